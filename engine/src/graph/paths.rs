//! A graph may not write what it reads: an output path that resolves to an input path of
//! the same graph would be emptied before it is read.

use super::check::at_param;
use super::diag::Diagnostics;
use super::model::{GraphFile, NodeDecl};
use crate::spec::OperatorSpec;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// One path parameter of a node, resolved to the file it names.
struct NamedPath<'a> {
    node: &'a NodeDecl,
    param: &'static str,
    shown: String,
    file: PathBuf,
}

/// Reports every output path that names an input of the graph, naming both nodes.
pub(super) fn check_outputs_against_inputs(
    file: &GraphFile,
    specs: &[Option<&OperatorSpec>],
    params: &[Map<String, Value>],
    diags: &mut Diagnostics,
) {
    let mut inputs = Vec::new();
    let mut outputs = Vec::new();
    for ((node, spec), params) in file.nodes.iter().zip(specs).zip(params) {
        let Some(spec) = spec else { continue };
        for p in &spec.params {
            let (Some(role), Some(path)) = (p.role, params.get(p.name).and_then(Value::as_str))
            else {
                continue;
            };
            // Paths that break their own rule are reported by those rules alone.
            if path == "-" || role.problem(Path::new(path)).is_some() {
                continue;
            }
            let Some(resolved) = canonical(Path::new(path)) else {
                continue;
            };
            let named = NamedPath {
                node,
                param: p.name,
                shown: path.to_owned(),
                file: resolved,
            };
            if role.is_input() {
                inputs.push(named);
            } else {
                outputs.push(named);
            }
        }
    }
    for out in &outputs {
        let Some(input) = inputs.iter().find(|i| i.file == out.file) else {
            continue;
        };
        let message = format!(
            "node '{}': parameter '{}' would overwrite {}, the input of node '{}' (parameter '{}')",
            out.node.id, out.param, out.shown, input.node.id, input.param
        );
        match out.node.params.iter().find(|d| d.key == out.param) {
            Some(decl) => at_param(diags, decl, decl.value_pos, message),
            None => diags.at(out.node.id_pos, message),
        }
    }
}

/// The absolute path without `..` or links; a file not yet written is named through its
/// folder. `None` when even the folder does not exist (the path rules report that).
fn canonical(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = path.canonicalize() {
        return Some(p);
    }
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(parent.canonicalize().ok()?.join(name))
}
