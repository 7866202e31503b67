# The paper's model-free pipeline (Algorithm "Purely Event-based Multiple-object Grasping")
# in the simulated cell. Run: flowgrasp run graphs/model_free.yaml
# Experiments: --set cell.scene=sizes|shapes, --set cell.lighting=low, --set cell.seed=N
# (`flowgrasp experiments` runs graphs/experiments.yaml for 5 seeds and writes the summary).
version: 1
name: model_free
nodes:
  - id: cell
    op: sim.cell
    # The closed loop: the sequencer's commands come back to the cell, which applies
    # those stamped before each slice at its start (docs/graph-files.md, feedback edges).
    inputs: { commands: { from: sequencer.commands, feedback: true } }
    # Start 8 cm off-axis in y so the camera (8 cm beside the hand) looks at the region's
    # centre. Mounting errors: the paper's sources ("the camera is not installed exactly
    # parallel to the work plane", camera-gripper offset), at a fraction of a degree / mm.
    params:
      scene: three_boxes
      seed: 7
      lighting: normal
      start_pose: [0.70, 0.08, 0.50, 0.0]
      tilt_deg: [0.4, -0.3]
      offset_m: [0.002, -0.0015, 0.0]
      # The software's hand-eye transform, from `flowgrasp calibrate` (graphs/calibrate.yaml:
      # six scans of the fixture box; rms error of its estimates 5.99 mm -> 0.15 mm).
      hand_eye_calibration: [0.003196, 0.078869, -0.149440, 0.395587, -0.399508, 0.024532]
      duration_s: 100
  # Noise filter: support over 20 ms (the sloshing camera's edges move about 1 px per
  # 20 ms, so dv-processing's 2 ms left half of them unsupported), and as many supporters
  # as the measured shot noise makes unlikely (max_noise_pass): one in normal light, four
  # in low light (v2e's 5 Hz per pixel, which one supporter in 2 ms passed 8% of: a
  # thousand noise events per MEMS window that doubled every cluster's span;
  # tests/perception_low_light.rs). So --set cell.lighting=low needs nothing else.
  - id: denoise
    op: noise.background_activity
    inputs: { events: cell.events }
    params: { dt_us: 20000, max_noise_pass: 0.01 }
  # Depth exploration: EMVS over the first window (the exploration move); the sequencer
  # freezes the first cloud.
  - id: emvs
    op: emvs
    inputs: { events: denoise.events, poses: cell.poses, camera: cell.camera }
    params: { window_us: 2000000, max_windows: 1, min_depth: 0.3, max_depth: 1.2, planes: 100, missing_poses: skip }
  - id: depth
    op: emvs.merge
    inputs: { partial: emvs.partial }
  - id: segment
    op: mems
    inputs: { events: denoise.events }
    # min_cluster_size 25 (default 50): the weakest-contrast box must stay a cluster while
    # the hand turns above it (docs/tuning.md).
    params: { alpha: 0.35, beta: 4, window_us: 30000, min_cluster_size: 25 }
  - id: corners
    op: corners.eharris
    inputs: { events: denoise.events }
  # The target's corners (SAFE -> SALE through its mask) give the heat-map centre (SAVE);
  # corner_weight says how far the servo's centroid moves from the events' box centre
  # towards it. 0: the heat-map centre lands mid-edge where corners are unseen
  # (docs/tuning.md).
  # corner_weight 1 is the corners' centre alone (the paper's SAVE), 0.5 the mean of the two.
  - id: sequencer
    op: task.sequencer
    inputs:
      robot_state: cell.robot_state
      camera: cell.camera
      clusters: segment.clusters
      corners: corners.stable
      depth: depth.cloud
    params: { mode: model_free, corner_weight: 0.0 }
  # One readable line per phase, target, attempt and skip on stderr (servo debug records
  # left out); the metrics stay JSON lines on stdout.
  - id: progress
    op: sink.log
    inputs: { in: sequencer.progress }
    params: { path: "-", skip: servo }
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
      corners: corners.stable
      corner_centre: corners.centroid
      clusters: segment.clusters
      camera: cell.camera
      robot_state: cell.robot_state
      commands: sequencer.commands
      progress: sequencer.progress
      depth_map: depth.depth_map
      cloud: depth.cloud
      truth: cell.objects
      grasps: sequencer.grasps
      metrics: cell.metrics
