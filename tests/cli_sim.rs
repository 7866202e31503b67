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
