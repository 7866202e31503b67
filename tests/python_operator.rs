//! The `python` operator (plugins/python) through the CLI, with the NumPy and dv-processing
//! 2.0.4 of .venv (created by .ci/python-env; the embedded interpreter finds its
//! site-packages through VIRTUAL_ENV). The tests fail, never skip, when .venv is missing.
#![cfg(feature = "python")]

mod common;

use common::python::venv;
use common::{arg, rpg_text, stderr, stdout, write};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the binary with VIRTUAL_ENV naming the repository's .venv.
fn flowgrasp_py(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flowgrasp"))
        .args(args)
        .env("VIRTUAL_ENV", venv())
        .env_remove("PYTHONPATH")
        .env_remove("RUST_LOG")
        .output()
        .expect("run flowgrasp")
}

/// The events of a sink.jsonl file, in order.
fn jsonl_events(path: &Path) -> Vec<(u64, u64, u64, bool)> {
    let text = std::fs::read_to_string(path).expect("the sink wrote its file");
    let mut events = Vec::new();
    for line in text.lines() {
        let record: Value = serde_json::from_str(line).expect("a JSON line");
        assert_eq!(record["kind"], "events");
        for e in record["data"].as_array().expect("events") {
            events.push((
                e["t"].as_u64().unwrap(),
                e["x"].as_u64().unwrap(),
                e["y"].as_u64().unwrap(),
                e["polarity"].as_bool().unwrap(),
            ));
        }
    }
    events
}

fn python_node(module: &str, class: &str, params: &str) -> String {
    format!(
        "  - id: py\n    op: python\n    inputs: {{ in: replay.events }}\n    params: {{ module: {module}, class: {class}, params: {{ {params} }} }}\n"
    )
}

const REPLAY_TEXT: &str = "version: 1\nname: t\nnodes:\n  - id: replay\n    op: replay.text\n    params: { path: events.txt, batch_events: 1000 }\n";

#[test]
fn describe_python_lists_its_ports_and_parameters() {
    let out = flowgrasp_py(&["describe", "python"]);
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(text.starts_with("python (operator): a Python class or function as an operator"));
    for line in [
        "  in             any          events (a NumPy structured array",
        "  events         events       the events the code returned",
        "  records        records      the dicts the code returned",
        "  module         string       required: a .py file",
        "  params         mapping      default {}: passed to the class or function",
    ] {
        assert!(text.contains(line), "{line} in:\n{text}");
    }
}

/// The demo recording of examples/custom_operator.rs: a hot pixel at (100, 100) every
/// 100 µs for 1 s, and 1 000 background events elsewhere.
fn hot_pixel_recording(dir: &Path) {
    let mut events = Vec::new();
    for i in 0..10_000u64 {
        events.push((i * 100, 100, 100, 1));
        if i % 10 == 0 {
            events.push((
                i * 100,
                ((i / 10) % 346) as u16,
                (150 + (i / 10) % 50) as u16,
                0,
            ));
        }
    }
    write(dir, "events.txt", &rpg_text(&events));
}

#[test]
fn the_numpy_hot_pixel_filter_caps_the_hot_pixel_per_window() {
    let dir = tempfile::tempdir().unwrap();
    hot_pixel_recording(dir.path());
    let module = root().join("examples/python/hot_pixel.py");
    let graph = format!(
        "{REPLAY_TEXT}{}  - id: out\n    op: sink.jsonl\n    inputs: {{ in: py.events }}\n    params: {{ path: kept.jsonl }}\n  - id: summary\n    op: sink.jsonl\n    inputs: {{ in: py.records }}\n    params: {{ path: summary.jsonl }}\n",
        python_node(
            arg(&module),
            "HotPixelFilter",
            "window_us: 100000, max_events: 20"
        )
    );
    let graph = write(dir.path(), "g.yaml", &graph);
    let out = flowgrasp_py(&["run", arg(&graph)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let kept = jsonl_events(&dir.path().join("kept.jsonl"));
    // 10 windows of 100 ms: the hot pixel keeps 20 events in each; the 1 000 others pass.
    assert_eq!(kept.len(), 1_200);
    let hot: Vec<_> = kept.iter().filter(|e| (e.1, e.2) == (100, 100)).collect();
    assert_eq!(hot.len(), 200);
    assert_eq!(hot[19].0, 1_900);
    assert_eq!(hot[20].0, 100_000, "the second window starts afresh");
    // on_end's record, stamped with the last input time.
    let summary = std::fs::read_to_string(dir.path().join("summary.jsonl")).unwrap();
    let record: Value = serde_json::from_str(summary.trim()).unwrap();
    assert_eq!(record["kind"], "records");
    assert_eq!(record["data"], serde_json::json!({ "dropped": 9_800 }));
}

#[test]
fn dv_processings_filter_as_an_operator_equals_noise_background_activity() {
    let dir = tempfile::tempdir().unwrap();
    let bag = root().join("plugins/formats/tests/data/evt3_640x480_ros1.bag");
    let replay = format!(
        "version: 1\nname: t\nnodes:\n  - id: replay\n    op: replay.rosbag1\n    params: {{ path: {}, batch_events: 5000 }}\n",
        arg(&bag)
    );
    let sink = |from: &str, file: &str| {
        format!(
            "  - id: out\n    op: sink.jsonl\n    inputs: {{ in: {from} }}\n    params: {{ path: {file} }}\n"
        )
    };
    let module = root().join("examples/python/dv_background_activity.py");
    let python = format!(
        "{replay}{}{}",
        python_node(
            arg(&module),
            "BackgroundActivity",
            "width: 640, height: 480, duration_us: 2000"
        ),
        sink("py.events", "dv.jsonl")
    );
    let native = format!(
        "{replay}  - id: ba\n    op: noise.background_activity\n    inputs: {{ events: replay.events }}\n    params: {{ width: 640, height: 480, dt_us: 2000 }}\n{}",
        sink("ba.events", "flowgrasp.jsonl")
    );
    for (name, graph) in [("python.yaml", python), ("native.yaml", native)] {
        let out = flowgrasp_py(&["run", arg(&write(dir.path(), name, &graph))]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
    }
    let through_dv = jsonl_events(&dir.path().join("dv.jsonl"));
    let native = jsonl_events(&dir.path().join("flowgrasp.jsonl"));
    // tests/noise_filter_conformance.rs: dv-processing keeps 96 224 of the bag's events.
    assert_eq!(through_dv.len(), 96_224);
    assert!(through_dv == native, "the two filters differ");
}

#[test]
fn a_python_exception_fails_the_run_at_its_file_and_line_after_the_earlier_output() {
    let dir = tempfile::tempdir().unwrap();
    hot_pixel_recording(dir.path());
    write(
        dir.path(),
        "fails.py",
        "class Fails:\n    def __init__(self):\n        self.n = 0\n\n    def process(self, events):\n        self.n += 1\n        if self.n == 3:\n            raise ValueError(f\"batch {self.n} is bad\")\n        return {\"batch\": self.n, \"events\": len(events)}\n",
    );
    let graph = format!(
        "{REPLAY_TEXT}{}  - id: log\n    op: sink.log\n    inputs: {{ in: py.records }}\n",
        python_node("fails.py", "Fails", "")
    );
    let out = flowgrasp_py(&["run", arg(&write(dir.path(), "g.yaml", &graph))]);
    assert_eq!(out.status.code(), Some(1));
    let log = stderr(&out);
    let file = dir.path().join("fails.py");
    assert!(log.contains("record batch=1 events=1000\n"), "{log}");
    assert!(log.contains("record batch=2 events=1000\n"), "{log}");
    assert!(!log.contains("batch=3"), "{log}");
    assert!(
        log.ends_with(&format!(
            "error: node 'py': {}:8: in process: ValueError: batch 3 is bad\n",
            file.display()
        )),
        "{log}"
    );
}

#[test]
fn check_reports_what_the_python_side_can_tell_before_a_run() {
    let dir = tempfile::tempdir().unwrap();
    hot_pixel_recording(dir.path());
    write(
        dir.path(),
        "ops.py",
        "class Wide:\n    inputs = {\"in\": \"events\"}\n    outputs = {\"clouds\": \"point_cloud\"}\n\n    def process(self, batch):\n        return None\n\n\nclass Plain:\n    def __init__(self, limit=3):\n        self.limit = limit\n\n    def process(self, batch):\n        return None\n",
    );
    let graph = format!(
        "{REPLAY_TEXT}{}",
        python_node("ops.py", "Plain", "limit: 5")
    );
    let graph = write(dir.path(), "g.yaml", &graph);
    let ok = flowgrasp_py(&["check", arg(&graph)]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let g = arg(&graph);
    let cases = [
        (
            "py.module=none.py",
            format!("--set py.module=none.py: error: node 'py': parameter 'module' names no file: {}\n", dir.path().join("none.py").display()),
        ),
        (
            "py.class=Missing",
            format!("--set py.class=Missing: error: node 'py': parameter 'class' names nothing in ops ({})\n", dir.path().join("ops.py").display()),
        ),
        (
            "py.class=Wide",
            "--set py.class=Wide: error: node 'py': parameter 'class' declares output 'clouds': the python operator's outputs are events and records\n".to_owned(),
        ),
    ];
    for (set, expected) in cases {
        let out = flowgrasp_py(&["check", g, "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}");
        assert_eq!(stderr(&out), expected, "{set}");
    }
    let bad_params = std::fs::read_to_string(&graph)
        .unwrap()
        .replace("limit: 5", "lmit: 5");
    std::fs::write(&graph, bad_params).unwrap();
    let out = flowgrasp_py(&["check", g]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "{g}:10:53: error: node 'py': parameter 'params' does not fit Plain(limit=3): got an unexpected keyword argument 'lmit'\n"
        )
    );
}

/// A point cloud reaches Python as an (N, 3) float64 array of its points.
#[test]
fn a_point_cloud_arrives_as_an_n_by_3_float64_array() {
    use flowgrasp::engine::payload::{Payload, PointCloud};
    use flowgrasp::engine::recording::{Header, RecordingWriter};
    let dir = tempfile::tempdir().unwrap();
    let file = std::fs::File::create(dir.path().join("clouds.fgr")).unwrap();
    let mut writer =
        RecordingWriter::new(file, "clouds", &Header::new("point_cloud", None, 0)).expect("writer");
    let points = vec![[0.5, -0.25, 0.125], [1.0, 2.0, 3.0]];
    writer
        .write_payload(7_000, &Payload::PointCloud(PointCloud { points }))
        .expect("write");
    writer.finish().expect("finish");
    write(
        dir.path(),
        "cloud.py",
        "def describe(cloud):\n    return {\"shape\": list(cloud.shape), \"dtype\": str(cloud.dtype), \"second\": cloud[1].tolist(), \"sum\": float(cloud.sum())}\n",
    );
    let graph = write(
        dir.path(),
        "g.yaml",
        "version: 1\nname: t\nnodes:\n  - id: replay\n    op: replay.native\n    params: { path: clouds.fgr }\n  - id: py\n    op: python\n    inputs: { in: replay.out }\n    params: { module: cloud.py, function: describe }\n  - id: out\n    op: sink.jsonl\n    inputs: { in: py.records }\n    params: { path: out.jsonl }\n",
    );
    let out = flowgrasp_py(&["run", arg(&graph)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("out.jsonl")).unwrap();
    let record: Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(record["t"], 7_000, "{text}");
    assert_eq!(
        record["data"],
        serde_json::json!({ "shape": [2, 3], "dtype": "float64", "second": [1.0, 2.0, 3.0], "sum": 6.375 })
    );
}
