# Hand-eye calibration scan (run by `flowgrasp calibrate`, which sets the start pose and the
# sinks' paths for each scan; run directly, the sinks write beside this file): the
# model-based perception of graphs/model_based.yaml on the `fixture` scene, one box standing
# at a known place. The cell's mounting errors are those of the grasping graphs: the
# calibration is what recovers them.
version: 1
name: calibrate
nodes:
  - id: cell
    op: sim.cell
    # The closed loop: the sequencer's commands come back to the cell, which applies
    # those stamped before each slice at its start (docs/graph-files.md, feedback edges).
    inputs: { commands: { from: sequencer.commands, feedback: true } }
    params:
      scene: fixture
      seed: 1
      lighting: normal
      start_pose: [0.60, 0.18, 0.65, 0.0]
      tilt_deg: [0.4, -0.3]
      offset_m: [0.002, -0.0015, 0.0]
      labels: false
      # The 4 s scan and the estimate after it.
      duration_s: 4.5
  - id: denoise
    op: noise.background_activity
    inputs: { events: cell.events }
    params: { dt_us: 2000 }
  - id: emvs
    op: emvs
    inputs: { events: denoise.events, poses: cell.poses, camera: cell.camera }
    params: { window_us: 4000000, max_windows: 1, min_depth: 0.4, max_depth: 1.1, planes: 150, missing_poses: skip }
  - id: depth
    op: emvs.merge
    inputs: { partial: emvs.partial }
  - id: outliers
    op: cloud.outlier
    inputs: { cloud: depth.cloud }
    params: { method: radius, radius: 0.03, min_neighbors: 2 }
  - id: clusters
    op: cloud.cluster
    inputs: { cloud: outliers.cloud }
    params: { tolerance: 0.03, min_size: 20 }
  - id: register
    op: register.inexact_model
    inputs: { clusters: clusters.clusters }
  - id: sequencer
    op: task.sequencer
    inputs:
      robot_state: cell.robot_state
      camera: cell.camera
      objects: register.objects
    params: { mode: model_based, explore_s: 4.0, explore_speed: 0.1 }
  - id: estimates
    op: sink.jsonl
    inputs: { in: register.objects }
    params: { path: calibration_estimates.jsonl }
  - id: states
    op: sink.jsonl
    inputs: { in: cell.robot_state }
    params: { path: calibration_states.jsonl }
  - id: camera
    op: sink.jsonl
    inputs: { in: cell.camera }
    params: { path: calibration_camera.jsonl }
