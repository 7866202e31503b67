//! Damaged bags through the CLI (issue 16 item 3): a cut MCAP summary is a warning on
//! `info` and on replay with every event delivered; a cut chunk is exit 1 with one error line
//! naming its byte offset and how much was read.

mod common;
use common::*;

const MCAP: &str = "plugins/formats/tests/data/evt3_ros2_subset_lz4.mcap";

fn cut(dir: &std::path::Path, len: usize) -> std::path::PathBuf {
    let whole = std::fs::read(MCAP).unwrap();
    let path = dir.join(format!("cut_{len}.mcap"));
    std::fs::write(&path, &whole[..len]).unwrap();
    path
}

#[test]
fn a_cut_summary_is_a_warning_on_info_and_replay_and_loses_no_event() {
    let dir = tempfile::tempdir().unwrap();
    let path = cut(dir.path(), 286_287);
    let warning = format!(
        "{}: byte offset 286280: truncated file: closing magic runs past the end; every message before it was read: 120 messages, 37571 events on /event_camera/events",
        path.display()
    );
    let out = flowgrasp(&["info", arg(&path)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["events"], 37_571);
    assert_eq!(info["messages_without_topic"], 0);
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("WARN") && err.contains(&warning), "{err}");

    let graph = write(
        dir.path(),
        "replay.yaml",
        &replay_graph("replay.rosbag2", arg(&path), "", "events.jsonl"),
    );
    let out = flowgrasp(&["run", arg(&graph)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let printed = format!("{}{}", String::from_utf8_lossy(&out.stdout), stderr(&out));
    assert!(printed.contains(&warning), "{printed}");
    assert!(printed.contains("n: 37571 events (11594 on)"), "{printed}");
}

#[test]
fn a_cut_chunk_is_one_error_line_after_the_events_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = cut(dir.path(), 260_000);
    let out = flowgrasp(&["info", arg(&path)]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: byte offset 251399: truncated file: chunk record of 33960 bytes runs past the end of the file (260000 bytes); read before it: 106 messages, 32985 events on /event_camera/events; topics: /event_camera/events (event_camera_msgs/EventPacket)\n",
            path.display()
        )
    );
}
