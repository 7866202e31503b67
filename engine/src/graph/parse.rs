//! YAML text to a [`GraphFile`], keeping the line and column of every key and value.
//!
//! Parsed with saphyr's marked tree (a maintained YAML 1.2 parser) so that each diagnostic
//! can point at the exact key or value.

use super::diag::{Diagnostics, Pos};
use super::limits::MAX_GRAPH_NODES;
use super::model::{GraphFile, InputDecl, NodeDecl, ParamDecl};
use super::yaml::YamlProblem;
use saphyr::{MarkedYaml, Scalar, YamlData};

const TOP_KEYS: &[&str] = &["version", "name", "nodes"];
const NODE_KEYS: &[&str] = &["id", "op", "params", "inputs"];

pub(super) fn pos(node: &MarkedYaml) -> Pos {
    Pos {
        line: node.span.start.line(),
        col: node.span.start.col() + 1,
    }
}

/// Parses a graph file. Structural problems are added to `diags`; what could be read is
/// returned so that later checks can report their problems too.
pub fn parse(text: &str, diags: &mut Diagnostics) -> GraphFile {
    let (docs, duplicates) = match super::yaml::load(text) {
        Ok(loaded) => (loaded.docs, loaded.duplicates),
        Err(problem) => {
            diags.at(problem.pos, problem.message);
            return GraphFile::default();
        }
    };
    let Some(root) = docs.first() else {
        diags.at(
            Pos { line: 1, col: 1 },
            "empty graph file: expected keys version, name, nodes",
        );
        return GraphFile::default();
    };
    for problem in duplicates {
        diags.at(problem.pos, in_node(root, problem.pos, &problem.message));
    }
    let mut graph = GraphFile::default();
    let YamlData::Mapping(top) = &root.data else {
        diags.at(
            pos(root),
            "a graph file is a mapping with keys version, name, nodes",
        );
        return graph;
    };
    let mut saw_version = false;
    let mut saw_nodes = false;
    for (key, value) in top.iter() {
        match key_str(key) {
            Some("version") => {
                saw_version = true;
                match &value.data {
                    YamlData::Value(Scalar::Integer(1)) => graph.version = Some(1),
                    _ => diags.at(
                        pos(value),
                        format!(
                            "unsupported graph version {}: this flowgrasp reads version 1",
                            show(value)
                        ),
                    ),
                }
            }
            Some("name") => match scalar_string(value) {
                Some(name) => graph.name = name,
                None => diags.at(pos(value), "'name' must be a string"),
            },
            Some("nodes") => {
                saw_nodes = true;
                match &value.data {
                    YamlData::Sequence(items) if items.len() > MAX_GRAPH_NODES => diags.at(
                        pos(&items[MAX_GRAPH_NODES]),
                        format!(
                            "more than {MAX_GRAPH_NODES} nodes: refused (see the limits in docs/graph-files.md)"
                        ),
                    ),
                    YamlData::Sequence(items) => {
                        graph.nodes = items
                            .iter()
                            .filter_map(|item| parse_node(item, diags))
                            .collect()
                    }
                    YamlData::Value(Scalar::Null) => {}
                    _ => diags.at(pos(value), "'nodes' must be a list of nodes"),
                }
            }
            Some(other) => diags.at(pos(key), unknown_key(other, TOP_KEYS, "the graph")),
            None => diags.at(pos(key), "keys of the graph must be strings"),
        }
    }
    if !saw_version {
        diags.at(pos(root), "missing 'version: 1'");
    }
    if !saw_nodes {
        diags.at(pos(root), "missing 'nodes'");
    }
    graph
}

/// `message`, prefixed with the node whose text holds `at` (for problems the YAML reader
/// finds before the nodes are read).
fn in_node(root: &MarkedYaml, at: Pos, message: &str) -> String {
    let inside = |node: &MarkedYaml| {
        let (start, end) = (pos(node), (node.span.end.line(), node.span.end.col() + 1));
        (start.line, start.col) <= (at.line, at.col) && (at.line, at.col) < end
    };
    let node = match &root.data {
        YamlData::Mapping(top) => top.iter().find_map(|(k, v)| match (key_str(k), &v.data) {
            (Some("nodes"), YamlData::Sequence(items)) => items.iter().find(|n| inside(n)),
            _ => None,
        }),
        _ => None,
    };
    let id = node.and_then(|n| match &n.data {
        YamlData::Mapping(map) => map
            .iter()
            .find(|(k, _)| key_str(k) == Some("id"))
            .and_then(|(_, v)| scalar_string(v)),
        _ => None,
    });
    match id {
        Some(id) => format!("node '{id}': {message}"),
        None => message.to_owned(),
    }
}

fn unknown_key(key: &str, known: &[&str], what: &str) -> String {
    let hint = crate::registry::nearest_name(key, known.iter().copied())
        .map(|n| format!(" (did you mean '{n}'?)"))
        .unwrap_or_default();
    format!(
        "unknown key '{key}' in {what}{hint}; expected one of {}",
        known.join(", ")
    )
}

fn parse_node(item: &MarkedYaml, diags: &mut Diagnostics) -> Option<NodeDecl> {
    let YamlData::Mapping(map) = &item.data else {
        diags.at(
            pos(item),
            "a node is a mapping with keys id, op, params, inputs",
        );
        return None;
    };
    let mut node = NodeDecl {
        pos: pos(item),
        ..NodeDecl::default()
    };
    let mut params = None;
    let mut inputs = None;
    for (key, value) in map.iter() {
        match key_str(key) {
            Some("id") => match scalar_string(value) {
                Some(id) if is_identifier(&id) => (node.id, node.id_pos) = (id, pos(value)),
                Some(id) => diags.at(
                    pos(value),
                    format!("node id '{id}' must be letters, digits, '_' or '-' (no '.')"),
                ),
                None => diags.at(pos(value), "node 'id' must be a string"),
            },
            Some("op") => match scalar_string(value) {
                Some(op) => (node.op, node.op_pos) = (op, pos(value)),
                None => diags.at(pos(value), "node 'op' must be a string"),
            },
            Some("params") => params = Some(value),
            Some("inputs") => inputs = Some(value),
            Some(other) => {
                let what = if node.id.is_empty() {
                    "a node".to_owned()
                } else {
                    format!("node '{}'", node.id)
                };
                diags.at(pos(key), unknown_key(other, NODE_KEYS, &what))
            }
            None => diags.at(pos(key), "keys of a node must be strings"),
        }
    }
    if node.id.is_empty() && !map.iter().any(|(k, _)| key_str(k) == Some("id")) {
        diags.at(node.pos, "node without 'id'");
    }
    if node.op.is_empty() && !map.iter().any(|(k, _)| key_str(k) == Some("op")) {
        diags.at(node.pos, format!("node '{}' without 'op'", node.id));
    }
    if let Some(params) = params {
        node.params = parse_params(&node.id, params, diags);
    }
    if let Some(inputs) = inputs {
        node.inputs = parse_inputs(&node.id, inputs, diags);
    }
    Some(node)
}

fn parse_params(id: &str, value: &MarkedYaml, diags: &mut Diagnostics) -> Vec<ParamDecl> {
    let YamlData::Mapping(map) = &value.data else {
        if !matches!(value.data, YamlData::Value(Scalar::Null)) {
            diags.at(
                pos(value),
                format!("node '{id}': 'params' must be a mapping of parameter: value"),
            );
        }
        return Vec::new();
    };
    let mut out = Vec::new();
    for (key, v) in map.iter() {
        let Some(name) = key_str(key) else {
            diags.at(
                pos(key),
                format!("node '{id}': parameter names must be strings"),
            );
            continue;
        };
        match to_json(v) {
            Ok(json) => out.push(ParamDecl {
                key: name.to_owned(),
                key_pos: pos(key),
                value: json,
                value_pos: pos(v),
                from_override: None,
            }),
            Err(problem) => diags.at(
                problem.pos,
                format!("node '{id}': parameter '{name}': {}", problem.message),
            ),
        }
    }
    out
}

fn parse_inputs(id: &str, value: &MarkedYaml, diags: &mut Diagnostics) -> Vec<InputDecl> {
    let YamlData::Mapping(map) = &value.data else {
        if !matches!(value.data, YamlData::Value(Scalar::Null)) {
            diags.at(
                pos(value),
                format!("node '{id}': 'inputs' must be a mapping of port: node.port"),
            );
        }
        return Vec::new();
    };
    let mut out = Vec::new();
    for (key, v) in map.iter() {
        let Some(port) = key_str(key) else {
            diags.at(
                pos(key),
                format!("node '{id}': input port names must be strings"),
            );
            continue;
        };
        out.extend(super::input_entry::parse_input_entry(
            id, port, key, v, diags,
        ));
    }
    out
}

pub(super) fn key_str<'a>(key: &'a MarkedYaml) -> Option<&'a str> {
    match &key.data {
        YamlData::Value(Scalar::String(s)) => Some(s.as_ref()),
        _ => None,
    }
}

/// A scalar as a string: strings as they are, numbers and booleans as written.
pub(super) fn scalar_string(value: &MarkedYaml) -> Option<String> {
    match &value.data {
        YamlData::Value(Scalar::String(s)) => Some(s.to_string()),
        YamlData::Value(Scalar::Integer(i)) => Some(i.to_string()),
        _ => None,
    }
}

fn is_identifier(id: &str) -> bool {
    !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Short text of a value for messages.
fn show(value: &MarkedYaml) -> String {
    to_json(value)
        .map(|v| v.to_string())
        .unwrap_or_else(|_| "(complex value)".into())
}

/// Converts a YAML value to JSON; parameters are JSON values for the operators. An error
/// says where (the offending value) and what.
pub(crate) fn to_json(value: &MarkedYaml) -> Result<serde_json::Value, YamlProblem> {
    use serde_json::Value;
    let problem = |at: &MarkedYaml, message: &str| YamlProblem {
        pos: pos(at),
        message: message.to_owned(),
    };
    Ok(match &value.data {
        YamlData::Value(Scalar::Null) => Value::Null,
        YamlData::Value(Scalar::Boolean(b)) => Value::Bool(*b),
        YamlData::Value(Scalar::Integer(i)) => Value::from(*i),
        YamlData::Value(Scalar::FloatingPoint(f)) => serde_json::Number::from_f64(f.into_inner())
            .map(Value::Number)
            .ok_or_else(|| problem(value, "numbers must be finite"))?,
        YamlData::Value(Scalar::String(s)) => Value::String(s.to_string()),
        YamlData::Sequence(items) => {
            Value::Array(items.iter().map(to_json).collect::<Result<_, _>>()?)
        }
        YamlData::Mapping(map) => {
            let mut out = serde_json::Map::new();
            for (k, v) in map.iter() {
                let key = key_str(k).ok_or_else(|| problem(k, "mapping keys must be strings"))?;
                out.insert(key.to_owned(), to_json(v)?);
            }
            Value::Object(out)
        }
        YamlData::Tagged(_, inner) => to_json(inner)?,
        YamlData::Representation(text, ..) => Value::String(text.to_string()),
        YamlData::Alias(_) => return Err(problem(value, "aliases are not supported")),
        YamlData::BadValue => return Err(problem(value, "unreadable value (an unknown alias?)")),
    })
}

/// Parses a YAML text (the first document) into JSON, refusing every problem; an empty text
/// is null.
pub(crate) fn text_to_json(text: &str) -> Result<serde_json::Value, YamlProblem> {
    let docs = super::yaml::load_strict(text)?;
    match docs.first() {
        Some(doc) => to_json(doc),
        None => Ok(serde_json::Value::Null),
    }
}
