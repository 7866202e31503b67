//! `flowgrasp check` on loops: a cycle passes only through a feedback edge, and the mapping
//! form of an input is checked key by key, each problem at its position.

mod common;
use common::*;

/// Three ROI filters in a ring; `closing` is how `a` takes `c`'s events.
fn ring(closing: &str) -> String {
    format!(
        "version: 1\nname: ring\nnodes:\n  - id: a\n    op: filter.roi\n    inputs: {{ events: {closing} }}\n  - id: b\n    op: filter.roi\n    inputs: {{ events: a.events }}\n  - id: c\n    op: filter.roi\n    inputs: {{ events: b.events }}\n  - id: n\n    op: sink.count\n    inputs: {{ in: c.events }}\n"
    )
}

#[test]
fn a_cycle_without_feedback_names_every_node_and_the_input_that_closes_it() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "g.yaml", &ring("c.events"));
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "{}:6:23: error: cycle a -> b -> c -> a: mark one input of the cycle as feedback\n",
            arg(&g)
        )
    );
}

#[test]
fn a_cycle_through_a_feedback_edge_checks_ok() {
    let dir = tempfile::tempdir().unwrap();
    for closing in [
        "{ from: c.events, feedback: true }",
        "{ from: c.events, feedback: true, delay_us: 10000 }",
    ] {
        let g = write(dir.path(), "g.yaml", &ring(closing));
        let out = flowgrasp(&["check", arg(&g)]);
        assert_eq!(out.status.code(), Some(0), "{closing}: {}", stderr(&out));
        assert_eq!(stdout(&out), format!("{}: ok (4 nodes)\n", arg(&g)));
    }
    // The mapping form without feedback is a plain edge: the cycle is still an error.
    let g = write(
        dir.path(),
        "g.yaml",
        &ring("{ from: c.events, feedback: false }"),
    );
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(
        stderr(&out),
        format!(
            "{}:6:31: error: cycle a -> b -> c -> a: mark one input of the cycle as feedback\n",
            arg(&g)
        )
    );
}

#[test]
fn bad_feedback_inputs_are_reported_at_their_keys_and_values() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "e.txt", "0.000001 1 1 1\n"); // the source's input exists
    let text = "version: 1\nname: bad\nnodes:\n  - id: src\n    op: replay.text\n    params: { path: e.txt }\n  - id: a\n    op: filter.roi\n    inputs: { events: { from: src.events, feedbak: true } }\n  - id: b\n    op: filter.roi\n    inputs: { events: { from: a.events, feedback: yes } }\n  - id: c\n    op: filter.roi\n    inputs: { events: { from: b.events, feedback: true, delay_us: 0 } }\n  - id: d\n    op: filter.roi\n    inputs: { events: { from: c.events, delay_us: 5 } }\n  - id: e\n    op: filter.roi\n    inputs: { events: { feedback: true } }\n  - id: f\n    op: filter.roi\n    inputs: { events: [a.events] }\n";
    let g = write(dir.path(), "g.yaml", text);
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(out.status.code(), Some(2));
    let f = arg(&g);
    let expected = [
        "7:9: error: node 'a': required input 'events' (events) is not connected",
        "9:43: error: node 'a': unknown key 'feedbak' in input 'events' (did you mean 'feedback'?); expected one of from, feedback, delay_us",
        "10:9: error: node 'b': required input 'events' (events) is not connected",
        "12:51: error: node 'b': input 'events': 'feedback' must be true or false",
        "13:9: error: node 'c': required input 'events' (events) is not connected",
        "15:67: error: node 'c': input 'events': 'delay_us' must be a whole number of microseconds >= 1",
        "16:9: error: node 'd': required input 'events' (events) is not connected",
        "18:41: error: node 'd': input 'events': 'delay_us' needs 'feedback: true'",
        "19:9: error: node 'e': required input 'events' (events) is not connected",
        "21:23: error: node 'e': input 'events' without 'from: NODE.PORT'",
        "22:9: error: node 'f': required input 'events' (events) is not connected",
        "24:23: error: node 'f': input 'events' must be NODE.PORT or { from: NODE.PORT, feedback: true }",
    ];
    let expected: String = expected.iter().map(|l| format!("{f}:{l}\n")).collect();
    assert_eq!(stderr(&out), expected);
}
