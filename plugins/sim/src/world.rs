//! The simulated world: scene, arm, hand and camera advanced slice by slice. `sim.cell`
//! drives it; commands fed back to `sim.cell` are applied at the start of the next slice.

use crate::arm::{ArmSim, TICK_US};
use crate::events::{EventConfig, EventSim};
use crate::hand::{
    BarrettHand, CollisionMonitor, GraspOutcome, HandAction, first_contact, grasp_outcome,
};
use crate::kinematics::{Joints, Ur10, Workspace};
use crate::metrics::{GraspMetrics, summary};
use crate::render::{Frame, MountingErrors, Renderer, SimCamera};
use crate::scene::{Lighting, ObjectState, Reach, Scene, SceneObject, SceneSpec, build_scene};
use crate::trajectory::Trajectory;
use flowgrasp_engine::payload::{
    ArmCommand, Command, GripperCommand, LabeledEvent, ObjectEstimate, Record, RobotState,
    StampedPose,
};
use flowgrasp_engine::{CameraGeometry, Event};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
#[cfg(test)]
use std::f64::consts::FRAC_PI_2;

/// Everything that defines a world; the plugin params map onto it.
#[derive(Clone, Debug)]
pub struct WorldConfig {
    pub scene: SceneSpec,
    pub seed: u64,
    pub lighting: Lighting,
    pub events: EventConfig,
    /// Nominal camera position in the TCP frame, metres.
    pub hand_eye: [f64; 3],
    /// The software's hand-eye transform from a calibration (`hand_eye_pose`), if any.
    pub calibration: Option<[f64; 6]>,
    pub mounting: MountingErrors,
    /// Initial TCP pose: x, y, z (m) and yaw (deg), pointing down.
    pub start_pose: [f64; 4],
    /// Flange to fingertip-centre distance of the Barrett hand, metres.
    pub tcp_length: f64,
    pub max_aperture: f64,
    pub closing_time_s: f64,
    pub workspace: Workspace,
    pub trajectory: Trajectory,
    /// ESIM's adaptive step: at most this many pixels of image motion between renders.
    pub lambda_flow_px: f64,
    /// And at most this fraction of the threshold C of log-intensity change per render
    /// (measured on the previous step; 0 = flow bound only).
    pub lambda_intensity: f64,
    /// Longest time between renders while the camera moves, microseconds.
    pub max_render_dt_us: u64,
    /// Emit camera poses from the true mounting instead of the nominal one.
    pub true_poses: bool,
    /// Render and generate events (off: kinematics, grasps and ground truth only).
    pub render: bool,
    /// Pixel binning of the camera (1 = DAVIS346 346 x 260; tests use coarser cameras).
    pub binning: u16,
}

impl WorldConfig {
    pub fn new(scene: SceneSpec, seed: u64, lighting: Lighting) -> Self {
        WorldConfig {
            scene,
            seed,
            lighting,
            events: EventConfig::for_lighting(lighting),
            hand_eye: crate::render::NOMINAL_HAND_EYE,
            calibration: None,
            mounting: MountingErrors::default(),
            start_pose: [0.7, 0.08, 0.5, 0.0],
            tcp_length: 0.25,
            max_aperture: Reach::default().max_aperture,
            closing_time_s: 1.0,
            workspace: Workspace::default(),
            trajectory: Trajectory::None,
            lambda_flow_px: 0.5,
            lambda_intensity: 0.0,
            max_render_dt_us: 10_000,
            true_poses: false,
            render: true,
            binning: 1,
        }
    }
}

/// What one slice produced.
#[derive(Clone, Debug, Default)]
pub struct SliceOutput {
    pub events: Vec<Event>,
    pub labels: Vec<LabeledEvent>,
    pub poses: Vec<StampedPose>,
    pub states: Vec<RobotState>,
    pub objects: Vec<ObjectEstimate>,
    pub records: Vec<Record>,
}

/// Where closing fingers first meet an object (`World::finger_contact`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FingerContact {
    pub object: u32,
    /// The finger that touches first, 1-3 (3 is the thumb).
    pub finger: u8,
    /// The hand's closure (0 open .. 1 closed) at the touch.
    pub closure: f64,
}

/// The object the fingers close on: the one nearest to the hand's axis within reach of the
/// open fingers.
fn grasp_target<'a>(
    objects: &'a [SceneObject],
    tcp: &Isometry3<f64>,
    aperture: f64,
) -> Option<&'a SceneObject> {
    let p = tcp.translation.vector;
    objects
        .iter()
        .filter(|o| o.state == ObjectState::OnTable)
        .map(|o| ((o.pose.translation.vector - p).xy().norm(), o))
        .filter(|(d, o)| *d < aperture / 2.0 + o.size[0].max(o.size[1]))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, o)| o)
}

/// A grasp whose fingers are still closing.
struct PendingGrasp {
    object: u32,
    outcome: GraspOutcome,
    tcp: Isometry3<f64>,
    before: Isometry3<f64>,
    done_us: u64,
    /// Hand-object collisions during this attempt's approach.
    collisions: u64,
}

pub struct World {
    pub config: WorldConfig,
    pub scene: Scene,
    pub arm: ArmSim,
    pub hand: BarrettHand,
    pub camera: SimCamera,
    renderer: Renderer,
    events: EventSim,
    frame: Frame,
    /// Camera pose and scene version of the current frame (to skip identical renders).
    frame_key: Option<(Isometry3<f64>, u64)>,
    scene_version: u64,
    next_render_us: u64,
    pending: Option<PendingGrasp>,
    grasps: Vec<GraspMetrics>,
    collisions: CollisionMonitor,
    now_us: u64,
    /// Renders done so far (for benchmarks).
    pub renders: u64,
}

/// A pose in the work plane: x, y, z (m) and the yaw of its x axis (degrees): an object's
/// first edge, the hand's closing axis.
fn plane_pose(pose: &Isometry3<f64>) -> Vec<f64> {
    let t = pose.translation.vector;
    let x = pose.rotation * Vector3::x();
    vec![t.x, t.y, t.z, x.y.atan2(x.x).to_degrees()]
}

/// TCP pointing down (tool z = -world z) at `p` with its x axis at `yaw` (radians).
pub fn tcp_down(x: f64, y: f64, z: f64, yaw: f64) -> Isometry3<f64> {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * down,
    )
}

/// Why the start pose cannot be used: its TCP position must lie in the workspace box, which
/// the arm never leaves.
pub fn start_pose_problem(start_pose: &[f64; 4], workspace: &Workspace) -> Option<String> {
    let [x, y, z, _] = *start_pose;
    let (lo, hi) = (workspace.min, workspace.max);
    (!workspace.contains(&Vector3::new(x, y, z))).then(|| {
        format!(
            "({x}, {y}, {z}) is outside the workspace x [{}, {}], y [{}, {}], z [{}, {}]",
            lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
        )
    })
}

/// Elbow-up, wrist-down joints near which the start pose's IK solution is picked.
const HOME: Joints = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

impl World {
    pub fn new(config: WorldConfig) -> Result<World, String> {
        let reach = Reach {
            max_aperture: config.max_aperture,
            ..Reach::default()
        };
        let scene = build_scene(&config.scene, config.seed, config.lighting, reach)?;
        if !(config.closing_time_s > 0.0 && config.closing_time_s.is_finite()) {
            return Err(format!(
                "closing_time_s must be > 0, got {}",
                config.closing_time_s
            ));
        }
        let kin = Ur10::with_tool_length(config.tcp_length);
        if let Some(problem) = start_pose_problem(&config.start_pose, &config.workspace) {
            return Err(format!("start pose {problem}"));
        }
        let [x, y, z, yaw] = config.start_pose;
        let start = tcp_down(x, y, z, yaw.to_radians());
        let mut arm = ArmSim::new(kin, HOME);
        arm.workspace = config.workspace;
        arm.q = arm
            .solve(&start)
            .map_err(|e| format!("start pose ({x}, {y}, {z}, {yaw} deg): {e}"))?;
        let camera = SimCamera::binned(config.hand_eye, config.mounting, config.binning)
            .calibrated(config.calibration.map(crate::render::hand_eye_pose));
        let res = camera.geometry.resolution;
        let renderer = Renderer::new(res, camera.geometry.intrinsics);
        let events = EventSim::new(
            config.events,
            res.width as usize,
            res.height as usize,
            config.seed,
        )?;
        let hand = BarrettHand::new(config.max_aperture, config.closing_time_s);
        Ok(World {
            config,
            scene,
            arm,
            hand,
            camera,
            renderer,
            events,
            frame: Frame::default(),
            frame_key: None,
            scene_version: 0,
            next_render_us: 0,
            pending: None,
            grasps: Vec::new(),
            collisions: CollisionMonitor::default(),
            now_us: 0,
            renders: 0,
        })
    }

    pub fn now_us(&self) -> u64 {
        self.now_us
    }

    pub fn geometry(&self) -> CameraGeometry {
        self.camera.geometry.clone()
    }

    pub fn grasps(&self) -> &[GraspMetrics] {
        &self.grasps
    }

    /// Whether every object lies in the drop box.
    pub fn all_placed(&self) -> bool {
        self.scene
            .objects
            .iter()
            .all(|o| o.state == ObjectState::Placed)
    }

    pub fn summary(&self) -> Record {
        let mut json = summary(&self.grasps);
        if let Some(map) = json.as_object_mut() {
            map.insert("collisions".into(), self.collisions.total().into());
        }
        Record::new(json)
    }

    /// Applies a command now; a refusal comes back as a record.
    pub fn apply(&mut self, command: &Command) -> Option<Record> {
        let now = self.now_us;
        let (stamp, result) = match command {
            Command::Arm { t, command } => (*t, self.arm.command(command, now)),
            Command::Gripper { t, command } => (*t, self.gripper(command, now)),
        };
        result.err().map(|reason| {
            Record::new(serde_json::json!({
                "type": "refused",
                "t": now,
                "stamp": stamp,
                "command": serde_json::to_value(command).unwrap_or(serde_json::Value::Null),
                "reason": reason,
            }))
        })
    }

    fn gripper(&mut self, command: &GripperCommand, now: u64) -> Result<(), String> {
        match self.hand.command(command, now)? {
            HandAction::None => {}
            HandAction::Close => self.start_grasp(now),
            HandAction::Open => self.release(),
        }
        Ok(())
    }

    /// Where the fingers, closing from where they are, first touch the grasp target: the
    /// object, the finger (1-3) and the hand's closure then. `None`: nothing in their way.
    pub fn finger_contact(&self) -> Option<FingerContact> {
        let aperture = self.hand.aperture();
        let object = grasp_target(&self.scene.objects, &self.arm.tcp(), aperture)?;
        let (finger, travel) = first_contact(&self.arm.tcp(), self.hand.spread, aperture, object)?;
        // Every finger travels the same distance: the opening shrinks by twice it.
        let closure = 1.0 - (aperture - 2.0 * travel) / self.hand.max_aperture;
        Some(FingerContact {
            object: object.id,
            finger: finger as u8 + 1,
            closure: closure.clamp(self.hand.closure, 1.0),
        })
    }

    /// The fingers start closing: decide from the contact geometry what they will do.
    fn start_grasp(&mut self, now: u64) {
        let tcp = self.arm.tcp();
        let target = grasp_target(&self.scene.objects, &tcp, self.hand.aperture());
        let collisions = self.collisions.start_attempt(target.map(|o| o.id));
        let Some(object) = target else {
            self.pending = None;
            return;
        };
        let outcome = grasp_outcome(&tcp, self.hand.spread, self.hand.aperture(), object);
        if outcome.held {
            // The outcome's closure is a share of the opening the fingers close from (a
            // preshape's); the hand's is a share of its full opening.
            let from = self.hand.closure;
            self.hand
                .stop_closing_at(1.0 - (1.0 - from) * (1.0 - outcome.closure));
        }
        let done_us = self.hand.contact_time().unwrap_or(now);
        self.pending = Some(PendingGrasp {
            object: object.id,
            before: object.pose,
            outcome,
            tcp,
            done_us,
            collisions,
        });
    }

    /// The fingers reached the object (or closed on nothing): apply the outcome.
    fn finish_grasp(&mut self, grasp: PendingGrasp, out: &mut SliceOutput) {
        let Some(index) = self.scene.objects.iter().position(|o| o.id == grasp.object) else {
            return;
        };
        let object = &mut self.scene.objects[index];
        let after = grasp.outcome.object_after;
        if grasp.outcome.held {
            let tcp = self.arm.tcp();
            // Held where the fingers squared it, relative to the hand pose at closing.
            object.pose = tcp * grasp.tcp.inverse() * after;
            object.state = ObjectState::Held(grasp.tcp.inverse() * after);
            self.hand.holding = Some(object.id);
            self.scene_version += 1;
        }
        let metrics = GraspMetrics::new(
            grasp.done_us,
            grasp.object,
            &grasp.tcp,
            object.size,
            &grasp.before,
            &after,
            grasp.outcome.held,
            grasp.outcome.reason.clone(),
        );
        // What the paper's tables group by: object shape and size, lighting.
        let mut json = metrics.to_json();
        if let Some(map) = json.as_object_mut() {
            let shape = serde_json::to_value(object.kind).unwrap_or(serde_json::Value::Null);
            map.insert("shape".into(), shape);
            map.insert(
                "size_cm".into(),
                serde_json::json!(object.size.map(|s| s * 100.0)),
            );
            let lighting =
                serde_json::to_value(self.scene.lighting).unwrap_or(serde_json::Value::Null);
            map.insert("lighting".into(), lighting);
            map.insert("collisions".into(), grasp.collisions.into());
            // Where it happened, for the report's top view of the table (docs/report.md).
            map.insert("object_pose".into(), plane_pose(&grasp.before).into());
            map.insert("tcp_pose".into(), plane_pose(&grasp.tcp).into());
        }
        out.records.push(Record::new(json));
        self.grasps.push(metrics);
    }

    /// Opening: a held object drops; inside the drop box's footprint it is placed.
    fn release(&mut self) {
        self.pending = None;
        self.collisions.release();
        let Some(id) = self.hand.holding.take() else {
            return;
        };
        let drop_box = self.scene.drop_box;
        if let Some(object) = self.scene.objects.iter_mut().find(|o| o.id == id) {
            let p = object.pose.translation.vector;
            let (_, _, yaw) = object.pose.rotation.euler_angles();
            let inside = drop_box.contains(p.x, p.y);
            object.pose = Isometry3::new(
                Vector3::new(p.x, p.y, object.size[2] / 2.0),
                Vector3::z() * yaw,
            );
            object.state = if inside {
                ObjectState::Placed
            } else {
                ObjectState::OnTable
            };
            self.scene_version += 1;
        }
    }

    fn robot_state(&self, t: u64) -> RobotState {
        RobotState {
            t,
            joints: self.arm.q,
            tcp_pose: self.arm.tcp(),
            tcp_speed: self.arm.tcp_speed(),
            gripper: self.hand.state(),
            // The simulated controller runs, and its protective stops do not latch: it
            // refuses a command and goes on (the served controller latches them).
            status: flowgrasp_engine::payload::ArmStatus::running(t),
        }
    }

    fn ground_truth(&self) -> Vec<ObjectEstimate> {
        self.scene
            .objects
            .iter()
            .map(|o| ObjectEstimate {
                id: o.id,
                pose: o.pose,
                size: o.size,
                residual: 0.0,
            })
            .collect()
    }

    /// Simulates [now, now + duration) and returns what the cell observed.
    pub fn step(&mut self, duration_us: u64) -> SliceOutput {
        let mut out = SliceOutput::default();
        let t0 = self.now_us;
        let t1 = t0 + duration_us;
        if let Some(twist) = self.config.trajectory.twist(t0 as f64 * 1e-6) {
            let cmd = ArmCommand::TcpVelocity {
                twist,
                acceleration: 5.0,
                duration_s: (duration_us + TICK_US) as f64 * 1e-6,
            };
            if let Err(reason) = self.arm.command(&cmd, t0) {
                out.records.push(Record::new(
                    serde_json::json!({"type": "refused", "t": t0, "reason": reason}),
                ));
            }
        }
        out.objects = self.ground_truth();
        if !self.events.is_started() && self.config.render {
            self.render_at(t0, &self.arm.tcp(), &mut out);
            self.next_render_us = t0;
        }
        let mut t = t0;
        while t < t1 {
            let state = self.robot_state(t);
            let tcp_a = state.tcp_pose;
            let cam = if self.config.true_poses {
                self.camera.true_pose(&tcp_a)
            } else {
                self.camera.nominal_pose(&tcp_a)
            };
            out.poses.push(StampedPose { t, pose: cam });
            out.states.push(state);
            let tb = t + TICK_US;
            self.arm.tick(tb);
            self.hand.tick(tb, TICK_US as f64 * 1e-6);
            for (when, notice) in self.arm.take_notices() {
                out.records.push(Record::new(
                    serde_json::json!({"type": "notice", "t": when, "message": notice}),
                ));
            }
            if let Some(grasp) = self.pending.take_if(|g| g.done_us <= tb) {
                self.finish_grasp(grasp, &mut out);
            }
            let tcp_b = self.arm.tcp();
            self.carry_held(&tcp_b);
            let hits = self
                .collisions
                .check(tb, &tcp_b, &self.hand, &self.scene.objects);
            out.records.extend(hits.into_iter().map(Record::new));
            // Renders due in (t, tb], camera interpolated between the two ticks.
            while self.next_render_us <= tb {
                let tr = self.next_render_us.max(t + 1);
                let s = (tr - t) as f64 / TICK_US as f64;
                let pose = StampedPose::interpolate(
                    &StampedPose { t: 0, pose: tcp_a },
                    &StampedPose {
                        t: 1_000_000,
                        pose: tcp_b,
                    },
                    (s * 1e6) as u64,
                );
                self.render_at(tr, &pose, &mut out);
                // Spread the renders evenly up to the slice end, which needs one anyway.
                let dt = self.render_step_us().max(1);
                let remaining = t1.saturating_sub(tr);
                self.next_render_us = if remaining > 0 {
                    tr + (remaining / remaining.div_ceil(dt)).max(1)
                } else {
                    tr + dt
                };
            }
            t = tb;
        }
        // Every event before t1 must be out in this slice: render at its end.
        if self.next_render_us > t1 && self.config.render {
            self.render_at(t1, &self.arm.tcp(), &mut out);
        }
        self.now_us = t1;
        out
    }

    fn carry_held(&mut self, tcp: &Isometry3<f64>) {
        for o in &mut self.scene.objects {
            if let ObjectState::Held(in_hand) = o.state {
                o.pose = tcp * in_hand;
            }
        }
    }

    fn render_at(&mut self, t: u64, tcp: &Isometry3<f64>, out: &mut SliceOutput) {
        if !self.config.render {
            self.carry_held(tcp);
            self.next_render_us = u64::MAX;
            return;
        }
        let cam = self.camera.true_pose(tcp);
        let key = (cam, self.scene_version);
        let unchanged = self.frame_key.is_some_and(|(p, v)| {
            v == key.1
                && (p.translation.vector - cam.translation.vector).norm() < 1e-12
                && p.rotation.angle_to(&cam.rotation) < 1e-12
        });
        if !unchanged {
            // Held objects follow the hand between ticks too.
            self.carry_held(tcp);
            self.renderer.render(&self.scene, &cam, &mut self.frame);
            self.frame_key = Some(key);
            self.renders += 1;
        }
        self.events.step(
            &self.frame.log,
            &self.frame.object,
            t,
            &mut out.events,
            &mut out.labels,
        );
    }

    /// Next render interval: ESIM's adaptive sampling from the camera's speed (image motion
    /// bound) and, optionally, the last step's fastest log-intensity change.
    fn render_step_us(&self) -> u64 {
        let max_dt = self.config.max_render_dt_us as f64 * 1e-6;
        let v = self.arm.tcp_speed();
        let tcp = self.arm.tcp();
        let cam = self.camera.true_pose(&tcp);
        let omega = Vector3::new(v[3], v[4], v[5]);
        let lever = cam.translation.vector - tcp.translation.vector;
        let linear = Vector3::new(v[0], v[1], v[2]) + omega.cross(&lever);
        let f = self.camera.geometry.intrinsics.fx;
        let depth = self.frame.min_depth.clamp(0.05, 10.0);
        let res = self.camera.geometry.resolution;
        let corner = (res.width as f64 / 2.0).hypot(res.height as f64 / 2.0) / f;
        let flow = f * (linear.norm() / depth + omega.norm() * (1.0 + corner * corner));
        let mut dt = if flow > 1e-9 {
            self.config.lambda_flow_px / flow
        } else {
            max_dt
        };
        if self.config.lambda_intensity > 0.0 && self.events.max_rate() > 1e-9 {
            dt = dt.min(
                self.config.lambda_intensity * self.config.events.threshold
                    / self.events.max_rate(),
            );
        }
        (dt.clamp(50e-6, max_dt) * 1e6) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(scene: &str, trajectory: Trajectory) -> World {
        world_with(scene, trajectory, true)
    }

    fn world_with(scene: &str, trajectory: Trajectory, render: bool) -> World {
        let mut config = WorldConfig::new(
            SceneSpec::preset(scene).expect("preset"),
            3,
            Lighting::Normal,
        );
        config.trajectory = trajectory;
        config.render = render;
        World::new(config).expect("world")
    }

    #[test]
    fn static_camera_gives_states_at_500_hz_and_almost_no_events() {
        let mut w = world("three_boxes", Trajectory::None);
        let out = w.step(100_000);
        assert_eq!(out.states.len(), 50);
        assert_eq!(out.poses.len(), 50);
        assert!(out.states.windows(2).all(|s| s[1].t - s[0].t == 2000));
        assert_eq!(out.objects.len(), 3);
        // Normal light: leak 0.01 Hz and shot noise 0.001 Hz over 89 960 pixels for 0.1 s:
        // a first leak event needs a drift of C_on - d with d uniform over C_on + C_off, so
        // about 90 / 2 leak events, plus 9 shot events, nothing else.
        assert!(
            (25..90).contains(&out.events.len()),
            "{} events",
            out.events.len()
        );
        assert!(
            w.renders <= 1,
            "a static camera must not re-render ({} renders)",
            w.renders
        );
    }

    #[test]
    fn moving_camera_gives_events_labelled_with_objects() {
        let mut config = WorldConfig::new(
            SceneSpec::preset("three_boxes").expect("preset"),
            3,
            Lighting::Normal,
        );
        config.trajectory = Trajectory::Linear { speed: 0.1 };
        // 2x binned (173 x 130): the same view at a quarter of the debug-build render cost.
        config.binning = 2;
        let mut w = World::new(config).expect("world");
        let mut events = 0;
        let mut object_events = 0;
        for _ in 0..20 {
            let out = w.step(10_000);
            assert_eq!(out.events.len(), out.labels.len());
            assert!(
                out.events
                    .iter()
                    .all(|e| e.t >= w.now_us() - 10_000 && e.t < w.now_us())
            );
            events += out.events.len();
            object_events += out.labels.iter().filter(|l| l.label > 0).count();
        }
        assert!(events > 4000, "{events} events");
        assert!(object_events > 1500, "{object_events} object events");
        // The TCP moved along +y.
        assert!(w.arm.tcp().translation.y > 0.01);
    }

    /// A linear move from the start pose keeps the TCP on the segment at every tick (a
    /// one-tick IK branch switch once threw it half a metre off the line).
    #[test]
    fn movel_from_the_start_pose_stays_on_the_line_every_tick() {
        let mut w = world_with("single", Trajectory::None, false);
        let o = w.scene.objects[0].clone();
        let (_, _, yaw) = o.pose.rotation.euler_angles();
        let from = w.arm.tcp().translation.vector;
        let to = tcp_down(
            o.pose.translation.x,
            o.pose.translation.y,
            0.3,
            yaw + FRAC_PI_2,
        );
        let command = ArmCommand::MoveL {
            pose: to,
            speed: 0.5,
            acceleration: 2.0,
        };
        w.arm.command(&command, 0).expect("accepted");
        let line = to.translation.vector - from;
        let mut worst: f64 = 0.0;
        for tick in 1..=1000 {
            w.arm.tick(tick * TICK_US);
            let p = w.arm.tcp().translation.vector - from;
            let along = (p.dot(&line) / line.norm_squared()).clamp(0.0, 1.0);
            worst = worst.max((p - line * along).norm());
        }
        assert!(worst < 1e-4, "TCP {worst} m off the line");
        assert!((w.arm.tcp().translation.vector - to.translation.vector).norm() < 1e-6);
        assert!(w.arm.take_notices().is_empty());
    }

    /// Grasps the single box with a scripted sequence: move above, descend, close, lift, go
    /// to the drop box, open.
    #[test]
    fn scripted_pick_and_place_puts_the_box_in_the_drop_box() {
        // Kinematics and grasping only: debug-build renders are slow.
        let mut w = world_with("single", Trajectory::None, false);
        let o = w.scene.objects[0].clone();
        let (_, _, yaw) = o.pose.rotation.euler_angles();
        let (x, y) = (o.pose.translation.x, o.pose.translation.y);
        let grasp_yaw = yaw + std::f64::consts::FRAC_PI_2;
        let mv = |pose: Isometry3<f64>| Command::Arm {
            t: 0,
            command: ArmCommand::MoveL {
                pose,
                speed: 0.5,
                acceleration: 2.0,
            },
        };
        let run = |w: &mut World, cmd: Option<Command>, slices: usize| {
            if let Some(c) = cmd {
                assert!(w.apply(&c).is_none(), "refused: {c:?}");
            }
            let mut records = Vec::new();
            for _ in 0..slices {
                records.extend(w.step(10_000).records);
            }
            records
        };
        run(&mut w, Some(mv(tcp_down(x, y, 0.3, grasp_yaw))), 150);
        run(
            &mut w,
            Some(mv(tcp_down(x, y, o.size[2] * 0.5, grasp_yaw))),
            150,
        );
        let records = run(
            &mut w,
            Some(Command::Gripper {
                t: 0,
                command: GripperCommand::Close,
            }),
            120,
        );
        let grasp = records
            .iter()
            .find(|r| r.0["type"] == "grasp")
            .expect("a grasp record");
        assert_eq!(grasp.0["held"], true, "{grasp:?}");
        assert!(
            grasp.0["e_gp_cm"].as_f64().is_some_and(|e| e < 0.1),
            "{grasp:?}"
        );
        assert!(
            grasp.0["d_p_cm"].as_f64().is_some_and(|d| d < 0.1),
            "{grasp:?}"
        );
        assert_eq!(grasp.0["success"], true);
        assert_eq!(grasp.0["shape"], "box");
        assert_eq!(grasp.0["lighting"], "normal");
        assert_eq!(grasp.0["size_cm"][0], 15.0);
        run(&mut w, Some(mv(tcp_down(x, y, 0.35, grasp_yaw))), 100);
        // Carried with the hand.
        assert!(w.scene.objects[0].pose.translation.z > 0.25);
        let [dx, dy] = w.scene.drop_box.centre;
        run(&mut w, Some(mv(tcp_down(dx, dy, 0.35, grasp_yaw))), 300);
        run(
            &mut w,
            Some(Command::Gripper {
                t: 0,
                command: GripperCommand::Open,
            }),
            10,
        );
        assert!(w.all_placed());
        // The hand passed beside the box, closed on it and carried it: no collision.
        assert_eq!(grasp.0["collisions"], 0, "{grasp:?}");
        assert_eq!(w.summary().0["collisions"], 0);
    }

    #[test]
    fn a_preshaped_hand_closes_until_its_fingers_touch_the_box() {
        let mut w = world_with("single", Trajectory::None, false);
        let o = w.scene.objects[0].clone();
        let (_, _, yaw) = o.pose.rotation.euler_angles();
        let (x, y) = (o.pose.translation.x, o.pose.translation.y);
        let grip = |command| Command::Gripper { t: 0, command };
        let run = |w: &mut World, cmd: Command, slices: usize| {
            assert!(w.apply(&cmd).is_none(), "refused: {cmd:?}");
            for _ in 0..slices {
                w.step(10_000);
            }
        };
        run(&mut w, grip(GripperCommand::Preshape(0.2)), 50);
        let down = tcp_down(x, y, o.size[2] * 0.5, yaw + std::f64::consts::FRAC_PI_2);
        let mv = ArmCommand::MoveL {
            pose: down,
            speed: 0.5,
            acceleration: 2.0,
        };
        run(&mut w, Command::Arm { t: 0, command: mv }, 150);
        run(&mut w, grip(GripperCommand::Close), 120);
        assert_eq!(w.hand.holding, Some(o.id));
        // Across the box's 10 cm side: the fingers stop where they touch it.
        assert!(
            (w.hand.aperture() - o.size[1]).abs() < 1e-9,
            "{}",
            w.hand.aperture()
        );
    }

    #[test]
    fn descending_beside_the_box_pushes_the_thumb_through_it() {
        let mut w = world_with("single", Trajectory::None, false);
        let o = w.scene.objects[0].clone();
        let (_, _, yaw) = o.pose.rotation.euler_angles();
        // Closing axis across the box, the hand 15 cm off along it: the open thumb's tip
        // (15 cm out along the closing axis) comes down onto the box's centre.
        let grasp_yaw = yaw + FRAC_PI_2;
        let closing = Vector3::new(grasp_yaw.cos(), grasp_yaw.sin(), 0.0);
        let at = o.pose.translation.vector - closing * 0.15;
        let mut records = Vec::new();
        for z in [0.3, o.size[2] * 0.5] {
            let mv = Command::Arm {
                t: 0,
                command: ArmCommand::MoveL {
                    pose: tcp_down(at.x, at.y, z, grasp_yaw),
                    speed: 0.5,
                    acceleration: 2.0,
                },
            };
            assert!(w.apply(&mv).is_none());
            for _ in 0..150 {
                records.extend(w.step(10_000).records);
            }
        }
        let hits: Vec<_> = records
            .iter()
            .filter(|r| r.0["type"] == "collision")
            .collect();
        assert_eq!(hits.len(), 1, "{hits:?}");
        assert_eq!(hits[0].0["object"], o.id);
        assert_eq!(hits[0].0["part"], "finger3");
        // It started on the way down, before the hand arrived (1.5 s + the descent).
        let t = hits[0].0["t"].as_u64().unwrap_or(0);
        assert!((1_500_000..3_000_000).contains(&t), "{t}");
        assert_eq!(w.summary().0["collisions"], 1);
    }

    #[test]
    fn refused_commands_are_reported() {
        let mut w = world_with("single", Trajectory::None, false);
        let bad = Command::Arm {
            t: 5,
            command: ArmCommand::MoveL {
                pose: tcp_down(2.0, 0.0, 0.3, 0.0),
                speed: 0.2,
                acceleration: 1.0,
            },
        };
        let record = w.apply(&bad).expect("refused");
        assert_eq!(record.0["type"], "refused");
        assert_eq!(record.0["stamp"], 5);
        assert!(
            record.0["reason"]
                .as_str()
                .is_some_and(|r| r.contains("workspace")),
            "{record:?}"
        );
    }

    /// Events per metre of camera travel over the same scene, noiseless.
    fn events_per_metre(speed: f64, seconds: f64, lambda_intensity: f64) -> (f64, u64, f64) {
        let mut config = WorldConfig::new(
            SceneSpec::preset("three_boxes").expect("preset"),
            3,
            Lighting::Normal,
        );
        config.events = config.events.noiseless();
        config.trajectory = Trajectory::Linear { speed };
        config.lambda_intensity = lambda_intensity;
        // A 4x binned camera (86 x 65): same optics, 16 times fewer pixels to render.
        config.binning = 4;
        let mut w = World::new(config).expect("world");
        let y0 = w.arm.tcp().translation.y;
        let mut events = 0;
        while w.now_us() < (seconds * 1e6) as u64 {
            events += w.step(10_000).events.len();
        }
        let travelled = w.arm.tcp().translation.y - y0;
        (events as f64 / travelled, w.renders, travelled)
    }

    #[test]
    fn adaptive_sampling_keeps_events_per_distance_at_three_times_the_speed() {
        let (slow, _, _) = events_per_metre(0.1, 0.25, 0.0);
        let (fast, fast_renders, travelled) = events_per_metre(0.3, 0.1, 0.0);
        assert!(slow > 1e4, "{slow} events per metre");
        assert!(
            (fast / slow - 1.0).abs() < 0.15,
            "{fast:.0} vs {slow:.0} events per metre"
        );
        // At most 0.5 px of image motion per render: f = 80 px (binned), nearest surface (box
        // top) about 0.53 m from the camera.
        let needed = travelled * 80.0 / 0.53 / 0.5;
        assert!(
            fast_renders as f64 >= needed,
            "{fast_renders} renders for {needed:.1} needed"
        );
    }

    #[test]
    fn intensity_bound_adds_renders() {
        let (_, flow_only, _) = events_per_metre(0.1, 0.05, 0.0);
        let (_, both, _) = events_per_metre(0.1, 0.05, 0.5);
        assert!(
            both > flow_only,
            "{both} renders with the intensity bound, {flow_only} without"
        );
    }

    #[test]
    fn off_centre_grasp_in_the_world_reports_the_paper_metrics() {
        let mut w = world_with("single", Trajectory::None, false);
        let o = w.scene.objects[0].clone();
        let (_, _, yaw) = o.pose.rotation.euler_angles();
        // Close 1 cm off-centre along the closing axis (the box's short axis), 5 deg turned.
        let closing = Vector3::new((yaw + FRAC_PI_2).cos(), (yaw + FRAC_PI_2).sin(), 0.0);
        let at = o.pose.translation.vector + closing * 0.01;
        let grasp_yaw = yaw + FRAC_PI_2 + 5f64.to_radians();
        let pose = tcp_down(at.x, at.y, o.size[2] * 0.5, grasp_yaw);
        let mv = Command::Arm {
            t: 0,
            command: ArmCommand::MoveL {
                pose,
                speed: 0.5,
                acceleration: 2.0,
            },
        };
        assert!(w.apply(&mv).is_none());
        for _ in 0..200 {
            w.step(10_000);
        }
        assert!(
            w.apply(&Command::Gripper {
                t: 0,
                command: GripperCommand::Close
            })
            .is_none()
        );
        let mut records = Vec::new();
        for _ in 0..120 {
            records.extend(w.step(10_000).records);
        }
        let g = records
            .iter()
            .find(|r| r.0["type"] == "grasp")
            .expect("grasp record");
        let num = |k: &str| g.0[k].as_f64().unwrap_or(f64::NAN);
        assert_eq!(g.0["held"], true, "{g:?}");
        assert!((num("e_gp_cm") - 1.0).abs() < 0.05, "{g:?}");
        assert!((num("e_gr_deg") - 5.0).abs() < 0.05, "{g:?}");
        assert_eq!(g.0["success"], true);
        // The fingers centre the box (1 cm towards the hand) and square it (5 deg).
        assert!((num("d_p_cm") - 1.0).abs() < 0.1, "{g:?}");
        assert!((num("d_r_deg") - 5.0).abs() < 0.1, "{g:?}");
        let q = 1.0 - 0.01 / 0.04 - 5.0 / 30.0;
        assert!((num("q_g") - q).abs() < 0.01, "{g:?}");
        // The object now sits centred under the TCP.
        let held = w.scene.objects[0].pose.translation.vector - w.arm.tcp().translation.vector;
        assert!(held.xy().norm() < 1e-3, "{held}");
    }
}
