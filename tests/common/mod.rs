//! Helpers of the CLI integration tests: run the binary, write graphs and event files.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub mod python;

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

/// `n` distinct free TCP ports on 127.0.0.1 (each held until all are chosen, so they differ).
pub fn free_ports(n: usize) -> Vec<u16> {
    let listeners: Vec<std::net::TcpListener> = (0..n)
        .map(|_| std::net::TcpListener::bind("127.0.0.1:0").expect("bind a free port"))
        .collect();
    listeners
        .iter()
        .map(|l| l.local_addr().expect("local address").port())
        .collect()
}

/// A cluster hosts file `dir/name`: one `127.0.0.1:PORT` line per port.
pub fn hosts_file(dir: &Path, name: &str, ports: &[u16]) -> PathBuf {
    let lines: String = ports.iter().map(|p| format!("127.0.0.1:{p}\n")).collect();
    write(dir, name, &lines)
}

/// Starts process `process` of a cluster run of `graph`, with more arguments; its stdout and
/// stderr are piped.
pub fn spawn_cluster_process(
    graph: &Path,
    hosts: &Path,
    processes: usize,
    process: usize,
    more: &[&str],
) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(["run", arg(graph), "--hosts", arg(hosts)])
        .args(["--processes", &processes.to_string()])
        .args(["--process", &process.to_string()])
        .args(more)
        .env_remove("RUST_LOG")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start flowgrasp")
}

/// Waits for `child` at most `limit`; past it the child is killed and the test fails.
pub fn wait_at_most(mut child: std::process::Child, limit: std::time::Duration) -> Output {
    let started = std::time::Instant::now();
    while child.try_wait().expect("wait for flowgrasp").is_none() {
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("flowgrasp did not finish within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().expect("flowgrasp output")
}
