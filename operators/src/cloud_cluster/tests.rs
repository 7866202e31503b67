use super::*;
use crate::synthetic::Rng;
use crate::test_support::context_with_defaults;

/// Corner clouds of `n` boxes 0.3 m apart, each corner a small blob of `per_corner` points.
pub(crate) fn corner_cloud(n: usize, per_corner: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = Rng::new(seed);
    let mut points = Vec::new();
    for b in 0..n {
        let origin = [0.3 * (b % 10) as f64, 0.3 * (b / 10) as f64, 0.0];
        for corner in 0..8 {
            let c = [
                (corner & 1) as f64 * 0.1,
                ((corner >> 1) & 1) as f64 * 0.08,
                ((corner >> 2) & 1) as f64 * 0.06,
            ];
            for _ in 0..per_corner {
                points.push([0, 1, 2].map(|k| origin[k] + c[k] + 0.004 * rng.normal()));
            }
        }
    }
    points
}

fn config(tolerance: f64) -> ClusterConfig {
    ClusterConfig {
        tolerance,
        min_size: 3,
        max_size: 100_000,
        accumulate: false,
    }
}

#[test]
fn dataflow_equals_union_find_on_boxes() {
    let cloud = corner_cloud(5, 10, 1);
    let mut inc = IncrementalClusterer::new(config(0.12));
    let a = inc.update(&cloud);
    let b = clusters_from_scratch(&cloud, &config(0.12));
    assert_eq!(a.len(), 5);
    assert_eq!(a, b);
    // A tolerance below the corner spacing splits every box into its 8 corners.
    let fine = clusters_from_scratch(&cloud, &config(0.03));
    assert_eq!(fine.len(), 40);
}

#[test]
fn clusters_follow_a_changing_cloud() {
    let mut inc = IncrementalClusterer::new(config(0.12));
    let full = corner_cloud(3, 6, 2);
    assert_eq!(inc.update(&full).len(), 3);
    // Replace: drop the last box, move nothing else.
    let two = &full[..full.len() * 2 / 3];
    let c = inc.update(two);
    assert_eq!(c, clusters_from_scratch(two, &config(0.12)));
    assert_eq!(c.len(), 2);
    // Accumulate: points arriving in pieces give the clusters of the whole.
    let mut acc = IncrementalClusterer::new(ClusterConfig {
        accumulate: true,
        ..config(0.12)
    });
    let mut last = Vec::new();
    for piece in full.chunks(17) {
        last = acc.update(piece);
    }
    assert_eq!(last, clusters_from_scratch(&full, &config(0.12)));
}

#[test]
fn bad_clouds_have_defined_results() {
    let mut inc = IncrementalClusterer::new(config(0.05));
    assert!(inc.update(&[]).is_empty());
    let pile = vec![[1.0, 1.0, 1.0]; 10];
    assert!(
        inc.update(&pile).is_empty(),
        "ten copies are one point, under min_size"
    );
    assert!(
        inc.update(&[[f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0]])
            .is_empty()
    );
}

#[test]
fn operator_emits_clusters_when_the_time_is_complete() {
    for method in ["dataflow", "union_find"] {
        let mut op = build(&mut context_with_defaults(
            &spec(),
            serde_json::json!({"tolerance": 0.12, "method": method}),
        ))
        .unwrap();
        let cloud = corner_cloud(2, 5, 3);
        let (a, b) = cloud.split_at(cloud.len() / 2);
        let mut out = Output::default();
        op.on_data(
            0,
            10,
            Payload::PointCloud(PointCloud { points: a.to_vec() }),
            &mut out,
        )
        .unwrap();
        op.on_data(
            0,
            10,
            Payload::PointCloud(PointCloud { points: b.to_vec() }),
            &mut out,
        )
        .unwrap();
        assert_eq!(op.hold(), Some(10));
        op.on_frontier(Some(10), &mut out).unwrap();
        assert!(out.is_empty());
        op.on_frontier(Some(11), &mut out).unwrap();
        let records = out.take();
        assert_eq!(records.len(), 2, "{method}");
        assert!(records.iter().all(|r| r.1 == 10));
        assert_eq!(op.hold(), None);
    }
}
