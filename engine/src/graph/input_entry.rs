//! One entry under a node's `inputs`: the plain `port: node.port`, or the mapping form
//! `port: { from: node.port, feedback: true, delay_us: N }` that declares a feedback edge.

use super::diag::Diagnostics;
use super::model::InputDecl;
use super::parse::{key_str, pos, scalar_string};
use saphyr::{MarkedYaml, Scalar, YamlData};

const INPUT_KEYS: &[&str] = &["from", "feedback", "delay_us"];

/// The delay of a feedback edge when `delay_us` is not given: one microsecond, the least
/// that lets the loop progress. A device at time T then sees every record stamped before T
/// (docs/graph-files.md).
pub const DEFAULT_FEEDBACK_DELAY_US: u64 = 1;

/// Reads the value of input `port` of node `id`; problems go to `diags`.
pub(super) fn parse_input_entry(
    id: &str,
    port: &str,
    key: &MarkedYaml,
    value: &MarkedYaml,
    diags: &mut Diagnostics,
) -> Option<InputDecl> {
    let plain = |source: String| InputDecl {
        port: port.to_owned(),
        port_pos: pos(key),
        source,
        source_pos: pos(value),
        feedback: None,
    };
    match &value.data {
        YamlData::Mapping(_) => parse_mapping(id, port, key, value, diags),
        _ => match scalar_string(value) {
            Some(source) => Some(plain(source)),
            None => {
                diags.at(
                    pos(value),
                    format!("node '{id}': input '{port}' must be NODE.PORT or {{ from: NODE.PORT, feedback: true }}"),
                );
                None
            }
        },
    }
}

fn parse_mapping(
    id: &str,
    port: &str,
    key: &MarkedYaml,
    value: &MarkedYaml,
    diags: &mut Diagnostics,
) -> Option<InputDecl> {
    let YamlData::Mapping(map) = &value.data else {
        return None;
    };
    let before = diags.list.len();
    let mut source = None;
    let mut feedback = false;
    let mut delay = None;
    for (k, v) in map.iter() {
        match key_str(k) {
            Some("from") => match scalar_string(v) {
                Some(s) => source = Some((s, pos(v))),
                None => diags.at(
                    pos(v),
                    format!("node '{id}': input '{port}': 'from' must be NODE.PORT"),
                ),
            },
            Some("feedback") => match &v.data {
                YamlData::Value(Scalar::Boolean(b)) => feedback = *b,
                _ => diags.at(
                    pos(v),
                    format!("node '{id}': input '{port}': 'feedback' must be true or false"),
                ),
            },
            Some("delay_us") => match &v.data {
                YamlData::Value(Scalar::Integer(n)) if *n >= 1 => delay = Some((*n as u64, pos(k))),
                _ => diags.at(
                    pos(v),
                    format!(
                        "node '{id}': input '{port}': 'delay_us' must be a whole number of microseconds >= 1"
                    ),
                ),
            },
            Some(other) => {
                let hint = crate::registry::nearest_name(other, INPUT_KEYS.iter().copied())
                    .map(|n| format!(" (did you mean '{n}'?)"))
                    .unwrap_or_default();
                diags.at(
                    pos(k),
                    format!(
                        "node '{id}': unknown key '{other}' in input '{port}'{hint}; expected one of {}",
                        INPUT_KEYS.join(", ")
                    ),
                )
            }
            None => diags.at(
                pos(k),
                format!("node '{id}': keys of input '{port}' must be strings"),
            ),
        }
    }
    if let (Some((_, at)), false) = (delay, feedback) {
        diags.at(
            at,
            format!("node '{id}': input '{port}': 'delay_us' needs 'feedback: true'"),
        );
    }
    let Some((source, source_pos)) = source else {
        if !map.iter().any(|(k, _)| key_str(k) == Some("from")) {
            diags.at(
                pos(value),
                format!("node '{id}': input '{port}' without 'from: NODE.PORT'"),
            );
        }
        return None;
    };
    if diags.list.len() > before {
        return None;
    }
    Some(InputDecl {
        port: port.to_owned(),
        port_pos: pos(key),
        source,
        source_pos,
        feedback: feedback.then(|| delay.map_or(DEFAULT_FEEDBACK_DELAY_US, |(d, _)| d)),
    })
}
