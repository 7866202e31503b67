//! The model-free sequence closed around a small kinematic bench: the arm integrates the
//! servo twists and jumps to `movel` / `movej` goals, the camera sees the outlines of the
//! boxes' top faces as one cluster per box. Ground truth (the boxes' poses) judges the plans;
//! the bad inputs of the issue (no objects, too wide, lost from view, refused command) each
//! end the object cleanly with a record and the run goes on.

use super::*;
use crate::control::geometry::{camera_pose, tcp_down, tool_x_yaw, wrap_half_pi};
use crate::control::kinematics::{Arm, Joints};
use crate::test_support::context_with_defaults;
use flowgrasp_engine::payload::{
    ArmCommand, Cluster, Command, GraspPlan, GripperCommand, GripperState, Pose, RobotState,
};
use flowgrasp_engine::{CameraGeometry, Event};
use nalgebra::{Point3, UnitQuaternion, Vector3};

const DT_US: u64 = 2_000;
const WINDOW_US: u64 = 30_000;
/// The sequencer's default drop_xy.
const DROP_XY: [f64; 2] = [0.10, -0.75];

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
    /// The arm refuses the `movel` goals this says (a lift or a place).
    refuse_movel: Option<fn(&Pose) -> bool>,
    /// While holding a box the arm reports a small speed: it never settles at a goal.
    restless_when_holding: bool,
    /// The arm refuses to go home once a lift or place has failed.
    refuse_home_after_failure: bool,
    /// The joints the arm model gives the TCP (IK from the last), else zeros.
    model: Option<(Arm, Joints, Pose)>,
    /// The camera sees nothing before this time, us (an object missed by a slosh).
    blind_until_us: u64,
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
            refuse_movel: None,
            restless_when_holding: false,
            refuse_home_after_failure: false,
            model: None,
            blind_until_us: 0,
        }
    }

    /// Reports joints from the UR10 model, starting in the configuration of the cell's arm
    /// (elbow down, wrist 2 at -90 deg: the joints of shapes seed 9's grasp far out).
    fn with_arm_model(mut self) -> Self {
        let arm = Arm::ur10(0.25);
        let seed = [0.374, -2.424, -0.953, 1.806, -1.571, 0.835];
        let q = arm.ik(&self.tcp, &seed).expect("home within reach");
        self.model = Some((arm, q, self.tcp));
        self
    }

    /// The joints at the TCP, reached from the last ones along the line between the two
    /// poses (the bench's moves jump; the IK converges only near its seed).
    fn joints(&mut self) -> Joints {
        let Some((arm, q, at)) = &mut self.model else {
            return [0.0; 6];
        };
        let (from, to) = (*at, self.tcp);
        let steps = ((to.translation.vector - from.translation.vector).norm() / 0.02).ceil();
        for i in 1..=steps.max(1.0) as usize {
            let s = i as f64 / steps.max(1.0);
            let pose = super::reach::along(&from, &to, s);
            *q = arm
                .ik(&pose, q)
                .expect("the bench's poses are within reach");
        }
        *at = to;
        *q
    }

    /// The clusters the camera sees now: one per block on the table, events on its outline.
    fn clusters(&self) -> Vec<Cluster> {
        let cam = camera_pose(&self.camera, &self.tcp);
        let to_cam = cam.inverse();
        let res = self.camera.resolution;
        let hidden = (self.vanish_when_servoing && self.seq.phase() == Phase::Servo)
            || self.t < self.blind_until_us;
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
                    if self.refuse_below_z.is_some_and(|z| pose.translation.z < z)
                        || self.refuse_movel.is_some_and(|refuse| refuse(&pose))
                    {
                        self.refused += 1;
                    } else {
                        self.tcp = pose;
                        self.twist = [0.0; 6];
                    }
                }
                ArmCommand::MoveJ { .. } => {
                    if self.refuse_home_after_failure && !self.of_type("carry_failed").is_empty() {
                        self.refused += 1;
                    } else {
                        self.tcp = self.home;
                        self.twist = [0.0; 6];
                    }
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
                // A box let go of outside the drop box lies on the table under the hand.
                GripperCommand::Open => {
                    if let Some(i) = self.holding.take() {
                        let at = self.tcp.translation.vector;
                        let [dx, dy] = [at.x - DROP_XY[0], at.y - DROP_XY[1]];
                        if dx.hypot(dy) > 0.1 {
                            self.blocks[i].xy = [at.x, at.y];
                            self.blocks[i].on_table = true;
                        }
                    }
                }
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
        let restless = self.restless_when_holding && self.holding.is_some();
        let state = RobotState {
            t: self.t,
            joints: self.joints(),
            tcp_pose: self.tcp,
            tcp_speed: if moving {
                self.twist
            } else if restless {
                [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
            } else {
                [0.0; 6]
            },
            gripper: GripperState {
                spread: 0.0,
                closure: if self.holding.is_some() { 1.0 } else { 0.0 },
                holding: self.holding.map(|i| i as u32 + 1),
            },
            status: flowgrasp_engine::payload::ArmStatus::running(self.t),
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

    /// How the sequence ended: its reason, objects started and placed.
    fn outcome(&self) -> (&str, Option<u64>, Option<u64>) {
        let d = self.done();
        (
            d["reason"].as_str().unwrap_or(""),
            d["objects"].as_u64(),
            d["placed"].as_u64(),
        )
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
fn the_grasp_waits_for_a_whole_position_span_and_the_servo_goes_on_meanwhile() {
    // The servo centres this box about 2.8 s after selecting it; with a 5 s position span
    // the grasp waits until the span is whole, and the target is centred again by then.
    let blocks = vec![Block::new(0.70, 0.0, 20.0, [0.15, 0.10, 0.10])];
    let mut b = Bench::new(
        blocks.clone(),
        serde_json::json!({"dither_speed": 0.0, "position_span_s": 5.0}),
    );
    b.run(60.0);
    let t = |kind: &str| b.of_type(kind).first().and_then(|r| r["t"].as_u64());
    let (selected, aligned) = (t("target").unwrap_or(0), t("aligned").unwrap_or(0));
    assert!(aligned >= selected + 5_000_000, "{:?}", b.records);
    let px = &b.of_type("aligned")[0]["pixel"];
    let k = b.camera.intrinsics;
    let off = (px[0].as_f64().unwrap_or(f64::NAN) - k.cx)
        .hypot(px[1].as_f64().unwrap_or(f64::NAN) - k.cy);
    assert!(off <= 3.0, "aligned {off} px from the centre");
    let at = b.plans[0].pose.translation.vector;
    let e_gp = (at.x - blocks[0].xy[0]).hypot(at.y - blocks[0].xy[1]);
    assert!(e_gp < 0.004, "e_gp {e_gp} m");
    assert_eq!(b.done()["placed"], 1);
}

#[test]
fn an_empty_table_finishes_with_zero_grasps() {
    let mut b = Bench::new(Vec::new(), quiet());
    b.run(30.0);
    assert_eq!(b.outcome(), ("no objects in view", Some(0), Some(0)));
    assert!(b.plans.is_empty());
    // It looked again `max_searches` times (2) before finishing.
    let searches: Vec<u64> = b
        .of_type("search")
        .iter()
        .filter_map(|r| r["search"].as_u64())
        .collect();
    assert_eq!(searches, vec![1, 2]);
}

#[test]
fn an_object_the_first_slosh_missed_is_found_by_the_next() {
    let blocks = vec![Block::new(0.70, 0.0, 20.0, [0.15, 0.10, 0.10])];
    let mut b = Bench::new(blocks, quiet());
    // Blind through the first slosh, which ends at 2.6 s (after the 2 s exploration).
    b.blind_until_us = 2_700_000;
    b.run(60.0);
    let t = |r: &serde_json::Value| r["t"].as_u64();
    let first_search = b.of_type("search").first().and_then(|r| t(r));
    let target = b.of_type("target").first().and_then(|r| t(r));
    assert_eq!(first_search, Some(2_604_000), "{:?}", b.records);
    assert!(target > first_search, "{:?}", b.records);
    assert_eq!(b.done()["placed"], 1, "{:?}", b.records);
    assert_eq!(b.plans.len(), 1);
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
    let (_, objects, placed) = b.outcome();
    assert_eq!((objects, placed), (Some(2), Some(0)));
}

fn two_boxes() -> Vec<Block> {
    vec![
        Block::new(0.70, 0.05, 0.0, [0.15, 0.10, 0.10]),
        Block::new(0.64, -0.14, 0.0, [0.10, 0.07, 0.08]),
    ]
}

/// Where each box lies now against where it lay: the released boxes are back on the table.
fn moved_m(b: &Bench, blocks: &[Block]) -> Vec<f64> {
    b.blocks
        .iter()
        .zip(blocks)
        .map(|(now, then)| {
            assert!(now.on_table, "{now:?} is not on the table");
            (now.xy[0] - then.xy[0]).hypot(now.xy[1] - then.xy[1])
        })
        .collect()
}

#[test]
fn a_refused_lift_releases_the_box_and_the_run_goes_on_with_the_next() {
    let blocks = two_boxes();
    let mut b = Bench::new(blocks.clone(), quiet());
    // The carry height (0.40 m) is refused; approaches (0.17 m and lower) are not.
    b.refuse_movel = Some(|pose| pose.translation.z > 0.3);
    b.run(200.0);
    let failed = b.of_type("carry_failed");
    assert_eq!(failed.len(), 2, "{:?}", b.records);
    for f in &failed {
        assert_eq!(
            (&f["phase"], &f["reason"], &f["released"]),
            (
                &"lift".into(),
                &"stopped short of its goal".into(),
                &true.into()
            )
        );
    }
    assert_eq!(b.refused, 2);
    // Both boxes were tried, largest first, and each lies where it was grasped.
    let skips = b.of_type("skip");
    assert_eq!(skips.len(), 2);
    assert_eq!(
        skips[0]["reason"],
        "lift stopped short of its goal: released where the hand was"
    );
    assert!(
        moved_m(&b, &blocks).iter().all(|m| *m < 0.01),
        "{:?}",
        b.blocks
    );
    assert!(b.of_type("timeout").is_empty());
    assert_eq!(b.outcome(), ("no objects left", Some(2), Some(0)));
}

#[test]
fn a_lift_that_never_settles_times_out_and_the_run_goes_on() {
    let blocks = two_boxes();
    let mut b = Bench::new(
        blocks.clone(),
        serde_json::json!({"dither_speed": 0.0, "phase_timeout_s": 15.0}),
    );
    b.restless_when_holding = true;
    b.run(200.0);
    let timeouts = b.of_type("timeout");
    assert_eq!(timeouts.len(), 2, "{:?}", b.records);
    assert!(timeouts.iter().all(|t| t["phase"] == "lift"));
    let failed = b.of_type("carry_failed");
    assert_eq!(failed.len(), 2);
    assert!(failed.iter().all(|f| f["reason"] == "timed out"));
    // Released 0.40 m above where each was grasped.
    assert!(
        moved_m(&b, &blocks).iter().all(|m| *m < 0.01),
        "{:?}",
        b.blocks
    );
    let done = b.done();
    assert_eq!(done["reason"], "no objects left");
    assert_eq!(done["objects"], 2);
    // Each timeout costs its bound, not more: the second box was grasped after the first.
    let t = |r: &serde_json::Value| r["t"].as_f64().unwrap_or(0.0) * 1e-6;
    assert!(t(timeouts[1]) - t(timeouts[0]) > 15.0 && t(done) < 120.0);
}

#[test]
fn a_refused_place_releases_the_box_where_the_hand_stopped() {
    let blocks = vec![Block::new(0.70, 0.05, 0.0, [0.15, 0.10, 0.10])];
    let mut b = Bench::new(blocks.clone(), quiet());
    b.refuse_movel = Some(|pose| pose.translation.y < -0.5);
    b.run(120.0);
    let failed = b.of_type("carry_failed");
    assert_eq!(failed.len(), 1, "{:?}", b.records);
    assert_eq!(failed[0]["phase"], "place");
    // Dropped from the carry height over where it was grasped, not in the drop box.
    assert!(moved_m(&b, &blocks)[0] < 0.01, "{:?}", b.blocks);
    assert_eq!(b.done()["placed"], 0);
}

#[test]
fn when_home_fails_after_a_failed_lift_the_run_stops() {
    // Joints from the model: `return` waits for the home joints.
    let mut b = Bench::new(
        two_boxes(),
        serde_json::json!({"dither_speed": 0.0, "phase_timeout_s": 15.0}),
    )
    .with_arm_model();
    b.refuse_movel = Some(|pose| pose.translation.z > 0.3);
    b.refuse_home_after_failure = true;
    b.run(200.0);
    assert_eq!(b.of_type("carry_failed").len(), 1, "{:?}", b.records);
    let timeouts = b.of_type("timeout");
    assert_eq!(timeouts.len(), 1);
    assert_eq!(timeouts[0]["phase"], "return");
    // The second box was never started.
    assert_eq!(b.outcome(), ("timeout", Some(1), Some(0)));
}

/// A carry height above the arm's reach over the box (shapes seed 9's octahedron-6 lay at
/// 0.90 m, where the elbow straightens 0.39 m up; the bench's servo cannot go that far
/// out, so here the carry height is raised instead): the lift stops `LIFT_MARGIN_M` below
/// the reach and the box is placed from there.
#[test]
fn a_lift_above_the_reach_is_lowered_within_it_then_placed() {
    let blocks = vec![Block::new(0.75, 0.0, -26.0, [0.15, 0.10, 0.10])];
    let high = serde_json::json!({"dither_speed": 0.0, "lift_z": 0.9});
    let mut b = Bench::new(blocks, high).with_arm_model();
    b.run(120.0);
    let lowered = b.of_type("lift_lowered");
    assert_eq!(lowered.len(), 1, "{:?}", b.records);
    let z = |key: &str| lowered[0][key].as_f64().unwrap_or(f64::NAN);
    assert!((0.5..0.9).contains(&z("reachable_z")), "{:?}", lowered[0]);
    assert!((z("z") - (z("reachable_z") - 0.03)).abs() < 1e-9);
    assert!(b.of_type("carry_failed").is_empty());
    assert_eq!(b.done()["placed"], 1);
    // With the default carry height (0.40 m) the lift goes all the way.
    let mut near = Bench::new(two_boxes(), quiet()).with_arm_model();
    near.run(200.0);
    assert!(
        near.of_type("lift_lowered").is_empty(),
        "{:?}",
        near.records
    );
    assert_eq!(near.done()["placed"], 2);
}
