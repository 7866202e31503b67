//! A graph file as written: nodes with their operator, parameters and inputs, with the
//! position of everything for diagnostics.

use super::diag::Pos;

/// A graph as parsed from YAML, before it is checked against the registry.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GraphFile {
    pub version: Option<i64>,
    pub name: String,
    pub nodes: Vec<NodeDecl>,
}

/// One node as written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NodeDecl {
    pub id: String,
    pub id_pos: Pos,
    pub op: String,
    pub op_pos: Pos,
    /// Position of the node's mapping (its first key).
    pub pos: Pos,
    pub params: Vec<ParamDecl>,
    pub inputs: Vec<InputDecl>,
}

/// `key: value` under `params`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    pub key: String,
    pub key_pos: Pos,
    pub value: serde_json::Value,
    pub value_pos: Pos,
    /// Set when the value came from a `--set` override (for diagnostics).
    pub from_override: Option<String>,
}

/// `port: node.port` under `inputs`, or `port: { from: node.port, feedback: true,
/// delay_us: N }` for an edge that closes a loop.
#[derive(Clone, Debug, PartialEq)]
pub struct InputDecl {
    pub port: String,
    pub port_pos: Pos,
    /// The text `node.port` as written.
    pub source: String,
    pub source_pos: Pos,
    /// `Some(delay in µs)` on a feedback edge: its records arrive that much later in event
    /// time, which is what lets a cycle make progress.
    pub feedback: Option<u64>,
}
