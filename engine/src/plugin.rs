//! What a plugin's constructor sees when the engine builds its node on a worker.

use crate::OpError;
use crate::output::Outputs;
use crate::results::Results;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The context of one node being built on one worker.
pub struct BuildContext {
    /// The node's id in the graph.
    pub node: String,
    /// The node's parameters, validated, with defaults filled in and paths resolved.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// Global index of this worker and the number of workers over all processes.
    pub worker: usize,
    pub peers: usize,
    /// Directory of the graph file (relative paths in params are already resolved).
    pub base_dir: PathBuf,
    /// Hash of the graph (after `--set` overrides), recorded in native recordings.
    pub graph_hash: u64,
    /// Where the node publishes its contribution to the run's result (see `results`).
    pub results: Results,
    /// Where the node creates its output files: they replace their targets only when the
    /// run succeeds (see `output`).
    pub outputs: Outputs,
}

impl BuildContext {
    /// Deserialises the parameters into the operator's typed params struct.
    pub fn params<P: DeserializeOwned>(&self) -> Result<P, OpError> {
        serde_json::from_value(serde_json::Value::Object(self.params.clone()))
            .map_err(|e| OpError::new(format!("parameters: {e}")))
    }

    pub fn resolve(&self, path: impl AsRef<Path>) -> PathBuf {
        self.base_dir.join(path)
    }

    /// A context for tests of constructors outside a dataflow.
    pub fn for_test(node: &str, params: serde_json::Value) -> Self {
        BuildContext {
            node: node.to_owned(),
            params: params.as_object().cloned().unwrap_or_default(),
            worker: 0,
            peers: 1,
            base_dir: PathBuf::from("."),
            graph_hash: 0,
            results: Results::detached(node),
            outputs: Outputs::default(),
        }
    }
}
