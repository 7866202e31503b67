//! `flowgrasp sim render` and `flowgrasp sim record` from the command line.

mod common;
use common::*;

#[test]
fn render_writes_three_pngs_and_record_writes_replayable_streams() {
    let dir = tempfile::tempdir().unwrap();
    let out = flowgrasp(&[
        "sim",
        "render",
        "--scene",
        "single",
        "--seed",
        "3",
        "--out",
        arg(dir.path()),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let pngs: Vec<String> = stdout(&out).lines().map(String::from).collect();
    assert_eq!(pngs.len(), 3, "{pngs:?}");
    for png in &pngs {
        let bytes = std::fs::read(png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png}");
    }

    let rec = dir.path().join("scan.fgr");
    let out = flowgrasp(&[
        "sim",
        "record",
        "--scene",
        "single",
        "--seed",
        "3",
        "--duration",
        "0.2",
        "--out",
        arg(&rec),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let recorded: u64 = stderr(&out)
        .lines()
        .find_map(|l| {
            l.strip_prefix("recorded ")?
                .strip_suffix(" events")?
                .parse()
                .ok()
        })
        .expect("recorded N events");
    assert!(recorded > 0);
    let info: serde_json::Value =
        serde_json::from_slice(&flowgrasp(&["info", arg(&rec)]).stdout).unwrap();
    assert_eq!(info["kind"], "events");
    assert_eq!(info["events"].as_u64(), Some(recorded));
    assert_eq!(
        (info["width"].as_u64(), info["height"].as_u64()),
        (Some(346), Some(260))
    );
    assert!(info["t_last_us"].as_u64().unwrap() < 200_000);
}

#[test]
fn an_unknown_scene_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = flowgrasp(&[
        "sim",
        "render",
        "--scene",
        "five_boxes",
        "--out",
        arg(dir.path()),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.starts_with("error: ") && err.contains("five_boxes"),
        "{err}"
    );
}

/// The time of the last complete block of a recording (also a `.partial` one being
/// written), or the first error reading it.
fn last_block_time(path: &std::path::Path) -> Result<Option<u64>, String> {
    use flowgrasp::engine::recording::RecordingReader;
    let mut reader = RecordingReader::open(path).map_err(|e| e.to_string())?;
    let mut last = None;
    let mut events = Vec::new();
    while let Some((time, _)) = reader.next_block(&mut events).map_err(|e| e.to_string())? {
        last = Some(time);
        events.clear();
    }
    Ok(last)
}

#[test]
fn a_recording_killed_with_sigkill_replays_every_stream_to_within_100_ms_of_the_cut() {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("cut.fgr");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(["sim", "record", "--scene", "single", "--seed", "3"])
        .args(["--duration", "600", "--out", arg(&rec)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start sim record");
    let events = flowgrasp::engine::output::partial_path(&rec);
    // Let it record a while (at least 300 ms of event time on disk), then kill -9.
    let started = Instant::now();
    let on_disk = || last_block_time(&events).ok().flatten().unwrap_or(0);
    while on_disk() < 300_000 && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    child.kill().expect("SIGKILL");
    child.wait().expect("reap");
    assert!(
        !rec.exists(),
        "the target exists before the recording finished"
    );
    let cut = last_block_time(&events).unwrap().expect("events recorded");
    assert!(cut >= 300_000, "only {cut} µs recorded");
    for kind in ["labels", "poses", "objects", "robot_state", "camera"] {
        let partial =
            flowgrasp::engine::output::partial_path(&flowgrasp::sim::cli::sibling(&rec, kind));
        let last = last_block_time(&partial)
            .unwrap_or_else(|e| panic!("{kind}: {e}"))
            .unwrap_or_else(|| panic!("{kind}: no block"));
        if kind == "camera" {
            assert_eq!(last, 0, "the camera is recorded once, at 0");
        } else {
            assert!(
                last + 100_000 >= cut,
                "{kind} ends at {last} µs, more than 100 ms before the events' {cut} µs"
            );
        }
    }
    // The cut events recording replays through the engine.
    let g = write(
        dir.path(),
        "g.yaml",
        &format!(
            "version: 1\nname: t\nnodes:\n  - id: src\n    op: replay.native\n    params: {{ path: {} }}\n  - id: n\n    op: sink.count\n    inputs: {{ in: src.out }}\n",
            events.display()
        ),
    );
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stdout(&out).starts_with("n: "), "{}", stdout(&out));
}
