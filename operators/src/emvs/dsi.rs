//! The Disparity Space Image of EMVS (Rebecq et al., BMVC 2016 / IJCV 2018; values of
//! uzh-rpg/rpg_emvs as in ALGORITHMS.md): a reference view of `width x height` pixels and
//! `planes` depth planes uniform in inverse depth between `min_depth` and `max_depth`
//! (plane 0 = max depth). Events are back-projected in packets sharing one pose: each event
//! is warped once to plane Z0 (the homography H_Z0 ~ R + t e3^T / Z0), then to every other
//! plane Zi by the per-plane affine map x_i = (x0 a + bx) / d, y_i = (y0 a + by) / d with
//! a = z0 (zi - Cz), bx = (z0 - zi)(Cx fx + Cz cx), by = (z0 - zi)(Cy fy + Cz cy),
//! d = zi (z0 - Cz), C = the event camera's centre in the reference frame, and votes
//! bilinearly into the four voxels around (x_i, y_i).
//!
//! A DSI may hold only a range of the planes (the work of one timely worker); the partial
//! maxima of several ranges merge into the same result as one DSI with all planes.

use flowgrasp_engine::CameraGeometry;
use flowgrasp_engine::payload::Pose;
use nalgebra::Vector3;

/// Depth of plane `i` of `n`, uniform in inverse depth, plane 0 = `max_depth`.
pub fn plane_depth(i: usize, n: usize, min_depth: f64, max_depth: f64) -> f64 {
    let (near, far) = (1.0 / min_depth, 1.0 / max_depth);
    let s = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        0.0
    };
    1.0 / (far + s * (near - far))
}

/// Normalised, undistorted bearings (x/z, y/z) of every pixel of a camera, row-major.
pub fn bearing_table(camera: &CameraGeometry) -> Vec<[f64; 2]> {
    let (w, h) = (
        camera.resolution.width as usize,
        camera.resolution.height as usize,
    );
    let k = camera.intrinsics;
    let mut table = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            let (xd, yd) = ((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy);
            table.push(if camera.distortion.is_zero() {
                [xd, yd]
            } else {
                undistort(camera, xd, yd)
            });
        }
    }
    table
}

/// Inverts the distortion by fixed-point iteration (as OpenCV's undistortPoints does).
fn undistort(camera: &CameraGeometry, xd: f64, yd: f64) -> [f64; 2] {
    let (mut x, mut y) = (xd, yd);
    for _ in 0..20 {
        let (dx, dy) = camera.distortion.distort(x, y);
        let (ex, ey) = (dx - xd, dy - yd);
        x -= ex;
        y -= ey;
        if ex.abs() + ey.abs() < 1e-12 {
            break;
        }
    }
    if x.is_finite() && y.is_finite() {
        [x, y]
    } else {
        [xd, yd]
    }
}

/// The votes of a range of depth planes of one reference view.
pub struct Dsi {
    pub width: usize,
    pub height: usize,
    pub planes: usize,
    /// The planes held here: `first..first + count`.
    pub first: usize,
    pub count: usize,
    pub depths: Vec<f64>,
    /// `votes[(y * width + x) * count + plane - first]`: the planes of a pixel side by side,
    /// since a ray's votes on successive planes fall on the same or neighbouring pixels (so
    /// they stay in a few cache lines instead of one per plane).
    pub votes: Vec<f32>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    reference_inverse: Pose,
}

impl Dsi {
    /// A DSI on `camera`'s image with reference pose `reference` (camera to world), holding
    /// planes `first..first + count` of `planes`.
    pub fn new(
        camera: &CameraGeometry,
        reference: &Pose,
        planes: usize,
        first: usize,
        count: usize,
        min_depth: f64,
        max_depth: f64,
    ) -> Self {
        let (width, height) = (
            camera.resolution.width as usize,
            camera.resolution.height as usize,
        );
        let planes = planes.max(1);
        let first = first.min(planes);
        let count = count.min(planes - first);
        let depths = (0..planes)
            .map(|i| plane_depth(i, planes, min_depth, max_depth))
            .collect();
        let k = camera.intrinsics;
        Dsi {
            width,
            height,
            planes,
            first,
            count,
            depths,
            votes: vec![0.0; count * width * height],
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            reference_inverse: reference.inverse(),
        }
    }

    /// Votes the rays of `bearings` (normalised, undistorted) seen from camera pose `pose`
    /// (camera to world). The event camera and the reference camera share the intrinsics.
    pub fn vote_packet(&mut self, pose: &Pose, bearings: impl Iterator<Item = [f64; 2]>) {
        if self.count == 0 {
            return;
        }
        // Event camera in the reference frame: X_ref = R X_cam + C.
        let relative = self.reference_inverse * pose;
        let r = relative.rotation.to_rotation_matrix();
        let c: Vector3<f64> = relative.translation.vector;
        let z0 = self.depths[0];
        // Per-plane affine coefficients (x_i = x0 * a_i + bx_i, y_i = y0 * a_i + by_i).
        let coefficients: Vec<(f32, f32, f32)> = (self.first..self.first + self.count)
            .map(|i| {
                let zi = self.depths[i];
                let d = zi * (z0 - c.z);
                if d.abs() < 1e-12 {
                    return (f32::NAN, 0.0, 0.0);
                }
                let a = z0 * (zi - c.z) / d;
                let bx = (z0 - zi) * (c.x * self.fx + c.z * self.cx) / d;
                let by = (z0 - zi) * (c.y * self.fy + c.z * self.cy) / d;
                (a as f32, bx as f32, by as f32)
            })
            .collect();
        let (w, h) = (self.width, self.height);
        let n = self.count;
        let (wm, hm) = ((w - 1) as f32, (h - 1) as f32);
        for b in bearings {
            let ray = r * Vector3::new(b[0], b[1], 1.0);
            if ray.z.abs() < 1e-12 {
                continue;
            }
            let lambda = (z0 - c.z) / ray.z;
            if lambda <= 0.0 {
                continue;
            }
            let p = c + ray * lambda;
            let x0 = (self.fx * p.x / z0 + self.cx) as f32;
            let y0 = (self.fy * p.y / z0 + self.cy) as f32;
            for (k, &(a, bx, by)) in coefficients.iter().enumerate() {
                let xi = x0 * a + bx;
                let yi = y0 * a + by;
                // Also false for NaN.
                if !(xi >= 0.0 && yi >= 0.0 && xi < wm && yi < hm) {
                    continue;
                }
                // Truncation is the floor here (both are non-negative), without the libm call
                // that `floor` is on baseline x86-64.
                let (xf, yf) = (xi as usize, yi as usize);
                let (dx, dy) = (xi - xf as f32, yi - yf as f32);
                let base = (yf * w + xf) * n + k;
                let below = base + w * n;
                self.votes[base] += (1.0 - dx) * (1.0 - dy);
                self.votes[base + n] += dx * (1.0 - dy);
                self.votes[below] += (1.0 - dx) * dy;
                self.votes[below + n] += dx * dy;
            }
        }
    }

    /// Per pixel, the largest vote over the planes held and its plane index (global).
    pub fn maxima(&self) -> (Vec<f32>, Vec<u16>) {
        let pixels = self.width * self.height;
        let mut best = vec![0f32; pixels];
        let mut index = vec![0u16; pixels];
        if self.count == 0 {
            return (best, index);
        }
        for (i, planes) in self.votes.chunks_exact(self.count).enumerate() {
            for (k, &v) in planes.iter().enumerate() {
                if v > best[i] {
                    best[i] = v;
                    index[i] = (self.first + k) as u16;
                }
            }
        }
        (best, index)
    }
}

/// Merges partial maxima: the larger vote wins, the lower plane index among equal votes (as
/// a single scan over all planes in order would).
pub fn merge_maxima(into: &mut (Vec<f32>, Vec<u16>), other: &(Vec<f32>, Vec<u16>)) {
    for i in 0..into.0.len().min(other.0.len()) {
        let (a, b) = (into.0[i], other.0[i]);
        if b > a || (b == a && b > 0.0 && other.1[i] < into.1[i]) {
            into.0[i] = b;
            into.1[i] = other.1[i];
        }
    }
}
