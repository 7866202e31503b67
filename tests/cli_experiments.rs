//! `flowgrasp experiments`: a tiny set (a ground-truth grasp and a run that cannot start),
//! one seed: summary.csv has exactly the header and one row per experiment, the values of the
//! run's report, and the failed run is recorded, not fatal.

mod common;
use common::*;
use serde_json::Value;

#[test]
fn writes_the_summary_of_each_experiment() {
    let dir = tempfile::tempdir().expect("temp dir");
    let graph = write(dir.path(), "gt.yaml", &ground_truth_graph("single"));
    let set = write(
        dir.path(),
        "set.yaml",
        "version: 1\nexperiments:\n  - { name: gt, graph: gt.yaml, set: [cell.scene=single] }\n  - { name: broken, graph: gt.yaml, set: [cell.duration_s=-1] }\n",
    );
    let out_dir = dir.path().join("out");
    let out = flowgrasp(&[
        "experiments",
        arg(&set),
        "--seeds",
        "1",
        "--out",
        arg(&out_dir),
    ]);
    // One run failed: recorded, and the exit status says so.
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("] gt seed 1: 1 of 1 placed, 1 grasp(s)"),
        "{err}"
    );
    assert!(err.contains("] broken seed 1: FAILED (exit 2: "), "{err}");
    // Not a terminal: plain result lines, no progress bars.
    assert!(!err.contains('\x1b') && !err.contains("ETA"), "{err}");

    let report: Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("runs/gt_seed1.report.json")).expect("report"),
    )
    .expect("JSON");
    let g = &report["grasps"][0];
    let f3 = |k: &str| format!("{:.3}", g[k].as_f64().expect(k));
    let csv = std::fs::read_to_string(out_dir.join("summary.csv")).expect("summary.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "experiment,graph,runs,completed,all_placed,grasps,e_gp_cm,e_gr_deg,ss,d_p_cm,d_r_deg,q_g,collisions,refused,protective_stops,rtf,latency_p50_us,latency_p99_us"
    );
    assert_eq!(lines.len(), 3, "{csv}");
    let fields: Vec<&str> = lines[1].split(',').collect();
    let collisions = report["summary"]["collisions"]
        .as_u64()
        .map_or(String::new(), |n| n.to_string());
    let expected = [
        "gt".to_string(),
        graph.display().to_string(),
        "1".into(),
        "1".into(),
        "1".into(),
        "1".into(),
        f3("e_gp_cm"),
        f3("e_gr_deg"),
        "1.000".into(),
        f3("d_p_cm"),
        f3("d_r_deg"),
        f3("q_g"),
        collisions,
        "0".into(),
        "0".into(),
    ];
    assert_eq!(fields[..15], expected, "{csv}");
    // Wall-clock figures: numbers, in order.
    let num = |i: usize| fields[i].parse::<f64>().unwrap_or(f64::NAN);
    assert!(num(15) > 0.0, "rtf: {csv}");
    assert!(num(16) > 0.0 && num(16) <= num(17), "latency: {csv}");
    assert_eq!(
        lines[2],
        format!("broken,{},1,0,0,0,,,,,,,,,,,,", graph.display())
    );

    let md = std::fs::read_to_string(out_dir.join("summary.md")).expect("summary.md");
    assert!(md.contains("| gt | "), "{md}");
    assert!(md.contains("\nmedium box 15x10x10 "), "{md}");
    assert!(md.contains("- broken seed 1: exit 2: "), "{md}");
    let runs = std::fs::read_to_string(out_dir.join("runs.csv")).expect("runs.csv");
    assert_eq!(runs.lines().count(), 3, "{runs}");
    assert!(
        runs.lines()
            .nth(1)
            .is_some_and(|l| l.starts_with("gt,1,ok,1,1,1,")),
        "{runs}"
    );
}

#[test]
fn unknown_experiment_names_are_usage_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(dir.path(), "gt.yaml", &ground_truth_graph("single"));
    let set = write(
        dir.path(),
        "set.yaml",
        "version: 1\nexperiments:\n  - { name: gt, graph: gt.yaml }\n",
    );
    let out = flowgrasp(&[
        "experiments",
        arg(&set),
        "--only",
        "gtt",
        "--out",
        arg(dir.path()),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "error: --only gtt: no such experiment in {} (experiments: gt)\n",
            set.display()
        )
    );
    let bad = write(
        dir.path(),
        "bad.yaml",
        "version: 1\nexperiments:\n  - { name: gt, graf: gt.yaml }\n",
    );
    let out = flowgrasp(&["experiments", arg(&bad)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("unknown field `graf`"),
        "{}",
        stderr(&out)
    );
}

/// On a terminal (`script` gives the command a pseudo-terminal) the runs get progress bars:
/// the overall one with the ETA, and the result line of each finished run above them.
#[test]
fn a_terminal_shows_progress_bars_and_the_result_lines() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(dir.path(), "gt.yaml", &ground_truth_graph("single"));
    let set = write(
        dir.path(),
        "set.yaml",
        "version: 1\nexperiments:\n  - { name: gt, graph: gt.yaml }\n",
    );
    let command = format!(
        "{} experiments {} --seeds 2 --out {}",
        env!("CARGO_BIN_EXE_flowgrasp"),
        arg(&set),
        arg(&dir.path().join("out"))
    );
    let out = std::process::Command::new("script")
        .args(["-qefc", &command, "/dev/null"])
        .env_remove("RUST_LOG")
        .stdin(std::process::Stdio::null())
        .output()
        .expect("run script (util-linux)");
    let screen = stdout(&out);
    assert!(out.status.success(), "{screen}");
    assert!(
        screen.contains("runs, ") && screen.contains("ETA"),
        "{screen}"
    );
    assert!(screen.contains("/2 runs"), "{screen}");
    assert!(screen.contains("[1/2] gt seed "), "{screen}");
    assert!(screen.contains("[2/2] gt seed "), "{screen}");
    assert!(screen.contains("1 of 1 placed"), "{screen}");
}
