//! Parameter rules beyond type and range (list lengths, a start pose in the workspace, what
//! a path names) are found by `check` with FILE:LINE:COL and exit 2, and `run` refuses the
//! same graph the same way before it starts.

mod common;
use common::*;
use std::path::Path;

/// `check` and `run` of `text` (written to DIR/g.yaml) both exit 2 with these lines, each
/// `LINE:COL: error: MESSAGE` after the file name; `{dir}` in a line is the graph's folder.
fn refused(dir: &Path, text: &str, lines: &[&str]) {
    let g = write(dir, "g.yaml", text);
    let f = arg(&g);
    let expected: String = lines
        .iter()
        .map(|l| format!("{f}:{}\n", l.replace("{dir}", arg(dir))))
        .collect();
    for command in ["check", "run"] {
        let out = flowgrasp(&[command, f]);
        assert_eq!(stderr(&out), expected, "{command}");
        assert_eq!(out.status.code(), Some(2), "{command}");
    }
}

const HEAD: &str = "version: 1\nname: rules\nnodes:\n";

#[test]
fn list_lengths_and_slice_length_of_the_cell_and_sequencer() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{HEAD}  - id: c1\n    op: sim.cell\n    params: {{ start_pose: [0.7], workspace: [1, 2, 3],\n              hand_eye_calibration: [1, 2, 3], slice_us: 2001 }}\n  - id: seq\n    op: task.sequencer\n    inputs: {{ robot_state: c1.robot_state, camera: c1.camera, objects: c1.objects }}\n    params: {{ mode: model_based, drop_xy: [1] }}\n"
    );
    refused(
        dir.path(),
        &text,
        &[
            "6:27: error: node 'c1': parameter 'start_pose' must be 4 numbers (x, y, z, yaw), got 1",
            "6:45: error: node 'c1': parameter 'workspace' must be 6 numbers [xmin, xmax, ymin, ymax, zmin, zmax], got 3",
            "7:37: error: node 'c1': parameter 'hand_eye_calibration' must be 6 numbers (x, y, z, rx, ry, rz) or empty, got 3",
            "7:58: error: node 'c1': parameter 'slice_us' = 2001 must be a multiple of 2000 (the 500 Hz state period)",
            "11:43: error: node 'seq': parameter 'drop_xy' must be 2 numbers (x, y), got 1",
        ],
    );
}

#[test]
fn a_start_pose_outside_the_workspace() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{HEAD}  - id: c1\n    op: sim.cell\n    params: {{ workspace: [-1, 1, -1, 1, 0.6, 1.2] }}\n"
    );
    // The default start pose (0.7, 0.08, 0.5) lies below the box: reported at the node.
    refused(
        dir.path(),
        &text,
        &[
            "4:9: error: node 'c1': parameter 'start_pose' (0.7, 0.08, 0.5) is outside the workspace x [-1, 1], y [-1, 1], z [0.6, 1.2]",
        ],
    );
}

#[test]
fn a_scene_that_names_a_folder_or_a_bad_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("scenes")).unwrap();
    let text = format!("{HEAD}  - id: c1\n    op: sim.cell\n    params: {{ scene: scenes }}\n");
    refused(
        dir.path(),
        &text,
        &[
            "6:22: error: node 'c1': parameter 'scene' is not usable: scene file {dir}/scenes: cannot read: it is a folder",
        ],
    );
    write(
        dir.path(),
        "mine.yaml",
        "name: mine\nobjects: []\nobjects: []\n",
    );
    let text = format!("{HEAD}  - id: c1\n    op: sim.cell\n    params: {{ scene: mine.yaml }}\n");
    refused(
        dir.path(),
        &text,
        &[
            "6:22: error: node 'c1': parameter 'scene' is not usable: scene file {dir}/mine.yaml: 3:1: duplicate key 'objects' (first at line 2)",
        ],
    );
}

#[test]
fn input_paths_that_are_missing_or_folders_and_outputs_that_cannot_be_written() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let text = format!(
        "{HEAD}  - id: a\n    op: replay.text\n    params: {{ path: missing.txt }}\n  - id: b\n    op: replay.file\n    params: {{ path: sub }}\n  - id: c\n    op: sink.jsonl\n    inputs: {{ in: a.events }}\n    params: {{ path: nope/out.jsonl }}\n  - id: d\n    op: sink.log\n    inputs: {{ in: b.events }}\n    params: {{ path: sub }}\n"
    );
    refused(
        dir.path(),
        &text,
        &[
            "6:21: error: node 'a': parameter 'path' names no file: {dir}/missing.txt",
            "9:21: error: node 'b': parameter 'path' names a folder that is not a ROS 2 bag: {dir}/sub",
            "13:21: error: node 'c': parameter 'path' is in a folder that does not exist: {dir}/nope",
            "17:21: error: node 'd': parameter 'path' names a folder, not a file: {dir}/sub",
        ],
    );
}

#[test]
fn set_values_are_checked_by_the_same_rules() {
    let out = flowgrasp(&[
        "check",
        "graphs/demo_replay.yaml",
        "--set",
        "replay.path=../data/none.txt",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "--set replay.path=../data/none.txt: error: node 'replay': parameter 'path' names no file: graphs/../data/none.txt\n"
    );
}

#[test]
fn a_failure_at_run_time_names_its_node_once() {
    let dir = tempfile::tempdir().unwrap();
    // Inside the workspace but out of the arm's reach: only the run can find that.
    let g = write(
        dir.path(),
        "g.yaml",
        &format!(
            "{HEAD}  - id: c1\n    op: sim.cell\n    params: {{ start_pose: [1.19, 1.19, 1.19, 0], duration_s: 0.01, binning: 8 }}\n"
        ),
    );
    let out = flowgrasp(&["check", arg(&g)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let out = flowgrasp(&["run", arg(&g)]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert_eq!(
        err.lines().last(),
        Some(
            "error: node 'c1': start pose (1.19, 1.19, 1.19, 0 deg): pose unreachable: elbow (|5.285987| > 1)"
        ),
        "{err}"
    );
}

#[test]
fn an_output_that_is_an_input_of_the_graph_is_refused_naming_both() {
    let before = std::fs::read("data/sample.txt").unwrap();
    for command in ["check", "run"] {
        let out = flowgrasp(&[
            command,
            "graphs/demo_replay.yaml",
            "--set",
            "rates.path=../data/sample.txt",
        ]);
        assert_eq!(out.status.code(), Some(2), "{command}");
        assert_eq!(
            stderr(&out),
            "--set rates.path=../data/sample.txt: error: node 'rates': parameter 'path' would overwrite graphs/../data/sample.txt, the input of node 'replay' (parameter 'path')\n"
        );
    }
    assert_eq!(std::fs::read("data/sample.txt").unwrap(), before);
    // Through another spelling of the same file, written in the graph.
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "in.txt", "0.000001 1 2 1\n");
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let text = format!(
        "{HEAD}  - id: src\n    op: replay.text\n    params: {{ path: in.txt }}\n  - id: log\n    op: sink.jsonl\n    inputs: {{ in: src.events }}\n    params: {{ path: sub/../in.txt }}\n"
    );
    refused(
        dir.path(),
        &text,
        &[
            "10:21: error: node 'log': parameter 'path' would overwrite {dir}/sub/../in.txt, the input of node 'src' (parameter 'path')",
        ],
    );
}
