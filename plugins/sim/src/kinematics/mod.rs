//! UR10 kinematics: DH forward kinematics, the analytic inverse (all 8 solutions), the
//! geometric Jacobian at the tool centre point, and the joint and workspace limits.

mod dh;
mod ik;
mod jacobian;
mod limits;

pub use dh::{UR10_DH, Ur10};
pub use ik::IkError;
pub use limits::{JointLimits, Workspace};

/// Six joint angles, radians: base, shoulder, elbow, wrist 1, wrist 2, wrist 3.
pub type Joints = [f64; 6];
