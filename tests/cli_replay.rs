//! Replay of text recordings: exact timestamps, order checks, pacing, bad input.

mod common;
use common::*;
use std::time::Instant;

/// Writes `text` as `e.txt` in a new directory and replays it into `out.jsonl` and a count.
fn replay_text(
    text: &str,
    extra: &str,
) -> (tempfile::TempDir, std::path::PathBuf, std::process::Output) {
    let dir = tempfile::tempdir().unwrap();
    let e = write(dir.path(), "e.txt", text);
    let out = run_graph(
        dir.path(),
        &replay_graph("replay.text", "e.txt", extra, "out.jsonl"),
    );
    (dir, e, out)
}

fn run_graph(dir: &std::path::Path, graph: &str) -> std::process::Output {
    let g = write(dir, "g.yaml", graph);
    flowgrasp(&["run", arg(&g)])
}

#[test]
fn events_keep_their_recorded_microseconds() {
    let (dir, _e, out) = replay_text(
        "0.000001000 5 6 1\n0.0000015 7 8 0\n0.25 9 10 1\n1.999999 1 2 0\n",
        ", batch_events: 2",
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let lines = std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap();
    assert_eq!(
        lines,
        concat!(
            r#"{"t":1,"kind":"events","data":[{"t":1,"x":5,"y":6,"polarity":true},{"t":2,"x":7,"y":8,"polarity":false}]}"#,
            "\n",
            r#"{"t":250000,"kind":"events","data":[{"t":250000,"x":9,"y":10,"polarity":true},{"t":1999999,"x":1,"y":2,"polarity":false}]}"#,
            "\n"
        )
    );
    assert_eq!(
        stdout(&out),
        "n: 4 events (2 on) in 2 records, times 1..250000 µs\n"
    );
}

#[test]
fn a_batch_never_splits_equal_timestamps() {
    let dir = tempfile::tempdir().unwrap();
    let events: Vec<_> = [10, 10, 10, 20, 20, 30]
        .iter()
        .enumerate()
        .map(|(i, t)| (*t as u64, i as u16, 0, 1))
        .collect();
    write(dir.path(), "e.txt", &rpg_text(&events));
    let out = run_graph(
        dir.path(),
        &replay_graph("replay.text", "e.txt", ", batch_events: 2", "out.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap();
    let stamps: Vec<(u64, usize)> = text
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["t"].as_u64().unwrap(),
                v["data"].as_array().unwrap().len(),
            )
        })
        .collect();
    assert_eq!(stamps, vec![(10, 3), (20, 2), (30, 1)]);
}

#[test]
fn csv_with_header_in_microseconds() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "e.csv", "t,x,y,p\n100,1,2,1\n150,3,4,0\n");
    let out = run_graph(
        dir.path(),
        &replay_graph("replay.csv", "e.csv", "", "out.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(
        stdout(&out),
        "n: 2 events (1 on) in 1 records, times 100..100 µs\n"
    );
}

/// The last error line of a failed run: its JSON-lines output `out.jsonl` in `dir` was left
/// as it was, what was written being in `out.jsonl.partial`.
fn kept_output_line(dir: &std::path::Path) -> String {
    let out = dir.join("out.jsonl");
    format!(
        "error: {}: left as it was (the run failed); what was written is in {}.partial\n",
        out.display(),
        out.display()
    )
}

#[test]
fn backwards_timestamp_is_an_error_naming_the_line_after_delivering_what_came_before() {
    let (dir, e, out) = replay_text(
        "0.000010 1 1 1\n0.000020 2 2 1\n0.000015 3 3 1\n0.000030 4 4 1\n",
        "",
    );
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stdout(&out),
        "n: 2 events (2 on) in 1 records, times 10..10 µs\n"
    );
    let err = stderr(&out);
    assert!(
        err.ends_with(&format!(
            "error: node 'src': {}:3: timestamp 15 µs goes back from 20 µs (set reorder_us to allow reordering)\n{}",
            arg(&e),
            kept_output_line(dir.path())
        )),
        "{err}"
    );
}

#[test]
fn reorder_buffer_sorts_within_its_bound_and_refuses_beyond() {
    let (dir, _e, out) = replay_text(
        "0.000010 1 1 1\n0.000020 2 2 1\n0.000015 3 3 1\n0.000030 4 4 1\n",
        ", reorder_us: 10",
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap();
    let times: Vec<u64> = text
        .lines()
        .flat_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["data"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| e["t"].as_u64().unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(times, vec![10, 15, 20, 30]);

    let e = write(
        dir.path(),
        "far.txt",
        "0.000010 1 1 1\n0.000100 2 2 1\n0.000120 2 2 1\n0.000050 3 3 1\n",
    );
    let out = run_graph(
        dir.path(),
        &replay_graph("replay.text", "far.txt", ", reorder_us: 10", "out.jsonl"),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).ends_with(&format!(
            "error: node 'src': {}:4: timestamp 50 µs goes back by 70 µs, more than reorder_us = 10\n{}",
            arg(&e),
            kept_output_line(dir.path())
        )),
        "{}",
        stderr(&out)
    );
    // Every event read before the fault was delivered, the held one (t = 120) included.
    assert_eq!(
        stdout(&out),
        "n: 3 events (3 on) in 1 records, times 10..10 µs\n"
    );
}

#[test]
fn malformed_line_reports_line_and_content_and_keeps_earlier_events() {
    let (dir, e, out) = replay_text("0.000010 1 1 1\n0.000020 2 2 0\n0.000030 three 3 1\n", "");
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stdout(&out),
        "n: 2 events (1 on) in 1 records, times 10..10 µs\n"
    );
    assert!(stderr(&out).ends_with(&format!(
        "error: node 'src': {}:3: malformed event line \"0.000030 three 3 1\": expected 't x y p' with t in seconds, x and y pixel numbers, p 0 or 1\n{}",
        arg(&e),
        kept_output_line(dir.path())
    )), "{}", stderr(&out));
}

#[test]
fn empty_file_gives_zero_events_and_success() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "e.txt", "");
    let out = run_graph(
        dir.path(),
        &replay_graph("replay.text", "e.txt", "", "out.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stdout(&out), "n: 0 items in 0 records\n");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap(),
        ""
    );
}

#[test]
fn missing_event_file_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_graph(
        dir.path(),
        &replay_graph("replay.text", "absent.txt", "", "out.jsonl"),
    );
    // The checker finds it (exit 2), so nothing runs and no output is created.
    assert_eq!(out.status.code(), Some(2));
    let path = dir.path().join("absent.txt");
    assert!(
        stderr(&out).contains(&format!(
            ": error: node 'src': parameter 'path' names no file: {}\n",
            path.display()
        )),
        "{}",
        stderr(&out)
    );
    assert!(!dir.path().join("out.jsonl").exists());
}

#[test]
fn speed_paces_against_the_wall_clock() {
    let dir = tempfile::tempdir().unwrap();
    // 0.4 s of event time at 2x real time takes at least 0.2 s.
    let events: Vec<_> = (0..=40).map(|i| (i * 10_000u64, 1, 1, 1)).collect();
    write(dir.path(), "e.txt", &rpg_text(&events));
    let started = Instant::now();
    let out = run_graph(
        dir.path(),
        &replay_graph(
            "replay.text",
            "e.txt",
            ", speed: 2.0, batch_events: 1",
            "out.jsonl",
        ),
    );
    let took = started.elapsed().as_secs_f64();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(
        stdout(&out),
        "n: 41 events (41 on) in 41 records, times 0..400000 µs\n"
    );
    assert!(took >= 0.2, "paced replay took only {took} s");
}

#[test]
fn the_demo_graph_counts_the_sample() {
    let out = flowgrasp(&["run", "graphs/demo_replay.yaml"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    // Two sinks share standard output: the JSON lines come in order, the count line
    // whenever its sink finishes.
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with('{')).collect();
    assert_eq!(lines.len(), 10);
    assert_eq!(
        lines[0],
        r#"{"t":100000,"kind":"records","data":{"start_us":0,"end_us":100000,"events":1076,"on":1076,"off":0}}"#
    );
    let windowed: u64 = lines[..10]
        .iter()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["data"]["events"]
                .as_u64()
                .unwrap()
        })
        .sum();
    assert_eq!(windowed, 27477);
    assert!(
        text.contains("total: 27477 events (27477 on) in 4 records, times 47..780195 µs\n"),
        "{text}"
    );
    assert_eq!(text.lines().count(), 11);
    assert!(
        stderr(&out).contains("flowgrasp: 63000 events in "),
        "{}",
        stderr(&out)
    );
}

/// Runs `flowgrasp ARGS`, killing it after `limit` (a hang fails the test instead of
/// stalling the suite).
fn flowgrasp_within(args: &[&str], limit: std::time::Duration) -> std::process::Output {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(args)
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run flowgrasp");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > limit {
            child.kill().expect("kill");
            let out = child.wait_with_output().expect("wait");
            panic!("flowgrasp {args:?} hung; stderr: {}", stderr(&out));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().expect("wait")
}

#[test]
fn the_evt3_fixture_with_equal_timestamps_across_the_default_batch_boundary_replays_whole() {
    // Events 16 383 and 16 384 of this file share a timestamp: replay used to wait forever
    // for the rest of that run.
    let raw = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/plugins/formats/tests/data/faery_evt3_640x480.raw"
    );
    let dir = tempfile::tempdir().unwrap();
    let g = write(
        dir.path(),
        "g.yaml",
        &format!(
            "version: 1\nname: t\nnodes:\n  - id: src\n    op: replay.file\n    params: {{ path: {raw} }}\n  - id: n\n    op: sink.count\n    inputs: {{ in: src.events }}\n"
        ),
    );
    for workers in ["1", "2"] {
        let out = flowgrasp_within(
            &["run", arg(&g), "-w", workers],
            std::time::Duration::from_secs(60),
        );
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        // The counts `flowgrasp info` decodes; 7 batches of about 16 384 events.
        assert_eq!(
            stdout(&out),
            "n: 112639 events (56686 on) in 7 records, times 16000000..17312416 µs\n"
        );
    }
}
