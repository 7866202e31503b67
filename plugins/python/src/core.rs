//! The `python` node's core: calls host.py's `Node` per batch and per frontier, and emits
//! what it returns. Built on worker 0 only (the exchange is single): other workers get an
//! inert core, so that the user's object exists once.

use crate::events;
use crate::interpreter::{self, attach};
use crate::spec::PythonParams;
use flowgrasp_engine::operator::{Operator, Output};
use flowgrasp_engine::payload::Record;
use flowgrasp_engine::{OpError, Payload};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes};
use std::path::Path;

pub struct PythonCore {
    /// host.Node, on worker 0.
    node: Option<Py<PyAny>>,
    /// The input kind the class declares, checked per batch.
    input_kind: Option<String>,
    /// Whether the class has on_frontier or on_end: then the core holds a time to emit at.
    hooks: bool,
    held: Option<u64>,
}

impl PythonCore {
    pub fn build(params: &PythonParams, base: &Path, worker: usize) -> Result<Self, OpError> {
        let mut core = PythonCore {
            node: None,
            input_kind: None,
            hooks: false,
            held: None,
        };
        if worker != 0 {
            return Ok(core);
        }
        attach(|py| {
            let host = interpreter::host(py)?;
            let made = host
                .call_method1("make_node", params.host_args(base))
                .and_then(|r| r.extract::<(Bound<PyAny>, Option<String>, Option<String>)>())
                .map_err(|e| OpError::new(interpreter::message(py, &e)))?;
            let node = match made {
                (_, Some(param), Some(problem)) => {
                    return Err(OpError::new(format!("parameter '{param}' {problem}")));
                }
                (_, None, Some(error)) => return Err(OpError::new(error)),
                (node, _, _) => node,
            };
            core.input_kind = node
                .getattr("input_kind")
                .and_then(|k| k.extract())
                .ok()
                .flatten();
            core.hooks = node
                .getattr("has_hooks")
                .and_then(|h| h.extract())
                .unwrap_or(false);
            core.node = Some(node.unbind());
            Ok(core)
        })
    }
}

/// Emits at `time` what a call of host.Node returned, or its error.
fn emit_returned(
    py: Python<'_>,
    result: PyResult<Bound<'_, PyAny>>,
    time: u64,
    out: &mut Output,
) -> Result<(), OpError> {
    let returned = result
        .and_then(|r| r.extract::<(Option<Bound<PyBytes>>, Option<String>, Option<String>)>());
    let (events, records, error) =
        returned.map_err(|e| OpError::new(interpreter::message(py, &e)))?;
    if let Some(error) = error {
        return Err(OpError::new(error));
    }
    if let Some(bytes) = events {
        let events = events::read(bytes.as_bytes())?;
        if !events.is_empty() {
            out.emit(0, time, Payload::Events(events));
        }
    }
    if let Some(text) = records {
        let values: Vec<serde_json::Value> = serde_json::from_str(&text)
            .map_err(|e| OpError::new(format!("returned records that are not JSON: {e}")))?;
        out.emit(
            1,
            time,
            Payload::Records(values.into_iter().map(Record).collect()),
        );
    }
    Ok(())
}

impl Operator for PythonCore {
    fn on_data(
        &mut self,
        _input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Some(node) = &self.node else {
            return Ok(());
        };
        if let Some(kind) = &self.input_kind
            && kind != "any"
            && kind != data.kind().name()
        {
            return Err(OpError::new(format!(
                "input 'in' got {}, but the class declares inputs = {{\"in\": \"{kind}\"}}",
                data.kind()
            )));
        }
        if self.hooks {
            self.held = Some(self.held.map_or(time, |h| h.max(time)));
        }
        attach(|py| {
            let node = node.bind(py);
            let result = match &data {
                Payload::Events(batch) => {
                    let mut problem = None;
                    let buffer = PyByteArray::new_with(py, batch.len() * events::RECORD, |b| {
                        events::write(batch, b).map_err(|e| {
                            problem = Some(e);
                            pyo3::exceptions::PyValueError::new_err("events")
                        })
                    });
                    if let Some(e) = problem {
                        return Err(e);
                    }
                    buffer.and_then(|b| node.call_method1("events", (b,)))
                }
                other => {
                    let json = other.to_json();
                    let text = json.get("data").map(|d| d.to_string()).unwrap_or_default();
                    node.call_method1("value", (text, other.kind().to_string()))
                }
            };
            emit_returned(py, result, time, out)
        })
    }

    fn on_frontier(&mut self, frontier: Option<u64>, out: &mut Output) -> Result<(), OpError> {
        if self.node.is_none() || !self.hooks {
            return Ok(());
        }
        attach(|py| {
            let Some(node) = self.node.as_ref().map(|n| n.clone_ref(py)) else {
                return Ok(());
            };
            let node = node.bind(py);
            match (frontier, self.held) {
                // Before any input there is no time to emit at: the hook waits for data.
                (Some(_), None) => Ok(()),
                (Some(f), Some(_)) => {
                    emit_returned(py, node.call_method1("frontier", (f,)), f, out)?;
                    self.held = Some(f);
                    Ok(())
                }
                (None, held) => {
                    let mut ended = Output::default();
                    emit_returned(py, node.call_method0("end"), held.unwrap_or(0), &mut ended)?;
                    if held.is_none() && !ended.is_empty() {
                        return Err(OpError::new(
                            "on_end returned output, but no input arrived to stamp it with",
                        ));
                    }
                    for (port, time, payload) in ended.take() {
                        out.emit(port, time, payload);
                    }
                    Ok(())
                }
            }
        })
    }

    fn hold(&self) -> Option<u64> {
        self.held
    }
}
