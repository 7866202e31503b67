//! `control.waypoints`: drives the TCP through a list of points, one after the other, with
//! `movel` (one command per point, the next once the arm is there and at rest) or with
//! `speedl` (a twist along the line to the point, slowing in proportion to the distance
//! left, sent with every robot state). The orientation is the one the arm had at the first
//! state. A small, robot-agnostic controller for trying an arm out (graphs/ur_square.yaml).

use flowgrasp_engine::param_rules::{ParamProblem, refuse};
use flowgrasp_engine::payload::{ArmCommand, Command, Pose, Record, RobotState};
use flowgrasp_engine::spec::{OperatorSpec, ParamDefault, ParamSpec, ParamType, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use nalgebra::{Translation3, Vector3};
use serde::Deserialize;

const IN_STATE: usize = 0;
const OUT_COMMANDS: usize = 0;
const OUT_PROGRESS: usize = 1;

/// Below this TCP speed (m/s) a `movel` has come to rest.
const AT_REST: f64 = 1e-4;

#[derive(Clone, Debug, Deserialize)]
pub struct Params {
    pub waypoints: Vec<f64>,
    pub mode: String,
    pub speed: f64,
    pub acceleration: f64,
    pub tolerance: f64,
    pub gain: f64,
    pub hold_s: f64,
}

fn problems(p: &Params) -> Vec<ParamProblem> {
    let mut out = Vec::new();
    if p.waypoints.is_empty() || p.waypoints.len() % 3 != 0 {
        out.push(ParamProblem::new(
            "waypoints",
            format!(
                "must be x y z triples (a multiple of 3 numbers, at least 3), got {}",
                p.waypoints.len()
            ),
        ));
    }
    out
}

/// The controller's state, with no timely in it.
pub struct Waypoints {
    p: Params,
    points: Vec<Vector3<f64>>,
    next: usize,
    /// The orientation held along the path (the first state's), once seen.
    start: Option<Pose>,
    /// The `movel` to `points[next]` has been sent.
    sent: bool,
    done: bool,
}

impl Waypoints {
    pub fn new(p: Params) -> Self {
        let points = p
            .waypoints
            .chunks_exact(3)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect();
        Waypoints {
            p,
            points,
            next: 0,
            start: None,
            sent: false,
            done: false,
        }
    }

    fn pose(&self, point: &Vector3<f64>) -> Pose {
        let rotation = self.start.map(|s| s.rotation).unwrap_or_default();
        Pose::from_parts(Translation3::from(*point), rotation)
    }

    /// The commands and progress records for one state.
    pub fn on_state(&mut self, s: &RobotState) -> (Vec<Command>, Vec<Record>) {
        let (mut commands, mut records) = (Vec::new(), Vec::new());
        if self.done {
            return (commands, records);
        }
        self.start.get_or_insert(s.tcp_pose);
        let here = s.tcp_pose.translation.vector;
        let speed = Vector3::new(s.tcp_speed[0], s.tcp_speed[1], s.tcp_speed[2]).norm();
        let to_go = self.points[self.next] - here;
        let arrived = to_go.norm() <= self.p.tolerance;
        let arm = |command| Command::Arm { t: s.t, command };
        if arrived && (self.p.mode == "speedl" || speed < AT_REST) {
            records.push(Record(serde_json::json!({
                "type": "waypoint", "t": s.t, "index": self.next,
                "error_m": to_go.norm(),
            })));
            self.next += 1;
            self.sent = false;
            if self.next == self.points.len() {
                self.done = true;
                if self.p.mode == "speedl" {
                    commands.push(arm(ArmCommand::Stop {
                        deceleration: self.p.acceleration,
                    }));
                }
                records.push(Record(serde_json::json!({"type": "done", "t": s.t})));
                return (commands, records);
            }
        }
        let target = self.points[self.next];
        if self.p.mode == "movel" {
            if !self.sent {
                self.sent = true;
                commands.push(arm(ArmCommand::MoveL {
                    pose: self.pose(&target),
                    speed: self.p.speed,
                    acceleration: self.p.acceleration,
                }));
            }
        } else {
            let d = target - here;
            let v = if d.norm() > 0.0 {
                d.normalize() * self.p.speed.min(self.p.gain * d.norm())
            } else {
                Vector3::zeros()
            };
            commands.push(arm(ArmCommand::TcpVelocity {
                twist: [v.x, v.y, v.z, 0.0, 0.0, 0.0],
                acceleration: self.p.acceleration,
                duration_s: self.p.hold_s,
            }));
        }
        (commands, records)
    }
}

struct WaypointsOperator(Waypoints);

impl Operator for WaypointsOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let states = match (input, data) {
            (IN_STATE, Payload::RobotState(states)) => states,
            (_, other) => {
                return Err(OpError::unexpected_input(
                    "control.waypoints",
                    input,
                    other.kind(),
                ));
            }
        };
        let (mut commands, mut records) = (Vec::new(), Vec::new());
        for s in &states {
            let (c, r) = self.0.on_state(s);
            commands.extend(c);
            records.extend(r);
        }
        // A batch of states asks for one motion: the newest wins, as on the controller.
        if let Some(last) = commands.pop() {
            out.emit(OUT_COMMANDS, time, Payload::Commands(vec![last]));
        }
        if !records.is_empty() {
            out.emit(OUT_PROGRESS, time, Payload::Records(records));
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    refuse(problems(&p))?;
    Ok(Box::new(WaypointsOperator(Waypoints::new(p))))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator("control.waypoints", "drive the TCP through a list of points with movel (one per point) or speedl (a twist towards the point with every state), keeping the first state's orientation", build)
        .input(PortSpec::new("robot_state", PortKind::RobotState, "arm state"))
        .output(PortSpec::new("commands", PortKind::Commands, "movel, or speedl and a final stopl"))
        .output(PortSpec::new("progress", PortKind::Records, "one record per point reached (its index and the distance left), then 'done'"))
        .param(ParamSpec::new("waypoints", ParamType::FloatList, ParamDefault::Required, "the points, x y z triples in the base frame, m"))
        .param(ParamSpec::choice("mode", &["movel", "speedl"], "movel", "how to move between points"))
        .param(ParamSpec::float("speed", 0.1, "TCP speed, m/s").range(1e-4, 1.0))
        .param(ParamSpec::float("acceleration", 0.5, "TCP acceleration, m/s^2").range(1e-3, 15.0))
        .param(ParamSpec::float("tolerance", 0.0002, "a point is reached within this distance, m").range(1e-6, 0.1))
        .param(ParamSpec::float("gain", 4.0, "speedl: speed = min(speed, gain * distance left), 1/s").range(0.1, 100.0))
        .param(ParamSpec::float("hold_s", 0.1, "speedl: how long each twist holds if no other follows, s").range(0.002, 10.0))
        .validate(|p: &Params, _| problems(p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::context_with_defaults;
    use flowgrasp_engine::payload::{ArmStatus, GripperState};

    fn state(t: u64, xyz: [f64; 3], speed: f64) -> RobotState {
        RobotState {
            t,
            joints: [0.0; 6],
            tcp_pose: Pose::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                Default::default(),
            ),
            tcp_speed: [speed, 0.0, 0.0, 0.0, 0.0, 0.0],
            gripper: GripperState::default(),
            status: ArmStatus::running(t),
        }
    }

    fn params(mode: &str) -> Params {
        let ctx = context_with_defaults(
            &spec(),
            serde_json::json!({"waypoints": [0.5, 0.0, 0.3, 0.6, 0.0, 0.3], "mode": mode}),
        );
        ctx.params().expect("params")
    }

    #[test]
    fn movel_sends_one_move_per_point_and_waits_for_rest() {
        let mut w = Waypoints::new(params("movel"));
        // At the first point already: reached at once, the move to the second goes out.
        let (c, r) = w.on_state(&state(0, [0.5, 0.0, 0.3], 0.0));
        assert_eq!(r[0].0["index"], 0);
        let [
            Command::Arm {
                t: 0,
                command:
                    ArmCommand::MoveL {
                        pose,
                        speed,
                        acceleration,
                    },
            },
        ] = c.as_slice()
        else {
            panic!("{c:?}")
        };
        assert_eq!(pose.translation.vector, Vector3::new(0.6, 0.0, 0.3));
        assert_eq!((*speed, *acceleration), (0.1, 0.5));
        // On the way: nothing more; there but still moving: nothing; at rest: done.
        assert!(w.on_state(&state(8000, [0.55, 0.0, 0.3], 0.1)).0.is_empty());
        let (c, r) = w.on_state(&state(9000, [0.6, 0.0, 0.3], 0.01));
        assert!(c.is_empty() && r.is_empty());
        let (c, r) = w.on_state(&state(10000, [0.6, 0.0, 0.3], 0.0));
        assert!(c.is_empty());
        assert_eq!(r[1].0, serde_json::json!({"type": "done", "t": 10000}));
        assert!(w.on_state(&state(12000, [0.6, 0.0, 0.3], 0.0)).1.is_empty());
    }

    #[test]
    fn speedl_slows_in_proportion_to_the_distance_and_stops_at_the_end() {
        let mut w = Waypoints::new(params("speedl"));
        w.on_state(&state(0, [0.5, 0.0, 0.3], 0.0));
        let twist = |c: &[Command]| match c {
            [
                Command::Arm {
                    command:
                        ArmCommand::TcpVelocity {
                            twist, duration_s, ..
                        },
                    ..
                },
            ] => {
                assert_eq!(*duration_s, 0.1);
                twist[0]
            }
            other => panic!("{other:?}"),
        };
        // 10 cm to go: the full speed; 1 cm: gain 4 * 0.01 = 0.04 m/s.
        assert_eq!(
            twist(&w.on_state(&state(2000, [0.5, 0.0, 0.3], 0.0)).0),
            0.1
        );
        let v = twist(&w.on_state(&state(4000, [0.59, 0.0, 0.3], 0.0)).0);
        assert!((v - 0.04).abs() < 1e-12, "{v}");
        let (c, _) = w.on_state(&state(6000, [0.5999, 0.0, 0.3], 0.0));
        assert!(
            matches!(
                c[..],
                [Command::Arm {
                    command: ArmCommand::Stop { deceleration: 0.5 },
                    t: 6000
                }]
            ),
            "{c:?}"
        );
    }

    #[test]
    fn waypoints_must_be_triples() {
        let mut p = params("movel");
        p.waypoints = vec![0.5, 0.0];
        assert_eq!(
            problems(&p)[0].to_string(),
            "parameter 'waypoints' must be x y z triples (a multiple of 3 numbers, at least 3), got 2"
        );
    }
}
