//! `flowgrasp sim serve` driven by a client nobody here wrote: SDU's ur_rtde 1.6.5 from
//! PyPI (pinned in .ci/requirements.txt, installed into .venv by .ci/python-env). Its
//! interfaces use the standard ports, so these tests take turns on 127.0.0.1. They fail,
//! never skip, when the Python environment is missing.

mod common;
mod ur_server;

use common::python::python;

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use ur_server::{Finished, Server};

/// The standard ports are one set: one served controller at a time.
static STANDARD_PORTS: Mutex<()> = Mutex::new(());

/// Runs tests/python/SCRIPT with ARGS, at most `limit`, and parses its JSON output.
fn run_python(script: &str, args: &[&str], limit: Duration) -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(script);
    let mut child = Command::new(python())
        .arg(&path)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    // Read both pipes while the script runs: a full pipe would block it.
    let drain = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut text = String::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_string(&mut text);
            }
            text
        })
    };
    let stdout = drain(
        child
            .stdout
            .take()
            .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
    );
    let stderr = drain(
        child
            .stderr
            .take()
            .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
    );
    let deadline = Instant::now() + limit;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{script} {args:?} ran past {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let (stdout, stderr) = (
        stdout.join().unwrap_or_default(),
        stderr.join().unwrap_or_default(),
    );
    assert!(
        status.success(),
        "{script} {args:?} failed ({status:?}); if ur_rtde is missing run .ci/python-env\n{stdout}\n{stderr}"
    );
    serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("{script}: {e}: {stdout}\n{stderr}"))
}

fn served<T>(extra: &[&str], client: impl FnOnce(&mut Server) -> T) -> (T, Finished) {
    let _turn = STANDARD_PORTS.lock().unwrap_or_else(|e| e.into_inner());
    let mut server = Server::start(None, extra);
    let result = client(&mut server);
    let finished = server.shutdown();
    assert_eq!(finished.code, Some(0), "{:?}", finished.log);
    (result, finished)
}

fn six(v: &Value) -> [f64; 6] {
    let a = v.as_array().unwrap_or_else(|| panic!("a list: {v}"));
    assert_eq!(a.len(), 6, "{v}");
    std::array::from_fn(|i| a[i].as_f64().unwrap_or(f64::NAN))
}

/// Each sample equals the served state of its tick within 1e-6.
fn assert_samples_are_the_served_state(samples: &[Value], finished: &Finished) -> usize {
    assert!(!samples.is_empty());
    for s in samples {
        let t_us = (s["t"].as_f64().unwrap_or(f64::NAN) * 1e6).round() as u64;
        let (_, q, tcp) = finished
            .trace
            .at(t_us)
            .unwrap_or_else(|| panic!("no served tick at {t_us} us"));
        let (sq, stcp) = (six(&s["q"]), six(&s["tcp"]));
        for i in 0..6 {
            assert!(
                (sq[i] - q[i]).abs() < 1e-6,
                "q at {t_us} us: {sq:?} vs {q:?}"
            );
            assert!(
                (stcp[i] - tcp[i]).abs() < 1e-6,
                "TCP at {t_us} us: {stcp:?} vs {tcp:?}"
            );
        }
    }
    samples.len()
}

/// Sample timestamps increase by whole periods of `period_s` (a poller may miss some) and
/// the shortest step is one period: the stream runs at 1 / `period_s`.
fn assert_timestamps_step_by(samples: &[Value], period_s: f64) {
    let t: Vec<f64> = samples
        .iter()
        .map(|s| s["t"].as_f64().unwrap_or(f64::NAN))
        .collect();
    let mut shortest = f64::INFINITY;
    for w in t.windows(2) {
        let steps = (w[1] - w[0]) / period_s;
        assert!(
            steps >= 0.5 && (steps - steps.round()).abs() < 1e-6,
            "{} -> {}",
            w[0],
            w[1]
        );
        shortest = shortest.min(w[1] - w[0]);
    }
    assert!(
        (shortest - period_s).abs() < 1e-9,
        "shortest step {shortest} s"
    );
}

#[test]
fn receive_interface_reads_the_simulated_state_at_500_hz() {
    let (out, finished) = served(&[], |_| {
        run_python(
            "ur_rtde_receive.py",
            &["127.0.0.1", "1.0"],
            Duration::from_secs(30),
        )
    });
    let samples = out["samples"].as_array().expect("samples");
    let n = assert_samples_are_the_served_state(samples, &finished);
    assert_timestamps_step_by(samples, 0.002);
    assert!(n > 200, "{n} samples");
    let span =
        samples[n - 1]["t"].as_f64().unwrap_or(0.0) - samples[0]["t"].as_f64().unwrap_or(0.0);
    // Late ticks on a loaded machine slow the controller's clock, never speed it up.
    assert!(
        (0.5..1.1).contains(&span),
        "controller time advanced {span} s in 1 s of wall time"
    );
    assert_eq!(
        (out["safety_mode"].as_i64(), out["robot_mode"].as_i64()),
        (Some(1), Some(7))
    );
    // Nothing the client asked for was missing.
    assert_eq!(
        finished.report["serve"]["protocol_errors"], 0,
        "{:?}",
        finished.log
    );
}

#[test]
fn a_cb3_controller_streams_at_125_hz() {
    let (out, finished) = served(&["--cb3"], |_| {
        run_python(
            "ur_rtde_receive.py",
            &["127.0.0.1", "0.6"],
            Duration::from_secs(30),
        )
    });
    let samples = out["samples"].as_array().expect("samples");
    assert_samples_are_the_served_state(samples, &finished);
    assert_timestamps_step_by(samples, 0.008);
}

#[test]
fn control_interface_movel_ends_on_the_pose_and_streams_the_path() {
    let (out, finished) = served(&[], |_| {
        run_python(
            "ur_rtde_control.py",
            &["127.0.0.1", "movel"],
            Duration::from_secs(60),
        )
    });
    assert_eq!(
        (
            out["program_running"].as_bool(),
            out["ok_async"].as_bool(),
            out["ok_back"].as_bool()
        ),
        (Some(true), Some(true), Some(true))
    );
    let close = |a: &Value, b: &Value| {
        let (a, b) = (
            flowgrasp_ur_protocol::pose::to_isometry(&six(a)),
            flowgrasp_ur_protocol::pose::to_isometry(&six(b)),
        );
        (
            (a.translation.vector - b.translation.vector).norm(),
            a.rotation.angle_to(&b.rotation),
        )
    };
    let (dp, dr) = close(&out["reached"], &out["target"]);
    assert!(
        dp < 1e-4 && dr < 0.01,
        "ended {dp} m, {dr} rad off the target"
    );
    let (dp, dr) = close(&out["back"], &out["start"]);
    assert!(
        dp < 1e-4 && dr < 0.01,
        "came back {dp} m, {dr} rad off the start"
    );
    // 0.122 m at 0.25 m/s with 1.2 m/s^2: 0.70 s, and the blocking call returned after it.
    let seconds = out["seconds_back"].as_f64().unwrap_or(0.0);
    assert!(
        (0.69..2.0).contains(&seconds),
        "blocking moveL returned after {seconds} s"
    );
    let samples = out["samples"].as_array().expect("samples");
    let n = assert_samples_are_the_served_state(samples, &finished);
    // The samples span the motion: the first near the start, poses all along the way.
    let moving = samples
        .windows(2)
        .filter(|w| w[0]["tcp"] != w[1]["tcp"])
        .count();
    assert!(n > 200 && moving > 100, "{n} samples, {moving} with motion");
    assert_eq!(finished.report["summary"]["protective_stops"], 0);
}

#[test]
fn control_interface_speedl_for_one_second_moves_xd_times_t() {
    let (out, _) = served(&[], |_| {
        run_python(
            "ur_rtde_control.py",
            &["127.0.0.1", "speedl"],
            Duration::from_secs(60),
        )
    });
    let (start, end) = (six(&out["start"]), six(&out["end"]));
    let moved: Vec<f64> = (0..3).map(|i| end[i] - start[i]).collect();
    // xd = 0.1 m/s along y for t = 1 s.
    assert!((moved[1] - 0.1).abs() < 0.002, "moved {moved:?}");
    assert!(
        moved[0].abs() < 1e-3 && moved[2].abs() < 1e-3,
        "moved {moved:?}"
    );
    assert!(
        six(&out["speed_at_end"]).iter().all(|v| v.abs() < 1e-9),
        "{}",
        out["speed_at_end"]
    );
}

#[test]
fn control_interface_stopl_stops_the_arm() {
    let (out, _) = served(&[], |_| {
        run_python(
            "ur_rtde_control.py",
            &["127.0.0.1", "stopl"],
            Duration::from_secs(60),
        )
    });
    let before = six(&out["speed_before"]);
    assert!((before[1] + 0.1).abs() < 1e-3, "{before:?}");
    assert!(
        six(&out["speed_after"]).iter().all(|v| v.abs() < 1e-9),
        "{}",
        out["speed_after"]
    );
    assert!(
        six(&out["drift"]).iter().all(|v| v.abs() < 1e-9),
        "{}",
        out["drift"]
    );
}

#[test]
fn movej_beyond_the_joint_limits_is_refused_with_a_protective_stop_until_unlocked() {
    let (out, finished) = served(&[], |_| {
        run_python(
            "ur_rtde_control.py",
            &["127.0.0.1", "limits"],
            Duration::from_secs(60),
        )
    });
    assert_eq!(out["ok"], false);
    assert_eq!(out["q_after"], out["q_before"], "the arm must not move");
    assert_eq!(
        (
            out["safety_mode_stopped"].as_i64(),
            out["protective_stopped"].as_bool()
        ),
        (Some(3), Some(true))
    );
    assert_eq!(out["safety_status_text"], "Safetystatus: PROTECTIVE_STOP");
    assert_eq!(
        (
            out["safety_mode_unlocked"].as_i64(),
            out["protective_stopped_after"].as_bool()
        ),
        (Some(1), Some(false))
    );
    let summary = &finished.report["summary"];
    assert_eq!(
        (
            summary["refused"].as_u64(),
            summary["protective_stops"].as_u64()
        ),
        (Some(1), Some(1))
    );
    assert!(
        finished.logged(
            "protective stop: command refused: movej target joint 2 = 3.500 rad outside its limits"
        ),
        "{:?}",
        finished.log
    );
}

#[test]
fn a_control_client_that_drops_mid_motion_leaves_the_arm_stopped() {
    let ((dropped, after), finished) = served(&[], |_| {
        let dropped = run_python(
            "ur_rtde_control.py",
            &["127.0.0.1", "drop"],
            Duration::from_secs(60),
        );
        std::thread::sleep(Duration::from_millis(500));
        let after = run_python(
            "ur_rtde_receive.py",
            &["127.0.0.1", "0.3"],
            Duration::from_secs(30),
        );
        (dropped, after)
    });
    assert!(
        (six(&dropped["speed_before_drop"])[1] - 0.05).abs() < 1e-3,
        "{dropped}"
    );
    let samples = after["samples"].as_array().expect("samples");
    let first = &samples[0]["tcp"];
    assert!(
        samples.iter().all(|s| &s["tcp"] == first),
        "the arm still moves after the drop"
    );
    assert!(
        finished.logged("with inputs disconnected: program stopped, arm stopped"),
        "{:?}",
        finished.log
    );
    // Stopped within the stop's ramp, not after the 30 s the speedl asked for.
    let travelled =
        finished.trace.rows.last().map_or(0.0, |r| r.2[1]) - finished.trace.rows[0].2[1];
    assert!(
        (0.01..0.06).contains(&travelled),
        "travelled {travelled} m along y"
    );
}
