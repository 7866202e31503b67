# A device in a closed loop (examples/device_loop.rs): a point mass that a P controller
# drives to a set point. The controller's force comes back to the plant over a feedback
# edge; the plant applies, at each step T, every force computed before T.
version: 1
name: device_loop
nodes:
  - id: plant
    op: toy.point_mass
    inputs: { force: { from: control.force, feedback: true } }
    params: { step_us: 1000, damping: 6.0, steps: 3000 }
  - id: control
    op: toy.p_controller
    inputs: { state: plant.state }
    params: { set_point: 1.0, kp: 25.0, tolerance: 0.001 }
