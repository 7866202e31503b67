//! The robot: the transform tree world -> base -> tool -> camera (with the camera's pinhole,
//! so the frustum moves with the tool), its joints and TCP twist, and the commands.

use crate::entities as e;
use crate::log::{pinhole, transform};
use crate::stream::Recorder;
use flowgrasp_engine::OpError;
use flowgrasp_engine::camera::CameraGeometry;
use flowgrasp_engine::payload::{ArmCommand, Command, RobotState, StampedPose};
use re_sdk_types::archetypes::{Scalars, TextLog, TransformAxes3D};

/// The camera: tool -> camera (its hand-eye transform, when it has one) and the pinhole.
pub fn camera(out: &Recorder, t: u64, camera: &CameraGeometry) -> Result<(), OpError> {
    out.at(t);
    if let Some(hand_eye) = &camera.hand_eye {
        out.log(e::CAMERA, &transform(hand_eye))?;
    }
    out.log(e::IMAGE, &pinhole(camera))
}

/// Camera-to-world poses of a replay: a frame with axes that moves along the trajectory.
pub fn poses(out: &Recorder, poses: &[StampedPose]) -> Result<(), OpError> {
    for p in poses {
        out.at(p.t);
        out.log(e::CAMERA_POSE, &transform(&p.pose))?;
        out.log(e::CAMERA_POSE, &TransformAxes3D::new(0.05))?;
    }
    Ok(())
}

fn scalars(values: &[f64]) -> Scalars {
    Scalars::new(values.iter().copied())
}

/// Per state: base -> tool, the six joints, the TCP twist, the fingers' closure.
pub fn states(out: &Recorder, states: &[RobotState]) -> Result<(), OpError> {
    for s in states {
        out.at(s.t);
        out.log(e::TOOL, &transform(&s.tcp_pose))?;
        out.log(e::JOINTS, &scalars(&s.joints))?;
        out.log(e::TCP_SPEED, &scalars(&s.tcp_speed))?;
        out.log(e::CLOSURE, &Scalars::single(s.gripper.closure))?;
    }
    Ok(())
}

/// Commanded twists and joint speeds as scalars (a stop is a zero twist); moves and gripper
/// commands as text.
pub fn commands(out: &Recorder, commands: &[Command]) -> Result<(), OpError> {
    for c in commands {
        match c {
            Command::Arm { t, command } => {
                out.at(*t);
                match command {
                    ArmCommand::TcpVelocity { twist, .. } => out.log(e::TWIST, &scalars(twist))?,
                    ArmCommand::JointVelocity { qd, .. } => out.log(e::QD, &scalars(qd))?,
                    ArmCommand::Stop { .. } => out.log(e::TWIST, &scalars(&[0.0; 6]))?,
                    ArmCommand::MoveL { pose, .. } => {
                        let p = pose.translation.vector;
                        let text = format!("movel to [{:.3}, {:.3}, {:.3}]", p.x, p.y, p.z);
                        out.log(e::COMMAND_LOG, &TextLog::new(text))?
                    }
                    ArmCommand::MoveJ { joints, .. } => {
                        let text = format!("movej to {joints:.3?}");
                        out.log(e::COMMAND_LOG, &TextLog::new(text))?
                    }
                }
            }
            Command::Gripper { t, command } => {
                out.at(*t);
                out.log(
                    e::COMMAND_LOG,
                    &TextLog::new(format!("gripper {command:?}")),
                )?;
            }
        }
    }
    Ok(())
}
