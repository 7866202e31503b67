//! Diagnostics of graph files: every problem, each with where and what.

use std::fmt;

/// Where a problem is: a position in a graph file, or a command-line override.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// `line` and `col` are 1-based.
    File {
        file: String,
        line: usize,
        col: usize,
    },
    /// A `--set node.param=value` argument.
    Override(String),
}

/// One problem found in a graph.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    pub location: Location,
    pub message: String,
}

impl fmt::Display for Diagnostic {
    /// `FILE:LINE:COL: error: MESSAGE`, or `--set ARG: error: MESSAGE`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            Location::File { file, line, col } => {
                write!(f, "{file}:{line}:{col}: error: {}", self.message)
            }
            Location::Override(arg) => write!(f, "--set {arg}: error: {}", self.message),
        }
    }
}

/// A position in the graph file being read (1-based line and column).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Pos {
    pub line: usize,
    pub col: usize,
}

/// Every problem found; a graph is usable only when this is empty.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Diagnostics {
    pub file: String,
    pub list: Vec<Diagnostic>,
    /// The `--set` arguments, in command-line order (their problems are listed in it).
    pub overrides: Vec<String>,
}

impl Diagnostics {
    pub fn new(file: &str) -> Self {
        Diagnostics {
            file: file.to_owned(),
            list: Vec::new(),
            overrides: Vec::new(),
        }
    }

    pub fn at(&mut self, pos: Pos, message: impl Into<String>) {
        self.list.push(Diagnostic {
            location: Location::File {
                file: self.file.clone(),
                line: pos.line,
                col: pos.col,
            },
            message: message.into(),
        });
    }

    pub fn on_override(&mut self, arg: &str, message: impl Into<String>) {
        self.list.push(Diagnostic {
            location: Location::Override(arg.to_owned()),
            message: message.into(),
        });
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Overrides first, in command-line order, then by position in the file, so the output
    /// reads top to bottom.
    pub fn sorted(mut self) -> Self {
        let overrides = std::mem::take(&mut self.overrides);
        self.list.sort_by_key(|d| match &d.location {
            Location::Override(arg) => (0, overrides.iter().position(|a| a == arg).unwrap_or(0), 0),
            Location::File { line, col, .. } => (1, *line, *col),
        });
        self.overrides = overrides;
        self
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in &self.list {
            writeln!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}
