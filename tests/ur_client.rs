//! flowgrasp's own UR client, the `ur.rtde` node, against `flowgrasp sim serve`: a square
//! with movel and with speedl (graphs/ur_square.yaml), its states against the served
//! trace, and the faults that stop the arm and fail the run (a protective stop, a command
//! beyond the node's limits, an arm that is not running, a stalled stream, a lost
//! connection). Each test has its own ports base.

mod ur_server;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use ur_server::{LineClient, Server, fresh_base};

/// The square of graphs/ur_square.yaml, corner after corner.
const SQUARE: [[f64; 3]; 5] = [
    [0.70, 0.08, 0.5],
    [0.80, 0.08, 0.5],
    [0.80, 0.18, 0.5],
    [0.70, 0.18, 0.5],
    [0.70, 0.08, 0.5],
];

fn graph() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("graphs/ur_square.yaml")
}

/// graphs/ur_square.yaml with the arm's states also written to `states`.
fn graph_with_states(dir: &Path, states: &Path) -> PathBuf {
    let text = std::fs::read_to_string(graph()).expect("graphs/ur_square.yaml");
    let text = format!(
        "{text}  - id: states\n    op: sink.jsonl\n    inputs: {{ in: arm.robot_state }}\n    params: {{ path: {} }}\n",
        states.display()
    );
    let path = dir.join("ur_square_states.yaml");
    std::fs::write(&path, text).expect("write graph");
    path
}

/// `flowgrasp run GRAPH` against the server, with `--set` overrides after the ports.
fn run_args(s: &Server, graph: &Path, sets: &[&str]) -> Vec<String> {
    let mut args = vec![
        "run".to_owned(),
        graph.display().to_string(),
        "--set".into(),
        format!("arm.rtde_port={}", s.port(30004)),
        "--set".into(),
        format!("arm.script_port={}", s.port(30002)),
        // A loaded test machine can pause the served controller for longer than the
        // default; the stall test sets its own.
        "--set".into(),
        "arm.stall_ms=2000".into(),
    ];
    for set in sets {
        args.extend(["--set".to_owned(), set.to_string()]);
    }
    args
}

fn run(s: &Server, graph: &Path, sets: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(run_args(s, graph, sets))
        .env_remove("RUST_LOG")
        .output()
        .expect("run flowgrasp")
}

fn spawn(s: &Server, graph: &Path, sets: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(run_args(s, graph, sets))
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn flowgrasp")
}

/// The records of a run's stdout (sink.jsonl: one `{t, kind, data}` line each).
fn records(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let line: Value = serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}"));
            line["data"].clone()
        })
        .collect()
}

fn of_type<'a>(records: &'a [Value], kind: &str) -> Vec<&'a Value> {
    records.iter().filter(|r| r["type"] == kind).collect()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The last line of a failed run's stderr: its one-line reason.
fn reason(out: &Output) -> String {
    stderr(out).lines().last().unwrap_or_default().to_owned()
}

/// Distance from `p` to the segment a..b.
fn to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab: Vec<f64> = (0..3).map(|i| b[i] - a[i]).collect();
    let ap: Vec<f64> = (0..3).map(|i| p[i] - a[i]).collect();
    let len2: f64 = ab.iter().map(|x| x * x).sum();
    let k = if len2 > 0.0 {
        (ap.iter().zip(&ab).map(|(x, y)| x * y).sum::<f64>() / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (0..3)
        .map(|i| (ap[i] - k * ab[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn to_square(p: [f64; 3]) -> f64 {
    SQUARE
        .windows(2)
        .map(|w| to_segment(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

fn xyz(pose: &[f64; 6]) -> [f64; 3] {
    [pose[0], pose[1], pose[2]]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn the_node_drives_the_served_arm_round_a_square_with_movel_and_speedl() {
    let s = Server::start(Some(fresh_base()), &[]);
    let dir = tempfile::tempdir().expect("temp dir");
    let states_path = dir.path().join("states.jsonl");
    let with_states = graph_with_states(dir.path(), &states_path);
    let movel = run(&s, &with_states, &["arm.duration_s=6"]);
    assert_eq!(movel.status.code(), Some(0), "{}", stderr(&movel));
    let states_text = std::fs::read_to_string(&states_path).expect("states written");
    let speedl = run(
        &s,
        &graph(),
        &["arm.duration_s=7", "path.mode=speedl", "path.gain=8"],
    );
    assert_eq!(speedl.status.code(), Some(0), "{}", stderr(&speedl));
    let f = s.shutdown();
    assert_eq!(f.code, Some(0));

    let mut sent = 0;
    for out in [&movel, &speedl] {
        let r = records(out);
        // Every corner reached within the tolerance (0.2 mm), then done.
        let reached = of_type(&r, "waypoint");
        assert_eq!(reached.len(), 5, "{r:?}");
        assert!(
            reached
                .iter()
                .all(|w| w["error_m"].as_f64().unwrap_or(1.0) <= 0.0002)
        );
        assert_eq!(of_type(&r, "done").len(), 1);
        let connected = of_type(&r, "ur.connected");
        assert_eq!(connected[0]["controller"], "5.4.3.0");
        let summary = of_type(&r, "ur.summary");
        assert_eq!(summary.len(), 1, "{r:?}");
        assert_eq!(summary[0]["repeated_samples"], 0);
        assert_eq!(summary[0]["gripper_commands_ignored"], 0);
        sent += summary[0]["commands_sent"].as_u64().unwrap_or(0);
    }
    // movel: one per corner after the first, and the stop at the end.
    assert_eq!(
        of_type(&records(&movel), "ur.summary")[0]["commands_sent"],
        5
    );
    // Every line the node sent reached the controller (each line is a program there).
    assert_eq!(f.report["serve"]["programs"], sent, "{}", f.report["serve"]);
    assert_eq!(f.report["serve"]["refused"], 0);
    assert_eq!(f.report["serve"]["protocol_errors"], 0);
    assert_eq!(f.report["summary"]["protective_stops"], 0);

    // The served path: every tick within 0.5 mm of the square, every corner visited.
    let worst = f
        .trace
        .rows
        .iter()
        .map(|r| to_square(xyz(&r.2)))
        .fold(0.0, f64::max);
    assert!(worst < 0.0005, "the path left the square by {worst} m");
    eprintln!("the served path's largest distance from the square: {worst:.2e} m");
    for corner in SQUARE {
        let nearest = f
            .trace
            .rows
            .iter()
            .map(|r| dist(xyz(&r.2), corner))
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 0.0005, "corner {corner:?} missed by {nearest} m");
    }
    let end = f.report["serve"]["final"]["actual_TCP_pose"]
        .as_array()
        .expect("final pose")
        .iter()
        .map(|v| v.as_f64().unwrap_or(f64::NAN))
        .collect::<Vec<_>>();
    assert!(
        dist([end[0], end[1], end[2]], SQUARE[4]) < 0.0005,
        "{end:?}"
    );

    // The node's time is the controller's clock less the first sample's: each state is
    // the served tick of its controller time, and states come every 8 ms (125 Hz).
    let states: Vec<Value> = states_text
        .lines()
        .flat_map(|l| {
            let v: Value = serde_json::from_str(l).expect("json");
            v["data"].as_array().cloned().unwrap_or_default()
        })
        .collect();
    assert!(states.len() > 600, "{} states", states.len());
    let origin = states[0]["status"]["controller_us"]
        .as_u64()
        .expect("clock");
    assert_eq!(states[0]["t"], 0);
    let mut gaps = Vec::new();
    for (i, st) in states.iter().enumerate() {
        let c = st["status"]["controller_us"].as_u64().expect("clock");
        assert_eq!(st["t"].as_u64(), Some(c - origin));
        assert_eq!(
            (
                st["status"]["robot_mode"].as_i64(),
                st["status"]["safety_mode"].as_i64()
            ),
            (Some(7), Some(1))
        );
        let (_, q, _) = f.trace.at(c).unwrap_or_else(|| panic!("no tick at {c} us"));
        let joints: Vec<f64> = st["joints"]
            .as_array()
            .expect("joints")
            .iter()
            .map(|v| v.as_f64().unwrap_or(f64::NAN))
            .collect();
        for j in 0..6 {
            assert!(
                (joints[j] - q[j]).abs() < 1e-9,
                "{joints:?} vs {q:?} at {c}"
            );
        }
        if i > 0 {
            gaps.push(
                c - states[i - 1]["status"]["controller_us"]
                    .as_u64()
                    .unwrap_or(0),
            );
        }
    }
    assert!(gaps.iter().all(|g| g % 8000 == 0), "{gaps:?}");
}

#[test]
fn a_protective_stop_or_an_arm_that_is_not_running_fails_the_run_with_its_reason() {
    let s = Server::start(Some(fresh_base()), &[]);
    // Into the table: the node's own box is opened so that the controller is the one
    // that stops it.
    let out = run(
        &s,
        &graph(),
        &[
            "path.waypoints=[0.7, 0.08, 0.5, 0.7, 0.08, -0.05]",
            "arm.workspace_min=[-2, -2, -1]",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let why = reason(&out);
    assert!(
        why.contains("node 'arm': safety stop at controller time ")
            && why.ends_with(" s: safety_mode 3 PROTECTIVE_STOP; arm stopped"),
        "{why}"
    );
    let r = records(&out);
    let fault = of_type(&r, "fault");
    assert_eq!(fault.len(), 1, "{r:?}");
    assert!(
        fault[0]["reason"]
            .as_str()
            .unwrap_or_default()
            .starts_with("safety stop")
    );
    let mut d = LineClient::dashboard(s.port(29999));
    assert_eq!(d.ask("safetymode"), "Safetymode: PROTECTIVE_STOP");
    // Latched: a second run stops at its first state, before any command.
    let again = run(&s, &graph(), &[]);
    assert_eq!(again.status.code(), Some(1));
    assert!(reason(&again).ends_with("safety_mode 3 PROTECTIVE_STOP; arm stopped"));
    assert_eq!(d.ask("unlock protective stop"), "Protective stop releasing");
    assert_eq!(d.ask("power off"), "Powering off");
    let off = run(&s, &graph(), &[]);
    assert_eq!(off.status.code(), Some(1));
    assert!(
        reason(&off).ends_with(
            " s: robot_mode 3 POWER_OFF (power it on and release the brakes); arm stopped"
        ),
        "{}",
        reason(&off)
    );
    drop(d);
    let f = s.shutdown();
    // The movel into the table and the node's stop after each fault reached the
    // controller; it refused all four (the stops while the stop was latched or the arm
    // was off), and stopped once.
    assert_eq!(f.report["serve"]["programs"], 4, "{}", f.report["serve"]);
    assert_eq!(f.report["summary"]["refused"], 4, "{}", f.report["summary"]);
    assert_eq!(f.report["summary"]["protective_stops"], 1);
}

#[test]
fn a_command_beyond_the_nodes_limits_is_never_sent() {
    let s = Server::start(Some(fresh_base()), &[]);
    // 0.3 m/s, above the graph's max_speed 0.25 (and inside the controller's 1 m/s).
    let out = run(&s, &graph(), &["path.speed=0.3"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(
        reason(&out),
        "error: node 'arm': refused movel stamped 0 µs: movel speed 0.3 m/s is above max_speed 0.25 m/s; arm stopped"
    );
    let f = s.shutdown();
    // Only the node's stop reached the controller; the arm never moved.
    assert_eq!(f.report["serve"]["programs"], 1);
    let (first, last) = (&f.trace.rows[0], &f.trace.rows[f.trace.rows.len() - 1]);
    assert_eq!((first.1, first.2), (last.1, last.2));
}

/// Waits for `child` at most `limit`; its output.
fn wait(mut child: Child, limit: Duration) -> Output {
    let deadline = Instant::now() + limit;
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the run did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().expect("output")
}

#[test]
fn a_stalled_stream_stops_the_arm_and_fails_the_run() {
    let s = Server::start(Some(fresh_base()), &[]);
    let child = spawn(&s, &graph(), &["arm.stall_ms=100"]);
    // Mid-way along the first edge (a movel to x = 0.8), the controller freezes.
    let mut d = LineClient::dashboard(s.port(29999));
    let deadline = Instant::now() + Duration::from_secs(20);
    while d.ask("running") != "Program running: true" {
        assert!(Instant::now() < deadline, "the movel never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let pid = s.pid() as i32;
    // SAFETY: signals to the child process this test started.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    let out = wait(child, Duration::from_secs(10));
    unsafe { libc::kill(pid, libc::SIGCONT) };
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(
        reason(&out),
        format!(
            "error: node 'arm': RTDE stream from 127.0.0.1:{} stalled: no data package for 100 ms; arm stopped",
            s.port(30004)
        )
    );
    // The stop reaches the controller when it runs again: the arm halts short of the
    // corner (a movel left alone would have run on to x = 0.8).
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(d.ask("running"), "Program running: false");
    drop(d);
    let f = s.shutdown();
    // The movel and the node's stop.
    assert_eq!(f.report["serve"]["programs"], 2);
    let rows = &f.trace.rows;
    let x_end = rows[rows.len() - 1].2[0];
    assert!(
        x_end > 0.7 && x_end < 0.79,
        "the arm went on to x = {x_end}"
    );
    let end = rows.len() - 1;
    assert_eq!(rows[end].2, rows[end - 50].2, "still moving at the end");
}

#[test]
fn a_lost_connection_fails_the_run_with_its_reason() {
    let s = Server::start(Some(fresh_base()), &[]);
    let (rtde, script) = (s.port(30004), s.port(30002));
    let child = spawn(&s, &graph(), &[]);
    std::thread::sleep(Duration::from_millis(1500));
    let f = s.shutdown();
    assert_eq!(f.code, Some(0));
    let out = wait(child, Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    // The controller closes both connections; whichever the node reads first is named.
    let why = reason(&out);
    let rtde = format!("lost the RTDE connection to 127.0.0.1:{rtde}: ");
    let script = format!("lost the script connection to 127.0.0.1:{script}: ");
    assert!(
        why.starts_with("error: node 'arm': ") && (why.contains(&rtde) || why.contains(&script)),
        "{why}"
    );
}
