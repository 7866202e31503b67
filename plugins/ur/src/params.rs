//! The parameters of `ur.rtde`: where the controller is, how fast to stream, when to give
//! up, and the command limits the node enforces before anything goes on the wire.

use crate::limits::Limits;
use flowgrasp_engine::param_rules::ParamProblem;
use flowgrasp_engine::spec::{ParamDefault, ParamSpec, ParamType};
use serde::Deserialize;
use std::time::Duration;

#[derive(Clone, Debug, Deserialize)]
pub struct RtdeParams {
    pub host: String,
    pub rtde_port: u16,
    pub script_port: u16,
    pub frequency: f64,
    pub connect_timeout_ms: u64,
    pub stall_ms: u64,
    pub duration_s: f64,
    pub stop_deceleration: f64,
    pub max_speed: f64,
    pub max_angular_speed: f64,
    pub max_acceleration: f64,
    pub max_joint_speed: f64,
    pub max_joint_acceleration: f64,
    pub max_hold_s: f64,
    pub workspace_min: Vec<f64>,
    pub workspace_max: Vec<f64>,
}

impl RtdeParams {
    pub fn limits(&self) -> Limits {
        let three = |v: &[f64]| std::array::from_fn(|i| v.get(i).copied().unwrap_or(f64::NAN));
        Limits {
            speed: self.max_speed,
            angular_speed: self.max_angular_speed,
            acceleration: self.max_acceleration,
            joint_speed: self.max_joint_speed,
            joint_acceleration: self.max_joint_acceleration,
            hold_s: self.max_hold_s,
            workspace_min: three(&self.workspace_min),
            workspace_max: three(&self.workspace_max),
        }
    }

    pub fn connect_timeout(&self) -> Duration {
        Duration::from_millis(self.connect_timeout_ms)
    }

    pub fn stall(&self) -> Duration {
        Duration::from_millis(self.stall_ms)
    }
}

pub fn problems(p: &RtdeParams) -> Vec<ParamProblem> {
    let mut out = Vec::new();
    for (name, v) in [
        ("workspace_min", &p.workspace_min),
        ("workspace_max", &p.workspace_max),
    ] {
        if v.len() != 3 {
            out.push(ParamProblem::new(
                name,
                format!("must be 3 numbers (x y z, m), got {}", v.len()),
            ));
        }
    }
    if out.is_empty() && (0..3).any(|i| p.workspace_min[i] >= p.workspace_max[i]) {
        out.push(ParamProblem::new(
            "workspace_max",
            format!(
                "{:?} must be above workspace_min {:?} on every axis",
                p.workspace_max, p.workspace_min
            ),
        ));
    }
    if p.stop_deceleration > p.max_acceleration {
        out.push(ParamProblem::new(
            "stop_deceleration",
            format!(
                "{} is above max_acceleration {}: the node's own stop would break its limit",
                p.stop_deceleration, p.max_acceleration
            ),
        ));
    }
    out
}

pub fn params() -> Vec<ParamSpec> {
    vec![
        ParamSpec::string("host", "127.0.0.1", "the controller's address (a real arm, URSim, or `flowgrasp sim serve`)"),
        ParamSpec::int("rtde_port", 30004, "RTDE port").range(1.0, 65535.0),
        ParamSpec::int("script_port", 30002, "URScript port the commands go to (30002 secondary, 30003 real-time)").range(1.0, 65535.0),
        ParamSpec::float("frequency", 125.0, "RTDE output rate, Hz (a CB3 streams at most 125, an e-Series 500)").range(1.0, 500.0),
        ParamSpec::int("connect_timeout_ms", 2000, "connecting and the RTDE handshake give up after this long").range(10.0, 60_000.0),
        ParamSpec::int("stall_ms", 250, "no data package for this long stops the arm and fails the run").range(5.0, 60_000.0),
        ParamSpec::float("duration_s", 60.0, "controller time after the first sample at which the node stops the arm and ends").range(0.0, 86_400.0),
        ParamSpec::float("stop_deceleration", 2.0, "deceleration of the node's own stops (stall, fault, end), m/s^2").range(0.1, 15.0),
        ParamSpec::float("max_speed", 0.5, "refuse a speedl or movel faster than this, m/s").range(0.0, 3.0),
        ParamSpec::float("max_angular_speed", 1.0, "refuse a speedl turning faster than this, rad/s").range(0.0, 6.3),
        ParamSpec::float("max_acceleration", 2.0, "refuse a speedl or movel accelerating harder than this; stops are capped at it, m/s^2").range(0.0, 15.0),
        ParamSpec::float("max_joint_speed", 1.05, "refuse a speedj or movej with a joint faster than this, rad/s").range(0.0, 3.2),
        ParamSpec::float("max_joint_acceleration", 2.0, "refuse a speedj or movej accelerating harder than this, rad/s^2").range(0.0, 40.0),
        ParamSpec::float("max_hold_s", 0.5, "refuse a speedl or speedj that holds longer than this (or forever): the protocol's watchdog stops the arm when commands stop, s").range(0.002, 60.0),
        ParamSpec::new("workspace_min", ParamType::FloatList, ParamDefault::FloatList(&[-1.2, -1.2, 0.02]), "refuse a movel target, or a speedl that would pass during its hold, below this corner of the box (x y z, m)"),
        ParamSpec::new("workspace_max", ParamType::FloatList, ParamDefault::FloatList(&[1.2, 1.2, 1.2]), "the box's upper corner (x y z, m)"),
    ]
}
