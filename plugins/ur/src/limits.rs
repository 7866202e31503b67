//! The command limits `ur.rtde` enforces itself, before a command goes on the wire: a
//! command beyond them is refused (never clipped: the controller that asked for it must
//! hear that it was not done), whatever the arm's own safety configuration would allow.

use flowgrasp_engine::payload::ArmCommand;
use nalgebra::Vector3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// TCP speed, m/s (speedl, movel).
    pub speed: f64,
    /// TCP angular speed, rad/s (speedl).
    pub angular_speed: f64,
    /// TCP acceleration, m/s^2 (speedl, movel; stops are capped at it).
    pub acceleration: f64,
    /// Joint speed, rad/s (speedj, movej).
    pub joint_speed: f64,
    /// Joint acceleration, rad/s^2 (speedj, movej).
    pub joint_acceleration: f64,
    /// Longest hold of a speedl or speedj, s.
    pub hold_s: f64,
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
}

fn norm3(v: &[f64]) -> f64 {
    Vector3::new(v[0], v[1], v[2]).norm()
}

fn above(what: &str, value: f64, limit: f64, param: &str, unit: &str) -> Result<(), String> {
    if value > limit {
        return Err(format!(
            "{what} {value} {unit} is above {param} {limit} {unit}"
        ));
    }
    Ok(())
}

impl Limits {
    fn inside(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.workspace_min[i] && p[i] <= self.workspace_max[i])
    }

    fn in_box(&self, what: &str, p: &Vector3<f64>) -> Result<(), String> {
        if self.inside(p) {
            return Ok(());
        }
        Err(format!(
            "{what} [{:.4}, {:.4}, {:.4}] m is outside the workspace box {:?}..{:?}",
            p.x, p.y, p.z, self.workspace_min, self.workspace_max
        ))
    }

    fn hold(&self, name: &str, t: f64) -> Result<(), String> {
        if t <= 0.0 {
            return Err(format!(
                "{name} holds forever (t = {t}): it must expire, so that the arm stops when the commands stop"
            ));
        }
        above(&format!("{name} hold"), t, self.hold_s, "max_hold_s", "s")
    }

    /// Whether `command` may be sent with the TCP at `tcp` (base frame, m): `Err` says
    /// which limit it breaks. A stop is always allowed (see [`Limits::stop_deceleration`]).
    pub fn check(&self, command: &ArmCommand, tcp: &Vector3<f64>) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match command {
            ArmCommand::TcpVelocity {
                twist,
                acceleration,
                duration_s,
            } => {
                if !finite(twist) || !acceleration.is_finite() || !duration_s.is_finite() {
                    return Err("speedl with a number that is not finite".into());
                }
                above("speedl speed", norm3(twist), self.speed, "max_speed", "m/s")?;
                above(
                    "speedl angular speed",
                    norm3(&twist[3..]),
                    self.angular_speed,
                    "max_angular_speed",
                    "rad/s",
                )?;
                above(
                    "speedl acceleration",
                    *acceleration,
                    self.acceleration,
                    "max_acceleration",
                    "m/s^2",
                )?;
                self.hold("speedl", *duration_s)?;
                // Where the hold would take the TCP if no other command followed.
                let end = tcp + Vector3::new(twist[0], twist[1], twist[2]) * *duration_s;
                self.in_box("speedl would take the TCP to", &end)
            }
            ArmCommand::MoveL {
                pose,
                speed,
                acceleration,
            } => {
                let p = pose.translation.vector;
                if !finite(p.as_slice()) || !speed.is_finite() || !acceleration.is_finite() {
                    return Err("movel with a number that is not finite".into());
                }
                above("movel speed", *speed, self.speed, "max_speed", "m/s")?;
                above(
                    "movel acceleration",
                    *acceleration,
                    self.acceleration,
                    "max_acceleration",
                    "m/s^2",
                )?;
                self.in_box("movel target", &p)
            }
            ArmCommand::MoveJ {
                joints,
                speed,
                acceleration,
            } => {
                if !finite(joints) || !speed.is_finite() || !acceleration.is_finite() {
                    return Err("movej with a number that is not finite".into());
                }
                above(
                    "movej speed",
                    *speed,
                    self.joint_speed,
                    "max_joint_speed",
                    "rad/s",
                )?;
                above(
                    "movej acceleration",
                    *acceleration,
                    self.joint_acceleration,
                    "max_joint_acceleration",
                    "rad/s^2",
                )
            }
            ArmCommand::JointVelocity {
                qd,
                acceleration,
                duration_s,
            } => {
                if !finite(qd) || !acceleration.is_finite() || !duration_s.is_finite() {
                    return Err("speedj with a number that is not finite".into());
                }
                let fastest = qd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                above(
                    "speedj joint speed",
                    fastest,
                    self.joint_speed,
                    "max_joint_speed",
                    "rad/s",
                )?;
                above(
                    "speedj acceleration",
                    *acceleration,
                    self.joint_acceleration,
                    "max_joint_acceleration",
                    "rad/s^2",
                )?;
                self.hold("speedj", *duration_s)
            }
            ArmCommand::Stop { .. } => Ok(()),
        }
    }

    /// A stop's deceleration as sent: capped at `acceleration`; a deceleration that is not
    /// a positive number becomes the cap (a stop is never refused).
    pub fn stop_deceleration(&self, asked: f64) -> f64 {
        if asked.is_finite() && asked > 0.0 {
            asked.min(self.acceleration)
        } else {
            self.acceleration
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flowgrasp_engine::payload::Pose;
    use nalgebra::Translation3;

    fn limits() -> Limits {
        Limits {
            speed: 0.25,
            angular_speed: 1.0,
            acceleration: 2.0,
            joint_speed: 1.0,
            joint_acceleration: 1.5,
            hold_s: 0.5,
            workspace_min: [-1.0, -1.0, 0.05],
            workspace_max: [1.0, 1.0, 1.0],
        }
    }

    fn speedl(twist: [f64; 6], acceleration: f64, duration_s: f64) -> ArmCommand {
        ArmCommand::TcpVelocity {
            twist,
            acceleration,
            duration_s,
        }
    }

    fn movel(xyz: [f64; 3], speed: f64, acceleration: f64) -> ArmCommand {
        ArmCommand::MoveL {
            pose: Pose::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                Default::default(),
            ),
            speed,
            acceleration,
        }
    }

    /// Each limit: a command just inside passes, one just beyond is refused with its line.
    #[test]
    fn each_limit_refuses_what_is_beyond_it_and_nothing_else() {
        let l = limits();
        let at = Vector3::new(0.5, 0.0, 0.5);
        let check = |c: ArmCommand| l.check(&c, &at);
        assert_eq!(
            check(speedl([0.25, 0.0, 0.0, 0.0, 0.0, 0.0], 2.0, 0.5)),
            Ok(())
        );
        assert_eq!(
            check(speedl([0.0, -0.5, 0.0, 0.0, 0.0, 0.0], 1.0, 0.1)).unwrap_err(),
            "speedl speed 0.5 m/s is above max_speed 0.25 m/s"
        );
        assert_eq!(
            check(speedl([0.0, 0.0, 0.0, 0.0, 0.0, 1.5], 1.0, 0.1)).unwrap_err(),
            "speedl angular speed 1.5 rad/s is above max_angular_speed 1 rad/s"
        );
        assert_eq!(
            check(speedl([0.1, 0.0, 0.0, 0.0, 0.0, 0.0], 2.5, 0.1)).unwrap_err(),
            "speedl acceleration 2.5 m/s^2 is above max_acceleration 2 m/s^2"
        );
        assert_eq!(
            check(speedl([0.1, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0, 0.6)).unwrap_err(),
            "speedl hold 0.6 s is above max_hold_s 0.5 s"
        );
        assert_eq!(
            check(speedl([0.1, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0, 0.0)).unwrap_err(),
            "speedl holds forever (t = 0): it must expire, so that the arm stops when the commands stop"
        );
        // 0.5 s down at 0.2 m/s from z 0.1 ends at z 0.0, under the box's floor of 0.05.
        assert_eq!(
            l.check(
                &speedl([0.0, 0.0, -0.2, 0.0, 0.0, 0.0], 1.0, 0.5),
                &Vector3::new(0.5, 0.0, 0.1)
            )
            .unwrap_err(),
            "speedl would take the TCP to [0.5000, 0.0000, 0.0000] m is outside the workspace box [-1.0, -1.0, 0.05]..[1.0, 1.0, 1.0]"
        );
        assert_eq!(check(movel([0.5, 0.1, 0.3], 0.25, 2.0)), Ok(()));
        assert_eq!(
            check(movel([0.5, 0.1, 0.3], 0.3, 1.0)).unwrap_err(),
            "movel speed 0.3 m/s is above max_speed 0.25 m/s"
        );
        assert_eq!(
            check(movel([0.5, 0.1, 0.3], 0.1, 3.0)).unwrap_err(),
            "movel acceleration 3 m/s^2 is above max_acceleration 2 m/s^2"
        );
        assert_eq!(
            check(movel([0.5, 0.1, 0.04], 0.1, 1.0)).unwrap_err(),
            "movel target [0.5000, 0.1000, 0.0400] m is outside the workspace box [-1.0, -1.0, 0.05]..[1.0, 1.0, 1.0]"
        );
        let movej = |speed, acceleration| ArmCommand::MoveJ {
            joints: [0.0, -1.5, 1.5, -1.5, -1.5, 0.0],
            speed,
            acceleration,
        };
        assert_eq!(check(movej(1.0, 1.5)), Ok(()));
        assert_eq!(
            check(movej(1.2, 1.0)).unwrap_err(),
            "movej speed 1.2 rad/s is above max_joint_speed 1 rad/s"
        );
        assert_eq!(
            check(movej(0.5, 1.6)).unwrap_err(),
            "movej acceleration 1.6 rad/s^2 is above max_joint_acceleration 1.5 rad/s^2"
        );
        let speedj = |qd5, acceleration, duration_s| ArmCommand::JointVelocity {
            qd: [0.0, 0.0, 0.0, 0.0, 0.0, qd5],
            acceleration,
            duration_s,
        };
        assert_eq!(check(speedj(-1.0, 1.5, 0.5)), Ok(()));
        assert_eq!(
            check(speedj(-1.1, 1.0, 0.1)).unwrap_err(),
            "speedj joint speed 1.1 rad/s is above max_joint_speed 1 rad/s"
        );
        assert_eq!(
            check(speedj(0.1, 2.0, 0.1)).unwrap_err(),
            "speedj acceleration 2 rad/s^2 is above max_joint_acceleration 1.5 rad/s^2"
        );
        assert_eq!(
            check(speedj(0.1, 1.0, 1.0)).unwrap_err(),
            "speedj hold 1 s is above max_hold_s 0.5 s"
        );
        assert_eq!(
            check(speedl([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0, 0.1)).unwrap_err(),
            "speedl with a number that is not finite"
        );
    }

    #[test]
    fn stops_are_never_refused_and_capped_at_the_acceleration_limit() {
        let l = limits();
        let stop = ArmCommand::Stop { deceleration: 9.0 };
        assert_eq!(l.check(&stop, &Vector3::zeros()), Ok(()));
        assert_eq!(l.stop_deceleration(9.0), 2.0);
        assert_eq!(l.stop_deceleration(1.0), 1.0);
        assert_eq!(l.stop_deceleration(f64::NAN), 2.0);
        assert_eq!(l.stop_deceleration(0.0), 2.0);
    }
}
