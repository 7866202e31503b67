//! Every graph shipped in graphs/ checks clean against the registry.

mod common;
use common::*;

#[test]
fn every_shipped_graph_checks_ok() {
    let mut graphs: Vec<_> = std::fs::read_dir("graphs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    graphs.sort();
    assert!(graphs.len() >= 2, "{graphs:?}");
    for graph in graphs {
        let out = flowgrasp(&["check", arg(&graph)]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(stdout(&out).starts_with(&format!("{}: ok (", graph.display())));
    }
}
