//! The work cell's scene: a textured table, convex objects, a drop box and the lighting.

mod file;
mod presets;
mod shapes;
mod texture;

pub use file::load_scene_file;
pub use presets::{FIXTURE_POSE, FIXTURE_SIZE, ObjectSpec, PRESETS, Reach, SceneSpec, build_scene};
pub use shapes::{ConvexShape, Plane, ShapeKind};
pub use texture::NoiseTexture;

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

/// Scene lighting. `low` dims the light tenfold and the camera gets v2e's noisy preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lighting {
    Normal,
    Low,
}

impl Lighting {
    pub fn parse(name: &str) -> Result<Lighting, String> {
        match name {
            "normal" => Ok(Lighting::Normal),
            "low" => Ok(Lighting::Low),
            other => Err(format!("unknown lighting '{other}' (known: normal, low)")),
        }
    }

    /// Irradiance scale of the scene.
    pub fn scale(self) -> f64 {
        match self {
            Lighting::Normal => 1.0,
            Lighting::Low => 0.1,
        }
    }
}

/// Where an object is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectState {
    OnTable,
    /// Held by the hand: the object's pose in the TCP frame.
    Held(Isometry3<f64>),
    /// Released inside the drop box.
    Placed,
}

/// One object of the scene.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// 1-based id (0 is the background in labels).
    pub id: u32,
    pub kind: ShapeKind,
    /// Bounding-box edge lengths, metres.
    pub size: [f64; 3],
    /// Object-to-world pose (centre of the bounding box).
    pub pose: Isometry3<f64>,
    /// Diffuse reflectance, 0..1.
    pub albedo: f64,
    pub shape: ConvexShape,
    pub state: ObjectState,
}

/// The drop box: an open box on the table; released objects inside its footprint are placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DropBox {
    pub centre: [f64; 2],
    pub size: [f64; 2],
}

impl DropBox {
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (x - self.centre[0]).abs() <= self.size[0] / 2.0
            && (y - self.centre[1]).abs() <= self.size[1] / 2.0
    }
}

/// The table top: the plane z = 0 over `extent` = [x0, x1, y0, y1] (base frame).
#[derive(Clone, Debug)]
pub struct Table {
    pub extent: [f64; 4],
    pub albedo: f64,
    pub texture: NoiseTexture,
}

impl Table {
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let [x0, x1, y0, y1] = self.extent;
        (x0..=x1).contains(&x) && (y0..=y1).contains(&y)
    }
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub table: Table,
    pub objects: Vec<SceneObject>,
    pub drop_box: DropBox,
    pub lighting: Lighting,
    /// Direction towards the light (unit, world frame).
    pub light_dir: Vector3<f64>,
}

impl Scene {
    pub fn object(&self, id: u32) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.id == id)
    }
}
