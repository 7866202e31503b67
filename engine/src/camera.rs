//! Camera geometry: resolution, pinhole intrinsics, distortion and the hand-eye transform.

use crate::event::Resolution;
use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Projects a point in the camera frame (z forward) to pixel coordinates.
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        (p.z > 0.0)
            .then(|| Point2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The bearing of a pixel at depth 1 in the camera frame.
    pub fn back_project(&self, u: f64, v: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }
}

/// Radial-tangential distortion in the RPG `calib.txt` / OpenCV order: k1 k2 p1 p2 k3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

impl Distortion {
    pub fn is_zero(&self) -> bool {
        *self == Distortion::default()
    }

    /// Applies the distortion to normalised image coordinates (x/z, y/z).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }
}

/// Everything needed to map between pixels and rays of one camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraGeometry {
    pub resolution: Resolution,
    pub intrinsics: Intrinsics,
    #[serde(default)]
    pub distortion: Distortion,
    /// Pose of the camera in the gripper (tool) frame, for an eye-in-hand camera.
    #[serde(default)]
    pub hand_eye: Option<Isometry3<f64>>,
}

impl CameraGeometry {
    /// A DAVIS346 with a 4.5 mm lens-like field of view and no distortion.
    pub fn davis346_ideal() -> Self {
        CameraGeometry {
            resolution: Resolution::DAVIS346,
            intrinsics: Intrinsics {
                fx: 320.0,
                fy: 320.0,
                cx: 173.0,
                cy: 130.0,
            },
            distortion: Distortion::default(),
            hand_eye: None,
        }
    }
}
