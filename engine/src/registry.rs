//! The operator registry: every operator, source and sink known by name.

use crate::spec::OperatorSpec;
use std::collections::BTreeMap;

/// Operators by name. Plugin crates add theirs with `register(spec)`; the CLI, the graph
/// checker and the builder look them up here.
#[derive(Default)]
pub struct Registry {
    specs: BTreeMap<&'static str, OperatorSpec>,
}

impl Registry {
    pub fn new() -> Self {
        Registry::default()
    }

    /// Adds an operator. A second registration under the same name replaces the first.
    pub fn register(&mut self, spec: OperatorSpec) -> &mut Self {
        self.specs.insert(spec.name, spec);
        self
    }

    pub fn get(&self, name: &str) -> Option<&OperatorSpec> {
        self.specs.get(name)
    }

    /// All operators, sorted by name.
    pub fn iter(&self) -> impl Iterator<Item = &OperatorSpec> {
        self.specs.values()
    }

    pub fn len(&self) -> usize {
        self.specs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// The known name closest to `name`, if it is close enough to be a likely typo.
    pub fn nearest(&self, name: &str) -> Option<&'static str> {
        nearest_name(name, self.specs.keys().copied())
    }
}

/// The candidate closest to `name` by edit distance, if within a third of its length (at
/// least 2 edits), or the one containing `name` as a prefix.
pub fn nearest_name<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let limit = (name.len() / 3).max(2);
    candidates
        .into_iter()
        .map(|c| (strsim::damerau_levenshtein(name, c), c))
        .filter(|(d, c)| *d <= limit || c.starts_with(name))
        .min()
        .map(|(_, c)| c)
}
