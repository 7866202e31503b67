//! `orientation.pca`: the principal axis of each cluster's events (the paper's "Grasping
//! Plan": eigen-decomposition of the 2-D covariance, theta = atan(u1y / u1x) in [-90, 90]),
//! and the robust orientation: every angle seen for a cluster id goes into a histogram of
//! 3-degree bins over [-90, 90] (61 bins); the fullest bin is the orientation to grasp at.

use flowgrasp_engine::Event;
use flowgrasp_engine::payload::{Cluster, Record};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use nalgebra::{Matrix2, SymmetricEigen};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The principal axis of a 2-D point set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrincipalAxis {
    /// Angle of the major axis, degrees, in [-90, 90].
    pub angle_deg: f64,
    /// Eigenvalues of the covariance, major first.
    pub lambda1: f64,
    pub lambda2: f64,
    pub centroid: [f64; 2],
}

/// Why a point set has no principal axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcaError {
    /// Fewer than two distinct points.
    TooFewPoints,
    /// Equal spread in every direction (a disc, a square's corners): no major axis.
    Isotropic,
}

impl std::fmt::Display for PcaError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PcaError::TooFewPoints => f.write_str("fewer than two distinct points"),
            PcaError::Isotropic => f.write_str("isotropic spread: no principal axis"),
        }
    }
}

/// Relative eigenvalue gap below which the axis is undefined.
const ISOTROPY: f64 = 1e-6;

/// PCA of points: covariance, symmetric eigen-decomposition (nalgebra), major eigenvector.
pub fn principal_axis(points: &[[f64; 2]]) -> Result<PrincipalAxis, PcaError> {
    if points.len() < 2 {
        return Err(PcaError::TooFewPoints);
    }
    let n = points.len() as f64;
    let (mut mx, mut my) = (0.0, 0.0);
    for p in points {
        mx += p[0];
        my += p[1];
    }
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let cov = Matrix2::new(sxx / n, sxy / n, sxy / n, syy / n);
    let eigen = SymmetricEigen::new(cov);
    let (major, minor) = if eigen.eigenvalues[0] >= eigen.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let (l1, l2) = (eigen.eigenvalues[major], eigen.eigenvalues[minor].max(0.0));
    if !(l1 > 0.0) {
        return Err(PcaError::TooFewPoints);
    }
    if l1 - l2 <= ISOTROPY * l1 {
        return Err(PcaError::Isotropic);
    }
    let u = eigen.eigenvectors.column(major);
    Ok(PrincipalAxis {
        angle_deg: fold_angle(u[1].atan2(u[0]).to_degrees()),
        lambda1: l1,
        lambda2: l2,
        centroid: [mx, my],
    })
}

/// An axis angle folded into [-90, 90] (an axis and its opposite are the same).
pub fn fold_angle(deg: f64) -> f64 {
    let mut a = deg % 180.0;
    if a > 90.0 {
        a -= 180.0;
    } else if a < -90.0 {
        a += 180.0;
    }
    a
}

/// Number of bins and their width, degrees.
pub const BINS: usize = 61;
pub const BIN_DEG: f64 = 3.0;

/// The histogram of orientations of one object.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientationHistogram {
    counts: [u32; BINS],
    samples: u32,
}

impl Default for OrientationHistogram {
    fn default() -> Self {
        OrientationHistogram {
            counts: [0; BINS],
            samples: 0,
        }
    }
}

impl OrientationHistogram {
    /// Bin i is centred on -90 + 3 i degrees.
    pub fn bin_of(angle_deg: f64) -> usize {
        (((fold_angle(angle_deg) + 90.0) / BIN_DEG).round() as usize).min(BINS - 1)
    }

    pub fn add(&mut self, angle_deg: f64) {
        if angle_deg.is_finite() {
            let b = Self::bin_of(angle_deg);
            self.counts[b] = self.counts[b].saturating_add(1);
            self.samples = self.samples.saturating_add(1);
        }
    }

    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// The centre of the fullest bin (the lowest angle among equals), `None` when empty.
    pub fn robust(&self) -> Option<f64> {
        if self.samples == 0 {
            return None;
        }
        let mut best = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            if c > self.counts[best] {
                best = i;
            }
        }
        Some(-90.0 + BIN_DEG * best as f64)
    }
}

/// The operator's core: per cluster id, the latest axis and the histogram.
#[derive(Default)]
pub struct OrientationTracker {
    histograms: BTreeMap<u32, OrientationHistogram>,
}

/// The result for one cluster.
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterOrientation {
    pub id: u32,
    pub axis: Result<PrincipalAxis, PcaError>,
    pub robust_deg: Option<f64>,
    pub samples: u32,
}

impl OrientationTracker {
    pub fn update(&mut self, cluster: &Cluster) -> ClusterOrientation {
        let points: Vec<[f64; 2]> = cluster
            .events
            .iter()
            .map(|e: &Event| [e.x as f64, e.y as f64])
            .collect();
        let axis = principal_axis(&points);
        let hist = self.histograms.entry(cluster.id).or_default();
        if let Ok(a) = &axis {
            hist.add(a.angle_deg);
        }
        ClusterOrientation {
            id: cluster.id,
            axis,
            robust_deg: hist.robust(),
            samples: hist.samples(),
        }
    }

    /// Forgets the histogram of one object (after it was grasped).
    pub fn reset(&mut self, id: u32) {
        self.histograms.remove(&id);
    }
}

#[derive(Deserialize)]
struct Params {
    robust: bool,
}

struct PcaOperator {
    tracker: OrientationTracker,
    robust: bool,
}

impl Operator for PcaOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::Clusters(mut clusters) = data else {
            return Err(OpError::unexpected_input(
                "orientation.pca",
                input,
                data.kind(),
            ));
        };
        let mut records = Vec::with_capacity(clusters.len());
        for c in clusters.iter_mut() {
            let r = self.tracker.update(c);
            let (angle, error) = match &r.axis {
                Ok(a) => (Some(a.angle_deg), None),
                Err(e) => (None, Some(e.to_string())),
            };
            c.orientation_deg = if self.robust { r.robust_deg } else { angle };
            records.push(Record::new(serde_json::json!({
                "id": r.id, "angle_deg": angle, "robust_deg": r.robust_deg, "samples": r.samples,
                "lambda1": r.axis.as_ref().ok().map(|a| a.lambda1), "lambda2": r.axis.as_ref().ok().map(|a| a.lambda2),
                "error": error,
            })));
        }
        out.emit(0, time, Payload::Clusters(clusters));
        out.emit(1, time, Payload::Records(records));
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    Ok(Box::new(PcaOperator {
        tracker: OrientationTracker::default(),
        robust: p.robust,
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "orientation.pca",
        "Principal-axis orientation of each cluster (PCA) and the robust orientation from a 61-bin, 3-degree histogram per cluster id",
        build,
    )
    .input(PortSpec::new("clusters", PortKind::Clusters, "clusters with their events"))
    .output(PortSpec::new("clusters", PortKind::Clusters, "the clusters with orientation_deg set (none when undefined)"))
    .output(PortSpec::new("orientations", PortKind::Records, "per cluster: id, angle_deg, robust_deg, samples, eigenvalues or error"))
    .param(ParamSpec::bool("robust", true, "orientation_deg is the histogram's fullest bin (false: this window's angle)"))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Rng;
    use crate::test_support::context_with_defaults;

    fn line(angle_deg: f64, n: usize, noise: f64, rng: &mut Rng) -> Vec<[f64; 2]> {
        let (c, s) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
        (0..n)
            .map(|i| {
                let along = i as f64 - n as f64 / 2.0;
                let across = noise * rng.normal();
                [
                    100.0 + along * c - across * s,
                    80.0 + along * s + across * c,
                ]
            })
            .collect()
    }

    #[test]
    fn angles_of_elongated_sets() {
        let mut rng = Rng::new(1);
        for angle in [-89.0, -45.0, -10.0, 0.0, 30.0, 60.0, 89.0] {
            let a = principal_axis(&line(angle, 200, 3.0, &mut rng)).unwrap();
            let err = fold_angle(a.angle_deg - angle).abs();
            assert!(err < 1.5, "angle {angle}: got {}", a.angle_deg);
            assert!(a.angle_deg >= -90.0 && a.angle_deg <= 90.0);
        }
    }

    #[test]
    fn degenerate_sets_are_errors_not_nan() {
        assert_eq!(principal_axis(&[]), Err(PcaError::TooFewPoints));
        assert_eq!(principal_axis(&[[1.0, 1.0]]), Err(PcaError::TooFewPoints));
        assert_eq!(
            principal_axis(&[[1.0, 1.0]; 50]),
            Err(PcaError::TooFewPoints)
        );
        assert_eq!(
            principal_axis(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
            Err(PcaError::Isotropic)
        );
        // Collinear points have a perfectly defined axis.
        let a = principal_axis(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).unwrap();
        assert!((a.angle_deg - 45.0).abs() < 1e-9 && a.lambda2.abs() < 1e-12);
    }

    #[test]
    fn histogram_has_61_bins_and_picks_the_fullest() {
        assert_eq!(OrientationHistogram::bin_of(-90.0), 0);
        assert_eq!(OrientationHistogram::bin_of(90.0), 60);
        assert_eq!(OrientationHistogram::bin_of(1.4), 30);
        assert_eq!(OrientationHistogram::bin_of(1.6), 31);
        let mut h = OrientationHistogram::default();
        assert_eq!(h.robust(), None);
        for a in [31.0, 29.5, 30.4, 80.0, -12.0, f64::NAN] {
            h.add(a);
        }
        assert_eq!(h.robust(), Some(30.0));
        assert_eq!(h.samples(), 5);
    }

    #[test]
    fn operator_sets_robust_orientation_per_id() {
        let mut op = build(&mut context_with_defaults(&spec(), serde_json::json!({}))).unwrap();
        let mut rng = Rng::new(2);
        let cluster = |id: u32, pts: Vec<[f64; 2]>| Cluster {
            id,
            centroid: [0.0, 0.0],
            size: pts.len(),
            orientation_deg: None,
            events: pts
                .iter()
                .map(|p| Event::new(0, p[0].round() as u16, p[1].round() as u16, true))
                .collect(),
        };
        let mut out = Output::default();
        for k in 0..5 {
            let angle = if k == 2 { -40.0 } else { 20.0 };
            let c = vec![
                cluster(1, line(angle, 120, 2.0, &mut rng)),
                cluster(2, vec![]),
            ];
            op.on_data(0, k, Payload::Clusters(c), &mut out).unwrap();
        }
        let records = out.take();
        let Payload::Clusters(last) = &records[records.len() - 2].2 else {
            panic!()
        };
        let robust = last[0].orientation_deg.unwrap();
        assert!((robust - 21.0).abs() <= 1.5, "{robust}");
        assert_eq!(last[1].orientation_deg, None);
    }
}
