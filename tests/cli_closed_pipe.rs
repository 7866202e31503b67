//! A reader of standard output that has gone away (`flowgrasp info FILE | head -1`) ends
//! every subcommand that prints quietly: status 0, no panic, nothing on stderr.

mod common;
use common::*;
use std::process::{Command, Output, Stdio};

/// Runs flowgrasp with its standard output on a pipe whose reading end is already closed,
/// so its first write to stdout meets EPIPE.
fn with_closed_stdout(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(args)
        .env_remove("RUST_LOG")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("run flowgrasp")
}

fn assert_quiet(args: &[&str]) {
    let out = with_closed_stdout(args);
    assert_eq!(
        (out.status.code(), stderr(&out).as_str()),
        (Some(0), ""),
        "flowgrasp {}",
        args.join(" ")
    );
}

#[test]
fn operators_describe_and_check_end_quietly() {
    assert_quiet(&["operators"]);
    assert_quiet(&["describe", "filter.roi"]);
    assert_quiet(&["check", "graphs/demo_replay.yaml"]);
}

#[test]
fn info_ends_quietly() {
    assert_quiet(&["info", "data/sample.txt"]);
    assert_quiet(&["info", "data/sample.fgr"]);
}

#[test]
fn a_run_writing_to_standard_output_ends_quietly() {
    // demo_replay writes its windows as JSON lines to `-` and its count line with println.
    assert_quiet(&["run", "graphs/demo_replay.yaml"]);
}

#[test]
fn sim_render_and_record_end_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let scene = ["--scene", "single", "--seed", "3"];
    let mut render = vec!["sim", "render", "--out", arg(dir.path())];
    render.extend(scene);
    assert_quiet(&render);
    let rec = dir.path().join("scan.fgr");
    let mut record = vec!["sim", "record", "--duration", "0.05", "--out", arg(&rec)];
    record.extend(scene);
    assert_quiet(&record);
}

#[test]
fn errors_still_go_to_stderr_with_their_status() {
    // Nothing is written to stdout here, so the closed pipe changes nothing.
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.yaml", "version: 1\nname: b\n");
    let out = with_closed_stdout(&["check", arg(&bad)]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out).trim_end(),
        format!("{}:1:1: error: missing 'nodes'", bad.display())
    );
}
