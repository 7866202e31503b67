//! The operator through the whole command line of this crate's binary: `describe` and
//! `check` know it, and `run` turns the graph's events.

use std::process::{Command, Output};

fn my_flowgrasp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_my-flowgrasp"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary starts")
}

/// A fresh folder for one test's output.
fn out_dir(test: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("my-flowgrasp-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    dir
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn describe_lists_the_operator_beside_the_built_in_ones() {
    let out = my_flowgrasp(&["describe", "transform.rotate180"]);
    assert!(out.status.success());
    let stdout = text(&out.stdout);
    assert!(stdout.starts_with("transform.rotate180 (operator): turn events by half a turn"));
    assert!(stdout.contains("  width          int          default 346, range [1, 65535]"));
    let listing = text(&my_flowgrasp(&["operators"]).stdout);
    assert!(listing.contains("\ntransform.rotate180 "));
    assert!(listing.contains("\nnoise.background_activity "));
}

#[test]
fn check_refuses_a_bad_parameter_of_the_operator() {
    let out = my_flowgrasp(&["check", "graph.yaml", "--set", "turn.width=0"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        text(&out.stderr),
        "--set turn.width=0: error: node 'turn': parameter 'width' = 0 is out of range [1, 65535]\n"
    );
}

#[test]
fn run_turns_the_events_of_the_graph() {
    let turned = out_dir("run").join("turned.jsonl");
    let set = format!("out.path={}", turned.display());
    let out = my_flowgrasp(&["run", "graph.yaml", "--set", &set]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // events.txt: (0,0) (3,2) (1,1) on a 4x3 sensor.
    assert_eq!(
        std::fs::read_to_string(&turned).unwrap(),
        concat!(
            r#"{"t":10,"kind":"events","data":[{"t":10,"x":3,"y":2,"polarity":true},"#,
            r#"{"t":20,"x":0,"y":0,"polarity":false},{"t":30,"x":2,"y":1,"polarity":true}]}"#,
            "\n"
        )
    );
}

#[test]
fn an_event_outside_the_sensor_fails_the_run_naming_the_node() {
    let turned = out_dir("fail").join("turned.jsonl");
    let set = format!("out.path={}", turned.display());
    let out = my_flowgrasp(&["run", "graph.yaml", "--set", &set, "--set", "turn.width=3"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).ends_with(
        "error: node 'turn': event at (3, 2), t = 20 us, is outside the 3x3 sensor\n"
    ));
    assert!(!turned.exists(), "a failed run writes no output");
}
