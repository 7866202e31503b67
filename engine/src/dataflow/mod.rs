//! Builds a timely dataflow from a checked graph: every node becomes a source or an operator
//! or a device through the engine's generic adapters, streams carry [`Payload`]s, and a probe after the
//! sinks tells sources how far the run has come.

mod build;
mod device_node;
mod guard;
mod operator_node;
mod pacing;
mod source_node;
mod stall;
mod stats;

pub use build::build;
pub use stats::{Monitor, NodeStats, WorkerParts, WorkerRun};

use crate::payload::Payload;
use timely::dataflow::Stream;

/// A record tagged with the port it is for (input port into an adapter, output port out).
pub(crate) type Tagged = (u8, Payload);
pub(crate) type TaggedStream<'s> = Stream<'s, u64, Vec<Tagged>>;
/// The stream of one output port.
pub type PortStream<'s> = Stream<'s, u64, Vec<Payload>>;
