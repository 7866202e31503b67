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
    assert_eq!(sequence, &expected);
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
    let nothing = serde_json::json!({"reason": null, "objects": 0, "placed": 0, "events": []});
    assert_eq!(report["sequence"], nothing);
    assert!(
        err.contains("0 attempt(s), 0 of 0 object(s) placed"),
        "{err}"
    );
}
