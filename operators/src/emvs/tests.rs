use super::*;
use crate::test_support::context_with_defaults;
use flowgrasp_engine::payload::StampedPose;
use nalgebra::{Translation3, UnitQuaternion, Vector3};

/// Samples (1 mm apart) of the 12 edges of two boxes at 0.6-0.7 m and 0.8-0.95 m depth.
fn box_edges() -> Vec<Vector3<f64>> {
    let boxes = [
        ([-0.15, -0.05, 0.6], [-0.05, 0.05, 0.7]),
        ([0.05, -0.10, 0.8], [0.15, 0.0, 0.95]),
    ];
    let mut points = Vec::new();
    for (lo, hi) in boxes {
        let corner = |i: usize| {
            Vector3::new(
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            )
        };
        for a in 0..8usize {
            for bit in [1usize, 2, 4] {
                if a & bit == 0 {
                    let (p, q): (Vector3<f64>, Vector3<f64>) = (corner(a), corner(a | bit));
                    let n = ((q - p).norm() / 0.001).ceil() as usize;
                    for k in 0..=n {
                        points.push(p + (q - p) * (k as f64 / n as f64));
                    }
                }
            }
        }
    }
    points
}

fn camera_at(t: u64) -> Pose {
    // A linear scan along x, 0.2 m in 1 s, looking along +z.
    let x = -0.1 + 0.2 * t as f64 * 1e-6;
    Pose::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity())
}

/// Ideal edge events: a pixel fires when an edge enters it (ON) or leaves it (OFF), as the
/// brightness changes; an edge sliding along itself changes nothing and fires nothing (as
/// with a real camera, whose edges parallel to the motion are invisible to EMVS too).
fn scan_events(camera: &CameraGeometry, points: &[Vector3<f64>]) -> (Vec<Event>, Vec<StampedPose>) {
    // The scans of the tests are all the same: render once.
    static SCAN: std::sync::OnceLock<(Vec<Event>, Vec<StampedPose>)> = std::sync::OnceLock::new();
    if *camera == CameraGeometry::davis346_ideal() && points.len() == box_edges().len() {
        return SCAN.get_or_init(|| render_scan(camera, points)).clone();
    }
    render_scan(camera, points)
}

fn render_scan(camera: &CameraGeometry, points: &[Vector3<f64>]) -> (Vec<Event>, Vec<StampedPose>) {
    let k = camera.intrinsics;
    let (w, h) = (
        camera.resolution.width as usize,
        camera.resolution.height as usize,
    );
    let mut previous: Vec<usize> = Vec::new();
    let mut events = Vec::new();
    for step in 0..=1000u64 {
        let t = step * 1000;
        let inverse = camera_at(t).inverse();
        let mut occupied: Vec<usize> = points
            .iter()
            .filter_map(|p| {
                let c = inverse * nalgebra::Point3::from(*p);
                let (u, v) = (
                    (k.fx * c.x / c.z + k.cx).floor() as i64,
                    (k.fy * c.y / c.z + k.cy).floor() as i64,
                );
                (u >= 0 && v >= 0 && (u as usize) < w && (v as usize) < h)
                    .then(|| v as usize * w + u as usize)
            })
            .collect();
        occupied.sort_unstable();
        occupied.dedup();
        if step > 0 {
            // Pixels in exactly one of the two sets changed, in pixel order.
            let mut changed: Vec<(usize, bool)> = occupied
                .iter()
                .filter(|i| previous.binary_search(i).is_err())
                .map(|&i| (i, true))
                .collect();
            changed.extend(
                previous
                    .iter()
                    .filter(|i| occupied.binary_search(i).is_err())
                    .map(|&i| (i, false)),
            );
            changed.sort_unstable();
            events.extend(
                changed
                    .into_iter()
                    .map(|(i, on)| Event::new(t, (i % w) as u16, (i / w) as u16, on)),
            );
        }
        previous = occupied;
    }
    let poses = (0..=100u64)
        .map(|i| StampedPose {
            t: i * 10_000,
            pose: camera_at(i * 10_000),
        })
        .collect();
    (events, poses)
}

/// Median relative depth error of the depth map's pixels against the true depth of the
/// nearest edge sample projecting within 1 px, and the number of pixels compared.
fn depth_error(map: &DepthMap, camera: &CameraGeometry, points: &[Vector3<f64>]) -> (f64, usize) {
    let k = camera.intrinsics;
    let (w, h) = (map.width as usize, map.height as usize);
    let mut truth = vec![f64::INFINITY; w * h];
    let inverse = map.reference.inverse();
    for p in points {
        let c = inverse * nalgebra::Point3::from(*p);
        let (u, v) = (
            (k.fx * c.x / c.z + k.cx).floor() as i64,
            (k.fy * c.y / c.z + k.cy).floor() as i64,
        );
        for dv in -1..=1 {
            for du in -1..=1 {
                let (x, y) = (u + du, v + dv);
                if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                    let i = y as usize * w + x as usize;
                    truth[i] = truth[i].min(c.z);
                }
            }
        }
    }
    let mut errors: Vec<f64> = (0..w * h)
        .filter(|&i| map.depth[i] > 0.0 && truth[i].is_finite())
        .map(|i| (map.depth[i] as f64 - truth[i]).abs() / truth[i])
        .collect();
    errors.sort_by(f64::total_cmp);
    (
        errors
            .get(errors.len() / 2)
            .copied()
            .unwrap_or(f64::INFINITY),
        errors.len(),
    )
}

fn scan_config() -> EmvsConfig {
    EmvsConfig {
        min_depth: 0.4,
        max_depth: 1.5,
        ..EmvsConfig::default()
    }
}

#[test]
fn linear_scan_depth_error_is_within_two_percent() {
    let camera = CameraGeometry::davis346_ideal();
    let points = box_edges();
    let (events, poses) = scan_events(&camera, &points);
    let mut trajectory = Trajectory::default();
    trajectory.extend(&poses);
    let (map, cloud) = reconstruct(
        &events,
        &trajectory,
        &camera,
        &scan_config(),
        &DepthConfig::default(),
    )
    .unwrap();
    let (median, compared) = depth_error(&map, &camera, &points);
    let with_depth = map.depth.iter().filter(|d| **d > 0.0).count();
    eprintln!(
        "EMVS linear scan: {} events, {with_depth} pixels with depth, {compared} compared, median relative error {:.2}%, {} cloud points",
        events.len(),
        median * 100.0,
        cloud.points.len()
    );
    assert!(compared > 300, "{compared}");
    assert!(median <= 0.02, "median relative error {median}");
    assert!(cloud.points.iter().all(|p| p.iter().all(|v| v.is_finite())));
}

#[test]
fn plane_shares_merge_to_the_single_worker_result() {
    let camera = CameraGeometry::davis346_ideal();
    let points = box_edges();
    let (events, poses) = scan_events(&camera, &points);
    let events: Vec<Event> = events.into_iter().step_by(4).collect();
    let mut trajectory = Trajectory::default();
    trajectory.extend(&poses);
    let config = EmvsConfig {
        planes: 30,
        ..scan_config()
    };
    let bearings = bearing_table(&camera);
    let whole = vote_window(
        &events,
        &trajectory,
        &camera,
        &bearings,
        &config,
        0,
        config.planes,
    )
    .unwrap();
    for peers in [2, 3] {
        let mut merged: Option<(Vec<f32>, Vec<u16>)> = None;
        for worker in 0..peers {
            let (first, count) = plane_share(config.planes, worker, peers);
            let part = vote_window(
                &events,
                &trajectory,
                &camera,
                &bearings,
                &config,
                first,
                count,
            )
            .unwrap();
            match &mut merged {
                None => merged = Some((part.confidence, part.plane)),
                Some(m) => merge_maxima(m, &(part.confidence, part.plane)),
            }
        }
        let merged = merged.unwrap();
        assert_eq!(merged.0, whole.confidence, "{peers} workers");
        assert_eq!(merged.1, whole.plane, "{peers} workers");
    }
}

#[test]
fn missing_poses_are_named_or_skipped() {
    let camera = CameraGeometry::davis346_ideal();
    let (events, poses) = scan_events(&camera, &box_edges());
    let mut trajectory = Trajectory::default();
    // Poses only for the first and last 300 ms: a gap in the middle.
    let kept: Vec<StampedPose> = poses
        .into_iter()
        .filter(|p| p.t <= 300_000 || p.t >= 700_000)
        .collect();
    trajectory.extend(&kept);
    let events: Vec<Event> = events.into_iter().step_by(3).collect();
    let config = EmvsConfig {
        planes: 40,
        ..scan_config()
    };
    let err = reconstruct(
        &events,
        &trajectory,
        &camera,
        &config,
        &DepthConfig::default(),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("jump from 300000 to 700000"),
        "{err}"
    );
    // Skipping: the reference pose (at 0.5 s) is in the gap too, so use the first half.
    let first: Vec<Event> = events.iter().filter(|e| e.t < 600_000).copied().collect();
    let skip = EmvsConfig {
        skip_missing_poses: true,
        ..config
    };
    let (map, _) =
        reconstruct(&first, &trajectory, &camera, &skip, &DepthConfig::default()).unwrap();
    assert!(map.depth.iter().any(|d| *d > 0.0));
}

#[test]
fn empty_and_single_event_windows() {
    let camera = CameraGeometry::davis346_ideal();
    let mut trajectory = Trajectory::default();
    trajectory.extend(&[
        StampedPose {
            t: 0,
            pose: camera_at(0),
        },
        StampedPose {
            t: 1000,
            pose: camera_at(1000),
        },
    ]);
    let config = scan_config();
    let (map, cloud) =
        reconstruct(&[], &trajectory, &camera, &config, &DepthConfig::default()).unwrap();
    assert!(map.depth.iter().all(|d| *d == 0.0) && cloud.points.is_empty());
    let (map, _) = reconstruct(
        &[Event::new(500, 100, 100, true)],
        &trajectory,
        &camera,
        &config,
        &DepthConfig::default(),
    )
    .unwrap();
    assert!(map.depth.iter().all(|d| d.is_finite()));
}

#[test]
fn operators_vote_and_merge() {
    let camera = CameraGeometry::davis346_ideal();
    let (events, poses) = scan_events(&camera, &box_edges());
    let mut merge = build_merge(&mut context_with_defaults(
        &merge_spec(),
        serde_json::json!({}),
    ))
    .unwrap();
    let events: Vec<Event> = events.into_iter().step_by(2).collect();
    let mut partials = Vec::new();
    for worker in 0..2 {
        let mut out = Output::default();
        let mut ctx = context_with_defaults(
            &spec(),
            serde_json::json!({"min_depth": 0.4, "max_depth": 1.5}),
        );
        ctx.worker = worker;
        ctx.peers = 2;
        let mut op = build(&mut ctx).unwrap();
        op.on_data(2, 0, Payload::Camera(camera.clone()), &mut out)
            .unwrap();
        op.on_data(1, 0, Payload::Poses(poses.clone()), &mut out)
            .unwrap();
        for chunk in events.chunks(5000) {
            op.on_data(0, chunk[0].t, Payload::Events(chunk.to_vec()), &mut out)
                .unwrap();
        }
        op.on_frontier(Some(2_000_000), &mut out).unwrap();
        assert!(
            out.is_empty(),
            "a whole-stream reconstruction waits for the end"
        );
        op.on_frontier(None, &mut out).unwrap();
        partials.extend(out.take());
    }
    let mut out = Output::default();
    assert_eq!(partials.len(), 2);
    for (_, time, payload) in partials {
        merge.on_data(0, time, payload, &mut out).unwrap();
    }
    let results = out.take();
    assert_eq!(results.len(), 2);
    let Payload::DepthMap(map) = &results[0].2 else {
        panic!()
    };
    let (median, _) = depth_error(map, &camera, &box_edges());
    assert!(median <= 0.02);
}
