//! Robot state and actuator commands: one command kind drives simulated and real robots.

use super::pose::Pose;
use serde::{Deserialize, Serialize};

/// State of the gripper (a Barrett hand in the paper's cell).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperState {
    /// Spread angle of the two moving fingers, radians (0..pi).
    pub spread: f64,
    /// Finger closure, 0 = open, 1 = fully closed.
    pub closure: f64,
    /// Whether an object is held.
    pub holding: Option<u32>,
}

/// What the arm's controller says about itself with each state: its own clock and its
/// modes, in Universal Robots' codes (RTDE `robot_mode`, `safety_mode`), which the
/// simulated UR10, the served controller and a real arm share.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmStatus {
    /// The controller's clock at this sample, µs since it started (RTDE `timestamp`).
    pub controller_us: u64,
    /// 7 running, 5 idle, 4 power on, 3 power off, ...
    pub robot_mode: i32,
    /// 1 normal, 2 reduced, 3 protective stop, 5 safeguard stop, 6/7 emergency stop, ...
    pub safety_mode: i32,
}

impl ArmStatus {
    pub const RUNNING: i32 = 7;
    pub const NORMAL: i32 = 1;
    pub const REDUCED: i32 = 2;
    pub const PROTECTIVE_STOP: i32 = 3;

    /// A running arm in normal safety at controller time `controller_us`.
    pub fn running(controller_us: u64) -> Self {
        ArmStatus {
            controller_us,
            robot_mode: Self::RUNNING,
            safety_mode: Self::NORMAL,
        }
    }
}

/// Recordings made before the status existed: a running arm at an unknown controller time.
impl Default for ArmStatus {
    fn default() -> Self {
        ArmStatus::running(0)
    }
}

/// The arm and gripper at time `t` (µs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    pub t: u64,
    /// Joint angles, radians (base, shoulder, elbow, wrist 1-3).
    pub joints: [f64; 6],
    /// Tool-centre-point pose in the base frame.
    pub tcp_pose: Pose,
    /// TCP twist in the base frame: vx vy vz (m/s), wx wy wz (rad/s).
    pub tcp_speed: [f64; 6],
    pub gripper: GripperState,
    #[serde(default)]
    pub status: ArmStatus,
}

/// A command for the arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ArmCommand {
    /// `speedl`: accelerate linearly (m/s^2) to a base-frame twist and hold it for `duration_s`.
    TcpVelocity {
        twist: [f64; 6],
        acceleration: f64,
        duration_s: f64,
    },
    /// `movel`: straight-line move of the TCP to a pose.
    MoveL {
        pose: Pose,
        speed: f64,
        acceleration: f64,
    },
    /// `movej`: joint-space move to joint angles.
    MoveJ {
        joints: [f64; 6],
        speed: f64,
        acceleration: f64,
    },
    /// Joint velocities (rad/s), e.g. from a joint-space PID controller.
    JointVelocity {
        qd: [f64; 6],
        acceleration: f64,
        duration_s: f64,
    },
    /// `stopl`: decelerate to rest.
    Stop { deceleration: f64 },
}

/// A command for the gripper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum GripperCommand {
    Open,
    Close,
    /// Spread angle of the moving fingers, radians.
    Spread(f64),
    /// Move the fingers to an opening (distance between the finger sides, metres) without
    /// grasping: the pre-grasp shape that clears the neighbours (Barrett `M pos`).
    Preshape(f64),
}

/// An actuator command, stamped with the event time that caused it (µs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Command {
    Arm { t: u64, command: ArmCommand },
    Gripper { t: u64, command: GripperCommand },
}

impl Command {
    /// The event time that caused the command (µs).
    pub fn t(&self) -> u64 {
        match self {
            Command::Arm { t, .. } | Command::Gripper { t, .. } => *t,
        }
    }
}
