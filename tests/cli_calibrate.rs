//! `flowgrasp calibrate`: six scans of the fixture with a camera mounted with known errors
//! (set here, not the graph's) recover that mounting; bad input is refused with the reason.

mod common;
use common::*;

fn numbers(line: &str) -> Vec<f64> {
    line.trim()
        .trim_start_matches("hand_eye_calibration: [")
        .trim_end_matches(']')
        .split(',')
        .map(|v| v.trim().parse().expect("number"))
        .collect()
}

#[test]
fn recovers_the_camera_mounting_from_scans_of_the_fixture() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out_dir = dir.path().join("cal");
    let out = flowgrasp(&[
        "calibrate",
        "graphs/calibrate.yaml",
        "--out",
        arg(&out_dir),
        "--set",
        "cell.tilt_deg=[0.5, 0.2]",
        "--set",
        "cell.offset_m=[-0.002, 0.001, 0.0]",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let printed = stdout(&out);
    let v = numbers(printed.lines().last().expect("a line"));
    assert_eq!(v.len(), 6, "{printed}");
    // The true mounting: the nominal camera (0, 0.08, -0.15) m moved by the offset and
    // turned by the tilt about its x and y axes.
    let (x, y) = (-0.002, 0.08 + 0.001);
    assert!(
        (v[0] - x).abs() < 0.002 && (v[1] - y).abs() < 0.002,
        "{v:?}"
    );
    assert!(
        (v[3] - 0.5).abs() < 0.15 && (v[4] - 0.2).abs() < 0.15,
        "{v:?}"
    );
    assert!(v[5].abs() < 0.3, "{v:?}");
    let file = std::fs::read_to_string(out_dir.join("hand_eye.yaml")).expect("hand_eye.yaml");
    let line = file
        .lines()
        .find(|l| l.starts_with("hand_eye_calibration:"))
        .expect("the parameter line");
    assert_eq!(numbers(line), v);
    assert!(file.contains("from 6 scans of the fixture"), "{file}");
    for i in 1..=6 {
        assert!(
            out_dir
                .join(format!("scans/scan{i}/estimates.jsonl"))
                .exists()
        );
    }
}

#[test]
fn one_height_or_a_bad_pose_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = flowgrasp(&["calibrate", "--pose", "0.6,0.18", "--out", arg(dir.path())]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("error: --pose 0.6,0.18: expected x,y,z,yaw_deg (4 numbers)"),
        "{}",
        stderr(&out)
    );
    let out = flowgrasp(&[
        "calibrate",
        "--pose",
        "0.60,0.18,0.55,0",
        "--out",
        arg(dir.path()),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out)
            .contains("error: hand-eye calibration needs sightings from at least 2 heights, got 1"),
        "{}",
        stderr(&out)
    );
}
