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
