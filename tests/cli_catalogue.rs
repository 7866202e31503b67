//! `flowgrasp operators` and `flowgrasp describe`.

mod common;
use common::*;

#[test]
fn describe_shows_ports_parameters_and_exchange() {
    let out = flowgrasp(&["describe", "filter.roi"]);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(
        stdout(&out),
        "filter.roi (operator): keep the events inside a rectangle of the sensor (crop)

inputs:
  events         events       events

outputs:
  events         events       the events inside the rectangle

parameters:
  x              int          default 0, range [0, 65535]: left edge of the rectangle, pixels
  y              int          default 0, range [0, 65535]: top edge of the rectangle, pixels
  width          int          default 65535, range [0, 65535]: width of the rectangle, pixels
  height         int          default 65535, range [0, 65535]: height of the rectangle, pixels
  translate      bool         default false: shift kept events so the rectangle starts at (0, 0)

exchange: pipeline (each worker processes its own batches); input delivered as batches arrive
"
    );
}

#[test]
fn describe_of_an_unknown_operator_suggests_the_nearest() {
    let out = flowgrasp(&["describe", "filter.rio"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "error: unknown operator 'filter.rio' (did you mean 'filter.roi'?)\n"
    );
}

#[test]
fn operators_lists_sources_operators_and_sinks_sorted() {
    let out = flowgrasp(&["operators"]);
    assert_eq!(out.status.code(), Some(0));
    let text = stdout(&out);
    let rows: Vec<(&str, &str)> = text
        .lines()
        .map(|l| {
            let mut cols = l.split_whitespace();
            (cols.next().unwrap_or(""), cols.next().unwrap_or(""))
        })
        .collect();
    for expected in [
        ("filter.polarity", "operator"),
        ("filter.roi", "operator"),
        ("window.tumbling", "operator"),
        ("window.sliding", "operator"),
        ("replay.text", "source"),
        ("replay.csv", "source"),
        ("replay.native", "source"),
        ("replay.file", "source"),
        ("record", "sink"),
        ("sink.jsonl", "sink"),
        ("sink.count", "sink"),
    ] {
        assert!(
            rows.contains(&expected),
            "{expected:?} missing from\n{text}"
        );
    }
    let names: Vec<&str> = rows.iter().map(|r| r.0).collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted);
}

#[test]
fn bad_usage_exits_with_2() {
    let out = flowgrasp(&["run"]);
    assert_eq!(out.status.code(), Some(2));
    let out = flowgrasp(&["run", "graphs/demo_replay.yaml", "-w", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let out = flowgrasp(&[
        "run",
        "graphs/demo_replay.yaml",
        "--processes",
        "2",
        "--hosts",
        "/nonexistent/hosts",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "error: /nonexistent/hosts: cannot read: No such file or directory (os error 2)\n"
    );
}

#[test]
fn the_report_holds_per_node_figures() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r.json");
    let out = flowgrasp(&["run", "graphs/demo_replay.yaml", "--report", arg(&report)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["ok"], true);
    assert_eq!(r["events"], 63000);
    assert_eq!(r["event_time_us"], 999985);
    let nodes = r["nodes"].as_array().unwrap();
    let ids: Vec<&str> = nodes.iter().map(|n| n["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["replay", "on", "crop", "windows", "rates", "total"]);
    assert_eq!(
        (
            nodes[1]["items_in"].as_u64(),
            nodes[1]["items_out"].as_u64()
        ),
        (Some(63000), Some(31485))
    );
    assert_eq!(
        (
            nodes[2]["items_in"].as_u64(),
            nodes[2]["items_out"].as_u64()
        ),
        (Some(31485), Some(27477))
    );
}
