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
use flowgrasp_engine::graph::{read_yaml_file, yaml_to_json};
use std::path::Path;

/// Reads and parses a scene file (within the limits of every YAML file flowgrasp reads);
/// errors name the file.
pub fn load_scene_file(path: &Path) -> Result<SceneSpec, String> {
    let text = read_yaml_file(path)
        .map_err(|e| format!("scene file {}: cannot read: {e}", path.display()))?;
    parse_scene(&text).map_err(|e| format!("scene file {}: {e}", path.display()))
}

/// Parses a scene's YAML; serde's derive (with deny_unknown_fields) checks the fields.
pub fn parse_scene(text: &str) -> Result<SceneSpec, String> {
    let value = yaml_to_json(text)?;
    if value.is_null() {
        return Err("empty file".into());
    }
    let mut spec: SceneSpec = serde_json::from_value(value).map_err(|e| format!("{e}"))?;
    if spec.name.is_empty() {
        spec.name = "file".into();
    }
    Ok(spec)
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

    #[test]
    fn scene_files_are_read_within_the_yaml_limits() {
        assert_eq!(
            parse_scene("name: a\nobjects: []\nname: b\n").unwrap_err(),
            "3:1: duplicate key 'name' (first at line 1)"
        );
        assert_eq!(
            parse_scene("name: a\nobjects: [\0]\n").unwrap_err(),
            "2:11: character U+0000 (NUL) at byte offset 18 is not allowed in YAML"
        );
        let dir = tempfile::tempdir().expect("temp dir");
        let err = load_scene_file(dir.path()).unwrap_err();
        assert_eq!(
            err,
            format!(
                "scene file {}: cannot read: it is a folder",
                dir.path().display()
            )
        );
    }
}
