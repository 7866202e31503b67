//! MEMS and e-Harris on the simulated cell's data (issue 5), judged from the cell's ground
//! truth: its per-event object labels and the true poses of the objects and the camera. The
//! camera flies the `linear` trajectory (0.1 m/s along y) over the three-box scene, so the
//! boxes move across the image; the events go through the pipeline's noise filter first, as
//! in `graphs/model_free.yaml`. Slow in a debug build (the cell renders every frame): run
//! with `cargo test --release --test perception_sim`.

use flowgrasp_engine::payload::{ObjectEstimate, StampedPose};
use flowgrasp_engine::{CameraGeometry, Event, Resolution};
use flowgrasp_operators::corners_eharris::detector::{EHarris, EHarrisConfig};
use flowgrasp_operators::mems::metrics::accuracy;
use flowgrasp_operators::mems::{MemsConfig, segment};
use flowgrasp_operators::noise_background_activity::BackgroundActivityFilter;
use flowgrasp_sim::plugin::CellParams;
use flowgrasp_sim::world::World;
use nalgebra::Point3;
use std::path::Path;

/// What the cell observed: denoised events with their object labels (0 = noise or table),
/// the true camera poses and the objects (static here).
struct Observation {
    events: Vec<Event>,
    labels: Vec<u32>,
    poses: Vec<StampedPose>,
    objects: Vec<ObjectEstimate>,
    camera: CameraGeometry,
    duration_us: u64,
    /// After each slice: its end, the filter's noise estimate (Hz) and support count.
    filter_trace: Vec<(u64, Option<f64>, u8)>,
}

/// The cell's scripted run: scene, lighting, camera trajectory and its speed (m/s).
struct Run<'a> {
    scene: &'a str,
    lighting: &'a str,
    trajectory: &'a str,
    speed: f64,
    duration_us: u64,
}

const LINEAR_THREE_BOXES: Run = Run {
    scene: "three_boxes",
    lighting: "normal",
    trajectory: "linear",
    speed: 0.1,
    duration_us: 600_000,
};

fn observe(scene: &str, duration_us: u64) -> Observation {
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
fn observe_run(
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
fn truth_labels(obs: &Observation) -> Vec<u32> {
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

/// F1 of MEMS against the labels, per 30 ms window (the pipeline's window and strategies).
#[test]
fn mems_segments_the_three_boxes_as_the_cell_labels_them() {
    let obs = observe("three_boxes", 600_000);
    let objects = obs.labels.iter().filter(|&&l| l > 0).count();
    assert!(
        obs.events.len() > 20_000 && objects * 2 > obs.events.len(),
        "{} events, {objects} on objects",
        obs.events.len()
    );
    let truth = truth_labels(&obs);
    let relabelled = obs
        .labels
        .iter()
        .zip(&truth)
        .filter(|(a, b)| a != b)
        .count();
    // The pipeline's strategies; the bandwidth is half the large box's image size (its
    // outline is about 80 x 110 px here): the default 32 px splits that hollow outline into
    // two modes further apart than the merge distance (mean F1 0.897, the large box's recall
    // 0.5-0.6), 40 px gives 0.911, 48 px 0.994 and 56 px 0.988.
    let config = MemsConfig {
        alpha: 0.35,
        beta: 4,
        bandwidth: 48.0,
        cell_size: 48.0,
        ..MemsConfig::default()
    };
    let f1s = window_f1s(&obs, &truth, &config, 3);
    let mean = f1s.iter().sum::<f64>() / f1s.len() as f64;
    let worst = f1s.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "MEMS on three_boxes: {} windows, mean F1 {mean:.4}, worst {worst:.4} ({relabelled} of {} events relabelled from table to a box)",
        f1s.len(),
        obs.events.len()
    );
    assert!(
        f1s.len() >= 15,
        "only {} windows with three boxes",
        f1s.len()
    );
    assert!(mean >= 0.95, "mean F1 {mean:.4} over {} windows", f1s.len());
}

/// MEMS F1 of each 30 ms window that sees at least `min_objects` objects.
fn window_f1s(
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
fn pose_at(poses: &[StampedPose], t: u64) -> &StampedPose {
    let i = poses.partition_point(|p| p.t < t).min(poses.len() - 1);
    if i > 0 && t - poses[i - 1].t < poses[i].t.saturating_sub(t) {
        &poses[i - 1]
    } else {
        &poses[i]
    }
}

/// The convex outline of `object`'s 8 projected corners seen from `pose`, counter-clockwise
/// in image coordinates (empty when a corner is behind the camera).
fn outline(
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
fn distance_to_polygon(polygon: &[(f64, f64)], p: (f64, f64)) -> f64 {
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

/// The image positions of the top-face corners of `object` seen from `pose`, if in view.
fn top_corners(
    object: &ObjectEstimate,
    pose: &StampedPose,
    camera: &CameraGeometry,
) -> Vec<Option<(f64, f64)>> {
    let [sx, sy, sz] = object.size.map(|s| s / 2.0);
    [(-sx, -sy), (sx, -sy), (sx, sy), (-sx, sy)]
        .iter()
        .map(|&(x, y)| {
            let world = object.pose * Point3::new(x, y, sz);
            let p = camera
                .intrinsics
                .project(&pose.pose.inverse_transform_point(&world))?;
            let (w, h) = (
                camera.resolution.width as f64,
                camera.resolution.height as f64,
            );
            // e-Harris scores pixels at least 4 away from the border.
            (p.x >= 4.0 && p.y >= 4.0 && p.x < w - 5.0 && p.y < h - 5.0).then_some((p.x, p.y))
        })
        .collect()
}

/// Whether both edges at corner `k` cross the corner's image motion `v` at 20 degrees or
/// more: an edge along the motion changes no pixel's brightness and fires no events, so such
/// a corner shows as the end of a single edge, which e-Harris places 2 to 3 px inside it.
fn both_edges_cross_the_motion(at: &[Option<(f64, f64)>], k: usize, v: (f64, f64)) -> bool {
    let Some((x, y)) = at[k] else { return false };
    [(k + 1) % 4, (k + 3) % 4].iter().all(|&j| {
        at[j].is_some_and(|(ex, ey)| {
            let e = (ex - x, ey - y);
            let cross = (e.0 * v.1 - e.1 * v.0).abs();
            let norms = (e.0.hypot(e.1) * v.0.hypot(v.1)).max(1e-12);
            cross / norms >= 20f64.to_radians().sin()
        })
    })
}

/// Every 10 ms while the camera moves, each top-face corner of each box in view should have
/// a corner event within 2 px of its true projection (at the event's time) within 5 ms: all
/// of them for the record, and the ones whose edges both cross the motion for the figure.
#[test]
fn eharris_fires_at_the_true_corners_of_moving_boxes() {
    let obs = observe("three_boxes", 600_000);
    let config = EHarrisConfig {
        width: obs.camera.resolution.width,
        height: obs.camera.resolution.height,
        ..Default::default()
    };
    let mut detector = EHarris::new(config);
    let corners: Vec<Event> = obs
        .events
        .iter()
        .copied()
        .filter(|e| detector.is_corner(e.x, e.y, e.polarity))
        .collect();
    assert!(corners.len() > 1000, "{} corner events", corners.len());
    let span = 5_000;
    // (hits within 2 px, within 3 px, samples) over all corners and over those whose edges
    // both cross the motion.
    let (mut all, mut crossing) = ([0usize; 3], [0usize; 3]);
    // Skip the first 100 ms: the arm accelerates and the queues fill.
    for ts in (100_000..=590_000).step_by(10_000) {
        let near: Vec<&Event> = corners
            .iter()
            .filter(|e| e.t + span >= ts && e.t <= ts + span)
            .collect();
        for object in &obs.objects {
            let expected = top_corners(object, pose_at(&obs.poses, ts), &obs.camera);
            let before = top_corners(object, pose_at(&obs.poses, ts - span), &obs.camera);
            let after = top_corners(object, pose_at(&obs.poses, ts + span), &obs.camera);
            for k in 0..4 {
                let (Some(_), Some(b), Some(a)) = (expected[k], before[k], after[k]) else {
                    continue;
                };
                let nearest = near
                    .iter()
                    .filter_map(|e| {
                        let at = top_corners(object, pose_at(&obs.poses, e.t), &obs.camera);
                        at[k].map(|(cx, cy)| (e.x as f64 - cx).hypot(e.y as f64 - cy))
                    })
                    .fold(f64::INFINITY, f64::min);
                let counts = [(nearest <= 2.0) as usize, (nearest <= 3.0) as usize, 1];
                let motion = (a.0 - b.0, a.1 - b.1);
                for (i, c) in counts.iter().enumerate() {
                    all[i] += c;
                    if both_edges_cross_the_motion(&expected, k, motion) {
                        crossing[i] += c;
                    }
                }
            }
        }
    }
    let rate = |c: [usize; 3], i: usize| c[i] as f64 / c[2].max(1) as f64;
    eprintln!(
        "e-Harris on three_boxes, {} corner events: all corners {} samples, {:.3} within 2 px, {:.3} within 3 px; edges crossing the motion {} samples, {:.3} within 2 px, {:.3} within 3 px",
        corners.len(),
        all[2],
        rate(all, 0),
        rate(all, 1),
        crossing[2],
        rate(crossing, 0),
        rate(crossing, 1)
    );
    assert!(
        all[2] >= 200 && crossing[2] >= 100,
        "samples: {all:?} {crossing:?}"
    );
    assert!(
        rate(crossing, 0) >= 0.9,
        "edges crossing the motion: {crossing:?}"
    );
    // The corners along the motion are found a little inside: within 3 px.
    assert!(rate(all, 1) >= 0.9, "all corners: {all:?}");
}

/// Scratch: low-light statistics per filter and bandwidth.
#[test]
#[ignore]
fn low_light_sweep() {
    use flowgrasp_operators::control::sequencer::extent;
    use flowgrasp_operators::noise_background_activity::BackgroundActivityOptions;
    let lighting = std::env::var("LL_LIGHTING").unwrap_or("low".into());
    let run = Run {
        scene: "sizes",
        lighting: &lighting,
        trajectory: "circle",
        speed: 0.08,
        duration_us: 900_000,
    };
    let variants: Vec<(u64, u8, f64)> = std::env::var("LL_FILTERS")
        .unwrap_or("2000:1:0,20000:1:0.01".into())
        .split(',')
        .map(|v| {
            let f: Vec<&str> = v.split(':').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect();
    for (dt, support, pass) in variants {
        let obs = observe_run(&run, |r| {
            BackgroundActivityFilter::with_options(
                r,
                dt,
                BackgroundActivityOptions {
                    min_support: support,
                    max_noise_pass: pass,
                    ..Default::default()
                },
            )
        });
        let truth = truth_labels(&obs);
        let noise = truth.iter().filter(|&&l| l == 0).count();
        let per_window = 30_000.0 / run.duration_us as f64;
        let trace: Vec<String> = obs
            .filter_trace
            .iter()
            .step_by(5)
            .map(|(t, r, k)| format!("{}ms:{:.2}Hz/{k}", t / 1000, r.unwrap_or(-1.0)))
            .collect();
        eprintln!("  trace {}", trace.join(" "));
        let late = obs.events.partition_point(|e| e.t < 100_000);
        let late_noise = truth[late..].iter().filter(|&&l| l == 0).count();
        eprintln!(
            "  after 100 ms: {:.0} signal, {:.0} noise per window",
            (truth.len() - late - late_noise) as f64 * 30_000.0
                / (run.duration_us - 100_000) as f64,
            late_noise as f64 * 30_000.0 / (run.duration_us - 100_000) as f64
        );
        eprintln!(
            "filter dt {dt} support {support} pass {pass}: {:.0} signal, {:.0} noise per window",
            (obs.events.len() - noise) as f64 * per_window,
            noise as f64 * per_window,
        );
        for bw in [32.0, 48.0] {
            let config = MemsConfig {
                alpha: 0.35,
                beta: 4,
                bandwidth: bw,
                cell_size: bw,
                ..MemsConfig::default()
            };
            let f1s = window_f1s(&obs, &truth, &config, 3);
            let mean = f1s.iter().sum::<f64>() / f1s.len().max(1) as f64;
            // Span ratios and mixing of the clusters of >= 40 events.
            let (mut ratios, mut mixed, mut clusters, mut start) = (Vec::new(), 0, 0, 0);
            for window_end in (30_000..=obs.duration_us).step_by(30_000) {
                let end = start + obs.events[start..].partition_point(|e| e.t < window_end);
                let (events, tr) = (&obs.events[start..end], &truth[start..end]);
                start = end;
                let seg = segment(events, &config);
                for (k, m) in seg.modes.iter().enumerate() {
                    if m.events.len() < 40 {
                        continue;
                    }
                    clusters += 1;
                    let mut counts = [0usize; 8];
                    for (l, &t) in seg.labels.iter().zip(tr) {
                        if *l as usize == k + 1 {
                            counts[t.min(7) as usize] += 1;
                        }
                    }
                    let (best, &nbest) =
                        counts[1..].iter().enumerate().max_by_key(|c| *c.1).unwrap();
                    let second = counts[1..]
                        .iter()
                        .filter(|&&c| c != nbest)
                        .max()
                        .copied()
                        .unwrap_or(0);
                    if second * 10 > nbest {
                        mixed += 1;
                    }
                    let own: Vec<Event> = events
                        .iter()
                        .zip(tr)
                        .filter(|&(_, &t)| t as usize == best + 1)
                        .map(|(e, _)| *e)
                        .collect();
                    if let (Some(a), Some(b)) = (extent(&m.events), extent(&own)) {
                        ratios.push(a.major / b.major.max(1.0));
                    }
                }
            }
            ratios.sort_by(f64::total_cmp);
            let q = |f: f64| {
                ratios
                    .get(((ratios.len() as f64 - 1.0) * f) as usize)
                    .copied()
                    .unwrap_or(0.0)
            };
            eprintln!(
                "  bw {bw}: mean F1 {mean:.3} over {} windows; {clusters} clusters, {mixed} mixed; major span / true: median {:.2}, p90 {:.2}, max {:.2}",
                f1s.len(),
                q(0.5),
                q(0.9),
                q(1.0)
            );
        }
    }
}
