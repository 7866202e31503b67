//! The order the builder creates nodes in, and the cycle rule: a cycle is allowed only
//! through a feedback edge (an input declared `feedback: true`), which the order ignores.

use super::diag::Diagnostics;
use super::model::{GraphFile, NodeDecl};
use crate::spec::OperatorSpec;
use std::collections::BTreeSet;

/// Per input port of `spec`: the feedback delay when the connected input is declared as
/// feedback. Any input may be (operator or device alike): the delay is what the builder's
/// loop variable adds, so the consumer needs nothing special.
pub(super) fn feedback_ports(
    node: &NodeDecl,
    spec: Option<&OperatorSpec>,
    edges: &[Option<(usize, usize)>],
) -> Vec<Option<u64>> {
    let Some(spec) = spec else {
        return Vec::new();
    };
    let mut delays = vec![None; spec.inputs.len()];
    for decl in &node.inputs {
        if let Some(port) = spec.input_index(&decl.port)
            && edges.get(port).is_some_and(Option::is_some)
        {
            delays[port] = decl.feedback;
        }
    }
    delays
}

/// Kahn's algorithm over the edges that are not feedback, taking ready nodes in file order
/// so the order is deterministic. Nodes left over lie on or behind a cycle without a
/// feedback edge; one cycle is reported per strongly connected group, at the input that
/// closes it (into the cycle's first node in the file).
pub(super) fn topological_order(
    file: &GraphFile,
    edges: &[Vec<Option<(usize, usize)>>],
    feedback: &[Vec<Option<u64>>],
    diags: &mut Diagnostics,
) -> Vec<usize> {
    let forward = forward_edges(edges, feedback);
    let n = file.nodes.len();
    let mut consumers: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut pending: Vec<usize> = vec![0; n];
    for (to, inputs) in forward.iter().enumerate() {
        for from in inputs {
            consumers[*from].push(to);
            pending[to] += 1;
        }
    }
    let mut ready: BTreeSet<usize> = (0..n).filter(|&i| pending[i] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(i) = ready.pop_first() {
        order.push(i);
        for &c in &consumers[i] {
            pending[c] -= 1;
            if pending[c] == 0 {
                ready.insert(c);
            }
        }
    }
    let mut reported = vec![false; n];
    for start in 0..n {
        if pending[start] == 0 || reported[start] {
            continue;
        }
        reported[start] = true;
        // A node behind a cycle (downstream of it) walks up into a cycle already reported.
        if let Some(cycle) = find_cycle(start, &forward, &pending)
            && !cycle.iter().any(|&i| reported[i] && i != start)
        {
            for &i in &cycle {
                reported[i] = true;
            }
            report_cycle(file, &cycle, diags);
        }
    }
    order
}

/// Per node, the producers of its inputs that are not feedback edges.
fn forward_edges(
    edges: &[Vec<Option<(usize, usize)>>],
    feedback: &[Vec<Option<u64>>],
) -> Vec<Vec<usize>> {
    edges
        .iter()
        .enumerate()
        .map(|(node, inputs)| {
            inputs
                .iter()
                .enumerate()
                .filter(|(port, _)| {
                    feedback
                        .get(node)
                        .and_then(|f| f.get(*port))
                        .is_none_or(Option::is_none)
                })
                .filter_map(|(_, edge)| edge.map(|(from, _)| from))
                .collect()
        })
        .collect()
}

/// `cycle a -> b -> a: mark one input of the cycle as feedback`, starting at the cycle's
/// first node in the file and placed at that node's input from the last one.
fn report_cycle(file: &GraphFile, cycle: &[usize], diags: &mut Diagnostics) {
    let Some(&first) = cycle.iter().min() else {
        return;
    };
    let at = cycle.iter().position(|&i| i == first).unwrap_or(0);
    let rotated: Vec<usize> = cycle[at..].iter().chain(&cycle[..at]).copied().collect();
    let mut path: Vec<&str> = rotated.iter().map(|&i| file.nodes[i].id.as_str()).collect();
    path.push(&file.nodes[first].id);
    let last = &file.nodes[*rotated.last().unwrap_or(&first)].id;
    let node = &file.nodes[first];
    let closing = node
        .inputs
        .iter()
        .find(|d| d.feedback.is_none() && d.source.split_once('.').is_some_and(|(n, _)| n == last))
        .map_or(node.id_pos, |d| d.source_pos);
    diags.at(
        closing,
        format!(
            "cycle {}: mark one input of the cycle as feedback",
            path.join(" -> ")
        ),
    );
}

/// A cycle upstream of the blocked node `start`, as node indices in data-flow order. Every
/// blocked node has a blocked producer, so walking upstream through blocked producers must
/// repeat a node.
fn find_cycle(start: usize, forward: &[Vec<usize>], pending: &[usize]) -> Option<Vec<usize>> {
    let mut path = vec![start];
    let mut seen = vec![usize::MAX; forward.len()];
    seen[start] = 0;
    let mut current = start;
    loop {
        let next = forward[current].iter().copied().find(|&f| pending[f] > 0)?;
        if seen[next] != usize::MAX {
            let mut cycle = path[seen[next]..].to_vec();
            cycle.reverse(); // upstream walk -> data-flow order
            return Some(cycle);
        }
        seen[next] = path.len();
        path.push(next);
        current = next;
    }
}
