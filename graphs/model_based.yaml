# The paper's model-based pipeline (Algorithm "Model-based Grasping Framework")
# in the simulated cell. Run: flowgrasp run graphs/model_based.yaml
# Experiments: --set cell.scene=sizes, --set cell.lighting=low, --set cell.seed=N
# (`flowgrasp experiments` runs graphs/experiments.yaml for 5 seeds and writes the summary).
version: 1
name: model_based
nodes:
  - id: cell
    op: sim.cell
    # The closed loop: the sequencer's commands come back to the cell, which applies
    # those stamped before each slice at its start (docs/graph-files.md, feedback edges).
    inputs: { commands: { from: sequencer.commands, feedback: true } }
    # The scan (a 10 cm square, see the sequencer) starts here so that its middle, EMVS's
    # reference view, puts the camera (8 cm beside the hand) 85 cm above the region's centre:
    # high enough to see the whole region in that one view. Mounting errors: the paper's sources ("the camera is not installed exactly
    # parallel to the work plane", camera-gripper offset), at a fraction of a degree / mm.
    params:
      scene: three_boxes
      seed: 7
      lighting: normal
      start_pose: [0.60, 0.18, 0.70, 0.0]
      tilt_deg: [0.4, -0.3]
      offset_m: [0.002, -0.0015, 0.0]
      # The software's hand-eye transform, from `flowgrasp calibrate` (graphs/calibrate.yaml:
      # six scans of the fixture box; rms error of its estimates 5.99 mm -> 0.15 mm).
      hand_eye_calibration: [0.003196, 0.078869, -0.149440, 0.395587, -0.399508, 0.024532]
      duration_s: 100
  - id: denoise
    op: noise.background_activity
    inputs: { events: cell.events }
    params: { dt_us: 2000 }
  # Scan stage: the sequencer moves the camera along a square of straight legs; EMVS over one
  # window = the scan, then outlier removal, Euclidean clustering and the inexact-model
  # registration per cluster. EMVS votes all (denoised) events, not only e-Harris corner
  # events as the paper does: in the simulated cell e-Harris fires along the whole of each
  # moving edge, and those sparse rays leave the DSI ambiguous (on the single box, kept
  # top-face pixels had a median depth error of -16 mm with corner events against 1.4 mm
  # with all events).
  - id: emvs
    op: emvs
    inputs: { events: denoise.events, poses: cell.poses, camera: cell.camera }
    params: { window_us: 4000000, min_depth: 0.4, max_depth: 1.1, planes: 150, missing_poses: skip }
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
  # One readable line per phase, target, attempt and skip on stderr (servo debug records
  # left out); the metrics stay JSON lines on stdout.
  - id: progress
    op: sink.log
    inputs: { in: sequencer.progress }
    params: { path: "-", skip: servo }
  - id: estimates
    op: sink.jsonl
    inputs: { in: register.objects }
    params: { path: "-" }
  - id: metrics
    op: sink.jsonl
    inputs: { in: cell.metrics }
    params: { path: "-" }
  # The Rerun viewer's wiring, idle unless given somewhere to log (docs/viewing.md):
  # --set viz.path=run.rrd writes a recording, --set viz.connect=true streams to a viewer.
  - id: viz
    op: sink.rerun
    inputs:
      events: denoise.events
      camera: cell.camera
      robot_state: cell.robot_state
      commands: sequencer.commands
      progress: sequencer.progress
      depth_map: depth.depth_map
      cloud: outliers.cloud
      objects: register.objects
      truth: cell.objects
      grasps: sequencer.grasps
      metrics: cell.metrics
