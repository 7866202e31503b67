//! Scene files (YAML): the same fields as a preset, for scenes of one's own.
//!
//! ```yaml
//! name: my_scene
//! objects:
//!   - { shape: box, size: [0.15, 0.10, 0.12], pose: [0.7, 0.1, 30] }   # x, y, yaw in degrees
//!   - { shape: octahedron_6, size: [0.15, 0.10, 0.10] }                 # placed by the seed
//! region: [0.5, 0.9, -0.2, 0.2]
//! ```

use super::presets::SceneSpec;
use saphyr::{LoadableYamlNode, Scalar, Yaml};
use std::path::Path;

/// Reads and parses a scene file; errors name the file.
pub fn load_scene_file(path: &Path) -> Result<SceneSpec, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("scene file {}: {e}", path.display()))?;
    parse_scene(&text).map_err(|e| format!("scene file {}: {e}", path.display()))
}

pub fn parse_scene(text: &str) -> Result<SceneSpec, String> {
    let docs = Yaml::load_from_str(text).map_err(|e| format!("YAML syntax: {e}"))?;
    let doc = docs.first().ok_or("empty file")?;
    let value = to_json(doc)?;
    let mut spec: SceneSpec = serde_json::from_value(value).map_err(|e| format!("{e}"))?;
    if spec.name.is_empty() {
        spec.name = "file".into();
    }
    Ok(spec)
}

/// YAML to JSON, so that serde's derive (with deny_unknown_fields) checks the fields.
fn to_json(yaml: &Yaml) -> Result<serde_json::Value, String> {
    use serde_json::Value;
    Ok(match yaml {
        Yaml::Value(scalar) => scalar_to_json(scalar),
        Yaml::Representation(text, _, _) => scalar_to_json(&Scalar::parse_from_cow(text.clone())),
        Yaml::Sequence(items) => Value::Array(items.iter().map(to_json).collect::<Result<_, _>>()?),
        Yaml::Mapping(map) => {
            let mut out = serde_json::Map::new();
            for (k, v) in map {
                let key = match k {
                    Yaml::Value(Scalar::String(s)) => s.to_string(),
                    Yaml::Value(other) => scalar_to_json(other).to_string(),
                    Yaml::Representation(text, _, _) => text.to_string(),
                    _ => return Err("mapping keys must be plain strings".into()),
                };
                out.insert(key, to_json(v)?);
            }
            Value::Object(out)
        }
        Yaml::Alias(_) | Yaml::BadValue => {
            return Err("aliases and malformed values are not supported".into());
        }
        _ => Value::Null,
    })
}

fn scalar_to_json(s: &Scalar) -> serde_json::Value {
    use serde_json::Value;
    match s {
        Scalar::Null => Value::Null,
        Scalar::Boolean(b) => Value::Bool(*b),
        Scalar::Integer(i) => Value::from(*i),
        Scalar::FloatingPoint(f) => Value::from(f.into_inner()),
        Scalar::String(s) => Value::String(s.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::ShapeKind;

    #[test]
    fn parses_objects_with_and_without_poses() {
        let spec = parse_scene(
            "name: two\nobjects:\n  - { shape: box, size: [0.15, 0.10, 0.12], pose: [0.7, 0.1, 30] }\n  - shape: octahedron_6\n    size: [0.15, 0.1, 0.1]\n",
        )
        .expect("valid scene");
        assert_eq!(spec.name, "two");
        assert_eq!(spec.objects.len(), 2);
        assert_eq!(spec.objects[0].pose, Some([0.7, 0.1, 30.0]));
        assert_eq!(spec.objects[1].shape, ShapeKind::Octahedron6);
        assert_eq!(spec.objects[1].pose, None);
    }

    #[test]
    fn unknown_fields_and_shapes_are_errors() {
        let err = parse_scene("objects:\n  - { shape: box, size: [0.1, 0.1, 0.1], colour: red }\n")
            .unwrap_err();
        assert!(err.contains("colour"), "{err}");
        let err =
            parse_scene("objects:\n  - { shape: sphere, size: [0.1, 0.1, 0.1] }\n").unwrap_err();
        assert!(err.contains("sphere"), "{err}");
    }
}
