//! The same graph gives byte-identical outputs for 1, 2 and 3 workers and for two processes
//! on loopback.

mod common;
use common::*;
use std::path::Path;
use std::time::Duration;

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

#[test]
fn two_processes_on_loopback_give_the_same_bytes_as_one_worker() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(dir.path());
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let single = outputs(dir.path());
    clear(dir.path());

    let hosts = hosts_file(dir.path(), "hosts.txt", &free_ports(2));
    let children: Vec<_> = [1, 0]
        .into_iter()
        .map(|process| spawn_cluster_process(&g, &hosts, 2, process, &["-w", "2"]))
        .collect();
    for child in children {
        let out = wait_at_most(child, Duration::from_secs(120));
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
