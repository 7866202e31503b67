//! Graph, scene and experiment files go through one guarded YAML reader: alias bombs,
//! duplicate keys, oversized files and NUL bytes are refused with FILE:LINE:COL and exit 2.

mod common;
use common::*;
use std::time::Instant;

/// "Billion laughs": each level lists ten aliases of the one before (10^levels leaves).
fn laughs(levels: usize) -> String {
    let mut text = "l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n".to_owned();
    for i in 1..levels {
        let refs = vec![format!("*l{}", i - 1); 10].join(", ");
        text += &format!("l{i}: &l{i} [{refs}]\n");
    }
    text
}

const BOMB: &str =
    "aliases expand to more than 100000 nodes: refused (see the limits in docs/graph-files.md)";

#[test]
fn an_alias_bomb_graph_is_refused_by_check_and_run_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("version: 1\nname: bomb\n{}nodes: []\n", laughs(9));
    let g = write(dir.path(), "bomb.yaml", &text);
    for command in ["check", "run"] {
        let started = Instant::now();
        let out = flowgrasp(&[command, arg(&g)]);
        let took = started.elapsed();
        assert_eq!(out.status.code(), Some(2), "{command}: {}", stderr(&out));
        // Line 7 is level 4; its eighth alias (column 45) passes the limit.
        assert_eq!(stderr(&out), format!("{}:7:45: error: {BOMB}\n", arg(&g)));
        assert!(took.as_secs_f64() < 1.0, "{command} took {took:?}");
    }
}

#[test]
fn an_alias_bomb_scene_is_refused_by_sim_record() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(
        dir.path(),
        "bomb.yaml",
        &format!("name: bomb\n{}", laughs(9)),
    );
    let rec = dir.path().join("out.fgr");
    let started = Instant::now();
    let out = flowgrasp(&["sim", "record", "--scene", arg(&scene), "--out", arg(&rec)]);
    assert!(
        started.elapsed().as_secs_f64() < 1.0,
        "{:?}",
        started.elapsed()
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(
        stderr(&out),
        format!(
            "error: --scene is not usable: scene file {}: 6:45: {BOMB}\n",
            arg(&scene)
        )
    );
    assert!(!rec.exists());
}

#[test]
fn a_parameter_given_twice_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "a.txt", "0.000001 1 2 1\n");
    write(dir.path(), "b.txt", "0.000001 1 2 1\n");
    let g = write(
        dir.path(),
        "g.yaml",
        "version: 1\nname: dup\nnodes:\n  - id: replay\n    op: replay.text\n    params: { path: a.txt, speed: 0,\n              path: b.txt }\n  - id: n\n    op: sink.count\n    inputs: { in: replay.events }\n",
    );
    for command in ["check", "run"] {
        let out = flowgrasp(&[command, arg(&g)]);
        assert_eq!(out.status.code(), Some(2), "{command}");
        assert_eq!(
            stderr(&out),
            format!(
                "{}:7:15: error: node 'replay': duplicate key 'path' (first at line 6)\n",
                arg(&g)
            )
        );
    }
}

#[test]
fn a_second_nodes_list_is_refused_naming_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(
        dir.path(),
        "g.yaml",
        "version: 1\nname: dup\nnodes:\n  - id: a\n    op: sink.count\n    inputs: { in: b.events }\nname: again\nnodes: []\n",
    );
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(out.status.code(), Some(2));
    let f = arg(&g);
    assert_eq!(
        stderr(&out),
        format!(
            "{f}:7:1: error: duplicate key 'name' (first at line 2)\n{f}:8:1: error: duplicate key 'nodes' (first at line 3)\n"
        )
    );
}

#[test]
fn a_graph_over_the_size_or_node_limit_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let big = write(dir.path(), "big.yaml", &"#".repeat((1 << 20) + 1));
    let out = flowgrasp(&["check", arg(&big)]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "{}:1:1: error: cannot read the graph file: it is 1048577 bytes, over the limit of 1048576 bytes\n",
            arg(&big)
        )
    );
    let nodes: String = (0..10_001)
        .map(|i| format!("  - {{ id: n{i}, op: sink.count }}\n"))
        .collect();
    let many = write(
        dir.path(),
        "many.yaml",
        &format!("version: 1\nname: many\nnodes:\n{nodes}"),
    );
    let started = Instant::now();
    let out = flowgrasp(&["check", arg(&many)]);
    let took = started.elapsed();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "{}:10004:5: error: more than 10000 nodes: refused (see the limits in docs/graph-files.md)\n",
            arg(&many)
        )
    );
    assert!(took.as_secs_f64() < 1.0, "{took:?}");
}

#[test]
fn a_nul_byte_is_refused_where_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "g.yaml", "version: 1\nna\0me: x\nnodes: []\n");
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "{}:2:3: error: character U+0000 (NUL) at byte offset 13 is not allowed in YAML\n",
            arg(&g)
        )
    );
}

#[test]
fn a_set_value_that_is_not_a_number_names_node_and_parameter() {
    let out = flowgrasp(&[
        "check",
        "graphs/demo_replay.yaml",
        "--set",
        "replay.speed=.nan",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "--set replay.speed=.nan: error: node 'replay': parameter 'speed': numbers must be finite\n"
    );
}

#[test]
fn an_endless_file_is_refused_after_the_limit() {
    // /dev/zero reports no length: reading stops one byte past the limit.
    let out = flowgrasp(&["check", "/dev/zero"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "/dev/zero:1:1: error: cannot read the graph file: it is over the limit of 1048576 bytes\n"
    );
}
