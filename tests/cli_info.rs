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
    let mut bytes = b"% camera_integrator_name Prophesee\n% format EVT4;height=720;width=1280\n% end\n".to_vec();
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
