//! Graph files: YAML that wires operators into a dataflow. Parsing keeps positions,
//! checking collects every problem as `FILE:LINE:COL: error: MESSAGE`.

mod check;
mod cycles;
mod diag;
mod hash;
mod input_entry;
pub mod limits;
mod model;
mod overrides;
mod parse;
mod paths;
mod rules;
mod yaml;

pub use diag::{Diagnostic, Diagnostics, Location, Pos};
pub use hash::fnv1a;
pub use input_entry::DEFAULT_FEEDBACK_DELAY_US;
pub use model::{GraphFile, InputDecl, NodeDecl, ParamDecl};

use crate::payload::PortKind;
use crate::registry::Registry;
use std::path::{Path, PathBuf};

/// A checked graph, nodes in a topological order (producers before consumers, feedback
/// edges aside).
#[derive(Clone, Debug)]
pub struct ValidatedGraph {
    pub name: String,
    /// The graph file's name as given (for messages).
    pub file: String,
    /// Directory against which relative paths were resolved.
    pub base_dir: PathBuf,
    pub nodes: Vec<ValidNode>,
    /// Stable hash of the graph text after overrides.
    pub hash: u64,
}

/// One node of a checked graph.
#[derive(Clone, Debug)]
pub struct ValidNode {
    pub id: String,
    /// Registered operator name.
    pub op: &'static str,
    /// Parameters with defaults filled in and paths resolved.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// Per declared input port: (index of the producing node in `nodes`, its output port).
    pub inputs: Vec<Option<(usize, usize)>>,
    /// Per declared input port: `Some(delay µs)` when it is a feedback edge. The producer
    /// of a feedback input may come after the node in `nodes`.
    pub feedback: Vec<Option<u64>>,
    pub output_kinds: Vec<PortKind>,
}

impl ValidatedGraph {
    pub fn node(&self, id: &str) -> Option<&ValidNode> {
        self.nodes.iter().find(|n| n.id == id)
    }
}

pub use yaml::{YamlProblem, read_file as read_yaml_file};

/// Parses YAML text into JSON the way graph files are read, within the same limits (for the
/// other YAML files: scene files, experiment sets). Errors are `LINE:COL: MESSAGE`.
pub fn yaml_to_json(text: &str) -> Result<serde_json::Value, String> {
    parse::text_to_json(text).map_err(|p| p.to_string())
}

/// Parses and checks graph text. `file` names it in diagnostics; relative paths in
/// parameters resolve against `base_dir`.
pub fn load_str(
    text: &str,
    file: &str,
    base_dir: &Path,
    registry: &Registry,
    overrides: &[String],
) -> Result<ValidatedGraph, Diagnostics> {
    let mut diags = Diagnostics::new(file);
    diags.overrides = overrides.to_vec();
    let mut graph = parse::parse(text, &mut diags);
    overrides::apply(&mut graph, overrides, &mut diags);
    let checked = check::check(&graph, registry, base_dir, &mut diags);
    match checked {
        Some(graph) if diags.is_empty() => Ok(graph),
        _ => Err(diags.sorted()),
    }
}

/// Reads, parses and checks a graph file; relative paths resolve against its directory.
pub fn load(
    path: &Path,
    registry: &Registry,
    overrides: &[String],
) -> Result<ValidatedGraph, Diagnostics> {
    let file = path.display().to_string();
    let text = yaml::read_file(path).map_err(|e| {
        let mut diags = Diagnostics::new(&file);
        diags.list.push(Diagnostic {
            location: Location::File {
                file: file.clone(),
                line: 1,
                col: 1,
            },
            message: format!("cannot read the graph file: {e}"),
        });
        diags
    })?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_str(&text, &file, &base_dir, registry, overrides)
}
