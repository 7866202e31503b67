//! flowgrasp-engine: the data model, graph files, operator registry and the timely dataflow
//! runtime of flowgrasp. The engine knows no algorithm: operators and plugins register with it.

pub mod camera;
pub mod dataflow;
mod error;
pub mod event;
pub mod graph;
pub mod operator;
pub mod output;
pub mod param_rules;
pub mod payload;
pub mod picture;
pub mod plugin;
pub mod recording;
pub mod registry;
pub mod replay;
pub mod results;
pub mod runtime;
pub mod spec;

pub use camera::{CameraGeometry, Distortion, Intrinsics};
pub use error::OpError;
pub use event::{Event, EventBatch, Resolution};
pub use operator::{Device, Operator, Output, Source, SourceOutput, SourceStatus};
pub use payload::{Payload, PortKind};
pub use plugin::BuildContext;
pub use registry::Registry;
pub use results::Results;
pub use spec::{Delivery, Exchange, OperatorSpec, ParamSpec, PortSpec};
