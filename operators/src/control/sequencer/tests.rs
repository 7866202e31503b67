//! The model-free sequence closed around a small kinematic bench: the arm integrates the
//! servo twists and jumps to `movel` / `movej` goals, the camera sees the outlines of the
//! boxes' top faces as one cluster per box. Ground truth (the boxes' poses) judges the plans;
//! the bad inputs of the issue (no objects, too wide, lost from view, refused command) each
//! end the object cleanly with a record and the run goes on.

use super::*;
use crate::control::geometry::{camera_pose, tcp_down, tool_x_yaw, wrap_half_pi};
use crate::test_support::context_with_defaults;
use flowgrasp_engine::payload::{
    ArmCommand, Cluster, Command, GraspPlan, GripperCommand, GripperState, Pose, RobotState,
};
use flowgrasp_engine::{CameraGeometry, Event};
use nalgebra::{Point3, UnitQuaternion, Vector3};

const DT_US: u64 = 2_000;
const WINDOW_US: u64 = 30_000;

/// A box on the table: centre (x, y), yaw, edges (x, y, z) in metres.
#[derive(Clone, Debug)]
struct Block {
    xy: [f64; 2],
    yaw: f64,
    size: [f64; 3],
    on_table: bool,
}

impl Block {
    fn new(x: f64, y: f64, yaw_deg: f64, size: [f64; 3]) -> Self {
        Block {
            xy: [x, y],
            yaw: yaw_deg.to_radians(),
            size,
            on_table: true,
        }
    }

    /// Points along the outline of the top face, world frame.
    fn outline(&self) -> Vec<Point3<f64>> {
        let (c, s) = (self.yaw.cos(), self.yaw.sin());
        let [w, h, z] = self.size;
        let mut v = Vec::new();
        for i in 0..=40 {
            let f = i as f64 / 40.0 - 0.5;
            for (a, b) in [
                (f * w, -h / 2.0),
                (f * w, h / 2.0),
                (-w / 2.0, f * h),
                (w / 2.0, f * h),
            ] {
                v.push(Point3::new(
                    self.xy[0] + a * c - b * s,
                    self.xy[1] + a * s + b * c,
                    z,
                ));
            }
        }
        v
    }
}

struct Bench {
    seq: Sequencer,
    camera: CameraGeometry,
    tcp: Pose,
    home: Pose,
    twist: [f64; 6],
    twist_until: u64,
    t: u64,
    blocks: Vec<Block>,
    holding: Option<usize>,
    records: Vec<serde_json::Value>,
    plans: Vec<GraspPlan>,
    /// The arm refuses `movel` goals below this height (a safety plane).
    refuse_below_z: Option<f64>,
    refused: u32,
    /// Blocks vanish from view once the sequencer servos on them.
    vanish_when_servoing: bool,
}

impl Bench {
    fn new(blocks: Vec<Block>, overrides: serde_json::Value) -> Self {
        let ctx = context_with_defaults(&super::spec(), overrides);
        let p: Params = ctx.params().expect("params");
        let mut camera = CameraGeometry::davis346_ideal();
        camera.hand_eye = Some(Pose::translation(0.0, 0.08, -0.15));
        let home = tcp_down(0.70, 0.08, 0.50, 0.0);
        let mut seq = Sequencer::new(p);
        seq.on_camera(camera.clone());
        Bench {
            seq,
            camera,
            tcp: home,
            home,
            twist: [0.0; 6],
            twist_until: 0,
            t: 0,
            blocks,
            holding: None,
            records: Vec::new(),
            plans: Vec::new(),
            refuse_below_z: None,
            refused: 0,
            vanish_when_servoing: false,
        }
    }

    /// The clusters the camera sees now: one per block on the table, events on its outline.
    fn clusters(&self) -> Vec<Cluster> {
        let cam = camera_pose(&self.camera, &self.tcp);
        let to_cam = cam.inverse();
        let res = self.camera.resolution;
        let hidden = self.vanish_when_servoing && self.seq.phase() == Phase::Servo;
        let mut out = Vec::new();
        for (i, b) in self.blocks.iter().enumerate() {
            if !b.on_table || hidden {
                continue;
            }
            let events: Vec<Event> = b
                .outline()
                .iter()
                .filter_map(|p| self.camera.intrinsics.project(&(to_cam * p)))
                .filter(|q| {
                    q.x >= 0.0
                        && q.y >= 0.0
                        && q.x < res.width as f64 - 1.0
                        && q.y < res.height as f64 - 1.0
                })
                .map(|q| Event::new(self.t, q.x.round() as u16, q.y.round() as u16, true))
                .collect();
            if events.len() < 20 {
                continue;
            }
            let n = events.len() as f64;
            let centroid = [
                events.iter().map(|e| e.x as f64).sum::<f64>() / n,
                events.iter().map(|e| e.y as f64).sum::<f64>() / n,
            ];
            out.push(Cluster {
                id: i as u32 + 1,
                centroid,
                size: events.len(),
                orientation_deg: None,
                events,
            });
        }
        out
    }

    fn apply(&mut self, command: Command) {
        match command {
            Command::Arm { command, .. } => match command {
                ArmCommand::TcpVelocity {
                    twist, duration_s, ..
                } => {
                    self.twist = twist;
                    self.twist_until = self.t + (duration_s * 1e6) as u64;
                }
                ArmCommand::MoveL { pose, .. } => {
                    if self.refuse_below_z.is_some_and(|z| pose.translation.z < z) {
                        self.refused += 1;
                    } else {
                        self.tcp = pose;
                        self.twist = [0.0; 6];
                    }
                }
                ArmCommand::MoveJ { .. } => {
                    self.tcp = self.home;
                    self.twist = [0.0; 6];
                }
                ArmCommand::Stop { .. } => self.twist = [0.0; 6],
                ArmCommand::JointVelocity { .. } => {}
            },
            Command::Gripper { command, .. } => match command {
                GripperCommand::Close => {
                    let at = self.tcp.translation.vector;
                    self.holding = self
                        .blocks
                        .iter()
                        .position(|b| b.on_table && (b.xy[0] - at.x).hypot(b.xy[1] - at.y) < 0.02);
                    if let Some(i) = self.holding {
                        self.blocks[i].on_table = false;
                    }
                }
                GripperCommand::Open => self.holding = None,
                GripperCommand::Spread(_) | GripperCommand::Preshape(_) => {}
            },
        }
    }

    fn step(&mut self) {
        self.t += DT_US;
        let moving = self.t <= self.twist_until;
        if moving {
            let dt = DT_US as f64 * 1e-6;
            let tw = self.twist;
            let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), tw[5] * dt);
            self.tcp = Pose::from_parts(
                (self.tcp.translation.vector + Vector3::new(tw[0], tw[1], tw[2]) * dt).into(),
                rot * self.tcp.rotation,
            );
        }
        let state = RobotState {
            t: self.t,
            joints: [0.0; 6],
            tcp_pose: self.tcp,
            tcp_speed: if moving { self.twist } else { [0.0; 6] },
            gripper: GripperState {
                spread: 0.0,
                closure: if self.holding.is_some() { 1.0 } else { 0.0 },
                holding: self.holding.map(|i| i as u32 + 1),
            },
        };
        self.seq.on_state(&[state], self.t);
        if self.t % WINDOW_US == 0 {
            let clusters = self.clusters();
            self.seq.on_clusters(&clusters, self.t);
        }
        let e = self.seq.take();
        self.records.extend(e.records.into_iter().map(|r| r.0));
        self.plans.extend(e.plans);
        for c in e.commands {
            self.apply(c);
        }
    }

    /// Runs until the sequence is done or `limit_s` of simulated time passed.
    fn run(&mut self, limit_s: f64) {
        while self.seq.phase() != Phase::Done && (self.t as f64) < limit_s * 1e6 {
            self.step();
        }
    }

    fn of_type(&self, kind: &str) -> Vec<&serde_json::Value> {
        self.records.iter().filter(|r| r["type"] == kind).collect()
    }

    fn done(&self) -> &serde_json::Value {
        let d = self.of_type("sequence_done");
        assert_eq!(d.len(), 1, "one sequence_done: {:?}", self.records);
        d[0]
    }
}

/// Angle between the plan's closing axis and the block's short axis, degrees (0..90).
fn closing_error_deg(plan: &GraspPlan, block: &Block) -> f64 {
    let short = block.yaw
        + if block.size[0] >= block.size[1] {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
    wrap_half_pi(tool_x_yaw(&plan.pose) - short)
        .abs()
        .to_degrees()
}

fn quiet() -> serde_json::Value {
    // No dither: the bench's outlines do not need motion to be seen.
    serde_json::json!({"dither_speed": 0.0})
}

#[test]
fn grasps_every_box_largest_first_across_its_short_side() {
    let blocks = vec![
        Block::new(0.66, -0.12, 35.0, [0.10, 0.07, 0.08]),
        Block::new(0.74, 0.10, -60.0, [0.15, 0.10, 0.12]),
    ];
    let mut b = Bench::new(blocks.clone(), quiet());
    b.run(120.0);
    assert_eq!(b.done()["placed"], 2, "{:?}", b.records);
    assert_eq!(b.plans.len(), 2);
    // Largest first: the 15 x 10 box, then the 10 x 7 one.
    for (plan, block) in b.plans.iter().zip([&blocks[1], &blocks[0]]) {
        let at = plan.pose.translation.vector;
        let e_gp = (at.x - block.xy[0]).hypot(at.y - block.xy[1]);
        assert!(e_gp < 0.004, "e_gp {e_gp} m for {block:?}");
        let e_gr = closing_error_deg(plan, block);
        assert!(e_gr <= 3.0, "e_gr {e_gr} deg for {block:?}");
        // The grasp plane is half the box's height.
        assert!((at.z - block.size[2] / 2.0).abs() < 0.02, "z {}", at.z);
    }
}

#[test]
fn an_empty_table_finishes_with_zero_grasps() {
    let mut b = Bench::new(Vec::new(), quiet());
    b.run(30.0);
    let done = b.done();
    assert_eq!(done["reason"], "no objects in view");
    assert_eq!(
        (done["objects"].as_u64(), done["placed"].as_u64()),
        (Some(0), Some(0))
    );
    assert!(b.plans.is_empty());
}

#[test]
fn a_box_too_wide_for_the_hand_is_skipped_with_the_reason() {
    let blocks = vec![
        Block::new(0.72, 0.06, 0.0, [0.15, 0.10, 0.10]),
        Block::new(0.64, -0.12, 10.0, [0.10, 0.07, 0.08]),
    ];
    // A hand opening 14 cm: the 10 cm side plus 2 x 3 cm clearance does not fit, 7 cm does.
    let mut b = Bench::new(
        blocks,
        serde_json::json!({"dither_speed": 0.0, "finger_distance": 0.14}),
    );
    b.run(120.0);
    let skips = b.of_type("skip");
    assert_eq!(skips.len(), 1, "{:?}", b.records);
    let reason = skips[0]["reason"].as_str().expect("reason");
    assert!(reason.contains("too wide for the hand"), "{reason}");
    assert_eq!(skips[0]["object"], 1);
    assert_eq!(b.done()["placed"], 1, "the other box is grasped");
    assert_eq!(b.plans.len(), 1);
}

#[test]
fn a_target_lost_from_view_is_searched_for_then_given_up() {
    let mut b = Bench::new(
        vec![Block::new(0.70, 0.0, 0.0, [0.15, 0.10, 0.10])],
        quiet(),
    );
    b.vanish_when_servoing = true;
    b.run(120.0);
    // max_searches = 2: lost three times (two searches), then skipped.
    let lost = b.of_type("lost");
    assert_eq!(lost.len(), 3, "{:?}", b.records);
    let skips = b.of_type("skip");
    assert_eq!(skips.len(), 1);
    assert_eq!(skips[0]["reason"], "target lost during servoing");
    assert_eq!(b.done()["placed"], 0);
}

#[test]
fn a_refused_descent_times_out_and_the_run_goes_on() {
    let blocks = vec![
        Block::new(0.70, 0.05, 0.0, [0.15, 0.10, 0.10]),
        Block::new(0.64, -0.14, 0.0, [0.10, 0.07, 0.08]),
    ];
    let mut b = Bench::new(
        blocks,
        serde_json::json!({"dither_speed": 0.0, "phase_timeout_s": 15.0}),
    );
    // Every grasp plane is below 0.06 m: each descent is refused.
    b.refuse_below_z = Some(0.06);
    b.run(200.0);
    assert!(b.refused >= 2, "refused {}: {:?}", b.refused, b.records);
    let timeouts = b.of_type("timeout");
    assert_eq!(timeouts.len(), 2, "{:?}", b.records);
    assert!(timeouts.iter().all(|t| t["phase"] == "descend"));
    let skips = b.of_type("skip");
    assert_eq!(skips.len(), 2);
    let done = b.done();
    assert_eq!(
        (done["objects"].as_u64(), done["placed"].as_u64()),
        (Some(2), Some(0))
    );
}
