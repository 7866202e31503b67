//! Named scenes and seeded placement of their objects within the arm's reach.

use super::shapes::{ConvexShape, ShapeKind};
use super::texture::NoiseTexture;
use super::{DropBox, Lighting, ObjectState, Scene, SceneObject, Table};
use crate::rng::stream;
use nalgebra::{Isometry3, Vector3};
use rand::RngExt;
use serde::Deserialize;

/// The paper's hexahedra (section "Experimental Setup": 15x10x12, 15x10x10 and 10x7x8 cm).
const LARGE: [f64; 3] = [0.15, 0.10, 0.12];
const MEDIUM: [f64; 3] = [0.15, 0.10, 0.10];
const SMALL: [f64; 3] = [0.10, 0.07, 0.08];

pub const PRESETS: &[&str] = &[
    "three_boxes",
    "sizes",
    "shapes",
    "single",
    "cluttered",
    "fixture",
];

/// Where the `fixture` scene's box stands: x, y (m), yaw (deg). `flowgrasp calibrate`
/// compares its estimates with this (graphs/calibrate.yaml).
pub const FIXTURE_POSE: [f64; 3] = [0.70, 0.0, 20.0];
/// And its size (the medium box), metres.
pub const FIXTURE_SIZE: [f64; 3] = MEDIUM;

/// One object to place: shape, size and an optional fixed pose [x, y, yaw_deg].
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    pub shape: ShapeKind,
    pub size: [f64; 3],
    #[serde(default)]
    pub pose: Option<[f64; 3]>,
    #[serde(default)]
    pub albedo: Option<f64>,
}

/// A scene before placement: a preset or the content of a scene file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    #[serde(default)]
    pub name: String,
    pub objects: Vec<ObjectSpec>,
    /// Region for random placement [x0, x1, y0, y1] (base frame, metres).
    #[serde(default = "default_region")]
    pub region: [f64; 4],
    /// Minimum gap between object footprints, metres.
    #[serde(default = "default_gap")]
    pub gap: f64,
    #[serde(default = "default_drop_box")]
    pub drop_box: [f64; 4],
}

fn default_region() -> [f64; 4] {
    [0.50, 0.90, -0.22, 0.22]
}
fn default_gap() -> f64 {
    0.06
}
fn default_drop_box() -> [f64; 4] {
    [0.10, -0.75, 0.35, 0.35]
}

fn object(shape: ShapeKind, size: [f64; 3]) -> ObjectSpec {
    ObjectSpec {
        shape,
        size,
        pose: None,
        albedo: None,
    }
}

impl SceneSpec {
    pub fn preset(name: &str) -> Result<SceneSpec, String> {
        use ShapeKind::*;
        let (objects, region, gap) = match name {
            "three_boxes" => (
                vec![object(Box, LARGE), object(Box, MEDIUM), object(Box, SMALL)],
                default_region(),
                0.06,
            ),
            // The size study: the three hexahedra side by side along y.
            "sizes" => (
                vec![
                    ObjectSpec {
                        pose: Some([0.70, -0.20, 0.0]),
                        ..object(Box, SMALL)
                    },
                    ObjectSpec {
                        pose: Some([0.70, 0.0, 0.0]),
                        ..object(Box, MEDIUM)
                    },
                    ObjectSpec {
                        pose: Some([0.70, 0.20, 0.0]),
                        ..object(Box, LARGE)
                    },
                ],
                default_region(),
                0.06,
            ),
            "shapes" => (
                vec![
                    object(Heptahedron, MEDIUM),
                    object(Octahedron6, MEDIUM),
                    object(Octahedron8, MEDIUM),
                ],
                default_region(),
                0.06,
            ),
            "single" => (vec![object(Box, MEDIUM)], [0.62, 0.78, -0.08, 0.08], 0.06),
            // The hand-eye calibration fixture: one box at a known, measured place.
            "fixture" => (
                vec![ObjectSpec {
                    pose: Some(FIXTURE_POSE),
                    ..object(Box, FIXTURE_SIZE)
                }],
                default_region(),
                0.06,
            ),
            "cluttered" => (
                vec![
                    object(Box, LARGE),
                    object(Box, MEDIUM),
                    object(Box, SMALL),
                    object(Heptahedron, SMALL),
                    object(Octahedron6, SMALL),
                    object(Octahedron8, SMALL),
                ],
                [0.45, 0.95, -0.28, 0.28],
                0.025,
            ),
            other => {
                let hint = flowgrasp_engine::registry::nearest_name(other, PRESETS.iter().copied())
                    .map(|n| format!("; did you mean '{n}'?"))
                    .unwrap_or_default();
                return Err(format!(
                    "unknown scene '{other}' (presets: {}){hint}",
                    PRESETS.join(", ")
                ));
            }
        };
        Ok(SceneSpec {
            name: name.to_owned(),
            objects,
            region,
            gap,
            drop_box: default_drop_box(),
        })
    }
}

/// Placement limits from the arm and the hand.
#[derive(Clone, Copy, Debug)]
pub struct Reach {
    /// Horizontal distance of an object centre from the base axis, metres.
    pub min: f64,
    pub max: f64,
    /// The hand's maximum opening, metres: an object's narrower side must fit.
    pub max_aperture: f64,
}

impl Default for Reach {
    fn default() -> Self {
        Reach {
            min: 0.35,
            max: 1.10,
            max_aperture: 0.30,
        }
    }
}

/// Default albedos, chosen to contrast with the table (0.35) and with each other.
const ALBEDOS: [f64; 6] = [0.80, 0.65, 0.92, 0.72, 0.58, 0.86];

/// Places the spec's objects (seeded) and builds the scene.
pub fn build_scene(
    spec: &SceneSpec,
    seed: u64,
    lighting: Lighting,
    reach: Reach,
) -> Result<Scene, String> {
    let mut rng = stream(seed, "placement");
    let [rx0, rx1, ry0, ry1] = spec.region;
    if !(rx0 < rx1 && ry0 < ry1) {
        return Err(format!(
            "scene '{}': region {:?} must be [x0, x1, y0, y1] with x0 < x1, y0 < y1",
            spec.name, spec.region
        ));
    }
    let mut objects: Vec<SceneObject> = Vec::new();
    for (index, o) in spec.objects.iter().enumerate() {
        let id = index as u32 + 1;
        let what = format!(
            "scene '{}', object {id} ({:?} {:?} m)",
            spec.name, o.shape, o.size
        );
        let shape = ConvexShape::new(o.shape, o.size).map_err(|e| format!("{what}: {e}"))?;
        let narrow = o.size[0].min(o.size[1]);
        if narrow > reach.max_aperture {
            return Err(format!(
                "{what}: narrower side {narrow:.3} m is larger than the hand's opening {:.3} m",
                reach.max_aperture
            ));
        }
        let footprint = 0.5 * o.size[0].hypot(o.size[1]);
        let overlaps = |x: f64, y: f64, gap: f64, objects: &[SceneObject]| {
            objects.iter().any(|p| {
                let other = 0.5 * p.size[0].hypot(p.size[1]);
                let d = (p.pose.translation.x - x).hypot(p.pose.translation.y - y);
                d < footprint + other + gap
            })
        };
        let (x, y, yaw) = match o.pose {
            Some([x, y, yaw_deg]) => (x, y, yaw_deg.to_radians()),
            None => {
                let mut placed = None;
                for _ in 0..2000 {
                    let x = rng.random_range(rx0..rx1);
                    let y = rng.random_range(ry0..ry1);
                    let yaw = rng.random_range(-90.0f64..90.0).to_radians();
                    if !overlaps(x, y, spec.gap, &objects) {
                        placed = Some((x, y, yaw));
                        break;
                    }
                }
                placed.ok_or_else(|| {
                    format!(
                        "{what}: no free place in region {:?} after 2000 tries",
                        spec.region
                    )
                })?
            }
        };
        let r = x.hypot(y);
        if !(reach.min..=reach.max).contains(&r) {
            return Err(format!(
                "{what}: at ({x:.3}, {y:.3}), {r:.3} m from the base, outside the arm's reach {:.2}..{:.2} m",
                reach.min, reach.max
            ));
        }
        // Fixed poses are the author's choice: only a real overlap of the footprints is refused.
        if o.pose.is_some() && overlaps(x, y, 0.0, &objects) {
            return Err(format!(
                "{what}: at ({x:.3}, {y:.3}) it overlaps another object"
            ));
        }
        let albedo = o.albedo.unwrap_or(ALBEDOS[index % ALBEDOS.len()]);
        if !(0.0..=1.0).contains(&albedo) {
            return Err(format!("{what}: albedo {albedo} outside 0..1"));
        }
        let pose = Isometry3::new(Vector3::new(x, y, o.size[2] / 2.0), Vector3::z() * yaw);
        objects.push(SceneObject {
            id,
            kind: o.shape,
            size: o.size,
            pose,
            albedo,
            shape,
            state: ObjectState::OnTable,
        });
    }
    let extent = [-0.4, 1.5, -1.1, 1.1];
    let table = Table {
        extent,
        albedo: 0.35,
        texture: NoiseTexture::new(&mut stream(seed, "table"), extent, 0.02, 0.15),
    };
    let [dx, dy, dw, dh] = spec.drop_box;
    Ok(Scene {
        name: spec.name.clone(),
        table,
        objects,
        drop_box: DropBox {
            centre: [dx, dy],
            size: [dw, dh],
        },
        lighting,
        light_dir: Vector3::new(0.3, 0.2, 1.0).normalize(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_builds_and_objects_do_not_overlap() {
        for name in PRESETS {
            let spec = SceneSpec::preset(name).expect("preset exists");
            let scene = build_scene(&spec, 7, Lighting::Normal, Reach::default()).expect("places");
            assert_eq!(scene.objects.len(), spec.objects.len());
            for a in &scene.objects {
                for b in &scene.objects {
                    if a.id < b.id {
                        let d = (a.pose.translation.vector - b.pose.translation.vector)
                            .xy()
                            .norm();
                        assert!(
                            d > 0.5 * a.size[0].hypot(a.size[1]),
                            "{name}: {} and {} overlap",
                            a.id,
                            b.id
                        );
                    }
                }
                // Resting on the table.
                assert!((a.pose.translation.z - a.size[2] / 2.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn placement_is_seeded() {
        let spec = SceneSpec::preset("three_boxes").expect("preset");
        let a = build_scene(&spec, 1, Lighting::Normal, Reach::default()).expect("ok");
        let b = build_scene(&spec, 1, Lighting::Normal, Reach::default()).expect("ok");
        let c = build_scene(&spec, 2, Lighting::Normal, Reach::default()).expect("ok");
        let poses = |s: &Scene| s.objects.iter().map(|o| o.pose).collect::<Vec<_>>();
        assert_eq!(poses(&a), poses(&b));
        assert_ne!(poses(&a), poses(&c));
    }

    #[test]
    fn bad_scenes_are_clear_errors() {
        let err = SceneSpec::preset("three_box").unwrap_err();
        assert!(err.contains("did you mean 'three_boxes'"), "{err}");
        let mut spec = SceneSpec::preset("single").expect("preset");
        spec.objects[0].pose = Some([1.6, 0.0, 0.0]);
        let err = build_scene(&spec, 1, Lighting::Normal, Reach::default()).unwrap_err();
        assert!(err.contains("outside the arm's reach"), "{err}");
        let mut spec = SceneSpec::preset("single").expect("preset");
        spec.objects[0].size = [0.4, 0.35, 0.1];
        let err = build_scene(&spec, 1, Lighting::Normal, Reach::default()).unwrap_err();
        assert!(err.contains("larger than the hand's opening"), "{err}");
    }
}
