//! USB event cameras with none attached (these machines have none): `flowgrasp devices`
//! lists nothing and succeeds; a graph with `camera.usb` fails at run time with one line
//! naming what it looked for.

mod common;
use common::*;

/// What the listing adds when the machine has no USB bus at all (a VM): libusb cannot
/// start there, which means no cameras rather than an error.
fn no_bus() -> Option<&'static str> {
    (!std::path::Path::new("/dev/bus/usb").exists())
        .then_some("this machine has no USB bus (/dev/bus/usb is missing)")
}

#[test]
fn devices_lists_no_camera_and_succeeds() {
    let out = flowgrasp(&["devices"]);
    assert_eq!(stdout(&out), "[]\n");
    let note = no_bus().map_or(String::new(), |why| format!("devices: {why}: no cameras\n"));
    assert_eq!(stderr(&out), note);
    assert_eq!(out.status.code(), Some(0));
}

#[test]
fn a_graph_with_camera_usb_and_no_camera_fails_naming_what_it_looked_for() {
    let dir = tempfile::tempdir().expect("temp dir");
    let graph = write(
        dir.path(),
        "usb.yaml",
        "version: 1\nname: usb\nnodes:\n  - id: cam\n    op: camera.usb\n    params: { model: inivation_davis346, serial: \"00000499\" }\n  - id: count\n    op: sink.count\n    inputs: { in: cam.events }\n",
    );
    let check = flowgrasp(&["check", arg(&graph)]);
    assert_eq!(check.status.code(), Some(0), "{}", stderr(&check));
    let out = flowgrasp(&["run", arg(&graph)]);
    let attached = no_bus().map_or("none".to_owned(), |why| format!("none: {why}"));
    let err = stderr(&out);
    assert_eq!(
        err.lines().last(),
        Some(format!("error: node 'cam': no USB event camera found: looked for model inivation_davis346, serial 00000499 (attached: {attached})").as_str()),
        "{err}"
    );
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "{err}"
    );
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn check_refuses_biases_that_are_not_name_value_pairs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let graph = write(
        dir.path(),
        "usb.yaml",
        "version: 1\nname: usb\nnodes:\n  - id: cam\n    op: camera.usb\n    params: { biases: \"pr=3, diff_on\" }\n  - id: count\n    op: sink.count\n    inputs: { in: cam.events }\n",
    );
    let out = flowgrasp(&["check", arg(&graph)]);
    assert_eq!(
        stderr(&out),
        format!(
            "{}:6:23: error: node 'cam': parameter 'biases' 'diff_on' is not name=value\n",
            arg(&graph)
        )
    );
    assert_eq!(out.status.code(), Some(2));
}
