//! What a plugin's constructor sees when the engine builds its node on a worker.

use crate::OpError;
use crate::results::Results;
use serde::de::DeserializeOwned;
use std::any::Any;
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// State shared by the nodes of one worker (a simulated world shared by a source and a sink).
#[derive(Default, Clone)]
pub struct SharedState {
    slots: Rc<RefCell<HashMap<String, Rc<dyn Any>>>>,
}

impl SharedState {
    /// The value stored under `key`, created by `init` on first use. Errors if the key holds
    /// a value of another type.
    pub fn get_or_init<T: 'static>(
        &self,
        key: &str,
        init: impl FnOnce() -> T,
    ) -> Result<Rc<T>, OpError> {
        let mut slots = self.slots.borrow_mut();
        let slot = slots
            .entry(key.to_owned())
            .or_insert_with(|| Rc::new(init()) as Rc<dyn Any>);
        slot.clone().downcast::<T>().map_err(|_| {
            OpError::new(format!(
                "shared state '{key}' holds a value of another type"
            ))
        })
    }

    /// The value stored under `key`, if any.
    pub fn get<T: 'static>(&self, key: &str) -> Option<Rc<T>> {
        self.slots
            .borrow()
            .get(key)
            .and_then(|slot| slot.clone().downcast::<T>().ok())
    }
}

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
    pub shared: SharedState,
    /// Where the node publishes its contribution to the run's result (see `results`).
    pub results: Results,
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
            shared: SharedState::default(),
            results: Results::detached(node),
        }
    }
}
