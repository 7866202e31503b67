//! `flowgrasp check`: every problem of a bad graph, each as FILE:LINE:COL: error: MESSAGE.

mod common;
use common::*;

#[test]
fn every_problem_of_a_bad_graph_is_reported_with_its_position() {
    let out = flowgrasp(&["check", "tests/graphs/bad_everything.yaml"]);
    assert_eq!(out.status.code(), Some(2));
    let f = "tests/graphs/bad_everything.yaml";
    let expected = [
        "6:44: error: node 'replay': unknown parameter 'sped' for operator 'replay.text' (did you mean 'speed'?)",
        "8:9: error: node 'on': unknown operator 'filter.polarty' (did you mean 'filter.polarity'?)",
        "12:23: error: node 'crop': input 'events' names unknown node 'replya' (did you mean 'replay'?)",
        "13:18: error: node 'crop': parameter 'x' = -4 is out of range [0, 65535]",
        "13:29: error: node 'crop': parameter 'width' must be an int, got string \"wide\"",
        "13:48: error: node 'crop': parameter 'translate' must be a bool, got string \"yes\"",
        "14:9: error: duplicate node id 'crop' (first defined at line 10)",
        "14:9: error: node 'crop': required input 'events' (events) is not connected",
        "16:15: error: node 'crop': operator 'filter.roi' has no input 'evnts' (did you mean 'events'?) (inputs: events)",
        "19:23: error: node 'win': input 'events' names unknown output 'replay.counts' (outputs of 'replay': events)",
        "20:26: error: node 'win': parameter 'length_us' = 0 is out of range [1, 1000000000000]",
        "23:23: error: node 'kinds': input 'events' expects events, but 'win.counts' carries records",
        "24:9: error: node 'dangling': required input 'events' (events) is not connected",
        "26:21: error: node 'dangling': parameter 'keep' must be one of on, off, got \"both\"",
        "29:23: error: cycle a -> b -> a: mark one input of the cycle as feedback",
    ];
    let expected: String = expected
        .iter()
        .map(|line| format!("{f}:{line}\n"))
        .collect();
    assert_eq!(stderr(&out), expected);
}

#[test]
fn yaml_syntax_error_names_its_position() {
    let out = flowgrasp(&["check", "tests/graphs/bad_yaml.yaml"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "tests/graphs/bad_yaml.yaml:6:7: error: YAML syntax: while parsing a flow mapping, did not find expected ',' or '}'\n"
    );
}

#[test]
fn a_good_graph_checks_ok() {
    let out = flowgrasp(&["check", "graphs/demo_replay.yaml"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stdout(&out), "graphs/demo_replay.yaml: ok (6 nodes)\n");
}

#[test]
fn structure_errors_top_level_and_node_keys() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "g.yaml", "version: 2\nname: x\nnodez: []\n");
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(out.status.code(), Some(2));
    let f = arg(&g);
    assert_eq!(
        stderr(&out),
        format!(
            "{f}:1:1: error: missing 'nodes'\n{f}:1:10: error: unsupported graph version 2: this flowgrasp reads version 1\n{f}:3:1: error: unknown key 'nodez' in the graph (did you mean 'nodes'?); expected one of version, name, nodes\n"
        )
    );
}

#[test]
fn missing_required_parameter_and_bad_reference() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(
        dir.path(),
        "g.yaml",
        "version: 1\nname: x\nnodes:\n  - id: src\n    op: replay.text\n  - id: n\n    op: sink.count\n    inputs: { in: src }\n",
    );
    let out = flowgrasp(&["check", arg(&g)]);
    let f = arg(&g);
    assert_eq!(
        stderr(&out),
        format!(
            "{f}:4:9: error: node 'src': missing required parameter 'path' (event file) of operator 'replay.text'\n\
             {f}:8:19: error: node 'n': input 'in' must be NODE.PORT, got 'src'\n"
        )
    );
}

#[test]
fn unknown_set_keys_are_usage_errors() {
    let out = flowgrasp(&[
        "run",
        "graphs/demo_replay.yaml",
        "--set",
        "crop.widht=3",
        "--set",
        "crap.x=1",
        "--set",
        "oops",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "--set crop.widht=3: error: node 'crop': unknown parameter 'widht' for operator 'filter.roi' (did you mean 'width'?)\n\
         --set crap.x=1: error: unknown node 'crap' (did you mean 'crop'?)\n\
         --set oops: error: expected NODE.PARAM=VALUE\n"
    );
}

#[test]
fn set_values_are_type_checked() {
    let out = flowgrasp(&["check", "graphs/demo_replay.yaml", "--set", "crop.x=left"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "--set crop.x=left: error: node 'crop': parameter 'x' must be an int, got string \"left\"\n"
    );
}

#[test]
fn missing_graph_file() {
    let out = flowgrasp(&["run", "graphs/no_such_graph.yaml"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "graphs/no_such_graph.yaml:1:1: error: cannot read the graph file: No such file or directory (os error 2)\n"
    );
}
