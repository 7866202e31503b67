//! The closed loop (sim.cell -> sequencer -> back to the cell over a feedback edge) gives
//! byte-identical metrics and the same report sections (grasps, summary, sequence) for one
//! worker, two workers and two processes on loopback.

mod common;
use common::*;
use serde_json::{Value, json};
use std::path::Path;
use std::time::Duration;

/// What must not depend on the workers: the metrics bytes and the report's sections.
fn outcome(dir: &Path, report: &str) -> (Vec<u8>, Value) {
    let metrics = std::fs::read(dir.join("metrics.jsonl")).expect("metrics written");
    let text = std::fs::read_to_string(dir.join(report)).expect("report written");
    let r: Value = serde_json::from_str(&text).expect("report is JSON");
    let sections = json!({
        "grasps": r["grasps"], "summary": r["summary"], "sequence": r["sequence"],
        "events": r["events"], "event_time_us": r["event_time_us"],
    });
    (metrics, sections)
}

#[test]
fn the_loop_is_the_same_on_one_two_workers_and_two_processes() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(dir.path(), "g.yaml", &ground_truth_graph("single"));
    let mut runs = Vec::new();
    for workers in ["1", "2"] {
        let report = dir.path().join("r.json");
        let out = flowgrasp(&["run", arg(&g), "-w", workers, "--report", arg(&report)]);
        assert_eq!(out.status.code(), Some(0), "-w {workers}: {}", stderr(&out));
        runs.push(outcome(dir.path(), "r.json"));
        std::fs::remove_file(dir.path().join("metrics.jsonl")).unwrap();
    }
    let hosts = hosts_file(dir.path(), "hosts.txt", &free_ports(2));
    let children: Vec<_> = [1, 0]
        .into_iter()
        .map(|process| {
            let report = dir.path().join(format!("r{process}.json"));
            spawn_cluster_process(
                &g,
                &hosts,
                2,
                process,
                &["-w", "1", "--report", arg(&report)],
            )
        })
        .collect();
    for child in children {
        let out = wait_at_most(child, Duration::from_secs(300));
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    }
    // Process 0 holds worker 0, where the cell runs and the sinks write.
    runs.push(outcome(dir.path(), "r0.json"));
    let (metrics, sections) = &runs[0];
    assert_eq!(sections["summary"]["placed"], 1, "{sections}");
    assert_eq!(sections["grasps"].as_array().map(Vec::len), Some(1));
    for (run, name) in runs[1..].iter().zip(["-w 2", "two processes"]) {
        assert!(&run.0 == metrics, "metrics differ between -w 1 and {name}");
        assert_eq!(&run.1, sections, "{name}");
    }
}
