# Replays events.txt, turns it by half a turn and writes the result as JSON lines.
version: 1
name: rotate_demo
nodes:
  - id: replay
    op: replay.text
    params: { path: events.txt }
  - id: turn
    op: transform.rotate180
    inputs: { events: replay.events }
    params: { width: 4, height: 3 }
  - id: out
    op: sink.jsonl
    inputs: { in: turn.events }
    params: { path: turned.jsonl }
