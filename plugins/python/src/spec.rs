//! The `python` operator's descriptor and what `check` validates: the module loads and
//! defines the class or function, the ports a class declares exist, and `params` fit its
//! signature.

use crate::core::PythonCore;
use crate::interpreter::{self, attach};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamProblem, ParamSpec, PortSpec};
use flowgrasp_engine::{Operator, PortKind};
use pyo3::prelude::*;
use serde::Deserialize;
use std::path::Path;

#[derive(Clone, Deserialize)]
pub struct PythonParams {
    pub module: String,
    pub class: Option<String>,
    pub function: Option<String>,
    pub params: serde_json::Map<String, serde_json::Value>,
}

impl PythonParams {
    /// The arguments of host.py's `check` and `Node`, after the interpreter.
    pub fn host_args(
        &self,
        base: &Path,
    ) -> (
        String,
        String,
        Option<String>,
        Option<String>,
        String,
        Vec<&'static str>,
    ) {
        let kinds = PortKind::ALL
            .iter()
            .map(|k| k.name())
            .chain(["any"])
            .collect();
        (
            self.module.clone(),
            base.to_string_lossy().into_owned(),
            self.class.clone(),
            self.function.clone(),
            serde_json::Value::Object(self.params.clone()).to_string(),
            kinds,
        )
    }
}

fn check(params: &PythonParams, base: &Path) -> Vec<ParamProblem> {
    attach(|py| {
        let problems = interpreter::host(py).and_then(|host| {
            host.call_method1("check", params.host_args(base))
                .and_then(|r| r.extract::<Vec<(String, String)>>())
                .map_err(|e| interpreter::message(py, &e).into())
        });
        match problems {
            Ok(list) => list
                .into_iter()
                .map(|(param, message)| ParamProblem::new(param, message))
                .collect(),
            Err(e) => vec![ParamProblem::new("module", e.to_string())],
        }
    })
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "python",
        "a Python class or function as an operator: events as dv-processing's NumPy array in, events, a mask or records out",
        |ctx| {
            let params: PythonParams = ctx.params()?;
            let core = PythonCore::build(&params, &ctx.base_dir, ctx.worker)?;
            Ok(Box::new(core) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new(
        "in",
        PortKind::Any,
        "events (a NumPy structured array: timestamp int64 µs, x, y int16, polarity int8), or any other stream as plain Python objects",
    ))
    .output(PortSpec::new("events", PortKind::Events, "the events the code returned"))
    .output(PortSpec::new("records", PortKind::Records, "the dicts the code returned"))
    .param(ParamSpec::string("module", "", "a .py file (relative to the graph) or an importable module name").required())
    .param(ParamSpec::string("class", "", "a class: built with **params, its process(batch) called per batch; on_frontier(t) and on_end() optional").unset())
    .param(ParamSpec::string("function", "", "or a function, called as function(batch, **params) per batch").unset())
    .param(ParamSpec::map("params", "passed to the class or function as keyword arguments"))
    .exchange(Exchange::Single)
    .ordered()
    .validate::<PythonParams>(check)
}
