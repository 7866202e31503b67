//! `flowgrasp info` on hostile input: a text file without line ends, RAW headers naming an
//! unknown format, and damaged EVT 2.0 / EVT 3.0 / AEDAT4 data whose anomalies it counts.

mod common;
use common::*;
use std::time::{Duration, Instant};

#[test]
fn info_of_dev_zero_as_text_ends_at_once_with_the_line_limit() {
    let started = Instant::now();
    let out = flowgrasp(&["info", "--format", "text", "/dev/zero"]);
    let took = started.elapsed();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(
        stderr(&out),
        "error: /dev/zero:1: line longer than 4096 bytes: not event text\n"
    );
    assert!(stdout(&out).is_empty());
    assert!(took < Duration::from_secs(5), "took {took:?}");
}

#[test]
fn a_raw_file_of_an_unknown_format_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    // EVT 3.0 words would decode (a TIME_HIGH and an event): the header must stop them.
    let mut bytes =
        b"% camera_integrator_name Prophesee\n% format EVT4;height=720;width=1280\n% end\n"
            .to_vec();
    bytes.extend([0x01, 0x80, 0x05, 0x00, 0x01, 0x20]);
    let path = dir.path().join("evt4.raw");
    std::fs::write(&path, &bytes).unwrap();
    for format in [&[][..], &["--format", "evt3"], &["--format", "evt2"]] {
        let mut args = vec!["info", arg(&path)];
        args.extend_from_slice(format);
        let out = flowgrasp(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stdout(&out));
        assert_eq!(
            stderr(&out),
            format!(
                "error: {}: header line 2: unknown event format 'EVT4' (flowgrasp reads EVT 2.0 and EVT 3.0)\n",
                path.display()
            )
        );
    }
}

#[test]
fn info_of_damaged_evt3_data_counts_its_anomalies() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = b"% evt 3.0\n% format EVT3;height=480;width=640\n% end\n".to_vec();
    // A TIME_HIGH one step back (a flipped bit) and an unknown word type.
    for word in [
        0x8002u16, 0x0005, 0x2001, 0x8001, 0x2002, 0x9000, 0x8002, 0x2003,
    ] {
        bytes.extend(word.to_le_bytes());
    }
    let path = dir.path().join("damaged.raw");
    std::fs::write(&path, &bytes).unwrap();
    let out = flowgrasp(&["info", arg(&path), "--opt", "on_error=skip"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["events"], 3);
    assert_eq!(info["skipped"], 1);
    assert_eq!(
        info["anomalies"],
        serde_json::json!({
            "time_backwards": 1, "outside_geometry": 0, "negative_times": 0,
            "unknown_word_types": 1, "unknown_streams": 0, "corrupt_packets": 0, "truncated": 0
        })
    );
}
