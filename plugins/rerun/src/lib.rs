//! flowgrasp-rerun: `sink.rerun`, which logs what flows through a graph to a Rerun recording
//! (an `.rrd` file, or a running viewer over gRPC) on one timeline, the event time.
//!
//! The node's spec is always registered, so graphs that carry an idle `sink.rerun` check and
//! run in every build; the Rerun SDK itself is behind this crate's `sdk` feature (the root
//! crate's `rerun` feature), because it roughly doubles a clean build. An idle node (no
//! `path`, no `connect`) drops what it receives. docs/viewing.md lists the entities.

pub mod entities;
pub mod frames;
#[cfg(feature = "sdk")]
mod log;
#[cfg(feature = "sdk")]
mod records;
#[cfg(feature = "sdk")]
mod robot;
#[cfg(feature = "sdk")]
mod scene;
mod spec;
#[cfg(feature = "sdk")]
mod stream;

pub use spec::{Inputs, Params, spec};

/// Registers `sink.rerun`.
pub fn register(registry: &mut flowgrasp_engine::Registry) {
    registry.register(spec());
}

/// Whether this build can write Rerun recordings (the `sdk` feature).
pub const ENABLED: bool = cfg!(feature = "sdk");
