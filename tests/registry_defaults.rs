//! Every registered operator's declared defaults fit its own rules: its validator reads them
//! into its params struct and finds no problem (a declaration and a struct that disagree
//! would otherwise surface only when a graph uses the defaults).

use flowgrasp_engine::spec::{ParamDefault, ParamType};
use serde_json::{Map, Value};
use std::path::Path;

#[test]
fn every_validated_spec_accepts_its_defaults() {
    let registry = flowgrasp::registry();
    let mut validated = Vec::new();
    for spec in registry.iter() {
        let Some(validator) = &spec.validator else {
            continue;
        };
        let mut params = Map::new();
        for p in &spec.params {
            let value = match (&p.default, &p.ty) {
                (ParamDefault::Required, ParamType::Path | ParamType::Str) => Value::from("x"),
                (ParamDefault::Required, ParamType::Int) => {
                    Value::from(p.min.unwrap_or(0.0) as i64)
                }
                // A required list: one x y z point (control.waypoints).
                (ParamDefault::Required, ParamType::FloatList) => Value::from(vec![0.0; 3]),
                (ParamDefault::Required, other) => panic!("{}: required {other:?}", spec.name),
                (default, _) => match default.to_json() {
                    Some(v) => v,
                    None => continue,
                },
            };
            params.insert(p.name.to_owned(), value);
        }
        if spec.name == "python" {
            // Its validator imports the module: a real one, with .venv's NumPy.
            python_params(&mut params);
        }
        let problems = validator(&params, Path::new("."));
        assert_eq!(problems, [], "{}", spec.name);
        validated.push(spec.name);
    }
    validated.sort();
    assert_eq!(
        validated,
        [
            "barrett.bh8",
            "camera.dv",
            "camera.usb",
            "control.waypoints",
            "emvs",
            "python",
            "replay.bag_camera",
            "replay.bag_poses",
            "replay.camera",
            "replay.file",
            "replay.rosbag2",
            "sim.cell",
            "sink.dv",
            "sink.rerun",
            "task.sequencer",
            "ur.rtde",
        ]
    );
}

/// The python operator's params naming examples/python/passthrough.py; VIRTUAL_ENV names
/// the repository's .venv (this file's only test, so setting it races nothing).
fn python_params(params: &mut Map<String, Value>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // SAFETY: no other thread of this test binary reads the environment.
    unsafe { std::env::set_var("VIRTUAL_ENV", root.join(".venv")) };
    let module = root.join("examples/python/passthrough.py");
    params.insert(
        "module".into(),
        Value::from(module.to_string_lossy().into_owned()),
    );
    params.insert("function".into(), Value::from("passthrough"));
}
