//! Incremental connected components with differential dataflow: label propagation
//! (every node takes the smallest node id it can reach) inside `iterate`, as in
//! TIMELY_0_32.md. The dataflow runs on a timely worker of its own, on this thread, owned by
//! the operator core: node and edge insertions and retractions go in as updates, one round
//! per call, and only the labels that changed come back, so a cloud that grows or changes a
//! little costs little.

use differential_dataflow::input::{Input, InputSession};
use differential_dataflow::operators::Iterate;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use timely::WorkerConfig;
use timely::communication::allocator::Allocator;
use timely::communication::allocator::Thread;
use timely::dataflow::operators::probe::Handle;
use timely::worker::Worker;

type Node = u32;

pub struct IncrementalComponents {
    worker: Worker,
    nodes: InputSession<u64, Node, isize>,
    edges: InputSession<u64, (Node, Node), isize>,
    probe: Handle<u64>,
    changes: Rc<RefCell<Vec<((Node, Node), isize)>>>,
    /// (node, label) -> multiplicity, accumulated from the changes.
    state: HashMap<(Node, Node), isize>,
    round: u64,
}

impl Default for IncrementalComponents {
    fn default() -> Self {
        Self::new()
    }
}

impl IncrementalComponents {
    pub fn new() -> Self {
        let mut worker = Worker::new(
            WorkerConfig::default(),
            Allocator::Thread(Thread::default()),
            Some(std::time::Instant::now()),
        );
        let changes: Rc<RefCell<Vec<((Node, Node), isize)>>> = Rc::default();
        let sink = changes.clone();
        let mut probe = Handle::new();
        let (nodes, edges) = worker.dataflow::<u64, _, _>(|scope| {
            let (node_input, nodes) = scope.new_collection::<Node, isize>();
            let (edge_input, edges) = scope.new_collection::<(Node, Node), isize>();
            let initial = nodes.map(|n| (n, n));
            let labels = initial.clone().iterate(|inner_scope, inner| {
                let edges = edges.enter(inner_scope);
                let initial = initial.enter(inner_scope);
                inner
                    .join_map(edges, |_node, label, next| (*next, *label))
                    .concat(initial)
                    .reduce(|_node, labels, output| output.push((*labels[0].0, 1)))
            });
            labels
                .inspect(move |(pair, _time, diff)| sink.borrow_mut().push((*pair, *diff)))
                .probe_with(&mut probe);
            (node_input, edge_input)
        });
        IncrementalComponents {
            worker,
            nodes,
            edges,
            probe,
            changes,
            state: HashMap::new(),
            round: 0,
        }
    }

    pub fn insert_node(&mut self, n: Node) {
        self.nodes.insert(n);
    }

    pub fn remove_node(&mut self, n: Node) {
        self.nodes.remove(n);
    }

    /// An undirected edge (both directions go in).
    pub fn insert_edge(&mut self, a: Node, b: Node) {
        self.edges.insert((a, b));
        self.edges.insert((b, a));
    }

    pub fn remove_edge(&mut self, a: Node, b: Node) {
        self.edges.remove((a, b));
        self.edges.remove((b, a));
    }

    /// Runs the round of the updates given since the last call; returns every node's label.
    pub fn labels(&mut self) -> HashMap<Node, Node> {
        self.round += 1;
        self.nodes.advance_to(self.round);
        self.edges.advance_to(self.round);
        self.nodes.flush();
        self.edges.flush();
        let (probe, round) = (self.probe.clone(), self.round);
        self.worker.step_while(|| probe.less_than(&round));
        for (pair, diff) in self.changes.borrow_mut().drain(..) {
            let entry = self.state.entry(pair).or_insert(0);
            *entry += diff;
            if *entry == 0 {
                self.state.remove(&pair);
            }
        }
        self.state
            .iter()
            .filter(|entry| *entry.1 > 0)
            .map(|entry| *entry.0)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_update_with_insertions_and_retractions() {
        let mut cc = IncrementalComponents::new();
        for n in 0..5 {
            cc.insert_node(n);
        }
        cc.insert_edge(0, 1);
        cc.insert_edge(1, 2);
        cc.insert_edge(3, 4);
        let l = cc.labels();
        assert_eq!((l[&0], l[&1], l[&2], l[&3], l[&4]), (0, 0, 0, 3, 3));
        // Joining the components, then cutting the chain in the middle.
        cc.insert_edge(2, 3);
        let l = cc.labels();
        assert!((0..5).all(|n| l[&n] == 0));
        cc.remove_edge(1, 2);
        cc.remove_node(0);
        cc.remove_edge(0, 1);
        let l = cc.labels();
        assert_eq!(l.len(), 4);
        assert_eq!((l[&1], l[&2], l[&3], l[&4]), (1, 2, 2, 2));
        assert_eq!(cc.labels(), l);
    }
}

#[cfg(test)]
mod chain_tests {
    use super::*;

    #[test]
    fn long_chain_converges() {
        let mut cc = IncrementalComponents::new();
        for n in 0..20 {
            cc.insert_node(n);
        }
        for n in 0..19 {
            cc.insert_edge(n, n + 1);
        }
        let l = cc.labels();
        let mut v: Vec<_> = l.into_iter().collect();
        v.sort();
        assert!(v.iter().all(|(_, label)| *label == 0), "{v:?}");
    }
}
