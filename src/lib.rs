//! flowgrasp: an event-camera robotics engine. This facade links the engine, the operators
//! and the plugins, and offers the registry with everything registered.

pub use flowgrasp_barrett as barrett;
pub use flowgrasp_engine as engine;
pub use flowgrasp_formats as formats;
pub use flowgrasp_operators as operators;
pub use flowgrasp_rerun as rerun;
pub use flowgrasp_sim as sim;
pub use flowgrasp_ur as ur;
pub use flowgrasp_usbcam as usbcam;

pub mod cli;

use flowgrasp_engine::Registry;
use flowgrasp_engine::graph::{self, Diagnostics, ValidatedGraph};
pub use flowgrasp_engine::runtime::{RunError, RunOptions, RunSummary};

use flowgrasp_engine::runtime;
use std::sync::Arc;

/// A registry holding every operator, source and sink that ships with flowgrasp.
pub fn registry() -> Registry {
    let mut registry = Registry::new();
    flowgrasp_operators::register(&mut registry);
    flowgrasp_formats::register(&mut registry);
    flowgrasp_sim::register(&mut registry);
    flowgrasp_rerun::register(&mut registry);
    flowgrasp_barrett::register(&mut registry);
    flowgrasp_usbcam::register(&mut registry);
    flowgrasp_ur::register(&mut registry);
    #[cfg(feature = "python")]
    flowgrasp_python::register(&mut registry);
    registry
}

/// Checks graph text against `registry` (relative paths resolve against the current
/// directory) and runs it: the one-call way to run a graph from a test or a program.
pub fn run_graph_str(
    yaml: &str,
    registry: Registry,
    overrides: &[String],
    options: &RunOptions,
) -> Result<RunSummary, RunGraphError> {
    let graph = graph::load_str(
        yaml,
        "<graph>",
        std::path::Path::new(""),
        &registry,
        overrides,
    )
    .map_err(RunGraphError::Graph)?;
    run_checked(&graph, registry, options)
}

/// Runs a checked graph.
pub fn run_checked(
    graph: &ValidatedGraph,
    registry: Registry,
    options: &RunOptions,
) -> Result<RunSummary, RunGraphError> {
    let summary = runtime::run(graph, Arc::new(registry), options).map_err(RunGraphError::Start)?;
    if summary.ok() {
        Ok(summary)
    } else {
        Err(RunGraphError::Failed(summary))
    }
}

/// Why a graph did not run to success.
#[derive(Debug)]
pub enum RunGraphError {
    /// The graph has problems (every one of them).
    Graph(Diagnostics),
    /// The workers could not start, or the cluster failed (a mismatch, a lost peer).
    Start(RunError),
    /// A node failed; what ran before the failure is in the summary.
    Failed(RunSummary),
}

impl std::fmt::Display for RunGraphError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunGraphError::Graph(diags) => write!(f, "{diags}"),
            RunGraphError::Start(e) => write!(f, "{e}"),
            RunGraphError::Failed(summary) => write!(f, "{}", summary.errors.join("\n")),
        }
    }
}

impl std::error::Error for RunGraphError {}
