//! Registration of a cluster of corner points against the inexact model, the 8 corners of a
//! unit cube (the paper's "Model Registration"): ICP whose alignment step is Umeyama's
//! similarity with scale, so the unknown size of the object is solved for.
//!
//! ICP from an identity start can collapse the scale to zero (ALGORITHMS.md), so each run
//! is seeded from the cluster's principal axes: the cube's axes on the cluster's PCA axes,
//! its size from the cluster's spread, turned about each PCA axis in steps of 22.5 degrees
//! (the cube repeats every 90) and centred on the cluster or half a cube to either side of
//! it along the minor axis; the first run that fits to within half `planar_tolerance` ends
//! the search. Correspondences are one to one (greedy by distance) while the
//! cluster has at most 8 points. The best run by residual wins.
//!
//! A planar cluster (its thinnest spread under `planar_tolerance`: only the top face is
//! seen) is registered against the cube's top face alone, and the cube is put on the side
//! opposite `up`: the object lies below its visible face. Against all 8 corners a
//! rectangle such as a 15 x 10 cm top face would rather match the cube's diagonal section
//! (1 x 1.41), which puts the centre in the plane of the face.
//!
//! Objects are boxes, not cubes: a final refinement fits one size per axis with the rotation
//! re-estimated rigidly, keeping the cube's size on an axis where the cluster shows only one
//! face (the depth of such an axis cannot be observed).

use super::umeyama::{Similarity, umeyama};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegistrationConfig {
    pub max_iterations: usize,
    /// A cluster thinner than this (RMS, metres) is one face of the object.
    pub planar_tolerance: f64,
    /// World "up": a single visible face is the top of the object; zero = along the
    /// cluster's minor axis as found.
    pub up: Vector3<f64>,
    /// Fit one size per axis after the similarity fit.
    pub refine_box: bool,
}

impl Default for RegistrationConfig {
    fn default() -> Self {
        RegistrationConfig {
            max_iterations: 30,
            planar_tolerance: 0.005,
            up: Vector3::z(),
            refine_box: true,
        }
    }
}

/// The fitted object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Registration {
    /// Object-to-world rotation (columns: the object's axes).
    pub rotation: Matrix3<f64>,
    /// Object centre, world frame.
    pub centre: Vector3<f64>,
    /// Edge lengths along the object's axes.
    pub size: Vector3<f64>,
    /// The similarity scale (cube edge).
    pub scale: f64,
    /// RMS distance of the cluster's points to their model corners.
    pub residual: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegistrationError {
    TooFewPoints(usize),
    Collinear,
    NoFit,
}

impl std::fmt::Display for RegistrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RegistrationError::TooFewPoints(n) => {
                write!(f, "{n} points: registration needs at least 3")
            }
            RegistrationError::Collinear => {
                f.write_str("collinear points: the object's orientation is undefined")
            }
            RegistrationError::NoFit => f.write_str("no seed converged to a non-degenerate fit"),
        }
    }
}

/// The unit cube's corners, centred at the origin.
pub fn unit_cube() -> [Vector3<f64>; 8] {
    let mut corners = [Vector3::zeros(); 8];
    for (i, c) in corners.iter_mut().enumerate() {
        *c = Vector3::new(
            if i & 1 == 0 { -0.5 } else { 0.5 },
            if i & 2 == 0 { -0.5 } else { 0.5 },
            if i & 4 == 0 { -0.5 } else { 0.5 },
        );
    }
    corners
}

/// Registers `points` (world frame) against the unit cube.
pub fn register(
    points: &[Vector3<f64>],
    config: &RegistrationConfig,
) -> Result<Registration, RegistrationError> {
    let n = points.len();
    if n < 3 {
        return Err(RegistrationError::TooFewPoints(n));
    }
    let mean = points.iter().sum::<Vector3<f64>>() / n as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - mean;
        cov += d * d.transpose();
    }
    cov /= n as f64;
    let eigen = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let l = order.map(|i| eigen.eigenvalues[i].max(0.0));
    if !(l[0] > 0.0) || l[1] <= 1e-9 * l[0] {
        return Err(RegistrationError::Collinear);
    }
    let axes: [Vector3<f64>; 3] = order.map(|i| eigen.eigenvectors.column(i).into_owned());
    let mut frame = Matrix3::from_columns(&axes);
    if frame.determinant() < 0.0 {
        frame.set_column(2, &(-axes[2]));
    }
    let minor = frame.column(2).into_owned();
    let rms = (l.iter().sum::<f64>()).sqrt();
    // The RMS radius of a cube's 8 corners is c sqrt(3) / 2.
    let scale0 = (2.0 * rms / 3f64.sqrt()).max(1e-9);

    let cube = unit_cube();
    let planar = l[2].sqrt() < config.planar_tolerance;
    // The model's corners: the whole cube, or its top face (z = +0.5) for a planar cluster.
    let model: Vec<Vector3<f64>> = if planar {
        cube.iter().filter(|m| m.z > 0.0).copied().collect()
    } else {
        cube.to_vec()
    };
    let offsets: &[f64] = if planar { &[0.0] } else { &[-1.0, 0.0, 1.0] };
    // Seeds: the PCA frame, and turned about each of its axes by 22.5, 45 and 67.5 degrees
    // (a partial view tilts the PCA axes off the object's). Stop at the first run that fits
    // to within the noise.
    let mut rotations = vec![frame];
    for axis in 0..3 {
        let about = nalgebra::Unit::new_normalize(frame.column(axis).into_owned());
        for step in 1..4 {
            let turn = nalgebra::Rotation3::from_axis_angle(
                &about,
                step as f64 * std::f64::consts::FRAC_PI_8,
            );
            rotations.push(turn.matrix() * frame);
        }
    }
    let good_enough = 0.5 * config.planar_tolerance;
    let mut best: Option<(Similarity, f64)> = None;
    'seeds: for rotation in rotations {
        for &offset in offsets {
            // For the top face the seed puts the model's face (z = 0.5 c) on the cluster.
            let shift = if planar {
                -0.5 * scale0
            } else {
                offset * 0.5 * scale0
            };
            let seed = Similarity {
                rotation,
                translation: mean + shift * minor,
                scale: scale0,
            };
            if let Some((fit, residual)) = icp(points, &model, seed, config.max_iterations) {
                if best.as_ref().is_none_or(|b| residual < b.1) {
                    best = Some((fit, residual));
                }
                if residual < good_enough {
                    break 'seeds;
                }
            }
        }
    }
    let (mut chosen, _) = best.ok_or(RegistrationError::NoFit)?;
    if planar {
        // The body goes below the face: turn 180 degrees about the model's x axis if its
        // top points down (the face's corners map onto themselves).
        let top = chosen.rotation * Vector3::z();
        let up = if config.up.norm_squared() > 0.0 {
            config.up
        } else {
            minor
        };
        if top.dot(&up) < 0.0 {
            let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
            let face_centre = chosen.apply(&Vector3::new(0.0, 0.0, 0.5));
            chosen.rotation *= flip;
            chosen.translation =
                face_centre - chosen.scale * (chosen.rotation * Vector3::new(0.0, 0.0, 0.5));
        }
    }
    let mut result = Registration {
        rotation: chosen.rotation,
        centre: chosen.translation,
        size: Vector3::repeat(chosen.scale),
        scale: chosen.scale,
        residual: residual_of(points, &model, &chosen),
    };
    if config.refine_box {
        refine_box(points, &model, &mut result, config.max_iterations);
    }
    Ok(result)
}

/// One ICP run from `seed`; `None` when the scale collapses or Umeyama fails.
fn icp(
    points: &[Vector3<f64>],
    model: &[Vector3<f64>],
    seed: Similarity,
    max_iterations: usize,
) -> Option<(Similarity, f64)> {
    let mut fit = seed;
    let mut previous: Vec<usize> = Vec::new();
    for _ in 0..max_iterations.max(1) {
        let placed: Vec<Vector3<f64>> = model.iter().map(|m| fit.apply(m)).collect();
        let matches = correspondences(points, &placed);
        if matches == previous {
            break;
        }
        let from: Vec<Vector3<f64>> = matches.iter().map(|&k| model[k]).collect();
        fit = umeyama(&from, points, true)?;
        if !(fit.scale > 1e-6 * seed.scale) {
            return None;
        }
        previous = matches;
    }
    let residual = residual_of(points, model, &fit);
    residual.is_finite().then_some((fit, residual))
}

/// For each point, the index of its model corner: one to one (closest pairs first) while
/// there are at most as many points as corners, nearest corner otherwise.
fn correspondences(points: &[Vector3<f64>], placed: &[Vector3<f64>]) -> Vec<usize> {
    if points.len() > placed.len() {
        return points
            .iter()
            .map(|p| {
                (0..placed.len())
                    .min_by(|&a, &b| {
                        (placed[a] - p)
                            .norm_squared()
                            .total_cmp(&(placed[b] - p).norm_squared())
                    })
                    .unwrap_or(0)
            })
            .collect();
    }
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(points.len() * placed.len());
    for (i, p) in points.iter().enumerate() {
        for (k, m) in placed.iter().enumerate() {
            pairs.push(((m - p).norm_squared(), i, k));
        }
    }
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut matches = vec![usize::MAX; points.len()];
    let mut used = [false; 64];
    let mut left = points.len();
    for (_, i, k) in pairs {
        if matches[i] == usize::MAX && !used[k] {
            matches[i] = k;
            used[k] = true;
            left -= 1;
            if left == 0 {
                break;
            }
        }
    }
    matches
}

fn residual_of(points: &[Vector3<f64>], model: &[Vector3<f64>], fit: &Similarity) -> f64 {
    let placed: Vec<Vector3<f64>> = model.iter().map(|m| fit.apply(m)).collect();
    let matches = correspondences(points, &placed);
    let sum: f64 = points
        .iter()
        .zip(&matches)
        .map(|(p, &k)| (placed[k] - p).norm_squared())
        .sum();
    (sum / points.len() as f64).sqrt()
}

/// Alternates matching, a rigid fit to the box-shaped model and a per-axis size fit.
fn refine_box(
    points: &[Vector3<f64>],
    model: &[Vector3<f64>],
    result: &mut Registration,
    rounds: usize,
) {
    let mut previous: Vec<usize> = Vec::new();
    for _ in 0..rounds.clamp(1, 10) {
        let shaped: Vec<Vector3<f64>> = model
            .iter()
            .map(|m| m.component_mul(&result.size))
            .collect();
        let placed: Vec<Vector3<f64>> = shaped
            .iter()
            .map(|m| result.rotation * m + result.centre)
            .collect();
        let matches = correspondences(points, &placed);
        let from: Vec<Vector3<f64>> = matches.iter().map(|&k| shaped[k]).collect();
        let Some(rigid) = umeyama(&from, points, false) else {
            return;
        };
        // Per axis in the object frame: z = s m + u with m = +-0.5.
        let local: Vec<Vector3<f64>> = points
            .iter()
            .map(|p| rigid.rotation.transpose() * (p - rigid.translation))
            .collect();
        let mut size = result.size;
        let mut offset = Vector3::zeros();
        for axis in 0..3 {
            let (mut hi, mut nh, mut lo, mut nl) = (0.0, 0, 0.0, 0);
            for (z, &k) in local.iter().zip(&matches) {
                if model[k][axis] > 0.0 {
                    hi += z[axis];
                    nh += 1;
                } else {
                    lo += z[axis];
                    nl += 1;
                }
            }
            if nh > 0 && nl > 0 {
                let (hi, lo) = (hi / nh as f64, lo / nl as f64);
                if hi - lo > 1e-6 * result.scale {
                    size[axis] = hi - lo;
                    offset[axis] = (hi + lo) / 2.0;
                    continue;
                }
            }
            // One face seen: keep the size, place the box by that face.
            let (sum, count, sign) = if nh > 0 {
                (hi, nh, 0.5)
            } else {
                (lo, nl, -0.5)
            };
            offset[axis] = sum / count.max(1) as f64 - sign * size[axis];
        }
        let candidate = Registration {
            rotation: rigid.rotation,
            centre: rigid.translation + rigid.rotation * offset,
            size,
            scale: result.scale,
            residual: 0.0,
        };
        let residual = box_residual(points, model, &candidate);
        if !(residual <= result.residual + 1e-12) {
            return;
        }
        *result = Registration {
            residual,
            ..candidate
        };
        if matches == previous {
            return;
        }
        previous = matches;
    }
}

fn box_residual(points: &[Vector3<f64>], model: &[Vector3<f64>], r: &Registration) -> f64 {
    let placed: Vec<Vector3<f64>> = model
        .iter()
        .map(|m| r.rotation * m.component_mul(&r.size) + r.centre)
        .collect();
    let matches = correspondences(points, &placed);
    let sum: f64 = points
        .iter()
        .zip(&matches)
        .map(|(p, &k)| (placed[k] - p).norm_squared())
        .sum();
    (sum / points.len() as f64).sqrt()
}
