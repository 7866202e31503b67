# Replays the sample recording with its exact timestamps: ON events inside a crop, counted
# per 100 ms window (JSON lines on standard output) and in total.
version: 1
name: demo_replay
nodes:
  - id: replay
    op: replay.text
    params: { path: ../data/sample.txt }
  - id: on
    op: filter.polarity
    inputs: { events: replay.events }
    params: { keep: on }
  - id: crop
    op: filter.roi
    inputs: { events: on.events }
    params: { x: 40, y: 30, width: 266, height: 200 }
  - id: windows
    op: window.tumbling
    inputs: { events: crop.events }
    params: { length_us: 100000 }
  - id: rates
    op: sink.jsonl
    inputs: { in: windows.counts }
    params: { path: "-" }
  - id: total
    op: sink.count
    inputs: { in: crop.events }
