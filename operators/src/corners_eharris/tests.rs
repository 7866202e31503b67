use super::*;
use crate::synthetic::{MovingRect, SceneConfig, events_of, render};
use crate::test_support::context_with_defaults;

fn box_scene() -> (MovingRect, Vec<Event>) {
    let rect = MovingRect {
        label: 1,
        x: 100.0,
        y: 90.0,
        w: 60.0,
        h: 40.0,
        vx: 300.0,
        vy: 200.0,
    };
    let scene = SceneConfig {
        width: 346,
        height: 260,
        duration_us: 200_000,
        step_us: 200,
        events_per_crossing: 2,
        noise_rate_hz: 2000.0,
        seed: 3,
    };
    (rect, events_of(&render(&[rect], &scene)))
}

fn default_stage() -> CornerStage {
    let p: Params = context_with_defaults(&spec(), serde_json::json!({}))
        .params()
        .unwrap();
    CornerStage::from_params(&p)
}

/// Fraction of (sample time, ground-truth corner) pairs with a detected corner event within
/// 2 px of the corner's position at the event's time, within `span` µs of the sample.
fn detection_rate(rect: &MovingRect, corners: &[Event], from: u64, to: u64, span: u64) -> f64 {
    let (mut hits, mut total) = (0, 0);
    let mut ts = from;
    while ts <= to {
        for k in 0..4 {
            total += 1;
            let found = corners
                .iter()
                .filter(|e| e.t + span >= ts && e.t <= ts + span)
                .any(|e| {
                    let (cx, cy) = rect.corners(e.t)[k];
                    // An event at pixel (x, y) covers [x, x+1); compare pixel centres.
                    let (dx, dy) = (e.x as f64 + 0.5 - cx, e.y as f64 + 0.5 - cy);
                    (dx * dx + dy * dy).sqrt() <= 2.0
                });
            hits += found as usize;
        }
        ts += span;
    }
    hits as f64 / total as f64
}

#[test]
fn corners_of_a_moving_box_are_detected() {
    let (rect, events) = box_scene();
    let mut stage = default_stage();
    let mut corners = Vec::new();
    let mut stable = Vec::new();
    for chunk in events.chunks(500) {
        let batch = stage.process(chunk);
        corners.extend(batch.corners);
        stable.extend(batch.stable);
    }
    let rate = detection_rate(&rect, &corners, 20_000, 200_000, 5_000);
    let stable_rate = detection_rate(&rect, &stable, 20_000, 200_000, 5_000);
    eprintln!(
        "e-Harris: {} events, {} corners, {} stable; corner detection {:.3}, stable {:.3}",
        events.len(),
        corners.len(),
        stable.len(),
        rate,
        stable_rate
    );
    assert!(rate >= 0.9, "detection rate {rate}");
    // Corner events are a small part of the events: edges are not corners.
    assert!(corners.len() * 4 < events.len());
}

fn near_fraction(rect: &MovingRect, corners: &[Event], radius: f64) -> f64 {
    let near = corners
        .iter()
        .filter(|e| {
            rect.corners(e.t).iter().any(|&(cx, cy)| {
                let (dx, dy) = (e.x as f64 + 0.5 - cx, e.y as f64 + 0.5 - cy);
                (dx * dx + dy * dy).sqrt() <= radius
            })
        })
        .count();
    near as f64 / corners.len().max(1) as f64
}

#[test]
fn stable_corners_lie_nearer_true_corners_than_raw_ones() {
    let (rect, events) = box_scene();
    let mut stage = default_stage();
    let (mut raw, mut stable) = (Vec::new(), Vec::new());
    for chunk in events.chunks(500) {
        let batch = stage.process(chunk);
        raw.extend(batch.corners);
        stable.extend(batch.stable);
    }
    assert!(!stable.is_empty());
    let (raw_near, stable_near) = (
        near_fraction(&rect, &raw, 4.0),
        near_fraction(&rect, &stable, 4.0),
    );
    eprintln!(
        "corner events within 4 px of a true corner: raw {raw_near:.3}, stable {stable_near:.3}"
    );
    assert!(
        stable_near > raw_near && stable_near > 0.6,
        "{raw_near} {stable_near}"
    );
}

#[test]
fn robust_centroid_follows_the_target_box() {
    let (rect, events) = box_scene();
    let mut stage = default_stage();
    // As a segmenter would: the target's cluster is refreshed every 30 ms window.
    let window = 30_000;
    let mut start = 0;
    let mut last = None;
    while start < events.len() {
        let end_t = events[start].t / window * window + window;
        let end = start + events[start..].iter().take_while(|e| e.t < end_t).count();
        stage.process(&events[start..end]);
        let cluster = Cluster {
            id: 7,
            centroid: [0.0, 0.0],
            size: end - start,
            orientation_deg: None,
            events: events[start..end].to_vec(),
        };
        stage.set_clusters(&[cluster]);
        last = stage
            .centroid(events[end - 1].t)
            .map(|c| (c, events[end - 1].t));
        start = end;
    }
    let (c, now) = last.expect("a robust centroid");
    // The corners span the last 30 ms: compare with the box centre in the middle of it.
    let (x, y) = rect.origin(now - 15_000);
    let (cx, cy) = (x + rect.w / 2.0, y + rect.h / 2.0);
    eprintln!(
        "robust centroid {:?} of {} corners, box centre ({cx:.1}, {cy:.1})",
        c.centroid, c.size
    );
    assert_eq!(c.id, 7);
    // The box moves 9 px per window and the mask is one window old: allow that lag.
    assert!((c.centroid[0] - cx).abs() < 6.0 && (c.centroid[1] - cy).abs() < 6.0);
}

#[test]
fn operator_emits_layers_and_accepts_empty_batches() {
    let (_, events) = box_scene();
    let mut op = build(&mut context_with_defaults(&spec(), serde_json::json!({}))).unwrap();
    let mut out = Output::default();
    op.on_data(0, 0, Payload::Events(Vec::new()), &mut out)
        .unwrap();
    assert!(out.is_empty());
    op.on_data(0, 0, Payload::Events(events), &mut out).unwrap();
    let ports: Vec<usize> = out.take().iter().map(|r| r.0).collect();
    assert!(ports.contains(&OUT_CORNERS) && ports.contains(&OUT_STABLE));
    assert!(
        op.on_data(0, 1, Payload::Records(vec![]), &mut out)
            .is_err()
    );
}
