//! The plugin template (examples/plugin-crate/, a package outside the workspace) builds
//! against this checkout and its own tests pass: the operator's unit tests and a graph run
//! through `flowgrasp::cli::main_with`. It builds into this workspace's target folder so that
//! the dependencies compiled for the workspace are reused.

use std::path::{Path, PathBuf};
use std::process::Command;

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("target"),
    }
}

#[test]
fn the_plugin_template_builds_and_its_tests_pass() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/plugin-crate/Cargo.toml");
    let out = Command::new(env!("CARGO"))
        .args(["test", "--release", "--locked", "--manifest-path"])
        .arg(&manifest)
        .env("CARGO_TARGET_DIR", target_dir())
        .output()
        .expect("cargo starts");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    // The two unit tests of src/rotate180.rs, the four of tests/cli.rs.
    assert!(
        stdout.contains("test result: ok. 2 passed; 0 failed"),
        "{stdout}"
    );
    assert!(
        stdout.contains("test result: ok. 4 passed; 0 failed"),
        "{stdout}"
    );
}
