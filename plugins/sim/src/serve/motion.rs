//! URScript motions as the simulated arm's commands, with the checks the controller makes
//! before it moves (the arm itself checks limits, speeds and the workspace on every tick).

use super::program::Wait;
use crate::arm::{ArmSim, TICK_US};
use flowgrasp_engine::payload::ArmCommand;
use flowgrasp_ur_protocol::pose;
use flowgrasp_ur_protocol::urscript::{Motion, Target};

/// What the controller must do for a motion.
#[derive(Debug, PartialEq)]
pub enum Plan {
    Arm {
        command: ArmCommand,
        wait: Wait,
    },
    /// No arm command: wait (sleep, sync) or nothing (textmsg).
    Idle {
        wait: Wait,
        message: Option<String>,
    },
}

fn joints_for(arm: &ArmSim, target: &Target) -> Result<[f64; 6], String> {
    match target {
        Target::Joints(q) => Ok(*q),
        Target::Pose(p) => arm
            .solve(&pose::to_isometry(p))
            .map_err(|e| format!("movej target p{p:?} unreachable: {e}")),
    }
}

/// `t` > 0 sets the move's duration instead of its speed (URScript): the speed that covers
/// `distance` in `t` at the profile's cruise.
fn speed_for(v: f64, t: f64, distance: f64) -> f64 {
    if t > 0.0 { (distance / t).max(1e-6) } else { v }
}

pub fn plan(arm: &ArmSim, motion: &Motion, now_us: u64) -> Result<Plan, String> {
    let until = |t: f64| Wait::Until(now_us + (t.max(0.0) * 1e6) as u64);
    let arm_plan = |command, wait| Ok(Plan::Arm { command, wait });
    match motion {
        Motion::MoveJ {
            target, a, v, t, ..
        } => {
            let joints = joints_for(arm, target)?;
            if let Some((i, q)) = arm.limits.violation(&joints) {
                return Err(format!(
                    "movej target joint {i} = {q:.3} rad outside its limits"
                ));
            }
            let p = arm.kin.fk(&joints).translation.vector;
            if !arm.workspace.contains(&p) {
                return Err(format!(
                    "movej target puts the TCP at ({:.3}, {:.3}, {:.3}), outside the workspace box",
                    p.x, p.y, p.z
                ));
            }
            let distance = (0..6)
                .map(|i| (joints[i] - arm.q[i]).abs())
                .fold(0.0, f64::max);
            arm_plan(
                ArmCommand::MoveJ {
                    joints,
                    speed: speed_for(*v, *t, distance),
                    acceleration: *a,
                },
                Wait::Stopped,
            )
        }
        Motion::MoveL {
            target, a, v, t, ..
        } => {
            let goal = match target {
                Target::Pose(p) => pose::to_isometry(p),
                Target::Joints(q) => arm.kin.fk(q),
            };
            let distance = (goal.translation.vector - arm.tcp().translation.vector).norm();
            arm_plan(
                ArmCommand::MoveL {
                    pose: goal,
                    speed: speed_for(*v, *t, distance),
                    acceleration: *a,
                },
                Wait::Stopped,
            )
        }
        Motion::SpeedL { xd, a, t } => arm_plan(
            ArmCommand::TcpVelocity {
                twist: *xd,
                acceleration: *a,
                duration_s: *t,
            },
            until(*t),
        ),
        Motion::SpeedJ { qd, a, t } => arm_plan(
            ArmCommand::JointVelocity {
                qd: *qd,
                acceleration: *a,
                duration_s: *t,
            },
            until(*t),
        ),
        Motion::ServoJ { q, t, .. } => {
            // Track the set point: the joint speeds that reach it in t (the servo's gain
            // and lookahead are not modelled).
            let t = t.max(TICK_US as f64 * 1e-6);
            let qd = std::array::from_fn(|i| (q[i] - arm.q[i]) / t);
            arm_plan(
                ArmCommand::JointVelocity {
                    qd,
                    acceleration: 1e3,
                    duration_s: t,
                },
                until(t),
            )
        }
        Motion::StopL { a } => arm_plan(ArmCommand::Stop { deceleration: *a }, Wait::Stopped),
        Motion::StopJ { a } => {
            if !(*a > 0.0 && a.is_finite()) {
                return Err(format!("stopj deceleration {a} must be > 0"));
            }
            arm_plan(
                ArmCommand::JointVelocity {
                    qd: [0.0; 6],
                    acceleration: *a,
                    duration_s: 0.0,
                },
                Wait::Stopped,
            )
        }
        Motion::Sleep { t } => Ok(Plan::Idle {
            wait: until(*t),
            message: None,
        }),
        Motion::Sync => Ok(Plan::Idle {
            wait: Wait::Until(now_us + TICK_US),
            message: None,
        }),
        Motion::TextMsg(text) => Ok(Plan::Idle {
            wait: Wait::None,
            message: Some(text.clone()),
        }),
    }
}
