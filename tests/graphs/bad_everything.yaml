version: 1
name: bad_everything
nodes:
  - id: replay
    op: replay.text
    params: { path: ../../data/sample.txt, sped: 2 }
  - id: on
    op: filter.polarty
    inputs: { events: replay.events }
  - id: crop
    op: filter.roi
    inputs: { events: replya.events }
    params: { x: -4, width: "wide", translate: yes }
  - id: crop
    op: filter.roi
    inputs: { evnts: replay.events }
  - id: win
    op: window.tumbling
    inputs: { events: replay.counts }
    params: { length_us: 0 }
  - id: kinds
    op: window.tumbling
    inputs: { events: win.counts }
  - id: dangling
    op: filter.polarity
    params: { keep: both }
  - id: a
    op: filter.roi
    inputs: { events: b.events }
  - id: b
    op: filter.roi
    inputs: { events: a.events }
