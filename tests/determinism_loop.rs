//! The closed loop (sim.cell -> sequencer -> back to the cell over a feedback edge) gives
//! byte-identical metrics and the same report sections (grasps, summary, sequence) for one
//! worker, two workers and two processes on loopback.

mod common;
use common::*;
use serde_json::{Value, json};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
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
    let hosts = write(
        dir.path(),
        "hosts.txt",
        &format!("127.0.0.1:{}\n127.0.0.1:{}\n", free_port(), free_port()),
    );
    let spawn = |process: &str| {
        let report = format!("r{process}.json");
        Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
            .current_dir(dir.path())
            .args([
                "run",
                "g.yaml",
                "-w",
                "1",
                "--processes",
                "2",
                "--process",
                process,
            ])
            .args(["--hosts", "hosts.txt", "--report", &report])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut children = vec![spawn("1"), spawn("0")];
    let started = Instant::now();
    while children.iter_mut().any(|c| c.try_wait().unwrap().is_none()) {
        if started.elapsed() > Duration::from_secs(300) {
            for c in &mut children {
                let _ = c.kill();
            }
            panic!("cluster run did not finish in 300 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    for child in children {
        let out = child.wait_with_output().unwrap();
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
