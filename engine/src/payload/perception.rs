//! Payloads produced by the perception stages: clusters, depth, clouds, objects, grasps.

use super::pose::Pose;
use crate::event::Event;
use serde::{Deserialize, Serialize};

/// An event with the id of the object that caused it (ground truth from a simulator, or the
/// cluster it was assigned to). Id 0 is the background / noise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LabeledEvent {
    pub event: Event,
    pub label: u32,
}

/// A cluster of events in the image plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    /// Stable id across windows.
    pub id: u32,
    /// Centroid in pixels (x, y).
    pub centroid: [f64; 2],
    /// Number of events in the cluster.
    pub size: usize,
    /// Principal-axis angle in degrees, [-90, 90], when computed.
    pub orientation_deg: Option<f64>,
    /// The events of the cluster, when the producer keeps them.
    #[serde(default)]
    pub events: Vec<Event>,
}

/// A semi-dense depth map on a reference view; `depth[y * width + x]` in metres, 0 = no depth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthMap {
    pub width: u16,
    pub height: u16,
    pub depth: Vec<f32>,
    /// Camera-to-world pose of the reference view.
    pub reference: Pose,
}

/// 3-D points in the world frame, metres.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud {
    pub points: Vec<[f64; 3]>,
}

/// An object's pose and size, estimated or ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectEstimate {
    pub id: u32,
    /// Object-to-world pose (centre of the object).
    pub pose: Pose,
    /// Edge lengths along the object's axes, metres.
    pub size: [f64; 3],
    /// Fit residual (registration) or 0 for ground truth.
    pub residual: f64,
}

/// A planned grasp of one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspPlan {
    pub object: u32,
    /// TCP pose at which to close the hand.
    pub pose: Pose,
    /// Finger spread angle, radians.
    pub spread: f64,
    /// Pre-grasp opening: distance between the finger sides while the hand descends, metres.
    pub aperture: f64,
}
