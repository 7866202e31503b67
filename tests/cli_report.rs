//! `flowgrasp run --report`: the sections the simulated cell publishes (grasps, summary,
//! timing) agree with its metrics records, the text block ends the run's output, and an
//! empty scene finishes cleanly with zero grasps.

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).expect("report written");
    serde_json::from_str(&text).expect("report is JSON")
}

/// The `data` of every metrics line.
fn metrics(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .expect("metrics written")
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).expect("JSON line")["data"].clone())
        .collect()
}

fn run_report(dir: &Path, graph: &str, extra: &[&str]) -> (Value, String) {
    let graph = write(dir, "g.yaml", graph);
    let report = dir.join("report.json");
    let mut args = vec!["run", arg(&graph), "--report", arg(&report)];
    args.extend(extra);
    let out = flowgrasp(&args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    (read_json(&report), stderr(&out))
}

#[test]
fn report_grasps_agree_with_the_metrics_records() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (report, err) = run_report(dir.path(), &ground_truth_graph("single"), &[]);
    let records = metrics(dir.path());
    let emitted: Vec<&Value> = records.iter().filter(|r| r["type"] == "grasp").collect();
    let grasps = report["grasps"].as_array().expect("grasps list");
    assert_eq!(grasps.len(), 1, "{report:#}");
    assert_eq!(grasps.len(), emitted.len());
    for (g, m) in grasps.iter().zip(&emitted) {
        for key in [
            "object", "attempt", "name", "held", "e_gp_cm", "e_gr_deg", "success", "d_p_cm",
            "d_r_deg", "q_g",
        ] {
            assert!(!g[key].is_null(), "grasp lacks {key}: {g}");
            assert_eq!(g[key], m[key], "{key}: report {g} vs metrics {m}");
        }
    }
    let g = &grasps[0];
    assert_eq!(
        (g["object"].as_u64(), g["attempt"].as_u64()),
        (Some(1), Some(1))
    );
    assert_eq!(g["name"], "medium box 15x10x10");
    // Ground truth in, a clean grasp out (the paper's limits L_P 2 cm, L_R 15 deg).
    assert_eq!(g["success"], true);
    assert!(g["e_gp_cm"].as_f64().is_some_and(|e| e < 0.5), "{g}");

    let summary = &report["summary"];
    assert_eq!(summary["scene"], "single");
    assert_eq!(summary["seed"], 7);
    for (key, value) in [
        ("objects_total", 1),
        ("placed", 1),
        ("failed", 0),
        ("not_attempted", 0),
        ("grasps", 1),
        ("refused", 0),
        ("protective_stops", 0),
        ("collisions", 0),
    ] {
        assert_eq!(summary[key], value, "{key}: {summary:#}");
    }
    assert_eq!(summary["all_placed"], true);
    assert_eq!(summary["objects"][0]["outcome"], "placed");
    let overall = &summary["overall"];
    assert_eq!(summary["rows"][0]["object"], "medium box 15x10x10");
    assert_eq!(overall["ss"], 1.0);
    // The metrics port's closing summary has the same means.
    let closing = records
        .iter()
        .find(|r| r["type"] == "summary")
        .expect("summary record");
    for key in ["e_gp_cm", "e_gr_deg", "d_p_cm", "d_r_deg", "q_g", "ss"] {
        assert_eq!(overall[key], closing[key], "{key}");
    }
    assert_eq!(overall["e_gp_cm"], g["e_gp_cm"]);

    let timing = &report["timing"];
    // The cell is the only source: its event count is the engine's.
    assert_eq!(timing["events"], report["events"]);
    assert_eq!(timing["simulated_s"], summary["simulated_s"]);
    let simulated = timing["simulated_s"].as_f64().expect("simulated_s");
    assert!(simulated > 5.0 && simulated < 30.0, "{timing}");
    assert!(timing["wall_s"].as_f64().is_some_and(|w| w > 0.0));
    assert!(timing["real_time_factor"].as_f64().is_some_and(|r| r > 0.0));
    let latency = &timing["latency"];
    let l = |k: &str| latency[k].as_f64().unwrap_or(f64::NAN);
    assert!(
        latency["samples"].as_u64().is_some_and(|n| n > 10),
        "{latency}"
    );
    assert!(
        l("p50_us") <= l("p99_us") && l("p99_us") <= l("max_us"),
        "{latency}"
    );
    let stages: Vec<&str> = timing["stages"]
        .as_array()
        .expect("stages")
        .iter()
        .filter_map(|s| s["id"].as_str())
        .collect();
    assert_eq!(stages, ["cell", "sequencer", "progress", "metrics"]);

    // Progress lines during the run, the table and the timing after the summary line.
    assert!(err.contains("] object 1: phase grasp\n"), "{err}");
    let tail = err
        .split_once("flowgrasp: ")
        .map(|(_, tail)| tail)
        .expect("summary line");
    assert!(tail.contains("1 of 1 object(s) placed"), "{err}");
    assert!(tail.contains("\nmedium box 15x10x10 "), "{err}");
    assert!(tail.contains("\nAverage/Overall "), "{err}");
    assert!(tail.contains("\ncontrol latency"), "{err}");
    assert!(
        tail.contains("\nper-stage time per event (ns): cell "),
        "{err}"
    );
    // The sequencer's account: nothing skipped or failed; the cell ended the run once the
    // object was placed, before the sequence looked for another.
    let sequence = &report["sequence"];
    let expected = serde_json::json!({"reason": null, "objects": 1, "placed": 1, "events": []});
    for key in ["reason", "objects", "placed", "events"] {
        assert_eq!(sequence[key], expected[key], "{key}: {sequence}");
    }
    assert!(
        tail.contains("\nsequence: the run ended first (1 object(s) started, 1 placed)\n"),
        "{err}"
    );

    // Two workers: the same grasps.
    let (two, _) = run_report(dir.path(), &ground_truth_graph("single"), &["-w", "2"]);
    assert_eq!(two["grasps"], report["grasps"]);
}

#[test]
fn an_empty_scene_finishes_cleanly_with_zero_grasps() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(dir.path(), "empty.yaml", "name: empty\nobjects: []\n");
    let (report, err) = run_report(dir.path(), &ground_truth_graph("empty.yaml"), &[]);
    assert_eq!(report["ok"], true);
    assert_eq!(report["grasps"], serde_json::json!([]));
    let summary = &report["summary"];
    assert_eq!(summary["objects_total"], 0);
    assert_eq!(summary["placed"], 0);
    assert_eq!(summary["grasps"], 0);
    assert!(summary["overall"].is_null(), "{summary}");
    assert!(report["timing"]["latency"].is_null());
    // The cell ends an empty scene's run at once: the sequencer started nothing.
    let nothing = serde_json::json!({"reason": null, "objects": 0, "placed": 0, "events": [],
                                     "phases": [], "attempts": []});
    assert_eq!(report["sequence"], nothing);
    assert!(
        err.contains("0 attempt(s), 0 of 0 object(s) placed"),
        "{err}"
    );
}

/// What the report page draws: the grasp's poses agree with its metrics, the trace counts
/// every event and samples the TCP once per period, the latency histogram holds every
/// sample, and the sequencer's phases and attempts are listed.
#[test]
fn report_has_the_poses_trace_histogram_and_phases_the_page_draws() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (report, _) = run_report(dir.path(), &ground_truth_graph("single"), &[]);
    let nums = |v: &Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    };
    let g = &report["grasps"][0];
    let (object, tcp) = (nums(&g["object_pose"]), nums(&g["tcp_pose"]));
    assert_eq!((object.len(), tcp.len()), (4, 4), "{g}");
    // e_gp is the planar distance of the two; e_gr the closing axis against the short side
    // (the box's y edge: its first edge is the long one), folded to 0..90 degrees.
    let e_gp = (tcp[0] - object[0]).hypot(tcp[1] - object[1]) * 100.0;
    assert!(
        (e_gp - g["e_gp_cm"].as_f64().unwrap_or(f64::NAN)).abs() < 1e-9,
        "{g}"
    );
    let d = (tcp[3] - (object[3] + 90.0)).rem_euclid(180.0);
    let e_gr = if d > 90.0 { 180.0 - d } else { d };
    assert!(
        (e_gr - g["e_gr_deg"].as_f64().unwrap_or(f64::NAN)).abs() < 1e-6,
        "{g}"
    );

    let trace = &report["trace"];
    assert_eq!(trace["period_us"], 50_000);
    let events = nums(&trace["events"]);
    assert_eq!(
        events.iter().sum::<f64>(),
        report["events"].as_f64().unwrap_or(-1.0)
    );
    let points = trace["tcp"].as_array().expect("tcp path");
    let simulated_us = report["timing"]["simulated_s"].as_f64().unwrap_or(0.0) * 1e6;
    assert_eq!(points.len(), (simulated_us / 50_000.0).ceil() as usize);
    // Robot states every 2 ms from 0: each period's first one is at its start.
    for (k, p) in points.iter().enumerate() {
        assert_eq!(p[0].as_f64(), Some(k as f64 * 50_000.0), "{p}");
    }

    let latency = &report["timing"]["latency"];
    let (edges, counts) = (
        nums(&latency["histogram"]["edges_us"]),
        nums(&latency["histogram"]["counts"]),
    );
    assert_eq!(edges.len(), counts.len() + 1);
    assert!(edges.windows(2).all(|w| w[0] < w[1]), "{edges:?}");
    assert_eq!(
        counts.iter().sum::<f64>(),
        latency["samples"].as_f64().unwrap_or(-1.0)
    );
    let max = latency["max_us"].as_f64().unwrap_or(f64::NAN);
    assert!(edges[0] <= max && max < edges[edges.len() - 1], "{latency}");

    let sequence = &report["sequence"];
    let phases: Vec<&str> = sequence["phases"]
        .as_array()
        .expect("phases")
        .iter()
        .filter_map(|p| p["phase"].as_str())
        .collect();
    assert_eq!(phases.first(), Some(&"explore"), "{phases:?}");
    assert!(phases.contains(&"grasp"), "{phases:?}");
    let attempts = sequence["attempts"].as_array().expect("attempts");
    assert_eq!(attempts.len(), 1, "{sequence}");
    let a = &attempts[0];
    assert_eq!(a["held"], true);
    assert!(
        a["t"].as_f64() >= g["t"].as_f64(),
        "judged after the fingers stopped: {a}"
    );
    // From ground truth: the estimate grasped is the object, within a millimetre.
    let xy = nums(&a["xy"]);
    assert!(
        (xy[0] - object[0]).hypot(xy[1] - object[1]) < 1e-3,
        "{a} vs {object:?}"
    );
    assert_eq!(nums(&a["size_cm"]).len(), 2);
}
