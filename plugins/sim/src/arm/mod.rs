//! The simulated UR10 controller: URScript-like motion commands executed at 500 Hz of
//! simulated time, inside the joint position and speed limits and the workspace box.
//!
//! Semantics (URScript manual, ROBOT_PROTOCOLS.md): `speedl(xd, a, t)` accelerates linearly
//! to the base-frame tool twist xd and holds it for t seconds (then decelerates); `movel` and
//! `movej` follow trapezoidal profiles in Cartesian and joint space; `stopl(a)` decelerates.
//! A command beyond the limits is refused with a reason and leaves the current motion as is;
//! a motion that would leave the limits stops the arm where it is (a protective stop), and so
//! does a `movel` whose line leaves the arm's configuration (a singularity ahead).

mod profile;

pub use profile::Trapezoid;

use crate::kinematics::{JointLimits, Joints, Ur10, Workspace};
use flowgrasp_engine::payload::ArmCommand;
use nalgebra::{Isometry3, Translation3};

/// Control period of the simulated controller (UR e-Series: 500 Hz).
pub const TICK_US: u64 = 2000;

/// A `movel` step needing a joint this many times faster than its limit is a jump to
/// another IK branch, not a motion (see `ArmSim::jumps`).
const JUMP_FACTOR: f64 = 10.0;

/// Cartesian limits of commands (UR10 tool speed limits of the default safety settings are
/// about 1 m/s; faster requests are refused, not clipped, so that the caller sees them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandLimits {
    pub tcp_speed: f64,
    pub tcp_rot_speed: f64,
    pub max_accel: f64,
}

impl Default for CommandLimits {
    fn default() -> Self {
        CommandLimits {
            tcp_speed: 1.0,
            tcp_rot_speed: std::f64::consts::PI,
            max_accel: 15.0,
        }
    }
}

#[derive(Clone, Debug)]
enum Motion {
    Idle,
    /// Ramp the commanded twist towards `target` until `end_us`, then towards zero.
    Twist {
        target: [f64; 6],
        accel: f64,
        end_us: u64,
    },
    /// Ramp joint velocities towards `target` until `end_us`, then towards zero.
    JointSpeed {
        target: Joints,
        accel: f64,
        end_us: u64,
    },
    /// movej: q(t) = from + delta * s(t) / distance.
    JointPath {
        from: Joints,
        delta: Joints,
        profile: Trapezoid,
        start_us: u64,
    },
    /// movel: straight line and slerp, both along the normalised profile s(t).
    LinePath {
        from: Isometry3<f64>,
        to: Isometry3<f64>,
        profile: Trapezoid,
        start_us: u64,
    },
}

pub struct ArmSim {
    pub kin: Ur10,
    pub limits: JointLimits,
    pub workspace: Workspace,
    pub command_limits: CommandLimits,
    pub q: Joints,
    pub qd: Joints,
    /// Commanded TCP twist while in a twist motion.
    twist: [f64; 6],
    motion: Motion,
    /// Protective stops and other notices since the last `take_notices`.
    notices: Vec<(u64, String)>,
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

impl ArmSim {
    pub fn new(kin: Ur10, q: Joints) -> Self {
        ArmSim {
            kin,
            limits: JointLimits::default(),
            workspace: Workspace::default(),
            command_limits: CommandLimits::default(),
            q,
            qd: [0.0; 6],
            twist: [0.0; 6],
            motion: Motion::Idle,
            notices: Vec::new(),
        }
    }

    pub fn tcp(&self) -> Isometry3<f64> {
        self.kin.fk(&self.q)
    }

    pub fn tcp_speed(&self) -> [f64; 6] {
        self.kin.twist(&self.q, &self.qd)
    }

    pub fn is_moving(&self) -> bool {
        !matches!(self.motion, Motion::Idle) || self.qd.iter().any(|v| v.abs() > 1e-12)
    }

    pub fn take_notices(&mut self) -> Vec<(u64, String)> {
        std::mem::take(&mut self.notices)
    }

    /// Joints for a TCP pose: the IK solution nearest to the current joints within limits.
    pub fn solve(&self, pose: &Isometry3<f64>) -> Result<Joints, String> {
        let solutions = self.kin.ik(pose, self.q[5]).map_err(|e| e.to_string())?;
        self.limits
            .pick_nearest(&solutions, &self.q)
            .ok_or_else(|| "every IK solution violates a joint limit".into())
    }

    /// Starts a command at time `now_us`, or refuses it with the reason.
    pub fn command(&mut self, command: &ArmCommand, now_us: u64) -> Result<(), String> {
        let lim = self.command_limits;
        let check_accel = |a: f64| {
            if !(a > 0.0 && a <= lim.max_accel) {
                return Err(format!("acceleration {a} outside (0, {}]", lim.max_accel));
            }
            Ok(())
        };
        let check_duration = |d: f64| {
            if !(0.0..=3600.0).contains(&d) {
                return Err(format!("duration {d} s outside 0..3600 s"));
            }
            Ok((d * 1e6) as u64)
        };
        match command {
            ArmCommand::TcpVelocity {
                twist,
                acceleration,
                duration_s,
            } => {
                if !finite(twist) {
                    return Err("twist has a non-finite component".into());
                }
                let v = (twist[0].powi(2) + twist[1].powi(2) + twist[2].powi(2)).sqrt();
                let w = (twist[3].powi(2) + twist[4].powi(2) + twist[5].powi(2)).sqrt();
                if v > lim.tcp_speed || w > lim.tcp_rot_speed {
                    return Err(format!(
                        "twist {v:.3} m/s, {w:.3} rad/s beyond the limits {} m/s, {:.3} rad/s",
                        lim.tcp_speed, lim.tcp_rot_speed
                    ));
                }
                check_accel(*acceleration)?;
                let end_us = now_us + check_duration(*duration_s)?;
                self.enter_twist_mode();
                self.motion = Motion::Twist {
                    target: *twist,
                    accel: *acceleration,
                    end_us,
                };
            }
            ArmCommand::JointVelocity {
                qd,
                acceleration,
                duration_s,
            } => {
                if !finite(qd) {
                    return Err("joint velocity has a non-finite component".into());
                }
                if let Some(i) = (0..6).find(|&i| qd[i].abs() > self.limits.speed[i]) {
                    return Err(format!(
                        "joint {i} speed {:.3} rad/s beyond its limit {:.3} rad/s",
                        qd[i], self.limits.speed[i]
                    ));
                }
                if !(*acceleration > 0.0 && acceleration.is_finite()) {
                    return Err(format!("joint acceleration {acceleration} must be > 0"));
                }
                let end_us = now_us + check_duration(*duration_s)?;
                self.motion = Motion::JointSpeed {
                    target: *qd,
                    accel: *acceleration,
                    end_us,
                };
            }
            ArmCommand::MoveJ {
                joints,
                speed,
                acceleration,
            } => {
                if !finite(joints) {
                    return Err("target joints have a non-finite component".into());
                }
                if let Some((i, v)) = self.limits.violation(joints) {
                    return Err(format!("target joint {i} = {v:.3} rad outside its limits"));
                }
                let fastest = self.limits.speed.iter().copied().fold(0.0, f64::max);
                if !(*speed > 0.0 && *speed <= fastest) {
                    return Err(format!(
                        "joint speed {speed} outside (0, {fastest:.3}] rad/s"
                    ));
                }
                if !(*acceleration > 0.0 && acceleration.is_finite()) {
                    return Err(format!("joint acceleration {acceleration} must be > 0"));
                }
                let delta: Joints = std::array::from_fn(|i| joints[i] - self.q[i]);
                let distance = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                // Slow the whole move so that no joint exceeds its own speed limit.
                let speed = (0..6)
                    .filter(|&i| delta[i].abs() > 1e-12)
                    .map(|i| self.limits.speed[i] * distance / delta[i].abs())
                    .fold(*speed, f64::min);
                let profile = Trapezoid::new(distance, speed, *acceleration);
                self.motion = Motion::JointPath {
                    from: self.q,
                    delta,
                    profile,
                    start_us: now_us,
                };
            }
            ArmCommand::MoveL {
                pose,
                speed,
                acceleration,
            } => {
                let p = pose.translation.vector;
                if !finite(p.as_slice()) || !pose.rotation.coords.iter().all(|c| c.is_finite()) {
                    return Err("target pose has a non-finite component".into());
                }
                if !self.workspace.contains(&p) {
                    return Err(format!(
                        "target ({:.3}, {:.3}, {:.3}) outside the workspace box",
                        p.x, p.y, p.z
                    ));
                }
                self.solve(pose)
                    .map_err(|e| format!("target unreachable: {e}"))?;
                if !(*speed > 0.0 && *speed <= lim.tcp_speed) {
                    return Err(format!(
                        "tool speed {speed} outside (0, {}] m/s",
                        lim.tcp_speed
                    ));
                }
                check_accel(*acceleration)?;
                let from = self.tcp();
                let linear = (p - from.translation.vector).norm();
                // Rotation shares the profile: 1 rad counts like 0.25 m (UR-like pace).
                let angular = from.rotation.angle_to(&pose.rotation) * 0.25;
                let profile = Trapezoid::new(linear.max(angular), *speed, *acceleration);
                self.motion = Motion::LinePath {
                    from,
                    to: *pose,
                    profile,
                    start_us: now_us,
                };
            }
            ArmCommand::Stop { deceleration } => {
                check_accel(*deceleration)?;
                self.enter_twist_mode();
                self.motion = Motion::Twist {
                    target: [0.0; 6],
                    accel: *deceleration,
                    end_us: now_us,
                };
            }
        }
        Ok(())
    }

    /// Starts twist control from the current TCP twist, so speed changes are continuous.
    fn enter_twist_mode(&mut self) {
        if !matches!(self.motion, Motion::Twist { .. }) {
            self.twist = self.tcp_speed();
        }
    }

    /// Advances the controller by one tick ending at `now_us`.
    pub fn tick(&mut self, now_us: u64) {
        let dt = TICK_US as f64 * 1e-6;
        let next: Option<Joints> = match self.motion.clone() {
            Motion::Idle => {
                self.qd = [0.0; 6];
                None
            }
            Motion::Twist {
                target,
                accel,
                end_us,
            } => {
                let goal = if now_us <= end_us { target } else { [0.0; 6] };
                ramp(&mut self.twist, &goal, accel * dt);
                if now_us > end_us && self.twist.iter().all(|v| v.abs() < 1e-12) {
                    self.motion = Motion::Idle;
                    self.qd = [0.0; 6];
                    None
                } else {
                    let mut qd = self.kin.joint_velocities(&self.q, &self.twist);
                    let scale = self.limits.speed_scale(&qd);
                    qd.iter_mut().for_each(|v| *v *= scale);
                    Some(std::array::from_fn(|i| self.q[i] + qd[i] * dt))
                }
            }
            Motion::JointSpeed {
                target,
                accel,
                end_us,
            } => {
                let goal = if now_us <= end_us { target } else { [0.0; 6] };
                let mut qd = self.qd;
                ramp(&mut qd, &goal, accel * dt);
                if now_us > end_us && qd.iter().all(|v| v.abs() < 1e-12) {
                    self.motion = Motion::Idle;
                    self.qd = [0.0; 6];
                    None
                } else {
                    Some(std::array::from_fn(|i| self.q[i] + qd[i] * dt))
                }
            }
            Motion::JointPath {
                from,
                delta,
                profile,
                start_us,
            } => {
                let t = now_us.saturating_sub(start_us) as f64 * 1e-6;
                let s = if profile.distance > 0.0 {
                    profile.position(t) / profile.distance
                } else {
                    1.0
                };
                if t >= profile.duration {
                    self.motion = Motion::Idle;
                }
                Some(std::array::from_fn(|i| from[i] + delta[i] * s))
            }
            Motion::LinePath {
                from,
                to,
                profile,
                start_us,
            } => {
                let t = now_us.saturating_sub(start_us) as f64 * 1e-6;
                let s = if profile.distance > 0.0 {
                    profile.position(t) / profile.distance
                } else {
                    1.0
                };
                let p = from.translation.vector.lerp(&to.translation.vector, s);
                let r = from.rotation.slerp(&to.rotation, s);
                match self.solve(&Isometry3::from_parts(Translation3::from(p), r)) {
                    Ok(q) if self.jumps(&q, dt) => {
                        self.protective_stop(
                            now_us,
                            format!(
                                "movel stopped before ({:.3}, {:.3}, {:.3}): the line leaves the arm's configuration there (a singularity or another IK branch)",
                                p.x, p.y, p.z
                            ),
                        );
                        None
                    }
                    Ok(q) => {
                        self.move_to(q, dt, now_us);
                        // The profile's end is the goal's time, not the arm's arrival: a
                        // step capped by the joint speeds goes on until it is there.
                        let arrived = (0..6).all(|i| (self.q[i] - q[i]).abs() < 1e-9);
                        if t >= profile.duration && arrived {
                            self.motion = Motion::Idle;
                        }
                        None
                    }
                    Err(e) => {
                        self.protective_stop(now_us, format!("movel stopped: {e}"));
                        None
                    }
                }
            }
        };
        if let Some(q_next) = next {
            self.move_to(q_next, dt, now_us);
        }
    }

    /// Whether reaching `q` in one tick needs some joint faster than `JUMP_FACTOR` times its
    /// limit: the nearest IK solution left the configuration the arm is in (at a
    /// singularity, e.g. the elbow straight, the next one lies on another branch). A real
    /// controller stops there rather than swing the arm across to it.
    fn jumps(&self, q: &Joints, dt: f64) -> bool {
        (0..6).any(|i| (q[i] - self.q[i]).abs() > JUMP_FACTOR * self.limits.speed[i] * dt)
    }

    /// Moves to `q_next` unless that leaves the limits; joint speeds are capped.
    fn move_to(&mut self, q_next: Joints, dt: f64, now_us: u64) {
        let mut qd: Joints = std::array::from_fn(|i| (q_next[i] - self.q[i]) / dt);
        let scale = self.limits.speed_scale(&qd);
        qd.iter_mut().for_each(|v| *v *= scale);
        let q: Joints = std::array::from_fn(|i| self.q[i] + qd[i] * dt);
        if let Some((i, v)) = self.limits.violation(&q) {
            self.protective_stop(
                now_us,
                format!("joint {i} would reach {v:.3} rad, beyond its limit"),
            );
            return;
        }
        let p = self.kin.fk(&q).translation.vector;
        if !self.workspace.contains(&p) {
            self.protective_stop(
                now_us,
                format!(
                    "TCP would leave the workspace box at ({:.3}, {:.3}, {:.3})",
                    p.x, p.y, p.z
                ),
            );
            return;
        }
        self.q = q;
        self.qd = qd;
    }

    fn protective_stop(&mut self, now_us: u64, why: String) {
        self.motion = Motion::Idle;
        self.qd = [0.0; 6];
        self.twist = [0.0; 6];
        self.notices
            .push((now_us, format!("protective stop: {why}")));
    }
}

/// Moves each component of `value` towards `goal` by at most `step` (vector-wise: the whole
/// difference is scaled so the direction is kept).
fn ramp<const N: usize>(value: &mut [f64; N], goal: &[f64; N], step: f64) {
    let diff: [f64; N] = std::array::from_fn(|i| goal[i] - value[i]);
    let norm = diff.iter().map(|d| d * d).sum::<f64>().sqrt();
    let k = if norm > step { step / norm } else { 1.0 };
    for i in 0..N {
        value[i] += diff[i] * k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    /// TCP 0.45 m above the table at (0.7, 0), pointing down.
    fn arm_above_table() -> ArmSim {
        let kin = Ur10::with_tool_length(0.2);
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let pose = Isometry3::from_parts(Translation3::new(0.7, 0.0, 0.45), down);
        let home = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let solver = ArmSim::new(kin.clone(), home);
        let q = solver.solve(&pose).expect("reachable");
        ArmSim::new(kin, q)
    }

    fn run(arm: &mut ArmSim, from_us: u64, to_us: u64) {
        let mut t = from_us + TICK_US;
        while t <= to_us {
            arm.tick(t);
            t += TICK_US;
        }
    }

    #[test]
    fn speedl_moves_at_the_commanded_speed_then_stops() {
        let mut arm = arm_above_table();
        let start = arm.tcp().translation.vector;
        let cmd = ArmCommand::TcpVelocity {
            twist: [0.0, 0.1, 0.0, 0.0, 0.0, 0.0],
            acceleration: 1.0,
            duration_s: 1.0,
        };
        arm.command(&cmd, 0).expect("accepted");
        run(&mut arm, 0, 500_000);
        let v = arm.tcp_speed();
        assert!(
            (v[1] - 0.1).abs() < 2e-3 && v[0].abs() < 2e-3 && v[2].abs() < 2e-3,
            "{v:?}"
        );
        run(&mut arm, 500_000, 1_400_000);
        assert!(!arm.is_moving());
        let moved = arm.tcp().translation.vector - start;
        // 1 s at 0.1 m/s, minus half the ramp-up, plus the ramp-down (0.1 s each at 1 m/s^2).
        assert!(
            (moved.y - 0.1).abs() < 0.005 && moved.x.abs() < 1e-3 && moved.z.abs() < 1e-3,
            "{moved}"
        );
        assert!(arm.take_notices().is_empty());
    }

    #[test]
    fn movel_reaches_the_target_pose() {
        let mut arm = arm_above_table();
        let mut target = arm.tcp();
        target.translation.vector += Vector3::new(-0.1, 0.15, -0.2);
        target.rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4) * target.rotation;
        arm.command(
            &ArmCommand::MoveL {
                pose: target,
                speed: 0.25,
                acceleration: 1.2,
            },
            0,
        )
        .expect("accepted");
        run(&mut arm, 0, 3_000_000);
        let reached = arm.tcp();
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
        assert!(reached.rotation.angle_to(&target.rotation) < 1e-6);
    }

    /// shapes seed 9: the octahedron-6 grasped at (0.90, 0.18), lifted straight up towards
    /// 0.40 m. The elbow straightens at about 0.39 m (the arm's reach in that configuration);
    /// the movel used to swing onto another IK branch there, leave the line by 11 cm and
    /// stop short of the goal without a notice.
    #[test]
    fn movel_beyond_the_reach_of_its_configuration_stops_on_the_line_with_a_notice() {
        let kin = Ur10::with_tool_length(0.25);
        let mut arm = ArmSim::new(kin, [0.374, -2.424, -0.953, 1.806, -1.571, 0.835]);
        let start = arm.tcp();
        let mut goal = start;
        goal.translation.vector.z = 0.40;
        arm.command(
            &ArmCommand::MoveL {
                pose: goal,
                speed: 0.25,
                acceleration: 1.0,
            },
            0,
        )
        .expect("the goal itself has an IK solution (on another branch)");
        let mut t = TICK_US;
        while t <= 3_000_000 {
            arm.tick(t);
            let off = (arm.tcp().translation.vector - start.translation.vector).xy();
            assert!(
                off.norm() < 1e-3,
                "left the line by {} m at {t}",
                off.norm()
            );
            t += TICK_US;
        }
        let z = arm.tcp().translation.z;
        assert!((0.35..0.395).contains(&z), "stopped at z = {z}");
        assert!(!arm.is_moving());
        let notices = arm.take_notices();
        assert_eq!(notices.len(), 1, "{notices:?}");
        assert!(notices[0].1.contains("configuration"), "{notices:?}");
    }

    #[test]
    fn movej_respects_joint_speed_limits() {
        let mut arm = arm_above_table();
        let mut target = arm.q;
        target[0] += 1.0;
        target[5] -= 2.0;
        arm.command(
            &ArmCommand::MoveJ {
                joints: target,
                speed: 3.0,
                acceleration: 10.0,
            },
            0,
        )
        .expect("accepted");
        let mut t = TICK_US;
        while t <= 4_000_000 {
            arm.tick(t);
            for i in 0..6 {
                assert!(
                    arm.qd[i].abs() <= arm.limits.speed[i] + 1e-9,
                    "joint {i} at {}",
                    arm.qd[i]
                );
            }
            t += TICK_US;
        }
        assert!((0..6).all(|i| (arm.q[i] - target[i]).abs() < 1e-9));
    }

    #[test]
    fn commands_beyond_limits_are_refused() {
        let mut arm = arm_above_table();
        let fast = ArmCommand::TcpVelocity {
            twist: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            acceleration: 1.0,
            duration_s: 1.0,
        };
        assert!(
            arm.command(&fast, 0)
                .unwrap_err()
                .contains("beyond the limits")
        );
        let mut q = arm.q;
        q[2] = 3.5;
        let elbow = ArmCommand::MoveJ {
            joints: q,
            speed: 1.0,
            acceleration: 1.0,
        };
        assert!(
            arm.command(&elbow, 0)
                .unwrap_err()
                .contains("outside its limits")
        );
        let far = ArmCommand::MoveL {
            pose: Isometry3::translation(1.15, 1.15, 0.5),
            speed: 0.2,
            acceleration: 1.0,
        };
        assert!(arm.command(&far, 0).unwrap_err().contains("unreachable"));
        let below = ArmCommand::MoveL {
            pose: Isometry3::translation(0.7, 0.0, -0.1),
            speed: 0.2,
            acceleration: 1.0,
        };
        assert!(arm.command(&below, 0).unwrap_err().contains("workspace"));
        assert!(!arm.is_moving());
    }

    #[test]
    fn speedl_into_the_table_stops_at_the_workspace_floor() {
        let mut arm = arm_above_table();
        let down = ArmCommand::TcpVelocity {
            twist: [0.0, 0.0, -0.5, 0.0, 0.0, 0.0],
            acceleration: 2.0,
            duration_s: 5.0,
        };
        arm.command(&down, 0).expect("accepted");
        run(&mut arm, 0, 3_000_000);
        let z = arm.tcp().translation.z;
        assert!(z >= arm.workspace.min.z - 1e-9 && z < 0.05, "z = {z}");
        let notices = arm.take_notices();
        assert_eq!(notices.len(), 1, "{notices:?}");
        assert!(notices[0].1.contains("workspace"));
        assert!(!arm.is_moving());
    }

    #[test]
    fn joint_velocity_stops_at_the_joint_limit() {
        let mut arm = arm_above_table();
        let speed = arm.limits.speed[5];
        let spin = ArmCommand::JointVelocity {
            qd: [0.0, 0.0, 0.0, 0.0, 0.0, speed],
            acceleration: 10.0,
            duration_s: 20.0,
        };
        arm.command(&spin, 0).expect("accepted");
        let mut t = TICK_US;
        while t <= 10_000_000 {
            arm.tick(t);
            assert!(
                arm.limits.violation(&arm.q).is_none(),
                "left the limits at {t}: {:?}",
                arm.q
            );
            t += TICK_US;
        }
        // Wrist 3 turned up to its +2 pi limit and the arm stopped there.
        assert!(
            arm.q[5] > 2.0 * std::f64::consts::PI - speed * 0.002 - 1e-9,
            "{}",
            arm.q[5]
        );
        assert!(!arm.is_moving());
        let notices = arm.take_notices();
        assert!(
            notices.iter().any(|(_, n)| n.contains("joint 5")),
            "{notices:?}"
        );
    }

    #[test]
    fn ik_picks_the_solution_nearest_to_the_current_joints() {
        let arm = arm_above_table();
        let mut pose = arm.tcp();
        pose.translation.vector += Vector3::new(0.01, -0.01, 0.005);
        let q = arm.solve(&pose).expect("reachable");
        // A small move gives a small joint change (not another of the 8 branches).
        let change = (0..6).map(|i| (q[i] - arm.q[i]).abs()).fold(0.0, f64::max);
        assert!(change < 0.1, "joint change {change} rad for a 1.5 cm move");
        assert!((arm.kin.fk(&q).translation.vector - pose.translation.vector).norm() < 1e-9);
    }
}
