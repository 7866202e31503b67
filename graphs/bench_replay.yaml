# Replays a native recording through two filters into a counter: the memory and throughput
# check of long replays. Give the file with --set replay.path=FILE.fgr.
version: 1
name: bench_replay
nodes:
  - id: replay
    op: replay.native
    params: { path: ../data/sample.fgr }
  - id: on
    op: filter.polarity
    inputs: { events: replay.out }
  - id: crop
    op: filter.roi
    inputs: { events: on.events }
    params: { x: 20, y: 20, width: 300, height: 220 }
  - id: total
    op: sink.count
    inputs: { in: crop.events }
