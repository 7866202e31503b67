//! What an operator declares about itself: ports, parameters, exchange. The graph checker,
//! `flowgrasp describe` and the dataflow builder all read these declarations.

use crate::OpError;
use crate::operator::{Device, Operator, Source};
pub use crate::param_rules::{ParamProblem, PathRole, Validator};
use crate::payload::PortKind;
use crate::plugin::BuildContext;
use std::sync::Arc;

/// An input or output port.
#[derive(Clone, Debug)]
pub struct PortSpec {
    pub name: &'static str,
    pub kind: PortKind,
    pub doc: &'static str,
    /// An optional input may be left unconnected.
    pub optional: bool,
}

impl PortSpec {
    pub const fn new(name: &'static str, kind: PortKind, doc: &'static str) -> Self {
        PortSpec {
            name,
            kind,
            doc,
            optional: false,
        }
    }

    pub const fn optional(mut self) -> Self {
        self.optional = true;
        self
    }
}

/// The type of a parameter value in a graph file.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamType {
    Bool,
    Int,
    Float,
    Str,
    /// A file path; relative paths are resolved against the graph file's directory.
    Path,
    /// One of a fixed set of strings.
    Choice(&'static [&'static str]),
    /// A list of numbers.
    FloatList,
    /// A mapping of free values, passed to the operator unchecked (a Python operator's
    /// `params`).
    Map,
}

impl ParamType {
    pub fn name(&self) -> String {
        match self {
            ParamType::Bool => "bool".into(),
            ParamType::Int => "int".into(),
            ParamType::Float => "float".into(),
            ParamType::Str => "string".into(),
            ParamType::Path => "path".into(),
            ParamType::Choice(options) => options.join("|"),
            ParamType::FloatList => "list of numbers".into(),
            ParamType::Map => "mapping".into(),
        }
    }
}

/// A parameter's default value.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamDefault {
    /// The graph must give it.
    Required,
    /// Absent unless given (the params struct holds an `Option`).
    Unset,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(&'static str),
    FloatList(&'static [f64]),
    /// An empty mapping.
    EmptyMap,
}

impl ParamDefault {
    /// The default as JSON, `None` for `Required` and `Unset`.
    pub fn to_json(&self) -> Option<serde_json::Value> {
        use serde_json::Value;
        match self {
            ParamDefault::Required | ParamDefault::Unset => None,
            ParamDefault::Bool(b) => Some(Value::Bool(*b)),
            ParamDefault::Int(i) => Some(Value::from(*i)),
            ParamDefault::Float(f) => Some(Value::from(*f)),
            ParamDefault::Str(s) => Some(Value::from(*s)),
            ParamDefault::FloatList(v) => Some(Value::from(v.to_vec())),
            ParamDefault::EmptyMap => Some(Value::Object(serde_json::Map::new())),
        }
    }
}

/// A parameter: name, type, default, one doc line and an optional inclusive range.
#[derive(Clone, Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub ty: ParamType,
    pub default: ParamDefault,
    pub doc: &'static str,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// What a `Path` parameter names, tested by the checker.
    pub role: Option<PathRole>,
}

impl ParamSpec {
    pub const fn new(
        name: &'static str,
        ty: ParamType,
        default: ParamDefault,
        doc: &'static str,
    ) -> Self {
        ParamSpec {
            name,
            ty,
            default,
            doc,
            min: None,
            max: None,
            role: None,
        }
    }
    pub const fn bool(name: &'static str, default: bool, doc: &'static str) -> Self {
        Self::new(name, ParamType::Bool, ParamDefault::Bool(default), doc)
    }
    pub const fn int(name: &'static str, default: i64, doc: &'static str) -> Self {
        Self::new(name, ParamType::Int, ParamDefault::Int(default), doc)
    }
    pub const fn float(name: &'static str, default: f64, doc: &'static str) -> Self {
        Self::new(name, ParamType::Float, ParamDefault::Float(default), doc)
    }
    pub const fn string(name: &'static str, default: &'static str, doc: &'static str) -> Self {
        Self::new(name, ParamType::Str, ParamDefault::Str(default), doc)
    }
    pub const fn choice(
        name: &'static str,
        options: &'static [&'static str],
        default: &'static str,
        doc: &'static str,
    ) -> Self {
        Self::new(
            name,
            ParamType::Choice(options),
            ParamDefault::Str(default),
            doc,
        )
    }
    /// A mapping of free values, empty by default.
    pub const fn map(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, ParamType::Map, ParamDefault::EmptyMap, doc)
    }
    /// A required path; the checker tests that it fits `role`.
    pub const fn path(name: &'static str, role: PathRole, doc: &'static str) -> Self {
        Self::new(name, ParamType::Path, ParamDefault::Required, doc).role(role)
    }
    pub const fn role(mut self, role: PathRole) -> Self {
        self.role = Some(role);
        self
    }
    /// Inclusive range of allowed values (numbers; for lists, every element).
    pub const fn range(mut self, min: f64, max: f64) -> Self {
        self.min = Some(min);
        self.max = Some(max);
        self
    }
    pub const fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }
    pub const fn required(mut self) -> Self {
        self.default = ParamDefault::Required;
        self
    }
    pub const fn unset(mut self) -> Self {
        self.default = ParamDefault::Unset;
        self
    }
}

/// How an operator's inputs are distributed over timely workers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exchange {
    /// Each worker processes the batches it holds (stateless per-batch logic).
    Pipeline,
    /// All data goes to worker 0 (stateful logic over the whole stream, sinks).
    Single,
    /// Every worker receives every batch (work split by the core itself, e.g. by depth plane).
    Broadcast,
}

/// How an operator delivers its input to the core.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// As batches arrive (lowest latency; order across timestamps not guaranteed).
    Arrival,
    /// In timestamp order, each timestamp once the frontier has passed it; within a
    /// timestamp, by input port, then in arrival order. Needed for deterministic state.
    Ordered,
}

/// Builds an operator core on a worker.
pub type OperatorConstructor =
    Arc<dyn Fn(&mut BuildContext) -> Result<Box<dyn Operator>, OpError> + Send + Sync>;
/// Builds a source core (on worker 0 only).
pub type SourceConstructor =
    Arc<dyn Fn(&mut BuildContext) -> Result<Box<dyn Source>, OpError> + Send + Sync>;

/// Builds a device core (on worker 0 only).
pub type DeviceConstructor =
    Arc<dyn Fn(&mut BuildContext) -> Result<Box<dyn Device>, OpError> + Send + Sync>;

/// Builds the core of a node on a worker.
#[derive(Clone)]
pub enum Constructor {
    Operator(OperatorConstructor),
    Source(SourceConstructor),
    Device(DeviceConstructor),
}

/// Declares the output kinds from the parameters, for nodes whose outputs depend on them
/// (a replay of a recording carries the kind stored in the file).
pub type OutputKinds = Arc<
    dyn Fn(&serde_json::Map<String, serde_json::Value>) -> Result<Vec<PortKind>, String>
        + Send
        + Sync,
>;

/// Everything the engine knows about an operator, source or sink.
#[derive(Clone)]
pub struct OperatorSpec {
    pub name: &'static str,
    pub doc: &'static str,
    pub inputs: Vec<PortSpec>,
    pub outputs: Vec<PortSpec>,
    pub params: Vec<ParamSpec>,
    pub exchange: Exchange,
    pub delivery: Delivery,
    pub constructor: Constructor,
    pub output_kinds: Option<OutputKinds>,
    /// Rules over the parameters that the checker applies before any run.
    pub validator: Option<Validator>,
}

impl OperatorSpec {
    /// An operator with inputs (and usually outputs); defaults: pipeline, arrival order.
    pub fn operator(
        name: &'static str,
        doc: &'static str,
        build: impl Fn(&mut BuildContext) -> Result<Box<dyn Operator>, OpError> + Send + Sync + 'static,
    ) -> Self {
        OperatorSpec {
            name,
            doc,
            inputs: Vec::new(),
            outputs: Vec::new(),
            params: Vec::new(),
            exchange: Exchange::Pipeline,
            delivery: Delivery::Arrival,
            constructor: Constructor::Operator(Arc::new(build)),
            output_kinds: None,
            validator: None,
        }
    }

    /// A source: no inputs, built on worker 0 only; its batches are spread over the workers.
    pub fn source(
        name: &'static str,
        doc: &'static str,
        build: impl Fn(&mut BuildContext) -> Result<Box<dyn Source>, OpError> + Send + Sync + 'static,
    ) -> Self {
        OperatorSpec {
            constructor: Constructor::Source(Arc::new(build)),
            ..Self::operator(name, doc, |_| {
                Err(OpError::new("a source has no operator constructor"))
            })
        }
    }

    /// A device: owns an external world, has inputs and outputs, advances its own time
    /// (see [`Device`]); built on worker 0 only, its inputs exchanged there, its outputs
    /// spread over the workers like a source's.
    pub fn device(
        name: &'static str,
        doc: &'static str,
        build: impl Fn(&mut BuildContext) -> Result<Box<dyn Device>, OpError> + Send + Sync + 'static,
    ) -> Self {
        OperatorSpec {
            constructor: Constructor::Device(Arc::new(build)),
            exchange: Exchange::Single,
            delivery: Delivery::Ordered,
            ..Self::operator(name, doc, |_| {
                Err(OpError::new("a device has no operator constructor"))
            })
        }
    }

    pub fn input(mut self, port: PortSpec) -> Self {
        self.inputs.push(port);
        self
    }
    pub fn output(mut self, port: PortSpec) -> Self {
        self.outputs.push(port);
        self
    }
    pub fn param(mut self, param: ParamSpec) -> Self {
        self.params.push(param);
        self
    }
    pub fn params(mut self, params: impl IntoIterator<Item = ParamSpec>) -> Self {
        self.params.extend(params);
        self
    }
    pub fn exchange(mut self, exchange: Exchange) -> Self {
        self.exchange = exchange;
        self
    }
    pub fn ordered(mut self) -> Self {
        self.delivery = Delivery::Ordered;
        self
    }
    pub fn output_kinds(
        mut self,
        f: impl Fn(&serde_json::Map<String, serde_json::Value>) -> Result<Vec<PortKind>, String>
        + Send
        + Sync
        + 'static,
    ) -> Self {
        self.output_kinds = Some(Arc::new(f));
        self
    }

    /// Rules over the typed params struct `P`, checked before any run (see
    /// [`crate::param_rules`]); the constructor may call the same function.
    pub fn validate<P: serde::de::DeserializeOwned>(
        mut self,
        rules: impl Fn(&P, &std::path::Path) -> Vec<ParamProblem> + Send + Sync + 'static,
    ) -> Self {
        self.validator = Some(crate::param_rules::typed(rules));
        self
    }

    pub fn is_source(&self) -> bool {
        matches!(self.constructor, Constructor::Source(_))
    }
    pub fn is_device(&self) -> bool {
        matches!(self.constructor, Constructor::Device(_))
    }
    pub fn is_sink(&self) -> bool {
        self.outputs.is_empty() && !self.is_source()
    }
    pub fn find_param(&self, name: &str) -> Option<&ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|p| p.name == name)
    }
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|p| p.name == name)
    }
}
