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
        let problems = validator(&params, Path::new("."));
        assert_eq!(problems, [], "{}", spec.name);
        validated.push(spec.name);
    }
    validated.sort();
    assert_eq!(
        validated,
        [
            "control.waypoints",
            "emvs",
            "replay.bag_camera",
            "replay.bag_poses",
            "replay.camera",
            "replay.file",
            "replay.rosbag2",
            "sim.cell",
            "task.sequencer",
            "ur.rtde",
        ]
    );
}
