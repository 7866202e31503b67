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

use super::plane::{Affine, GROUP, Kernels, RAY_LANES, Slabs};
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

/// The rays of one window and the range of depth planes they vote into, on one reference
/// view.
///
/// Voting is deferred to `maxima`, which votes a few planes at a time: all rays into the
/// planes' slabs of `width x height` votes, then their per-pixel maxima, then the next
/// planes in the same slabs. The slabs (2 x 360 kB for 346 x 260) stay in L2 while the rays
/// stream by, where the whole DSI (18 MB for half of 100 planes) would not; and each voxel
/// still sums its votes in event order, so the result is the same as voting event by event.
pub struct Dsi {
    pub width: usize,
    pub height: usize,
    pub planes: usize,
    /// The planes held here: `first..first + count`.
    pub first: usize,
    pub count: usize,
    pub depths: Vec<f64>,
    /// Every ray's pixel position on plane 0 (the farthest), in packet order.
    x0: Vec<f32>,
    y0: Vec<f32>,
    /// Per packet: the end of its rays in `x0`/`y0`, and from `coefficients`, its
    /// per-plane affine map (`packet * count + plane - first`).
    packet_ends: Vec<usize>,
    coefficients: Vec<Affine>,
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
            x0: Vec::new(),
            y0: Vec::new(),
            packet_ends: Vec::new(),
            coefficients: Vec::new(),
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            reference_inverse: reference.inverse(),
        }
    }

    /// Adds the rays of `bearings` (normalised, undistorted) seen from camera pose `pose`
    /// (camera to world) as one packet. The event camera and the reference camera share the
    /// intrinsics.
    pub fn add_packet(&mut self, pose: &Pose, bearings: impl Iterator<Item = [f64; 2]>) {
        if self.count == 0 {
            return;
        }
        // Event camera in the reference frame: X_ref = R X_cam + C.
        let relative = self.reference_inverse * pose;
        let r = relative.rotation.to_rotation_matrix();
        let c: Vector3<f64> = relative.translation.vector;
        let z0 = self.depths[0];
        // Per-plane affine coefficients (x_i = x0 * a_i + bx_i, y_i = y0 * a_i + by_i).
        self.coefficients
            .extend((self.first..self.first + self.count).map(|i| {
                let zi = self.depths[i];
                let d = zi * (z0 - c.z);
                if d.abs() < 1e-12 {
                    return Affine {
                        a: f32::NAN,
                        bx: 0.0,
                        by: 0.0,
                    };
                }
                Affine {
                    a: (z0 * (zi - c.z) / d) as f32,
                    bx: ((z0 - zi) * (c.x * self.fx + c.z * self.cx) / d) as f32,
                    by: ((z0 - zi) * (c.y * self.fy + c.z * self.cy) / d) as f32,
                }
            }));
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
            self.x0.push((self.fx * p.x / z0 + self.cx) as f32);
            self.y0.push((self.fy * p.y / z0 + self.cy) as f32);
        }
        // Whole vectors of rays for the kernels; NaN votes nowhere.
        let padded = self.x0.len().next_multiple_of(RAY_LANES);
        self.x0.resize(padded, f32::NAN);
        self.y0.resize(padded, f32::NAN);
        self.packet_ends.push(padded);
    }

    /// Votes every ray into the planes held and returns, per pixel, the largest vote over
    /// them and its plane index (global; the lowest among equal votes).
    pub fn maxima(&self) -> (Vec<f32>, Vec<u16>) {
        self.maxima_with(Kernels::best())
    }

    fn maxima_with(&self, kernels: Kernels) -> (Vec<f32>, Vec<u16>) {
        let pixels = self.width * self.height;
        let mut best = vec![0f32; pixels];
        let mut index = vec![0u16; pixels];
        if self.count == 0 || self.width < 2 || self.height < 2 {
            return (best, index);
        }
        let mut votes = vec![0f32; GROUP * pixels];
        for group in (0..self.count).step_by(GROUP) {
            let planes = GROUP.min(self.count - group);
            let mut slabs = Slabs {
                votes: &mut votes,
                width: self.width,
                height: self.height,
            };
            let mut start = 0;
            for (packet, &end) in self.packet_ends.iter().enumerate() {
                let maps = &self.coefficients[packet * self.count + group..][..planes];
                kernels.vote(&mut slabs, &self.x0[start..end], &self.y0[start..end], maps);
                start = end;
            }
            for (p, slab) in votes.chunks_exact_mut(pixels).take(planes).enumerate() {
                let plane = (self.first + group + p) as u16;
                kernels.take_maximum(slab, &mut best, &mut index, plane);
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

#[cfg(test)]
#[path = "dsi_tests.rs"]
mod tests;
