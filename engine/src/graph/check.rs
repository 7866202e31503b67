//! Checks a parsed graph against the registry, collecting every problem: unknown operators,
//! parameters and ports, ill-typed or out-of-range values, dangling or missing inputs, kind
//! mismatches, duplicate ids and cycles.

use super::diag::{Diagnostics, Pos};
use super::model::{GraphFile, NodeDecl, ParamDecl};
use super::{ValidNode, ValidatedGraph};
use crate::payload::PortKind;
use crate::registry::{Registry, nearest_name};
use crate::spec::{OperatorSpec, ParamDefault, ParamSpec, ParamType};
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;

fn hint(name: Option<&str>) -> String {
    name.map(|n| format!(" (did you mean '{n}'?)"))
        .unwrap_or_default()
}

/// Reports at a parameter's value, or at the `--set` that gave it.
pub(super) fn at_param(diags: &mut Diagnostics, decl: &ParamDecl, pos: Pos, message: String) {
    match &decl.from_override {
        Some(arg) => diags.on_override(arg, message),
        None => diags.at(pos, message),
    }
}

/// Checks `file` and builds the runnable graph, or returns every problem found.
pub fn check(
    file: &GraphFile,
    registry: &Registry,
    base_dir: &Path,
    diags: &mut Diagnostics,
) -> Option<ValidatedGraph> {
    let before = diags.list.len();
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (i, node) in file.nodes.iter().enumerate() {
        if node.id.is_empty() {
            continue;
        }
        if let Some(&first) = index.get(node.id.as_str()) {
            let line = file.nodes[first].id_pos.line;
            diags.at(
                node.id_pos,
                format!(
                    "duplicate node id '{}' (first defined at line {line})",
                    node.id
                ),
            );
        } else {
            index.insert(&node.id, i);
        }
    }
    let specs: Vec<Option<&OperatorSpec>> = file
        .nodes
        .iter()
        .map(|n| lookup_op(n, registry, diags))
        .collect();
    let params: Vec<serde_json::Map<String, Value>> = file
        .nodes
        .iter()
        .zip(&specs)
        .map(|(node, spec)| {
            spec.map(|s| super::rules::checked_params(node, s, base_dir, diags))
                .unwrap_or_default()
        })
        .collect();
    super::paths::check_outputs_against_inputs(file, &specs, &params, diags);
    let output_kinds: Vec<Option<Vec<PortKind>>> = file
        .nodes
        .iter()
        .zip(&specs)
        .zip(&params)
        .map(|((node, spec), params)| {
            let spec = (*spec)?;
            let declared: Vec<PortKind> = spec.outputs.iter().map(|p| p.kind).collect();
            match &spec.output_kinds {
                Some(resolve) if diags.list.len() == before => match resolve(params) {
                    Ok(kinds) => Some(kinds),
                    Err(e) => {
                        diags.at(node.id_pos, format!("node '{}': {e}", node.id));
                        Some(declared)
                    }
                },
                _ => Some(declared),
            }
        })
        .collect();
    let mut edges: Vec<Vec<Option<(usize, usize)>>> = Vec::new();
    for (i, node) in file.nodes.iter().enumerate() {
        edges.push(match specs[i] {
            Some(spec) => check_inputs(node, spec, file, &index, &specs, &output_kinds, diags),
            None => Vec::new(),
        });
    }
    let feedback: Vec<Vec<Option<u64>>> = file
        .nodes
        .iter()
        .zip(&specs)
        .zip(&edges)
        .map(|((node, spec), edges)| super::cycles::feedback_ports(node, *spec, edges))
        .collect();
    let order = super::cycles::topological_order(file, &edges, &feedback, diags);
    if diags.list.len() > before {
        return None;
    }
    let position: HashMap<usize, usize> =
        order.iter().enumerate().map(|(pos, &i)| (i, pos)).collect();
    let nodes = order
        .iter()
        .map(|&i| ValidNode {
            id: file.nodes[i].id.clone(),
            op: specs[i].map(|s| s.name).unwrap_or_default(),
            params: params[i].clone(),
            inputs: edges[i]
                .iter()
                .map(|e| e.map(|(n, p)| (position[&n], p)))
                .collect(),
            feedback: feedback[i].clone(),
            output_kinds: output_kinds[i].clone().unwrap_or_default(),
        })
        .collect();
    Some(ValidatedGraph {
        name: file.name.clone(),
        file: diags.file.clone(),
        base_dir: base_dir.to_path_buf(),
        nodes,
        hash: super::hash::graph_hash(file),
    })
}

fn lookup_op<'r>(
    node: &NodeDecl,
    registry: &'r Registry,
    diags: &mut Diagnostics,
) -> Option<&'r OperatorSpec> {
    if node.op.is_empty() {
        return None;
    }
    let spec = registry.get(&node.op);
    if spec.is_none() {
        diags.at(
            node.op_pos,
            format!(
                "node '{}': unknown operator '{}'{}",
                node.id,
                node.op,
                hint(registry.nearest(&node.op))
            ),
        );
    }
    spec
}

/// Checks each given parameter and fills in defaults. Paths are resolved against `base_dir`.
pub(super) fn check_params(
    node: &NodeDecl,
    spec: &OperatorSpec,
    base_dir: &Path,
    diags: &mut Diagnostics,
) -> serde_json::Map<String, Value> {
    let mut out = serde_json::Map::new();
    for decl in &node.params {
        let Some(param) = spec.find_param(&decl.key) else {
            let known = spec.params.iter().map(|p| p.name);
            let message = format!(
                "node '{}': unknown parameter '{}' for operator '{}'{}",
                node.id,
                decl.key,
                spec.name,
                hint(nearest_name(&decl.key, known))
            );
            at_param(diags, decl, decl.key_pos, message);
            continue;
        };
        match check_value(param, &decl.value) {
            Ok(()) => {
                let value = match (&param.ty, &decl.value) {
                    (ParamType::Path, Value::String(p)) if p != "-" => {
                        Value::String(base_dir.join(p).to_string_lossy().into_owned())
                    }
                    _ => decl.value.clone(),
                };
                out.insert(decl.key.clone(), value);
            }
            Err(problem) => {
                let message = format!("node '{}': parameter '{}' {problem}", node.id, decl.key);
                at_param(diags, decl, decl.value_pos, message);
            }
        }
    }
    for param in &spec.params {
        if out.contains_key(param.name) || node.params.iter().any(|d| d.key == param.name) {
            continue;
        }
        match &param.default {
            ParamDefault::Required => diags.at(
                node.id_pos,
                format!(
                    "node '{}': missing required parameter '{}' ({}) of operator '{}'",
                    node.id, param.name, param.doc, spec.name
                ),
            ),
            default => {
                if let Some(value) = default.to_json() {
                    out.insert(param.name.to_owned(), value);
                }
            }
        }
    }
    out
}

/// Why `value` does not fit `param`, as the rest of a sentence.
fn check_value(param: &ParamSpec, value: &Value) -> Result<(), String> {
    let got = || match value {
        Value::String(s) => format!("string \"{s}\""),
        Value::Array(_) => "a list".to_owned(),
        Value::Object(_) => "a mapping".to_owned(),
        other => other.to_string(),
    };
    let number = match (&param.ty, value) {
        (ParamType::Bool, Value::Bool(_)) => None,
        (ParamType::Int, Value::Number(n)) if n.is_i64() || n.is_u64() => n.as_f64(),
        (ParamType::Float, Value::Number(n)) => n.as_f64(),
        (ParamType::Str | ParamType::Path, Value::String(_)) => None,
        (ParamType::Map, Value::Object(_)) => None,
        (ParamType::Choice(options), Value::String(s)) => {
            if options.contains(&s.as_str()) {
                None
            } else {
                return Err(format!(
                    "must be one of {}, got \"{s}\"{}",
                    options.join(", "),
                    hint(nearest_name(s, options.iter().copied()))
                ));
            }
        }
        (ParamType::FloatList, Value::Array(items)) => {
            for item in items {
                let Some(x) = item.as_f64() else {
                    return Err(format!("must be a list of numbers, got an element {item}"));
                };
                check_range(param, x)?;
            }
            None
        }
        (ty, _) => {
            let article = if matches!(ty, ParamType::Int) {
                "an"
            } else {
                "a"
            };
            return Err(format!("must be {article} {}, got {}", ty.name(), got()));
        }
    };
    match number {
        Some(x) => check_range(param, x),
        None => Ok(()),
    }
}

fn check_range(param: &ParamSpec, x: f64) -> Result<(), String> {
    let below = param.min.is_some_and(|min| x < min);
    let above = param.max.is_some_and(|max| x > max);
    if below || above {
        let show = |b: Option<f64>| b.map_or("..".to_owned(), |v| v.to_string());
        return Err(format!(
            "= {x} is out of range [{}, {}]",
            show(param.min),
            show(param.max)
        ));
    }
    Ok(())
}

/// Resolves each declared input port to (producing node, output port), reporting problems.
fn check_inputs(
    node: &NodeDecl,
    spec: &OperatorSpec,
    file: &GraphFile,
    index: &HashMap<&str, usize>,
    specs: &[Option<&OperatorSpec>],
    output_kinds: &[Option<Vec<PortKind>>],
    diags: &mut Diagnostics,
) -> Vec<Option<(usize, usize)>> {
    let mut edges = vec![None; spec.inputs.len()];
    let id = &node.id;
    for decl in &node.inputs {
        let Some(port) = spec.input_index(&decl.port) else {
            let names: Vec<_> = spec.inputs.iter().map(|p| p.name).collect();
            let listing = if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            };
            diags.at(
                decl.port_pos,
                format!(
                    "node '{id}': operator '{}' has no input '{}'{} (inputs: {listing})",
                    spec.name,
                    decl.port,
                    hint(nearest_name(&decl.port, names.iter().copied()))
                ),
            );
            continue;
        };
        let Some((from, from_port)) = decl.source.split_once('.') else {
            diags.at(
                decl.source_pos,
                format!(
                    "node '{id}': input '{}' must be NODE.PORT, got '{}'",
                    decl.port, decl.source
                ),
            );
            continue;
        };
        let Some(&from_index) = index.get(from) else {
            let near = nearest_name(from, file.nodes.iter().map(|n| n.id.as_str()));
            diags.at(
                decl.source_pos,
                format!(
                    "node '{id}': input '{}' names unknown node '{from}'{}",
                    decl.port,
                    hint(near)
                ),
            );
            continue;
        };
        let Some(from_spec) = specs[from_index] else {
            continue;
        };
        let Some(out_port) = from_spec.output_index(from_port) else {
            let names: Vec<_> = from_spec.outputs.iter().map(|p| p.name).collect();
            let listing = if names.is_empty() {
                "none, it is a sink".to_owned()
            } else {
                names.join(", ")
            };
            diags.at(
                decl.source_pos,
                format!(
                    "node '{id}': input '{}' names unknown output '{}'{} (outputs of '{from}': {listing})",
                    decl.port,
                    decl.source,
                    hint(nearest_name(from_port, names.iter().copied()).map(|p| format!("{from}.{p}")).as_deref())
                ),
            );
            continue;
        };
        let produced = output_kinds[from_index]
            .as_ref()
            .and_then(|k| k.get(out_port))
            .copied()
            .unwrap_or(PortKind::Any);
        let expected = spec.inputs[port].kind;
        if !produced.feeds(expected) {
            diags.at(
                decl.source_pos,
                format!(
                    "node '{id}': input '{}' expects {expected}, but '{}' carries {produced}",
                    decl.port, decl.source
                ),
            );
            continue;
        }
        edges[port] = Some((from_index, out_port));
    }
    for (port, input) in spec.inputs.iter().enumerate() {
        let declared = node.inputs.iter().any(|d| d.port == input.name);
        if edges[port].is_none() && !input.optional && !declared {
            diags.at(
                node.id_pos,
                format!(
                    "node '{id}': required input '{}' ({}) is not connected",
                    input.name, input.kind
                ),
            );
        }
    }
    edges
}
