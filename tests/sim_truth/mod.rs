//! Ground truth of the simulated cell for the perception tests: a scripted run's events
//! through a noise filter, with the cell's per-event object labels (trailing edges given
//! their box), the true camera poses and the objects' image outlines.
#![allow(dead_code)]

use flowgrasp_engine::payload::{ObjectEstimate, StampedPose};
use flowgrasp_engine::{CameraGeometry, Event, Resolution};
use flowgrasp_operators::mems::metrics::accuracy;
use flowgrasp_operators::mems::{MemsConfig, segment};
use flowgrasp_operators::noise_background_activity::BackgroundActivityFilter;
use flowgrasp_sim::plugin::CellParams;
use flowgrasp_sim::world::World;
use nalgebra::Point3;
use std::path::Path;

/// What the cell observed: denoised events with their object labels (0 = noise or table),
/// the true camera poses and the objects (static here).
pub struct Observation {
    pub events: Vec<Event>,
    pub labels: Vec<u32>,
    pub poses: Vec<StampedPose>,
    pub objects: Vec<ObjectEstimate>,
    pub camera: CameraGeometry,
    pub duration_us: u64,
    /// After each slice: its end, the filter's noise estimate (Hz) and support count.
    pub filter_trace: Vec<(u64, Option<f64>, u8)>,
}

/// The cell's scripted run: scene, lighting, camera trajectory and its speed (m/s).
pub struct Run<'a> {
    pub scene: &'a str,
    pub lighting: &'a str,
    pub trajectory: &'a str,
    pub speed: f64,
    pub duration_us: u64,
}

pub const LINEAR_THREE_BOXES: Run = Run {
    scene: "three_boxes",
    lighting: "normal",
    trajectory: "linear",
    speed: 0.1,
    duration_us: 600_000,
};

pub fn observe(scene: &str, duration_us: u64) -> Observation {
    let run = Run {
        scene,
        duration_us,
        ..LINEAR_THREE_BOXES
    };
    observe_run(&run, |resolution| {
        BackgroundActivityFilter::new(resolution, 2000)
    })
}

/// Runs the cell and passes its events through the noise filter `make_filter` builds.
pub fn observe_run(
    run: &Run,
    make_filter: impl Fn(Resolution) -> BackgroundActivityFilter,
) -> Observation {
    let mut params = CellParams::defaults();
    params.scene = run.scene.to_owned();
    params.lighting = run.lighting.to_owned();
    params.trajectory = run.trajectory.to_owned();
    params.speed = run.speed;
    // The poses are ground truth here, not what the robot believes.
    params.true_poses = true;
    let config = params.world_config(Path::new(".")).expect("cell config");
    let mut world = World::new(config).expect("world");
    let camera = world.geometry();
    let mut filter = make_filter(camera.resolution);
    let mut obs = Observation {
        events: Vec::new(),
        labels: Vec::new(),
        poses: Vec::new(),
        objects: Vec::new(),
        camera,
        duration_us: run.duration_us,
        filter_trace: Vec::new(),
    };
    while world.now_us() < run.duration_us {
        let slice = world.step(params.slice_us);
        assert_eq!(slice.events.len(), slice.labels.len());
        let kept = filter.filter(&slice.events).expect("time-ordered events");
        // The kept events are a subsequence of the slice: walk both to keep their labels.
        let mut labelled = slice.labels.iter();
        for e in kept {
            let l = labelled
                .find(|l| l.event == e)
                .expect("a kept event is one of the slice");
            obs.events.push(e);
            obs.labels.push(l.label);
        }
        obs.poses.extend(slice.poses);
        obs.objects = slice.objects;
        obs.filter_trace
            .push((world.now_us(), filter.noise_rate_hz(), filter.support()));
    }
    obs
}

/// The cell labels an event by the surface its pixel sees after the change, so the events
/// of a box's trailing edges come labelled as table (0): this gives events within 2 px of a
/// box's true image outline that box's id.
pub fn truth_labels(obs: &Observation) -> Vec<u32> {
    obs.events
        .iter()
        .zip(&obs.labels)
        .map(|(e, &label)| {
            if label > 0 {
                return label;
            }
            let pose = pose_at(&obs.poses, e.t);
            obs.objects
                .iter()
                .find(|o| {
                    let hull = outline(o, pose, &obs.camera);
                    distance_to_polygon(&hull, (e.x as f64, e.y as f64)) <= 2.0
                })
                .map_or(0, |o| o.id)
        })
        .collect()
}

/// MEMS F1 of each 30 ms window that sees at least `min_objects` objects.
pub fn window_f1s(
    obs: &Observation,
    truth: &[u32],
    config: &MemsConfig,
    min_objects: usize,
) -> Vec<f64> {
    let (mut f1s, mut start) = (Vec::new(), 0);
    for window_end in (30_000..=obs.duration_us).step_by(30_000) {
        let end = start + obs.events[start..].partition_point(|e| e.t < window_end);
        let (events, truth) = (&obs.events[start..end], &truth[start..end]);
        start = end;
        // Windows must see the objects to count (the camera starts still).
        let mut seen: Vec<u32> = truth.iter().copied().filter(|&l| l > 0).collect();
        seen.sort_unstable();
        seen.dedup();
        if seen.len() < min_objects {
            continue;
        }
        let seg = segment(events, config);
        f1s.push(accuracy(truth, &seg.labels).f1);
    }
    f1s
}

/// The camera pose nearest to `t` (poses come every 2 ms tick; the image moves about
/// 0.2 px in that time here).
pub fn pose_at(poses: &[StampedPose], t: u64) -> &StampedPose {
    let i = poses.partition_point(|p| p.t < t).min(poses.len() - 1);
    if i > 0 && t - poses[i - 1].t < poses[i].t.saturating_sub(t) {
        &poses[i - 1]
    } else {
        &poses[i]
    }
}

/// The convex outline of `object`'s 8 projected corners seen from `pose`, counter-clockwise
/// in image coordinates (empty when a corner is behind the camera).
pub fn outline(
    object: &ObjectEstimate,
    pose: &StampedPose,
    camera: &CameraGeometry,
) -> Vec<(f64, f64)> {
    let half = object.size.map(|s| s / 2.0);
    let mut points = Vec::new();
    for i in 0..8 {
        let local = [0, 1, 2].map(|a| if i >> a & 1 == 1 { half[a] } else { -half[a] });
        let world = object.pose * Point3::from(local);
        match camera
            .intrinsics
            .project(&pose.pose.inverse_transform_point(&world))
        {
            Some(p) => points.push((p.x, p.y)),
            None => return Vec::new(),
        }
    }
    // Andrew's monotone chain.
    points.sort_by(|a, b| a.partial_cmp(b).expect("finite projections"));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in [points.clone(), points.iter().rev().copied().collect()] {
        let base = hull.len();
        for p in pass {
            while hull.len() >= base + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// 0 inside the convex polygon, else the distance to its boundary.
pub fn distance_to_polygon(polygon: &[(f64, f64)], p: (f64, f64)) -> f64 {
    if polygon.len() < 3 {
        return f64::INFINITY;
    }
    let edges = || (0..polygon.len()).map(|i| (polygon[i], polygon[(i + 1) % polygon.len()]));
    let inside = edges().all(|(a, b)| (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) >= 0.0);
    if inside {
        return 0.0;
    }
    edges()
        .map(|(a, b)| {
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy).max(1e-12))
                .clamp(0.0, 1.0);
            (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}
