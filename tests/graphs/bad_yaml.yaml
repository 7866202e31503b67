version: 1
nodes:
  - id: replay
    op: replay.text
    params: { path: x.txt
  - id: next
