//! MEMS and e-Harris on the simulated cell's data (issue 5), judged from the cell's ground
//! truth: its per-event object labels and the true poses of the objects and the camera. The
//! camera flies the `linear` trajectory (0.1 m/s along y) over the three-box scene, so the
//! boxes move across the image; the events go through dv-processing's noise filter (2 ms)
//! first (tests/perception_low_light.rs compares the pipeline's). Slow in a debug build
//! (the cell renders every frame): run with `cargo test --release --test perception_sim`.

mod sim_truth;

use flowgrasp_engine::payload::{ObjectEstimate, StampedPose};
use flowgrasp_engine::{CameraGeometry, Event};
use flowgrasp_operators::corners_eharris::detector::{EHarris, EHarrisConfig};
use flowgrasp_operators::mems::MemsConfig;
use nalgebra::Point3;
use sim_truth::{observe, pose_at, truth_labels, window_f1s};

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
