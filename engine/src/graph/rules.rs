//! The parameter rules beyond type and range, applied once a node's parameters are well
//! typed: what each path names (its role) and the operator's own validator.

use super::check::{at_param, check_params};
use super::diag::Diagnostics;
use super::model::NodeDecl;
use crate::spec::{OperatorSpec, ParamProblem};
use serde_json::{Map, Value};
use std::path::Path;

/// The node's parameters (defaults filled in, paths resolved), every problem reported.
pub(super) fn checked_params(
    node: &NodeDecl,
    spec: &OperatorSpec,
    base_dir: &Path,
    diags: &mut Diagnostics,
) -> Map<String, Value> {
    let before = diags.list.len();
    let params = check_params(node, spec, base_dir, diags);
    if diags.list.len() > before {
        return params; // the rules read well-typed parameters only
    }
    let mut problems: Vec<ParamProblem> = spec
        .params
        .iter()
        .filter_map(|p| {
            let path = params.get(p.name)?.as_str().filter(|s| *s != "-")?;
            let message = p.role?.problem(Path::new(path))?;
            Some(ParamProblem::new(p.name, message))
        })
        .collect();
    if problems.is_empty() {
        if let Some(validator) = &spec.validator {
            problems = validator(&params, base_dir);
        }
    }
    for problem in problems {
        report(node, &problem, diags);
    }
    params
}

/// At the parameter's value (or its `--set`), or at the node when it was left to its default.
fn report(node: &NodeDecl, problem: &ParamProblem, diags: &mut Diagnostics) {
    let message = if problem.param.is_empty() {
        format!("node '{}': parameters {}", node.id, problem.message)
    } else {
        format!("node '{}': {problem}", node.id)
    };
    match node.params.iter().find(|d| d.key == problem.param) {
        Some(decl) => at_param(diags, decl, decl.value_pos, message),
        None => diags.at(node.id_pos, message),
    }
}
