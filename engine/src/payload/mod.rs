//! Typed payloads that travel on the ports of a graph, and their port kinds.
//!
//! Every stream of a flowgrasp dataflow carries [`Payload`] values stamped with event time in
//! microseconds. A port declares a [`PortKind`]; the graph checker refuses an edge whose kinds
//! differ, and the adapter refuses (as a runtime error naming the node and port) a payload of
//! another kind than its port declares.

mod perception;
mod pose;
mod record;
mod robot;

pub use perception::{Cluster, DepthMap, GraspPlan, LabeledEvent, ObjectEstimate, PointCloud};
pub use pose::{Pose, StampedPose};
pub use record::Record;
pub use robot::{ArmCommand, ArmStatus, Command, GripperCommand, GripperState, RobotState};

use crate::camera::CameraGeometry;
use crate::event::EventBatch;
use serde::{Deserialize, Serialize};

macro_rules! port_kinds {
    ($( $variant:ident ( $ty:ty ) = $name:literal : $doc:literal ),* $(,)?) => {
        /// The kind of data a port carries. `Any` accepts every kind (generic sinks).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        pub enum PortKind { $( $variant, )* Any }

        /// One timely record: a batch of events, or one value of another kind.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        pub enum Payload { $( #[doc = $doc] $variant($ty), )* }

        impl PortKind {
            /// Every concrete kind, in declaration order.
            pub const ALL: &'static [PortKind] = &[ $( PortKind::$variant, )* ];

            /// The name used in graph files and recordings.
            pub fn name(self) -> &'static str {
                match self { $( PortKind::$variant => $name, )* PortKind::Any => "any" }
            }

            pub fn doc(self) -> &'static str {
                match self { $( PortKind::$variant => $doc, )* PortKind::Any => "any kind" }
            }
        }

        impl Payload {
            pub fn kind(&self) -> PortKind {
                match self { $( Payload::$variant(_) => PortKind::$variant, )* }
            }
        }
    };
}

port_kinds! {
    Events(EventBatch) = "events": "a batch of events in time order",
    Poses(Vec<StampedPose>) = "poses": "stamped SE(3) poses (camera or object)",
    Camera(CameraGeometry) = "camera": "camera geometry: resolution, intrinsics, distortion, hand-eye",
    Records(Vec<Record>) = "records": "JSON records (metrics, counts, logs)",
    RobotState(Vec<RobotState>) = "robot_state": "arm joints, TCP pose and speed, gripper state",
    Commands(Vec<Command>) = "commands": "actuator commands for an arm and a gripper",
    Labels(Vec<LabeledEvent>) = "labels": "events with the id of the object that caused them",
    Clusters(Vec<Cluster>) = "clusters": "event clusters with id, centroid, size, orientation",
    DepthMap(DepthMap) = "depth_map": "a semi-dense depth map on a reference view",
    PointCloud(PointCloud) = "point_cloud": "3-D points in a world frame",
    Objects(Vec<ObjectEstimate>) = "objects": "object poses (estimated or ground truth)",
    Grasp(Vec<GraspPlan>) = "grasp": "grasp plans",
}

impl PortKind {
    /// Parses a kind name as written in graph files.
    pub fn from_name(name: &str) -> Option<PortKind> {
        if name == "any" {
            return Some(PortKind::Any);
        }
        PortKind::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// Whether a stream of kind `self` may feed a port of kind `port`.
    pub fn feeds(self, port: PortKind) -> bool {
        self == port || port == PortKind::Any || self == PortKind::Any
    }
}

impl std::fmt::Display for PortKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Payload {
    /// How many items (events, poses, records, ...) the payload holds; used for counters.
    pub fn len(&self) -> usize {
        match self {
            Payload::Events(v) => v.len(),
            Payload::Poses(v) => v.len(),
            Payload::Camera(_) => 1,
            Payload::Records(v) => v.len(),
            Payload::RobotState(v) => v.len(),
            Payload::Commands(v) => v.len(),
            Payload::Labels(v) => v.len(),
            Payload::Clusters(v) => v.len(),
            Payload::DepthMap(_) => 1,
            Payload::PointCloud(c) => c.points.len(),
            Payload::Objects(v) => v.len(),
            Payload::Grasp(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The payload as JSON for logging sinks: `{"kind": ..., "data": ...}`.
    pub fn to_json(&self) -> serde_json::Value {
        let data = match serde_json::to_value(self) {
            // The externally tagged enum serialises as {"Variant": data}; keep the data only.
            Ok(serde_json::Value::Object(mut map)) => map
                .values_mut()
                .next()
                .map(std::mem::take)
                .unwrap_or(serde_json::Value::Null),
            Ok(other) => other,
            Err(e) => serde_json::Value::String(format!("unserialisable payload: {e}")),
        };
        serde_json::json!({ "kind": self.kind().name(), "data": data })
    }
}
