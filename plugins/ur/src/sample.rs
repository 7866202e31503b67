//! The output recipe `ur.rtde` subscribes to, one data package of it as a [`Sample`], and a
//! sample as the `robot_state` payload that `sim.cell` emits.

use flowgrasp_engine::payload::{ArmStatus, GripperState, RobotState};
use flowgrasp_ur_protocol::pose;
use flowgrasp_ur_protocol::rtde::Value;

/// The variables of the output recipe, in recipe order.
pub const OUTPUTS: [&str; 7] = [
    "timestamp",
    "actual_q",
    "actual_qd",
    "actual_TCP_pose",
    "actual_TCP_speed",
    "robot_mode",
    "safety_mode",
];

/// One data package of [`OUTPUTS`].
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The controller's clock, s.
    pub timestamp: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub tcp_pose: [f64; 6],
    pub tcp_speed: [f64; 6],
    pub robot_mode: i32,
    pub safety_mode: i32,
}

impl Sample {
    /// The sample of decoded values in [`OUTPUTS`] order (the recipe's types are checked
    /// at setup, so `None` only for a controller that answered other types).
    pub fn from_values(values: &[Value]) -> Option<Sample> {
        let six = |v: &Value| match v {
            Value::Vector6d(x) => Some(*x),
            _ => None,
        };
        match values {
            [t, q, qd, tcp, speed, robot, safety] => Some(Sample {
                timestamp: t.as_f64()?,
                q: six(q)?,
                qd: six(qd)?,
                tcp_pose: six(tcp)?,
                tcp_speed: six(speed)?,
                robot_mode: robot.as_i32()?,
                safety_mode: safety.as_i32()?,
            }),
            _ => None,
        }
    }

    /// The controller's clock in whole µs.
    pub fn controller_us(&self) -> u64 {
        (self.timestamp * 1e6).round().max(0.0) as u64
    }

    /// As `sim.cell`'s `robot_state` at time `t`; the hand is not on this wire, so the
    /// gripper is the open default.
    pub fn robot_state(&self, t: u64) -> RobotState {
        RobotState {
            t,
            joints: self.q,
            tcp_pose: pose::to_isometry(&self.tcp_pose),
            tcp_speed: self.tcp_speed,
            gripper: GripperState::default(),
            status: ArmStatus {
                controller_us: self.controller_us(),
                robot_mode: self.robot_mode,
                safety_mode: self.safety_mode,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_in_recipe_order_make_a_robot_state() {
        let values = [
            Value::Double(12.3456785),
            Value::Vector6d([0.0, -1.5, 1.5, -1.5, -1.5, 0.0]),
            Value::Vector6d([0.0; 6]),
            Value::Vector6d([0.7, 0.08, 0.5, std::f64::consts::PI, 0.0, 0.0]),
            Value::Vector6d([0.0, 0.05, 0.0, 0.0, 0.0, 0.0]),
            Value::Int32(7),
            Value::Int32(3),
        ];
        let s = Sample::from_values(&values).expect("sample");
        assert_eq!(s.controller_us(), 12_345_679);
        let state = s.robot_state(2000);
        assert_eq!(state.t, 2000);
        assert_eq!(state.joints[1], -1.5);
        assert_eq!(state.tcp_speed[1], 0.05);
        assert!((state.tcp_pose.translation.vector.x - 0.7).abs() < 1e-15);
        assert_eq!(
            state.status,
            ArmStatus {
                controller_us: 12_345_679,
                robot_mode: 7,
                safety_mode: 3
            }
        );
        assert_eq!(Sample::from_values(&values[..6]), None);
        let mut wrong = values.clone();
        wrong[5] = Value::Double(7.0);
        assert_eq!(Sample::from_values(&wrong), None);
    }
}
