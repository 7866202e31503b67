use super::*;
use crate::synthetic::{box_edges, scan_camera_at as camera_at, scan_events};
use crate::test_support::context_with_defaults;
use flowgrasp_engine::payload::StampedPose;
use nalgebra::Vector3;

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

/// Runs the voting operator (one worker) over the scan in batches and returns its records.
fn run_windows(params: serde_json::Value) -> (Vec<(usize, u64, Payload)>, Option<u64>) {
    let camera = CameraGeometry::davis346_ideal();
    let (events, poses) = scan_events(&camera, &box_edges());
    let mut op = build(&mut context_with_defaults(&spec(), params)).unwrap();
    let mut out = Output::default();
    op.on_data(2, 0, Payload::Camera(camera.clone()), &mut out)
        .unwrap();
    op.on_data(1, 0, Payload::Poses(poses), &mut out).unwrap();
    for chunk in events.chunks(5000) {
        let time = chunk[0].t;
        op.on_data(0, time, Payload::Events(chunk.to_vec()), &mut out)
            .unwrap();
        op.on_frontier(Some(time), &mut out).unwrap();
    }
    let hold = op.hold();
    op.on_frontier(None, &mut out).unwrap();
    (out.take(), hold)
}

#[test]
fn max_windows_stops_voting_after_the_first_windows() {
    let camera = CameraGeometry::davis346_ideal();
    let (events, _) = scan_events(&camera, &box_edges());
    let span = events.last().unwrap().t - events[0].t;
    let window_us = span / 4 + 1;
    let base = serde_json::json!({"min_depth": 0.4, "max_depth": 1.5, "window_us": window_us});
    let (all, _) = run_windows(base.clone());
    assert!(all.len() >= 4, "{} windows", all.len());
    let mut limited = base;
    limited["max_windows"] = 1.into();
    let (first, hold) = run_windows(limited);
    // Only the first window, equal to the unlimited run's first, and nothing held back.
    assert_eq!(first.len(), 1);
    assert_eq!(first[0].1, all[0].1);
    assert_eq!(first[0].2, all[0].2);
    assert_eq!(hold, None);
}
