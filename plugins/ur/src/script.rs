//! Arm commands as URScript lines, the form every UR controller (CB3, e-Series, URSim,
//! `flowgrasp sim serve`) runs from its script ports: a line at top level replaces the
//! running program, so the newest command is the one the arm follows.

use flowgrasp_engine::payload::ArmCommand;
use flowgrasp_ur_protocol::pose;

/// Numbers as URScript reads them: Rust's `Display` of an f64 has no exponent and the
/// fewest digits that read back as the same value.
fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
    items.join(", ")
}

/// The line for `command`; a stop decelerates with `stop_deceleration` (already capped).
pub fn line(command: &ArmCommand, stop_deceleration: f64) -> String {
    match command {
        ArmCommand::TcpVelocity {
            twist,
            acceleration,
            duration_s,
        } => format!("speedl([{}], {acceleration}, {duration_s})\n", list(twist)),
        ArmCommand::JointVelocity {
            qd,
            acceleration,
            duration_s,
        } => format!("speedj([{}], {acceleration}, {duration_s})\n", list(qd)),
        ArmCommand::MoveL {
            pose: p,
            speed,
            acceleration,
        } => format!(
            "movel(p[{}], a={acceleration}, v={speed})\n",
            list(&pose::from_isometry(p))
        ),
        ArmCommand::MoveJ {
            joints,
            speed,
            acceleration,
        } => format!("movej([{}], a={acceleration}, v={speed})\n", list(joints)),
        ArmCommand::Stop { .. } => stop(stop_deceleration),
    }
}

pub fn stop(deceleration: f64) -> String {
    format!("stopl({deceleration})\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use flowgrasp_engine::payload::Pose;
    use flowgrasp_ur_protocol::urscript::{Motion, Target, command, parse};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    /// What the served controller's parser makes of a line.
    fn parsed(line: &str) -> Motion {
        command(&parse(line).expect("parses").statements[0]).expect("a motion")
    }

    #[test]
    fn lines_parse_back_to_the_same_motion() {
        assert_eq!(
            parsed(&line(
                &ArmCommand::TcpVelocity {
                    twist: [0.1, -0.02, 0.0, 0.0, 0.0, 0.3],
                    acceleration: 1.0,
                    duration_s: 0.1,
                },
                2.0
            )),
            Motion::SpeedL {
                xd: [0.1, -0.02, 0.0, 0.0, 0.0, 0.3],
                a: 1.0,
                t: 0.1
            }
        );
        let down = UnitQuaternion::from_scaled_axis(Vector3::new(std::f64::consts::PI, 0.0, 0.0));
        let pose = Pose::from_parts(Translation3::new(0.7, 0.08, 0.5), down);
        let text = line(
            &ArmCommand::MoveL {
                pose,
                speed: 0.1,
                acceleration: 0.5,
            },
            2.0,
        );
        assert_eq!(
            text,
            "movel(p[0.7, 0.08, 0.5, 3.141592653589793, 0, 0], a=0.5, v=0.1)\n"
        );
        let Motion::MoveL {
            target: Target::Pose(p),
            a,
            v,
            ..
        } = parsed(&text)
        else {
            panic!("movel")
        };
        assert_eq!((p, a, v), (pose::from_isometry(&pose), 0.5, 0.1));
        assert_eq!(
            line(
                &ArmCommand::MoveJ {
                    joints: [0.0, -1.5, 1.5, -1.5, -1.5, 0.0],
                    speed: 1.0,
                    acceleration: 1.5
                },
                2.0
            ),
            "movej([0, -1.5, 1.5, -1.5, -1.5, 0], a=1.5, v=1)\n"
        );
        assert_eq!(
            parsed(&line(
                &ArmCommand::JointVelocity {
                    qd: [0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
                    acceleration: 1.0,
                    duration_s: 0.2
                },
                2.0
            )),
            Motion::SpeedJ {
                qd: [0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
                a: 1.0,
                t: 0.2
            }
        );
        assert_eq!(
            line(&ArmCommand::Stop { deceleration: 9.0 }, 2.0),
            "stopl(2)\n"
        );
        assert_eq!(parsed(&stop(1e-7)), Motion::StopL { a: 1e-7 });
    }
}
