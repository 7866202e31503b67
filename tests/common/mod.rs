//! Helpers of the CLI integration tests: run the binary, write graphs and event files.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn flowgrasp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .expect("run flowgrasp")
}

pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write test file");
    path
}

pub fn arg(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

/// The RPG text lines `t x y p` of events (t in µs).
pub fn rpg_text(events: &[(u64, u16, u16, u8)]) -> String {
    events
        .iter()
        .map(|(t, x, y, p)| format!("{}.{:06} {x} {y} {p}\n", t / 1_000_000, t % 1_000_000))
        .collect()
}

/// A graph replaying `input` (a path relative to the graph's directory) into a JSON-lines
/// sink `out` and a count sink, with extra replay parameters.
pub fn replay_graph(source_op: &str, input: &str, extra: &str, out: &str) -> String {
    format!(
        "version: 1\nname: t\nnodes:\n  - id: src\n    op: {source_op}\n    params: {{ path: {input}{extra} }}\n  - id: log\n    op: sink.jsonl\n    inputs: {{ in: src.events }}\n    params: {{ path: {out} }}\n  - id: n\n    op: sink.count\n    inputs: {{ in: src.events }}\n"
    )
}

/// A closed loop that grasps from ground truth: the cell's true object poses go straight
/// into the model-based sequencer (no perception), on a coarse 8x binned camera, so a whole
/// pick and place of `scene` takes about a second. Progress lines go to stderr and the
/// cell's metrics to `metrics.jsonl` beside the graph.
pub fn ground_truth_graph(scene: &str) -> String {
    format!(
        "version: 1\nname: ground_truth\nnodes:\n  - id: cell\n    op: sim.cell\n    inputs: {{ commands: {{ from: sequencer.commands, feedback: true }} }}\n    params: {{ scene: {scene}, binning: 8, duration_s: 30, labels: false }}\n  - id: sequencer\n    op: task.sequencer\n    inputs: {{ robot_state: cell.robot_state, camera: cell.camera, objects: cell.objects }}\n    params: {{ mode: model_based }}\n  - id: progress\n    op: sink.log\n    inputs: {{ in: sequencer.progress }}\n    params: {{ skip: servo }}\n  - id: metrics\n    op: sink.jsonl\n    inputs: {{ in: cell.metrics }}\n    params: {{ path: metrics.jsonl }}\n"
    )
}
