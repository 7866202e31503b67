//! `cloud.outlier`: outlier removal on point clouds with a k-d tree (kiddo), after PCL:
//! radius removal drops a point whose radius search (itself included) finds `min_neighbors`
//! points or fewer, i.e. it keeps points with at least `min_neighbors` others within
//! `radius` (EMVS reference: 0.05 m, 3); statistical removal drops a point whose mean
//! distance to its `k` nearest neighbours exceeds the mean of those distances over the cloud
//! by more than `std_mul` standard deviations. Non-finite points are always dropped.

use crate::spatial::KdIndex;
use flowgrasp_engine::payload::PointCloud;
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use serde::Deserialize;

fn finite(points: &[[f64; 3]]) -> Vec<[f64; 3]> {
    points
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .copied()
        .collect()
}

/// Points with at least `min_neighbors` other points within `radius`.
pub fn radius_filter(points: &[[f64; 3]], radius: f64, min_neighbors: usize) -> Vec<[f64; 3]> {
    let points = finite(points);
    let index = KdIndex::new(&points);
    points
        .iter()
        .filter(|p| {
            let mut found = 0usize;
            index.within(p, radius, |_| found += 1);
            found > min_neighbors
        })
        .copied()
        .collect()
}

/// Points whose mean distance to their `k` nearest neighbours is at most mean + std_mul *
/// sigma over the cloud. Clouds of fewer than 2 points pass unchanged.
pub fn statistical_filter(points: &[[f64; 3]], k: usize, std_mul: f64) -> Vec<[f64; 3]> {
    let points = finite(points);
    if points.len() < 2 || k == 0 {
        return points;
    }
    let k = k.min(points.len() - 1);
    let index = KdIndex::new(&points);
    let mean_distance: Vec<f64> = points
        .iter()
        .map(|p| {
            // The query finds the point itself first: ask for k + 1 and skip it.
            let near = index.nearest(p, k + 1);
            let sum: f64 = near.iter().skip(1).map(|n| n.1).sum();
            sum / k as f64
        })
        .collect();
    let n = mean_distance.len() as f64;
    let mean = mean_distance.iter().sum::<f64>() / n;
    let var = mean_distance
        .iter()
        .map(|d| (d - mean).powi(2))
        .sum::<f64>()
        / (n - 1.0);
    let limit = mean + std_mul * var.sqrt();
    points
        .iter()
        .zip(&mean_distance)
        .filter(|(_, d)| **d <= limit)
        .map(|(p, _)| *p)
        .collect()
}

#[derive(Deserialize)]
struct Params {
    method: String,
    radius: f64,
    min_neighbors: usize,
    k: usize,
    std_mul: f64,
}

struct OutlierOperator {
    params: Params,
}

impl Operator for OutlierOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::PointCloud(cloud) = data else {
            return Err(OpError::unexpected_input(
                "cloud.outlier",
                input,
                data.kind(),
            ));
        };
        let p = &self.params;
        let points = match p.method.as_str() {
            "statistical" => statistical_filter(&cloud.points, p.k, p.std_mul),
            _ => radius_filter(&cloud.points, p.radius, p.min_neighbors),
        };
        out.emit(0, time, Payload::PointCloud(PointCloud { points }));
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let params: Params = ctx.params()?;
    Ok(Box::new(OutlierOperator { params }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "cloud.outlier",
        "Radius or statistical outlier removal on point clouds (k-d tree, PCL semantics)",
        build,
    )
    .input(PortSpec::new(
        "cloud",
        PortKind::PointCloud,
        "a point cloud",
    ))
    .output(PortSpec::new(
        "cloud",
        PortKind::PointCloud,
        "the points kept",
    ))
    .param(ParamSpec::choice(
        "method",
        &["radius", "statistical"],
        "radius",
        "radius: neighbours within radius; statistical: mean k-NN distance",
    ))
    .param(
        ParamSpec::float(
            "radius",
            0.05,
            "radius method: search radius, metres (EMVS reference 0.05)",
        )
        .range(0.0, 1e6),
    )
    .param(
        ParamSpec::int(
            "min_neighbors",
            3,
            "radius method: other points needed within the radius",
        )
        .range(0.0, 1e6),
    )
    .param(
        ParamSpec::int(
            "k",
            8,
            "statistical method: neighbours in the mean distance",
        )
        .range(1.0, 1e4),
    )
    .param(
        ParamSpec::float(
            "std_mul",
            1.0,
            "statistical method: standard deviations above the mean allowed",
        )
        .range(0.0, 1e3),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Rng;
    use crate::test_support::context_with_defaults;

    fn blob(centre: [f64; 3], n: usize, spread: f64, rng: &mut Rng) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| [0, 1, 2].map(|k| centre[k] + spread * rng.normal()))
            .collect()
    }

    #[test]
    fn radius_filter_drops_isolated_points() {
        let mut rng = Rng::new(1);
        let mut pts = blob([0.0, 0.0, 1.0], 50, 0.01, &mut rng);
        pts.push([1.0, 1.0, 1.0]);
        pts.push([1.01, 1.0, 1.0]); // a pair: 1 neighbour each, under 3
        pts.push([f64::NAN, 0.0, 0.0]);
        let kept = radius_filter(&pts, 0.05, 3);
        assert_eq!(kept.len(), 50);
        assert!(radius_filter(&[], 0.05, 3).is_empty());
        // Exactly min_neighbors others: kept (PCL drops at <= min_pts counting itself).
        let four = [
            [0.0, 0.0, 0.0],
            [0.01, 0.0, 0.0],
            [0.0, 0.01, 0.0],
            [0.0, 0.0, 0.01],
        ];
        assert_eq!(radius_filter(&four, 0.05, 3).len(), 4);
        assert_eq!(radius_filter(&four, 0.05, 4).len(), 0);
    }

    #[test]
    fn statistical_filter_drops_far_points() {
        let mut rng = Rng::new(2);
        let mut pts = blob([0.0, 0.0, 1.0], 200, 0.01, &mut rng);
        pts.push([0.5, 0.5, 0.5]);
        let kept = statistical_filter(&pts, 8, 1.0);
        assert!(!kept.contains(&[0.5, 0.5, 0.5]));
        assert!(kept.len() > 150);
        assert_eq!(statistical_filter(&[[1.0, 2.0, 3.0]], 8, 1.0).len(), 1);
        assert_eq!(statistical_filter(&[[1.0, 2.0, 3.0]; 10], 4, 1.0).len(), 10);
    }

    #[test]
    fn operator_filters_clouds() {
        let mut op = build(&mut context_with_defaults(&spec(), serde_json::json!({}))).unwrap();
        let mut out = Output::default();
        let cloud = PointCloud {
            points: vec![[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]],
        };
        op.on_data(0, 3, Payload::PointCloud(cloud), &mut out)
            .unwrap();
        assert_eq!(
            out.take()[0].2,
            Payload::PointCloud(PointCloud { points: vec![] })
        );
    }
}
