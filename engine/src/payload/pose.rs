//! Stamped rigid-body poses.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// A rigid-body transform (SE(3)): rotation then translation, in metres.
pub type Pose = Isometry3<f64>;

/// A pose valid at time `t` (µs): for a camera, the camera-to-world transform.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StampedPose {
    pub t: u64,
    pub pose: Pose,
}

impl StampedPose {
    /// Interpolates on SE(3) between two stamped poses: T0 * exp(s * log(T0^-1 T1)),
    /// done as slerp of the rotation and linear interpolation of the translation, which is
    /// the same curve for the rotation and the usual choice for trajectories.
    pub fn interpolate(a: &StampedPose, b: &StampedPose, t: u64) -> Pose {
        if b.t <= a.t {
            return a.pose;
        }
        let s = ((t as f64 - a.t as f64) / (b.t as f64 - a.t as f64)).clamp(0.0, 1.0);
        let rotation: UnitQuaternion<f64> = a.pose.rotation.slerp(&b.pose.rotation, s);
        let translation = a
            .pose
            .translation
            .vector
            .lerp(&b.pose.translation.vector, s);
        Isometry3::from_parts(Translation3::from(translation), rotation)
    }
}
