# A UR arm over the wire: flowgrasp's own `ur.rtde` node drives the TCP round a 10 cm
# square at the served cell's start pose (x 0.70..0.80, y 0.08..0.18, z 0.5), with movel
# (one per corner) or, with --set path.mode=speedl, a speedl towards the corner with every
# state. Against the simulated cell served as a UR controller:
#   flowgrasp sim serve --trace trace.csv            (in one terminal)
#   flowgrasp run graphs/ur_square.yaml              (in another)
# A real arm or URSim: --set arm.host=ADDRESS (docs/robots.md; move it to the start first).
version: 1
name: ur_square
nodes:
  - id: arm
    op: ur.rtde
    inputs: { commands: { from: path.commands, feedback: true } }
    params: { host: 127.0.0.1, frequency: 125, duration_s: 8, max_speed: 0.25 }
  - id: path
    op: control.waypoints
    inputs: { robot_state: arm.robot_state }
    params:
      waypoints: [0.70, 0.08, 0.5,  0.80, 0.08, 0.5,  0.80, 0.18, 0.5,  0.70, 0.18, 0.5,  0.70, 0.08, 0.5]
      mode: movel
      speed: 0.1
      acceleration: 0.5
  - id: progress
    op: sink.jsonl
    inputs: { in: path.progress }
    params: { path: "-" }
  - id: metrics
    op: sink.jsonl
    inputs: { in: arm.metrics }
    params: { path: "-" }
