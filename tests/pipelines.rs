//! The closed-loop pipelines end to end in the simulated cell, judged from ground truth (the
//! cell's grasp metrics): `graphs/model_free.yaml` and `graphs/model_based.yaml` on the
//! one-box scene. Slow in a debug build (the cell renders every frame): run with
//! `cargo test --release --test pipelines`.

use flowgrasp::RunOptions;
use std::path::Path;

/// Runs a graph file with overrides and returns the cell's metrics records.
fn run(graph: &str, dir: &Path, extra: &[&str]) -> Vec<serde_json::Value> {
    let yaml = std::fs::read_to_string(graph).expect("graph file");
    let metrics = dir.join("metrics.jsonl");
    let progress = dir.join("progress.jsonl");
    let mut overrides = vec![
        format!("metrics.path={}", metrics.display()),
        format!("progress.path={}", progress.display()),
    ];
    overrides.extend(extra.iter().map(|s| s.to_string()));
    flowgrasp::run_graph_str(
        &yaml,
        flowgrasp::registry(),
        &overrides,
        &RunOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{graph}: {e}"));
    std::fs::read_to_string(&metrics)
        .expect("metrics written")
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("json line")["data"].clone())
        .collect()
}

fn grasps(records: &[serde_json::Value]) -> Vec<&serde_json::Value> {
    records.iter().filter(|r| r["type"] == "grasp").collect()
}

fn assert_placed_within(records: &[serde_json::Value], e_gp_cm: f64, e_gr_deg: f64) {
    let g = grasps(records);
    assert!(!g.is_empty(), "no grasp attempted: {records:?}");
    let ok = g
        .iter()
        .find(|g| g["held"] == true)
        .unwrap_or_else(|| panic!("no grasp held: {g:?}"));
    assert_eq!(ok["success"], true, "{ok}");
    let gp = ok["e_gp_cm"].as_f64().expect("e_gp_cm");
    let gr = ok["e_gr_deg"].as_f64().expect("e_gr_deg");
    assert!(gp <= e_gp_cm, "e_gp {gp} cm > {e_gp_cm}: {ok}");
    assert!(gr <= e_gr_deg, "e_gr {gr} deg > {e_gr_deg}: {ok}");
    let summary = records
        .iter()
        .find(|r| r["type"] == "summary")
        .expect("summary");
    assert!(summary["ss"].as_f64().expect("ss") > 0.0, "{summary}");
    // No refused command and no protective stop on the way.
    assert!(
        !records.iter().any(|r| r["type"] == "refused"),
        "refused commands: {records:?}"
    );
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "closed-loop simulation: run with --release"
)]
fn model_free_grasps_and_places_the_single_box() {
    let dir = tempfile::tempdir().expect("tempdir");
    let records = run(
        "graphs/model_free.yaml",
        dir.path(),
        &["cell.scene=single", "cell.duration_s=60"],
    );
    // The paper's limits L_P = 2 cm, L_R = 15 deg; the simulated cell does better.
    assert_placed_within(&records, 1.5, 12.0);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "closed-loop simulation: run with --release"
)]
fn model_based_grasps_and_places_the_single_box() {
    let dir = tempfile::tempdir().expect("tempdir");
    let records = run(
        "graphs/model_based.yaml",
        dir.path(),
        &["cell.scene=single", "cell.duration_s=60"],
    );
    // Measured 0.90 cm and 0.14 deg (seed 7); most of e_gp is the cell's stated camera
    // mounting error (tilt and offset against the nominal hand-eye transform, about 8 mm at
    // the scan's 72 cm depth), which no step of the pipeline calibrates.
    assert_placed_within(&records, 1.5, 2.0);
}
