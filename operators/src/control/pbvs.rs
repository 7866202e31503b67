//! `control.pbvs`: position-based visual servoing of the model-based approach (section
//! "Robot Manipulation and Grasp Planning"): inverse kinematics to the grasp pose, a
//! time-parametrised joint trajectory (the paper plans it with OMPL; here a minimum-jerk
//! quintic per joint, synchronised) and a PID controller per joint tracking it, which
//! outputs joint velocities (UR `speedj`).

use super::kinematics::{Arm, Joints};
use flowgrasp_engine::payload::{ArmCommand, Command, GraspPlan, Pose, RobotState};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use serde::Deserialize;

/// Minimum-jerk joint trajectory from `from` to `to` over `duration_s`.
#[derive(Clone, Debug)]
pub struct JointTrajectory {
    pub from: Joints,
    pub to: Joints,
    pub start_us: u64,
    pub duration_s: f64,
}

impl JointTrajectory {
    /// Duration so that no joint exceeds `max_speed` (rad/s): the quintic's peak speed is
    /// 1.875 x the mean speed.
    pub fn new(from: Joints, to: Joints, start_us: u64, max_speed: f64) -> Self {
        let span = (0..6).map(|i| (to[i] - from[i]).abs()).fold(0.0, f64::max);
        let duration_s = (1.875 * span / max_speed.max(1e-3)).max(0.2);
        JointTrajectory {
            from,
            to,
            start_us,
            duration_s,
        }
    }

    /// Desired joints and joint speeds at time `t_us`.
    pub fn sample(&self, t_us: u64) -> (Joints, Joints) {
        let s =
            (t_us.saturating_sub(self.start_us) as f64 * 1e-6 / self.duration_s).clamp(0.0, 1.0);
        let pos = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let vel = 30.0 * s * s * (1.0 - s) * (1.0 - s) / self.duration_s;
        (
            std::array::from_fn(|i| self.from[i] + (self.to[i] - self.from[i]) * pos),
            std::array::from_fn(|i| (self.to[i] - self.from[i]) * vel),
        )
    }

    pub fn end_us(&self) -> u64 {
        self.start_us + (self.duration_s * 1e6) as u64
    }
}

#[derive(Clone, Copy, Debug, Deserialize)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// Largest joint speed commanded, rad/s (UR10 base and shoulder: 2.09 rad/s).
    pub max_speed: f64,
}

impl Default for PidGains {
    fn default() -> Self {
        PidGains {
            kp: 4.0,
            ki: 0.5,
            kd: 0.05,
            max_speed: 0.8,
        }
    }
}

/// Per-joint PID on the tracking error, with the trajectory's speed as feed-forward.
#[derive(Clone, Debug)]
pub struct JointPid {
    pub gains: PidGains,
    integral: Joints,
    last_error: Option<(u64, Joints)>,
}

impl JointPid {
    pub fn new(gains: PidGains) -> Self {
        JointPid {
            gains,
            integral: [0.0; 6],
            last_error: None,
        }
    }

    pub fn step(&mut self, t_us: u64, q: &Joints, q_d: &Joints, qd_d: &Joints) -> Joints {
        let g = self.gains;
        let e: Joints = std::array::from_fn(|i| q_d[i] - q[i]);
        let (dt, de) = match self.last_error {
            Some((t0, e0)) if t_us > t0 => {
                let dt = (t_us - t0) as f64 * 1e-6;
                (
                    dt,
                    std::array::from_fn::<f64, 6, _>(|i| (e[i] - e0[i]) / dt),
                )
            }
            _ => (0.0, [0.0; 6]),
        };
        self.last_error = Some((t_us, e));
        std::array::from_fn(|i| {
            // Anti-windup: the integral is bounded to what max_speed can use.
            self.integral[i] = (self.integral[i] + e[i] * dt).clamp(-0.2, 0.2);
            let v = qd_d[i] + g.kp * e[i] + g.ki * self.integral[i] + g.kd * de[i];
            if v.is_finite() {
                v.clamp(-g.max_speed, g.max_speed)
            } else {
                0.0
            }
        })
    }
}

/// Trajectory + PID towards one goal pose.
#[derive(Clone, Debug)]
pub struct PbvsCore {
    pub arm: Arm,
    pub pid: JointPid,
    pub trajectory: Option<JointTrajectory>,
    /// Joint error under which the goal counts as reached, rad.
    pub tolerance: f64,
}

impl PbvsCore {
    pub fn new(arm: Arm, gains: PidGains, tolerance: f64) -> Self {
        PbvsCore {
            arm,
            pid: JointPid::new(gains),
            trajectory: None,
            tolerance,
        }
    }

    /// Plans a trajectory from the current joints to `goal` (IK near the current joints).
    pub fn set_goal(&mut self, t_us: u64, q: &Joints, goal: &Pose) -> Result<(), String> {
        let target = self.arm.ik(goal, q)?;
        self.trajectory = Some(JointTrajectory::new(
            *q,
            target,
            t_us,
            self.pid.gains.max_speed * 0.8,
        ));
        self.pid = JointPid::new(self.pid.gains);
        Ok(())
    }

    /// Joint speeds now, and whether the goal is reached (trajectory over, error small).
    pub fn step(&mut self, t_us: u64, q: &Joints) -> (Joints, bool) {
        let Some(traj) = &self.trajectory else {
            return ([0.0; 6], true);
        };
        let (q_d, qd_d) = traj.sample(t_us);
        let err = (0..6)
            .map(|i| (traj.to[i] - q[i]).abs())
            .fold(0.0, f64::max);
        let done = t_us >= traj.end_us() && err < self.tolerance;
        if done {
            return ([0.0; 6], true);
        }
        (self.pid.step(t_us, q, &q_d, &qd_d), false)
    }
}

/// A `speedj` command held a little longer than a control period.
pub fn speedj(t: u64, qd: Joints, hold_s: f64) -> Command {
    let qd = super::geometry::finite_or_zero(qd);
    Command::Arm {
        t,
        command: ArmCommand::JointVelocity {
            qd,
            acceleration: 4.0,
            duration_s: hold_s,
        },
    }
}

pub fn pbvs_params() -> Vec<ParamSpec> {
    let g = PidGains::default();
    vec![
        ParamSpec::float("kp", g.kp, "PID proportional gain, 1/s").range(0.0, 100.0),
        ParamSpec::float("ki", g.ki, "PID integral gain, 1/s^2").range(0.0, 100.0),
        ParamSpec::float("kd", g.kd, "PID derivative gain").range(0.0, 10.0),
        ParamSpec::float(
            "max_joint_speed",
            g.max_speed,
            "largest joint speed, rad/s (UR10: 2.09 base/shoulder)",
        )
        .range(0.01, 2.0),
        ParamSpec::float(
            "joint_tolerance",
            0.002,
            "joint error at which a goal is reached, rad",
        )
        .range(1e-5, 0.5),
        ParamSpec::float(
            "tool_length",
            0.25,
            "flange to TCP (Barrett fingertip centre), metres",
        )
        .range(0.0, 1.0),
    ]
}

/// The parameters of `pbvs_params()`, shared with `task.sequencer`.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct PbvsParams {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub max_joint_speed: f64,
    pub joint_tolerance: f64,
    pub tool_length: f64,
}

impl PbvsParams {
    /// The controller for a UR10 with this tool.
    pub fn core(&self) -> PbvsCore {
        let gains = PidGains {
            kp: self.kp,
            ki: self.ki,
            kd: self.kd,
            max_speed: self.max_joint_speed,
        };
        PbvsCore::new(Arm::ur10(self.tool_length), gains, self.joint_tolerance)
    }
}

#[derive(Deserialize)]
struct Params {
    #[serde(flatten)]
    pbvs: PbvsParams,
    hold_s: f64,
}

/// The standalone operator: drives the arm to the first grasp plan it receives.
struct PbvsOperator {
    core: PbvsCore,
    goal: Option<Pose>,
    planned: bool,
    done: bool,
    hold_s: f64,
}

impl Operator for PbvsOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        match data {
            Payload::Grasp(plans) => {
                if self.goal.is_none() {
                    self.goal = plans.first().map(|p: &GraspPlan| p.pose);
                }
            }
            Payload::RobotState(states) => {
                let Some(s) = states.last().copied() else {
                    return Ok(());
                };
                let s: RobotState = s;
                let Some(goal) = self.goal else { return Ok(()) };
                if !self.planned {
                    self.planned = true;
                    if let Err(e) = self.core.set_goal(time, &s.joints, &goal) {
                        self.done = true;
                        let rec = serde_json::json!({"type": "pbvs", "t": time, "error": e});
                        out.emit(1, time, Payload::Records(vec![rec.into()]));
                    }
                }
                if self.done {
                    return Ok(());
                }
                let (qd, done) = self.core.step(s.t, &s.joints);
                out.emit(
                    0,
                    time,
                    Payload::Commands(vec![speedj(time, qd, self.hold_s)]),
                );
                if done {
                    self.done = true;
                    let rec = serde_json::json!({"type": "pbvs", "t": time, "reached": true});
                    out.emit(1, time, Payload::Records(vec![rec.into()]));
                }
            }
            other => {
                return Err(OpError::unexpected_input(
                    "control.pbvs",
                    input,
                    other.kind(),
                ));
            }
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    Ok(Box::new(PbvsOperator {
        core: p.pbvs.core(),
        goal: None,
        planned: false,
        done: false,
        hold_s: p.hold_s,
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator("control.pbvs", "Position-based visual servoing: IK to the grasp pose, minimum-jerk joint trajectory, PID joint controller (speedj)", build)
        .input(PortSpec::new("grasps", PortKind::Grasp, "grasp plans; the first one is the goal"))
        .input(PortSpec::new("robot_state", PortKind::RobotState, "joints"))
        .output(PortSpec::new("commands", PortKind::Commands, "JointVelocity commands"))
        .output(PortSpec::new("status", PortKind::Records, "goal reached or IK failure"))
        .params(pbvs_params())
        .param(ParamSpec::float("hold_s", 0.05, "each joint speed is held this long unless renewed, s").range(0.002, 10.0))
        .exchange(Exchange::Single)
        .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::geometry::tcp_down;

    #[test]
    fn trajectory_is_smooth_and_ends_at_the_goal() {
        let t = JointTrajectory::new([0.0; 6], [1.0, 0.0, 0.0, 0.0, 0.0, -0.5], 1000, 1.0);
        assert!((t.duration_s - 1.875).abs() < 1e-12);
        let (q0, v0) = t.sample(1000);
        assert_eq!(q0, [0.0; 6]);
        assert!(v0.iter().all(|v| v.abs() < 1e-12));
        let (q1, _) = t.sample(t.end_us() + 10);
        assert!((q1[0] - 1.0).abs() < 1e-12 && (q1[5] + 0.5).abs() < 1e-12);
        let (_, vm) = t.sample(1000 + (t.duration_s * 0.5e6) as u64);
        assert!((vm[0] - 1.0).abs() < 1e-3, "peak {}", vm[0]);
    }

    /// The PID tracks the trajectory on an integrator plant and reaches the IK goal.
    #[test]
    fn pid_reaches_the_goal_pose() {
        let arm = Arm::ur10(0.25);
        let mut q = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let goal = tcp_down(0.75, 0.1, 0.1, 0.3);
        let mut core = PbvsCore::new(arm.clone(), PidGains::default(), 0.002);
        core.set_goal(0, &q, &goal).expect("reachable");
        let mut t = 0;
        let mut reached = false;
        for _ in 0..5000 {
            let (qd, done) = core.step(t, &q);
            if done {
                reached = true;
                break;
            }
            assert!(qd.iter().all(|v| v.abs() <= 0.8 + 1e-12));
            // Plant: the controller applies the speeds one 2 ms tick later.
            for i in 0..6 {
                q[i] += qd[i] * 0.002;
            }
            t += 2000;
        }
        assert!(reached);
        let e = Arm::pose_error(&arm.fk(&q), &goal);
        assert!(e.fixed_rows::<3>(0).norm() < 0.003, "{e}");
    }
}
