//! `--set node.param=value`: overrides applied to a parsed graph before it is checked.

use super::diag::Diagnostics;
use super::model::{GraphFile, ParamDecl};
use super::parse::text_to_json;
use crate::registry::nearest_name;

/// Applies each override; problems (malformed argument, unknown node, bad value) are
/// reported against the argument. Unknown parameter names are reported by the checker.
pub fn apply(file: &mut GraphFile, overrides: &[String], diags: &mut Diagnostics) {
    for arg in overrides {
        let Some((target, text)) = arg.split_once('=') else {
            diags.on_override(arg, "expected NODE.PARAM=VALUE");
            continue;
        };
        let Some((node_id, key)) = target.split_once('.') else {
            diags.on_override(arg, "expected NODE.PARAM=VALUE");
            continue;
        };
        let Some(node) = file.nodes.iter_mut().find(|n| n.id == node_id) else {
            let near = nearest_name(node_id, file.nodes.iter().map(|n| n.id.as_str()))
                .map(|n| format!(" (did you mean '{n}'?)"))
                .unwrap_or_default();
            diags.on_override(arg, format!("unknown node '{node_id}'{near}"));
            continue;
        };
        let value = match text_to_json(text) {
            Ok(value) => value,
            Err(problem) => {
                let message = format!("node '{node_id}': parameter '{key}': {}", problem.message);
                diags.on_override(arg, message);
                continue;
            }
        };
        let decl = ParamDecl {
            key: key.to_owned(),
            key_pos: node.id_pos,
            value,
            value_pos: node.id_pos,
            from_override: Some(arg.clone()),
        };
        match node.params.iter_mut().find(|p| p.key == key) {
            Some(existing) => *existing = decl,
            None => node.params.push(decl),
        }
    }
}
