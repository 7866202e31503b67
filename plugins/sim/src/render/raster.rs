//! Ray-cast renderer of the scene's log intensity (ESIM's L = log(I + eps), eps = 1e-3).
//!
//! Objects are convex, so a ray meets one as an interval cut by the face planes (entering
//! faces raise the lower bound, leaving faces lower the upper bound); the table is the plane
//! z = 0. Shading is Lambertian with an ambient term. Pixels on a silhouette or face
//! boundary get four rotated-grid sub-samples, so that edges move smoothly across pixels and
//! the event generator sees continuous intensity instead of jumps.

use crate::scene::Scene;
use flowgrasp_engine::{Intrinsics, Resolution};
use nalgebra::{Isometry3, Vector3};

/// ESIM's offset inside the logarithm.
pub const LOG_EPS: f64 = 1e-3;
/// Surface keys besides objects (object keys are id * 16 + face).
pub const SURFACE_FLOOR: u16 = u16::MAX;
pub const SURFACE_DROP_BOX: u16 = u16::MAX - 1;
const SURFACE_TABLE: u16 = 0;

/// Radiance of whatever lies outside the table (the floor far below).
const FLOOR_RADIANCE: f64 = 0.05;
const DROP_BOX_ALBEDO: f64 = 0.12;
const AMBIENT: f64 = 0.35;

/// One render: log intensity, linear intensity and the object id per pixel (row-major).
#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub log: Vec<f32>,
    pub intensity: Vec<f32>,
    /// Object id at the pixel centre, 0 for table, floor and drop box.
    pub object: Vec<u16>,
    /// Smallest depth seen (metres), for the adaptive time step.
    pub min_depth: f64,
}

/// An object prepared for one render: world planes relative to the camera centre.
struct PreparedObject {
    id: u16,
    albedo: f64,
    /// (normal, offset relative to the camera centre, shading factor)
    planes: Vec<(Vector3<f64>, f64, f64)>,
    /// Pixel bounding box [u0, u1] x [v0, v1] (inclusive).
    bbox: [i32; 4],
}

pub struct Renderer {
    pub resolution: Resolution,
    pub intrinsics: Intrinsics,
    /// Bearing of each pixel centre at depth 1 in the camera frame.
    bearings: Vec<Vector3<f64>>,
}

struct Hit {
    key: u16,
    object: u16,
    radiance: f64,
    depth: f64,
}

impl Renderer {
    pub fn new(resolution: Resolution, intrinsics: Intrinsics) -> Self {
        let mut bearings = Vec::with_capacity(resolution.pixels());
        for v in 0..resolution.height {
            for u in 0..resolution.width {
                bearings.push(intrinsics.back_project(u as f64, v as f64));
            }
        }
        Renderer {
            resolution,
            intrinsics,
            bearings,
        }
    }

    /// Renders the scene seen from `camera` (camera-to-world; z forward, x right, y down).
    pub fn render(&self, scene: &Scene, camera: &Isometry3<f64>, frame: &mut Frame) {
        let n = self.resolution.pixels();
        let (w, h) = (
            self.resolution.width as usize,
            self.resolution.height as usize,
        );
        frame.log.resize(n, 0.0);
        frame.intensity.resize(n, 0.0);
        frame.object.resize(n, 0);
        let objects = self.prepare(scene, camera);
        let rotation = camera.rotation.to_rotation_matrix();
        let env = TraceEnv {
            origin: camera.translation.vector,
            scale: scene.lighting.scale(),
            table_shade: AMBIENT + (1.0 - AMBIENT) * scene.light_dir.z.max(0.0),
        };
        let mut keys = vec![0u16; n];
        let mut min_depth = f64::INFINITY;
        let (mut row, mut candidates) = (Vec::new(), Vec::new());
        for v in 0..h {
            objects_in_row(&objects, v as i32, &mut row);
            for u in 0..w {
                let i = v * w + u;
                let dir = rotation * self.bearings[i];
                candidates_at(&objects, &row, u as i32, &mut candidates);
                let hit = self.trace(scene, &env, &objects, &candidates, &dir);
                keys[i] = hit.key;
                frame.object[i] = hit.object;
                frame.intensity[i] = hit.radiance as f32;
                min_depth = min_depth.min(hit.depth);
            }
        }
        // Anti-alias pixels whose right or lower neighbour shows another surface.
        let mut edge = vec![false; n];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                if u + 1 < w && keys[i] != keys[i + 1] {
                    edge[i] = true;
                    edge[i + 1] = true;
                }
                if v + 1 < h && keys[i] != keys[i + w] {
                    edge[i] = true;
                    edge[i + w] = true;
                }
            }
        }
        // Rotated-grid super-sampling pattern (4 samples).
        const OFFSETS: [(f64, f64); 4] = [
            (-0.125, -0.375),
            (0.375, -0.125),
            (0.125, 0.375),
            (-0.375, 0.125),
        ];
        for v in 0..h {
            objects_in_row(&objects, v as i32, &mut row);
            for u in 0..w {
                let i = v * w + u;
                if !edge[i] {
                    continue;
                }
                candidates_at(&objects, &row, u as i32, &mut candidates);
                let mut sum = 0.0;
                for (du, dv) in OFFSETS {
                    let b = self.intrinsics.back_project(u as f64 + du, v as f64 + dv);
                    sum += self
                        .trace(scene, &env, &objects, &candidates, &(rotation * b))
                        .radiance;
                }
                frame.intensity[i] = (sum / 4.0) as f32;
            }
        }
        for i in 0..n {
            frame.log[i] = (frame.intensity[i] + LOG_EPS as f32).ln();
        }
        frame.min_depth = min_depth;
    }

    fn prepare(&self, scene: &Scene, camera: &Isometry3<f64>) -> Vec<PreparedObject> {
        let origin = camera.translation.vector;
        let to_camera = camera.inverse();
        let (w, h) = (self.resolution.width as i32, self.resolution.height as i32);
        let light = scene.light_dir;
        scene
            .objects
            .iter()
            .map(|o| {
                let planes = o
                    .shape
                    .planes
                    .iter()
                    .map(|p| {
                        let normal = o.pose.rotation * p.normal;
                        let offset =
                            p.offset + normal.dot(&o.pose.translation.vector) - normal.dot(&origin);
                        (
                            normal,
                            offset,
                            AMBIENT + (1.0 - AMBIENT) * normal.dot(&light).max(0.0),
                        )
                    })
                    .collect();
                // Project the corners; a corner behind the camera makes the box the whole image.
                let mut bbox = [w, -1, h, -1];
                let mut behind = false;
                for p in o.shape.points() {
                    let c = to_camera * (o.pose * p);
                    match self.intrinsics.project(&c) {
                        Some(px) if c.z > 1e-3 => {
                            bbox[0] = bbox[0].min(px.x.floor() as i32 - 1);
                            bbox[1] = bbox[1].max(px.x.ceil() as i32 + 1);
                            bbox[2] = bbox[2].min(px.y.floor() as i32 - 1);
                            bbox[3] = bbox[3].max(px.y.ceil() as i32 + 1);
                        }
                        _ => behind = true,
                    }
                }
                if behind {
                    bbox = [0, w - 1, 0, h - 1];
                }
                PreparedObject {
                    id: o.id as u16,
                    albedo: o.albedo,
                    planes,
                    bbox,
                }
            })
            .collect()
    }

    /// The surface a world-frame ray from the camera centre meets first. `candidates` are
    /// the objects whose image bounding box holds the pixel.
    #[inline]
    fn trace(
        &self,
        scene: &Scene,
        env: &TraceEnv,
        objects: &[PreparedObject],
        candidates: &[usize],
        dir: &Vector3<f64>,
    ) -> Hit {
        let mut best = Hit {
            key: SURFACE_FLOOR,
            object: 0,
            radiance: env.scale * FLOOR_RADIANCE,
            depth: f64::INFINITY,
        };
        for &index in candidates {
            let o = &objects[index];
            let (mut enter, mut exit, mut face) = (0.0f64, f64::INFINITY, usize::MAX);
            for (k, (normal, offset, _)) in o.planes.iter().enumerate() {
                let nb = normal.dot(dir);
                if nb.abs() < 1e-12 {
                    if *offset < 0.0 {
                        face = usize::MAX;
                        break;
                    }
                    continue;
                }
                let t = offset / nb;
                if nb < 0.0 {
                    if t > enter {
                        enter = t;
                        face = k;
                    }
                } else if t < exit {
                    exit = t;
                }
                if enter > exit {
                    face = usize::MAX;
                    break;
                }
            }
            // Depth along the optical axis: the bearing has z = 1 in the camera frame, and
            // `dir` is that bearing rotated, so the ray parameter is the depth.
            if face != usize::MAX && enter < best.depth {
                best = Hit {
                    key: o.id * 16 + face as u16,
                    object: o.id,
                    radiance: env.scale * o.albedo * o.planes[face].2,
                    depth: enter,
                };
            }
        }
        // The table plane z = 0, if the ray goes down towards it before any object hit.
        if dir.z < -1e-12 {
            let s = -env.origin.z / dir.z;
            if s > 0.0 && s < best.depth {
                let (x, y) = (env.origin.x + s * dir.x, env.origin.y + s * dir.y);
                let table = &scene.table;
                return if scene.drop_box.contains(x, y) {
                    Hit {
                        key: SURFACE_DROP_BOX,
                        object: 0,
                        radiance: env.scale * DROP_BOX_ALBEDO * env.table_shade,
                        depth: s,
                    }
                } else if table.contains(x, y) {
                    let albedo = table.albedo * table.texture.sample(x, y) as f64;
                    Hit {
                        key: SURFACE_TABLE,
                        object: 0,
                        radiance: env.scale * albedo * env.table_shade,
                        depth: s,
                    }
                } else {
                    Hit {
                        key: SURFACE_FLOOR,
                        object: 0,
                        radiance: env.scale * FLOOR_RADIANCE,
                        depth: s,
                    }
                };
            }
        }
        best
    }
}

/// Per-render constants of `trace`.
struct TraceEnv {
    origin: Vector3<f64>,
    scale: f64,
    table_shade: f64,
}

/// Objects whose bounding box spans row `v`.
fn objects_in_row(objects: &[PreparedObject], v: i32, out: &mut Vec<usize>) {
    out.clear();
    out.extend(
        (0..objects.len()).filter(|&k| (objects[k].bbox[2]..=objects[k].bbox[3]).contains(&v)),
    );
}

/// Of those, the ones whose bounding box holds column `u`.
#[inline]
fn candidates_at(objects: &[PreparedObject], row: &[usize], u: i32, out: &mut Vec<usize>) {
    out.clear();
    out.extend(
        row.iter()
            .copied()
            .filter(|&i| (objects[i].bbox[0]..=objects[i].bbox[1]).contains(&u)),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Lighting, Reach, SceneSpec, build_scene};
    use nalgebra::{UnitQuaternion, Vector3};

    fn looking_down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        // Camera z (forward) = world -z; camera x = world x, camera y = world -y.
        Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    #[test]
    fn object_below_the_camera_is_seen_at_the_centre() {
        let mut spec = SceneSpec::preset("single").expect("preset");
        spec.objects[0].pose = Some([0.7, 0.0, 0.0]);
        let scene = build_scene(&spec, 1, Lighting::Normal, Reach::default()).expect("scene");
        let r = Renderer::new(
            Resolution::DAVIS346,
            flowgrasp_engine::CameraGeometry::davis346_ideal().intrinsics,
        );
        let mut frame = Frame::default();
        r.render(&scene, &looking_down(0.7, 0.0, 0.5), &mut frame);
        let centre = 130 * 346 + 173;
        assert_eq!(frame.object[centre], 1);
        // Top face at 0.1 m: depth 0.4.
        assert!((frame.min_depth - 0.4).abs() < 1e-9, "{}", frame.min_depth);
        // The box (albedo 0.8) is brighter than the table (0.35 +- 15 %).
        assert!(frame.intensity[centre] > 0.6);
        assert!(frame.intensity[5 * 346 + 5] < 0.45);
        // Box footprint 15 x 10 cm at 0.4 m with f = 320: about 120 x 80 pixels.
        let count = frame.object.iter().filter(|&&o| o == 1).count();
        assert!((8000..11000).contains(&count), "{count}");
        // Every log value is finite.
        assert!(frame.log.iter().all(|l| l.is_finite()));
    }
}
