//! The same graph gives byte-identical outputs for 1, 2 and 3 workers and for two processes
//! on loopback.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn graph(dir: &Path) -> std::path::PathBuf {
    let sample = std::fs::canonicalize("data/sample.txt").unwrap();
    write(
        dir,
        "g.yaml",
        &format!(
            "version: 1\nname: det\nnodes:\n  - id: src\n    op: replay.text\n    params: {{ path: {}, batch_events: 500 }}\n  - id: on\n    op: filter.polarity\n    inputs: {{ events: src.events }}\n  - id: crop\n    op: filter.roi\n    inputs: {{ events: on.events }}\n    params: {{ x: 30, y: 20, width: 250, height: 200, translate: true }}\n  - id: win\n    op: window.sliding\n    inputs: {{ events: crop.events }}\n    params: {{ length_us: 30000, hop_us: 10000 }}\n  - id: events_log\n    op: sink.jsonl\n    inputs: {{ in: crop.events }}\n    params: {{ path: events.jsonl }}\n  - id: windows_log\n    op: sink.jsonl\n    inputs: {{ in: win.events }}\n    params: {{ path: windows.jsonl }}\n  - id: counts\n    op: record\n    inputs: {{ in: win.counts }}\n    params: {{ path: counts.fgr }}\n  - id: n\n    op: sink.count\n    inputs: {{ in: win.events }}\n",
            sample.display()
        ),
    )
}

fn outputs(dir: &Path) -> Vec<Vec<u8>> {
    ["events.jsonl", "windows.jsonl", "counts.fgr"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect()
}

fn clear(dir: &Path) {
    for f in ["events.jsonl", "windows.jsonl", "counts.fgr"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
}

#[test]
fn outputs_are_byte_identical_for_any_worker_count() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path());
    let mut reference: Option<(Vec<Vec<u8>>, String)> = None;
    for workers in ["1", "2", "3"] {
        clear(dir.path());
        let out = flowgrasp(&["run", arg(&g), "-w", workers]);
        assert_eq!(out.status.code(), Some(0), "-w {workers}: {}", stderr(&out));
        let got = (outputs(dir.path()), stdout(&out));
        match &reference {
            None => reference = Some(got),
            Some(first) => {
                for (i, (a, b)) in first.0.iter().zip(&got.0).enumerate() {
                    assert!(a == b, "output {i} differs between -w 1 and -w {workers}");
                }
                assert_eq!(first.1, got.1);
            }
        }
    }
    // Checked against an independent count of the sample (ON events in the crop, each in
    // every 30 ms window that holds it).
    let (files, count) = reference.unwrap();
    assert_eq!(
        count,
        "n: 77373 events (77373 on) in 100 records, times 30000..1020000 µs\n"
    );
    assert_eq!(String::from_utf8_lossy(&files[1]).lines().count(), 100);
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn two_processes_on_loopback_give_the_same_bytes_as_one_worker() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path());
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let single = outputs(dir.path());
    clear(dir.path());

    let hosts = write(
        dir.path(),
        "hosts.txt",
        &format!("127.0.0.1:{}\n127.0.0.1:{}\n", free_port(), free_port()),
    );
    let spawn = |process: &str| {
        Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
            .args([
                "run",
                arg(&g),
                "-w",
                "2",
                "--processes",
                "2",
                "--process",
                process,
                "--hosts",
                arg(&hosts),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut children = vec![spawn("1"), spawn("0")];
    let started = Instant::now();
    while children.iter_mut().any(|c| c.try_wait().unwrap().is_none()) {
        if started.elapsed() > Duration::from_secs(120) {
            for c in &mut children {
                let _ = c.kill();
            }
            panic!("cluster run did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    for child in children {
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    }
    let cluster = outputs(dir.path());
    for (i, (a, b)) in single.iter().zip(&cluster).enumerate() {
        assert!(
            a == b,
            "output {i} differs between one worker and two processes"
        );
    }
}
