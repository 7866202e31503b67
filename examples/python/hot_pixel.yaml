# The NumPy hot-pixel filter (hot_pixel.py) on the repository's sample recording.
version: 1
name: python_hot_pixel
nodes:
  - id: replay
    op: replay.text
    params: { path: ../../data/sample.txt }
  - id: cool
    op: python
    inputs: { in: replay.events }
    params:
      module: hot_pixel.py
      class: HotPixelFilter
      params: { width: 346, height: 260, window_us: 100000, max_events: 20 }
  - id: total
    op: sink.count
    inputs: { in: cool.events }
  - id: summary
    op: sink.log
    inputs: { in: cool.records }
