//! What nodes contribute to a run's result: named JSON sections (written by `--report` as
//! top-level keys) and named text blocks (printed by `run` after its summary line). The
//! engine only stores and merges them; what they mean is the publishing plugin's business.
//!
//! A node publishes through the [`Results`] handle of its `BuildContext`, at any time and as
//! often as it likes: a later value under the same name replaces the earlier one, so a node
//! may publish its final figures when it finishes (a source when it returns `Done`, a sink
//! in `on_frontier(None)`).
//!
//! Merging is deterministic whatever the worker count: contributions are ordered by the
//! node's place in the graph (topological order), then by worker index, then by the order in
//! which the node first published each name. A section name belongs to the first publisher
//! in that order; the same name from a later node or worker is dropped with a warning. Text
//! blocks are all kept, in that order. Nodes that run on one worker (sources,
//! `Exchange::Single`) run on worker 0, so their contributions are never duplicated. In a
//! cluster, each process reports the contributions of its own workers.

use std::cell::RefCell;
use std::rc::Rc;

/// A named JSON section or text block from one node on one worker.
#[derive(Clone, Debug, PartialEq)]
pub struct Contribution {
    /// The node's index in the graph (topological order) and its id.
    pub node_index: usize,
    pub node: String,
    pub worker: usize,
    pub name: String,
    pub content: Content,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Content {
    Section(serde_json::Value),
    Text(String),
}

/// The handle a node publishes through (one per node and worker).
#[derive(Clone, Debug)]
pub struct Results {
    node_index: usize,
    node: String,
    worker: usize,
    store: Rc<RefCell<Vec<Contribution>>>,
}

impl Results {
    pub(crate) fn new(
        node_index: usize,
        node: &str,
        worker: usize,
        store: Rc<RefCell<Vec<Contribution>>>,
    ) -> Self {
        Results {
            node_index,
            node: node.to_owned(),
            worker,
            store,
        }
    }

    /// A handle that keeps what is published for inspection (tests of constructors).
    pub fn detached(node: &str) -> Self {
        Results::new(0, node, 0, Rc::default())
    }

    /// Publishes (or replaces) the JSON section `name`.
    pub fn section(&self, name: &str, value: serde_json::Value) {
        self.put(name, Content::Section(value));
    }

    /// Publishes (or replaces) the text block `name`.
    pub fn text(&self, name: &str, text: impl Into<String>) {
        self.put(name, Content::Text(text.into()));
    }

    fn put(&self, name: &str, content: Content) {
        let mut store = self.store.borrow_mut();
        let same = |c: &&mut Contribution| {
            c.node_index == self.node_index
                && c.worker == self.worker
                && c.name == name
                && std::mem::discriminant(&c.content) == std::mem::discriminant(&content)
        };
        match store.iter_mut().find(same) {
            Some(existing) => existing.content = content,
            None => store.push(Contribution {
                node_index: self.node_index,
                node: self.node.clone(),
                worker: self.worker,
                name: name.to_owned(),
                content,
            }),
        }
    }

    /// What this handle's store holds so far (for tests).
    pub fn published(&self) -> Vec<Contribution> {
        self.store.borrow().clone()
    }
}

/// A section of the merged result.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    pub name: String,
    /// The id of the node that published it.
    pub node: String,
    pub value: serde_json::Value,
}

/// A text block of the merged result.
#[derive(Clone, Debug, PartialEq)]
pub struct TextBlock {
    pub name: String,
    pub node: String,
    pub text: String,
}

/// Merges the contributions of every worker of a process (see the module doc for the order
/// and the rule for duplicate section names).
pub fn merge(mut all: Vec<Contribution>) -> (Vec<Section>, Vec<TextBlock>) {
    // Stable sort: the publication order within one node and worker is kept.
    all.sort_by_key(|c| (c.node_index, c.worker));
    let mut sections: Vec<Section> = Vec::new();
    let mut texts = Vec::new();
    for c in all {
        match c.content {
            Content::Section(value) => {
                if let Some(first) = sections.iter().find(|s| s.name == c.name) {
                    tracing::warn!(
                        "result section '{}' of node '{}' (worker {}) dropped: node '{}' published it first",
                        c.name,
                        c.node,
                        c.worker,
                        first.node
                    );
                    continue;
                }
                sections.push(Section {
                    name: c.name,
                    node: c.node,
                    value,
                });
            }
            Content::Text(text) => texts.push(TextBlock {
                name: c.name,
                node: c.node,
                text,
            }),
        }
    }
    (sections, texts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn later_values_replace_earlier_ones_of_the_same_node() {
        let r = Results::detached("cell");
        r.section("summary", json!({"n": 1}));
        r.text("table", "a");
        r.section("summary", json!({"n": 2}));
        r.text("table", "b");
        let published = r.published();
        assert_eq!(published.len(), 2);
        assert_eq!(published[0].content, Content::Section(json!({"n": 2})));
        assert_eq!(published[1].content, Content::Text("b".into()));
    }

    #[test]
    fn merge_orders_by_node_then_worker_and_keeps_the_first_section_of_a_name() {
        let store: Rc<RefCell<Vec<Contribution>>> = Rc::default();
        let late = Results::new(3, "late", 1, store.clone());
        let early_w1 = Results::new(1, "early", 1, store.clone());
        let early_w0 = Results::new(1, "early", 0, store.clone());
        late.section("timing", json!("late"));
        late.text("t", "from late");
        early_w1.section("timing", json!("early w1"));
        early_w0.text("t", "from early w0");
        early_w0.section("grasps", json!([]));
        early_w0.section("timing", json!("early w0"));
        let (sections, texts) = merge(store.borrow().clone());
        let names: Vec<(&str, &str)> = sections
            .iter()
            .map(|s| (s.name.as_str(), s.node.as_str()))
            .collect();
        assert_eq!(names, [("grasps", "early"), ("timing", "early")]);
        assert_eq!(sections[1].value, json!("early w0"));
        let texts: Vec<&str> = texts.iter().map(|t| t.text.as_str()).collect();
        assert_eq!(texts, ["from early w0", "from late"]);
    }
}
