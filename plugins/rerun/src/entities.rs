//! The entity paths `sink.rerun` logs to (docs/viewing.md shows the tree). The camera's
//! image-plane entities live under its pinhole, so a viewer draws them on the frustum that
//! flies with the tool; 3-D ones are in the world frame.

/// The timeline: event time, a duration from the run's start (µs in flowgrasp, ns in Rerun).
pub const TIMELINE: &str = "event_time";

/// The arm's base; the simulated cell's base is the world origin.
pub const BASE: &str = "world/base";
/// The tool centre point (the robot state's TCP pose in the base frame).
pub const TOOL: &str = "world/base/tool";
/// The event camera on the tool (hand-eye transform) ...
pub const CAMERA: &str = "world/base/tool/camera";
/// ... and its pinhole: the image plane of every 2-D entity below.
pub const IMAGE: &str = "world/base/tool/camera/image";
pub const EVENTS: &str = "world/base/tool/camera/image/events";
pub const CORNERS: &str = "world/base/tool/camera/image/corners";
pub const CORNER_CENTRE: &str = "world/base/tool/camera/image/corner_centre";
pub const CLUSTERS: &str = "world/base/tool/camera/image/clusters";
pub const CLUSTER_BOXES: &str = "world/base/tool/camera/image/cluster_boxes";
pub const TARGET: &str = "world/base/tool/camera/image/target";
pub const TRACK: &str = "world/base/tool/camera/image/track";
pub const CLUSTER_AXES: &str = "world/base/tool/camera/image/cluster_axes";

/// Where the servo aligned on the target: its centre on the table and its principal axis.
pub const TARGET_CENTRE: &str = "world/target/centre";
pub const TARGET_AXIS: &str = "world/target/axis";

/// Camera-to-world poses of a `poses` stream (a replay without robot state).
pub const CAMERA_POSE: &str = "world/camera_pose";

/// EMVS: the reference view (transform + pinhole), its depth image, the cloud.
pub const DEPTH_VIEW: &str = "world/emvs/reference";
pub const DEPTH: &str = "world/emvs/reference/depth";
pub const CLOUD: &str = "world/cloud";

pub const ESTIMATES: &str = "world/objects/estimated";
pub const TRUTH: &str = "world/objects/true";
/// The latest grasp plan's TCP pose, and the hand's opening there.
pub const GRASP: &str = "world/grasp";
pub const GRASP_OPENING: &str = "world/grasp/opening";

/// Scalars: `robot/joints/q1..q6`, `robot/tcp_speed/vx..wz`, `robot/gripper/closure`,
/// `robot/command/twist/vx..wz`, `robot/command/qd/q1..q6`, `grasp/aperture_m`,
/// `grasp/spread_rad`, `metrics/e_gp_cm`, `metrics/e_gr_deg`.
pub const JOINTS: &str = "robot/joints";
pub const TCP_SPEED: &str = "robot/tcp_speed";
pub const CLOSURE: &str = "robot/gripper/closure";
pub const TWIST: &str = "robot/command/twist";
pub const QD: &str = "robot/command/qd";
pub const APERTURE: &str = "grasp/aperture_m";
pub const SPREAD: &str = "grasp/spread_rad";
pub const E_GP: &str = "metrics/e_gp_cm";
pub const E_GR: &str = "metrics/e_gr_deg";

/// Text logs: the sequencer's records (phases, targets, attempts), the cell's metrics, the
/// moves and gripper commands.
pub const PROGRESS_LOG: &str = "log/progress";
pub const METRICS_LOG: &str = "log/metrics";
pub const COMMAND_LOG: &str = "log/commands";

/// Names of the six twist components and of the six joints, for scalar paths.
pub const TWIST_AXES: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];
pub const JOINT_NAMES: [&str; 6] = ["q1", "q2", "q3", "q4", "q5", "q6"];
