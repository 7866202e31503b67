//! Output files replace their targets only at a successful end: a failed run leaves every
//! output path as it was and keeps what was written in `NAME.partial`.

mod common;
use common::*;

/// Text events, 10 per ms for 50 ms, then a malformed line: the run fails after several
/// batches have reached the sinks.
fn failing_input(dir: &std::path::Path) -> std::path::PathBuf {
    let good: Vec<(u64, u16, u16, u8)> = (0..500).map(|i| (i * 100, 1, 2, 1)).collect();
    write(dir, "e.txt", &(rpg_text(&good) + "0.06 x 3 1\n"))
}

fn graph(sinks: &str) -> String {
    format!(
        "version: 1\nname: t\nnodes:\n  - id: src\n    op: replay.text\n    params: {{ path: e.txt, batch_events: 50 }}\n{sinks}"
    )
}

const SINKS: &str = "  - id: lines\n    op: sink.jsonl\n    inputs: { in: src.events }\n    params: { path: out.jsonl }\n  - id: rec\n    op: record\n    inputs: { in: src.events }\n    params: { path: out.fgr }\n  - id: log\n    op: sink.log\n    inputs: { in: src.events }\n    params: { path: out.log }\n";

#[test]
fn a_run_that_fails_midway_leaves_every_existing_output_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    failing_input(dir.path());
    let old: Vec<(&str, Vec<u8>)> = ["out.jsonl", "out.fgr", "out.log"]
        .into_iter()
        .map(|name| {
            (
                name,
                format!("the good {name} of an earlier run\n").into_bytes(),
            )
        })
        .collect();
    for (name, bytes) in &old {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let g = write(dir.path(), "g.yaml", &graph(SINKS));
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    for (name, bytes) in &old {
        assert_eq!(
            &std::fs::read(dir.path().join(name)).unwrap(),
            bytes,
            "{name} changed"
        );
    }
    let err = stderr(&out);
    assert!(
        err.contains("e.txt:501: malformed event line \"0.06 x 3 1\""),
        "{err}"
    );
    for name in ["out.jsonl", "out.fgr", "out.log"] {
        let target = dir.path().join(name);
        let line = format!(
            "error: {}: left as it was (the run failed); what was written is in {}.partial\n",
            target.display(),
            target.display()
        );
        assert!(err.contains(&line), "no line {line:?} in {err}");
    }
    // What was written before the failure is kept: every one of the 500 good events.
    let partial = std::fs::read_to_string(dir.path().join("out.jsonl.partial")).unwrap();
    let events: usize = partial
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["data"].as_array().unwrap().len()
        })
        .sum();
    assert_eq!(events, 500);
    let info = flowgrasp(&["info", arg(&dir.path().join("out.fgr.partial"))]);
    assert_eq!(info.status.code(), Some(0), "{}", stderr(&info));
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["events"], 500);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.log.partial"))
            .unwrap()
            .lines()
            .count(),
        10
    );
}

#[test]
fn a_successful_run_replaces_its_outputs_and_leaves_no_partial_files() {
    let dir = tempfile::tempdir().unwrap();
    let good: Vec<(u64, u16, u16, u8)> = (0..500).map(|i| (i * 100, 1, 2, 1)).collect();
    write(dir.path(), "e.txt", &rpg_text(&good));
    for name in ["out.jsonl", "out.fgr", "out.log"] {
        std::fs::write(dir.path().join(name), "old\n").unwrap();
    }
    let g = write(dir.path(), "g.yaml", &graph(SINKS));
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let lines = std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 10);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.log"))
            .unwrap()
            .lines()
            .count(),
        10
    );
    let info = flowgrasp(&["info", arg(&dir.path().join("out.fgr"))]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["events"], 500);
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["e.txt", "g.yaml", "out.fgr", "out.jsonl", "out.log"]
    );
}

#[test]
fn a_run_that_fails_before_writing_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    // The first line is malformed: the sinks receive nothing.
    write(dir.path(), "e.txt", "0.1 1 1\n");
    std::fs::write(dir.path().join("out.jsonl"), "old\n").unwrap();
    std::fs::write(dir.path().join("out.log"), "old\n").unwrap();
    let sinks = "  - id: lines\n    op: sink.jsonl\n    inputs: { in: src.events }\n    params: { path: out.jsonl }\n  - id: log\n    op: sink.log\n    inputs: { in: src.events }\n    params: { path: out.log }\n";
    let g = write(dir.path(), "g.yaml", &graph(sinks));
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(!stderr(&out).contains(".partial"), "{}", stderr(&out));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap(),
        "old\n"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.log")).unwrap(),
        "old\n"
    );
    assert!(!dir.path().join("out.jsonl.partial").exists());
    assert!(!dir.path().join("out.log.partial").exists());
}
