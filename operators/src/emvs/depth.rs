//! From DSI maxima to a semi-dense depth map and a point cloud (rpg_emvs values, see
//! ALGORITHMS.md): confidence = max vote, normalised to 0..255 (8-bit); keep pixels whose
//! confidence exceeds the Gaussian-weighted 5 x 5 local mean by 5 (OpenCV adaptiveThreshold,
//! C = -5, whose 5-tap kernel is 1 4 6 4 1 / 16, border replicated); masked median filter of
//! size 5 on the depth index; drop a border of 2 pixels; back-project, then radius outlier
//! removal (0.05 m, 3 neighbours).

use crate::cloud_outlier::radius_filter;
use flowgrasp_engine::payload::{DepthMap, PointCloud, Pose};
use nalgebra::Point3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthConfig {
    pub threshold_offset: f64,
    pub median_size: usize,
    pub border: usize,
    pub outlier_radius: f64,
    pub outlier_neighbors: usize,
}

impl Default for DepthConfig {
    fn default() -> Self {
        DepthConfig {
            threshold_offset: 5.0,
            median_size: 5,
            border: 2,
            outlier_radius: 0.05,
            outlier_neighbors: 3,
        }
    }
}

/// The kept pixels and their plane index after threshold, median filter and border.
pub fn semi_dense(
    width: usize,
    height: usize,
    confidence: &[f32],
    plane: &[u16],
    config: &DepthConfig,
) -> Vec<Option<u16>> {
    let n = width * height;
    let mut result = vec![None; n];
    if n == 0 || confidence.len() < n || plane.len() < n {
        return result;
    }
    let (lo, hi) = confidence[..n]
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(hi > lo) {
        return result;
    }
    let scale = 255.0 / (hi - lo) as f64;
    let eight_bit: Vec<f64> = confidence[..n]
        .iter()
        .map(|&c| ((c - lo) as f64 * scale).round())
        .collect();
    let mean = gaussian_5x5(&eight_bit, width, height);
    let keep: Vec<bool> = (0..n)
        .map(|i| eight_bit[i] > mean[i] + config.threshold_offset)
        .collect();
    let r = (config.median_size / 2) as isize;
    let border = config.border;
    let mut window = Vec::with_capacity((2 * r as usize + 1).pow(2));
    for y in border..height.saturating_sub(border) {
        for x in border..width.saturating_sub(border) {
            let i = y * width + x;
            if !keep[i] {
                continue;
            }
            window.clear();
            for dy in -r..=r {
                for dx in -r..=r {
                    let (qx, qy) = (x as isize + dx, y as isize + dy);
                    if qx >= 0 && qy >= 0 && (qx as usize) < width && (qy as usize) < height {
                        let q = qy as usize * width + qx as usize;
                        if keep[q] {
                            window.push(plane[q]);
                        }
                    }
                }
            }
            window.sort_unstable();
            result[i] = Some(window[window.len() / 2]);
        }
    }
    result
}

/// The separable 1 4 6 4 1 / 16 blur with replicated borders.
fn gaussian_5x5(src: &[f64], w: usize, h: usize) -> Vec<f64> {
    const K: [f64; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
    let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    let mut rows = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            rows[y * w + x] = (0..5)
                .map(|k| K[k] * src[y * w + clamp(x as isize + k as isize - 2, w)])
                .sum();
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = (0..5)
                .map(|k| K[k] * rows[clamp(y as isize + k as isize - 2, h) * w + x])
                .sum();
        }
    }
    out
}

/// The depth map of the kept pixels (metres, 0 = none) and its world point cloud.
pub fn depth_and_cloud(
    width: usize,
    height: usize,
    kept: &[Option<u16>],
    depths: &[f64],
    bearings: &[[f64; 2]],
    reference: &Pose,
    config: &DepthConfig,
) -> (DepthMap, PointCloud) {
    let mut depth = vec![0f32; width * height];
    let mut points = Vec::new();
    for (i, k) in kept.iter().enumerate() {
        if let (Some(plane), Some(b)) = (k, bearings.get(i)) {
            let z = depths.get(*plane as usize).copied().unwrap_or(0.0);
            if z > 0.0 && z.is_finite() {
                depth[i] = z as f32;
                let p = reference * Point3::new(b[0] * z, b[1] * z, z);
                points.push([p.x, p.y, p.z]);
            }
        }
    }
    let points = if config.outlier_neighbors > 0 {
        radius_filter(&points, config.outlier_radius, config.outlier_neighbors)
    } else {
        points
    };
    (
        DepthMap {
            width: width as u16,
            height: height as u16,
            depth,
            reference: *reference,
        },
        PointCloud { points },
    )
}
