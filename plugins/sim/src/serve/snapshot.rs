//! The controller's state at one tick, as the RTDE output stream serves it.

use super::registers::Registers;
use flowgrasp_ur_protocol::rtde::{Value, output_type};

/// `joint_mode` of a joint under servo control (JOINT_RUNNING_MODE).
const JOINT_RUNNING: i32 = 253;

#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Controller ticks since the start (500 Hz).
    pub tick: u64,
    /// Controller time, seconds.
    pub timestamp: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub tcp_pose: [f64; 6],
    pub tcp_speed: [f64; 6],
    pub robot_mode: i32,
    pub safety_mode: i32,
    pub safety_status_bits: u32,
    pub robot_status_bits: u32,
    pub runtime_state: u32,
    pub registers: Registers,
}

impl Snapshot {
    /// The value of an output variable. Variables the simulated cell does not model (tool
    /// I/O, currents, temperatures, ...) are served as zeros of their type; `None` for a
    /// name the controller does not have.
    pub fn value(&self, name: &str) -> Option<Value> {
        Some(match name {
            "timestamp" => Value::Double(self.timestamp),
            "actual_q" | "target_q" => Value::Vector6d(self.q),
            "actual_qd" | "target_qd" => Value::Vector6d(self.qd),
            "actual_TCP_pose" | "target_TCP_pose" => Value::Vector6d(self.tcp_pose),
            "actual_TCP_speed" | "target_TCP_speed" => Value::Vector6d(self.tcp_speed),
            "robot_mode" => Value::Int32(self.robot_mode),
            "safety_mode" | "safety_status" => Value::Int32(self.safety_mode),
            "safety_status_bits" => Value::Uint32(self.safety_status_bits),
            "robot_status_bits" => Value::Uint32(self.robot_status_bits),
            "runtime_state" => Value::Uint32(self.runtime_state),
            "joint_mode" => Value::Vector6Int32([JOINT_RUNNING; 6]),
            "speed_scaling" => Value::Double(1.0),
            "target_speed_fraction" => Value::Double(self.registers.speed_slider_fraction),
            _ => {
                return self
                    .registers
                    .read(name)
                    .or_else(|| output_type(name).map(|t| t.zero()));
            }
        })
    }
}
