//! Ray-cast renderer of the scene's log intensity (ESIM's L = log(I + eps), eps = 1e-3).
//!
//! Objects are convex, so a ray meets one as an interval cut by the face planes (entering
//! faces raise the lower bound, leaving faces lower the upper bound); the table is the plane
//! z = 0. Shading is Lambertian with an ambient term. Pixels on a silhouette or face
//! boundary get four rotated-grid sub-samples, so that edges move smoothly across pixels and
//! the event generator sees continuous intensity instead of jumps.

use super::block::{BlockOut, Grid, render_block};
use super::outline::Outline;
use super::rows;
use super::trace::{AMBIENT, PreparedObject, TraceEnv};
use crate::scene::{ObjectState, Scene};
use flowgrasp_engine::{Intrinsics, Resolution};
use nalgebra::Isometry3;

pub use super::trace::{SURFACE_DROP_BOX, SURFACE_FLOOR};

/// ESIM's offset inside the logarithm.
pub const LOG_EPS: f64 = 1e-3;

/// One render: log intensity, linear intensity and the object id per pixel (row-major).
/// `log` is ln(intensity + LOG_EPS) of the same pixel (the renderer's vectorised logarithm,
/// within a few f32 ulps of the library's).
#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub log: Vec<f32>,
    pub intensity: Vec<f32>,
    /// Object id at the pixel centre, 0 for table, floor and drop box.
    pub object: Vec<u16>,
    /// Smallest depth of a surface fixed in the world (metres), for the adaptive time step;
    /// held objects ride with the camera, so they do not move in the image and are left out.
    pub min_depth: f64,
}

pub struct Renderer {
    pub resolution: Resolution,
    pub intrinsics: Intrinsics,
    /// Bearing x of each column's and y of each row's pixel centres at depth 1 (camera frame).
    columns: Vec<f64>,
    rows: Vec<f64>,
    /// Threads a render uses (the frame does not depend on it).
    threads: usize,
}

impl Renderer {
    /// A renderer using `rows::default_threads()` threads (`FLOWGRASP_SIM_THREADS`).
    pub fn new(resolution: Resolution, intrinsics: Intrinsics) -> Self {
        let columns = (0..resolution.width)
            .map(|u| intrinsics.back_project(u as f64, 0.0).x)
            .collect();
        let rows = (0..resolution.height)
            .map(|v| intrinsics.back_project(0.0, v as f64).y)
            .collect();
        Renderer {
            resolution,
            intrinsics,
            columns,
            rows,
            threads: rows::default_threads(),
        }
    }

    /// The same renderer on `threads` threads (at least 1).
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Renders the scene seen from `camera` (camera-to-world; z forward, x right, y down).
    pub fn render(&self, scene: &Scene, camera: &Isometry3<f64>, frame: &mut Frame) {
        let n = self.resolution.pixels();
        let (w, h) = (
            self.resolution.width as usize,
            self.resolution.height as usize,
        );
        frame.intensity.resize(n, 0.0);
        frame.log.resize(n, 0.0);
        frame.object.resize(n, 0);
        let objects = self.prepare(scene, camera);
        let rotation = camera.rotation.to_rotation_matrix();
        let env = TraceEnv {
            scene,
            objects: &objects,
            origin: camera.translation.vector,
            scale: scene.lighting.scale(),
            table_shade: AMBIENT + (1.0 - AMBIENT) * scene.light_dir.z.max(0.0),
        };
        let grid = Grid {
            intrinsics: &self.intrinsics,
            columns: &self.columns,
            rows: &self.rows,
        };
        let blocks = rows::blocks(h, self.threads);
        let outputs = rows::split(&mut frame.intensity, w, &blocks)
            .into_iter()
            .zip(rows::split(&mut frame.log, w, &blocks))
            .zip(rows::split(&mut frame.object, w, &blocks));
        let (env, rotation, grid) = (&env, &rotation, &grid);
        let jobs: Vec<_> = blocks
            .iter()
            .zip(outputs)
            .map(|(rows, ((intensity, log), object))| {
                let rows = rows.clone();
                let out = BlockOut {
                    intensity,
                    log,
                    object,
                };
                move || render_block(env, rotation, grid, LOG_EPS as f32, rows, out)
            })
            .collect();
        frame.min_depth = rows::run(jobs).into_iter().fold(f64::INFINITY, f64::min);
    }

    fn prepare(&self, scene: &Scene, camera: &Isometry3<f64>) -> Vec<PreparedObject> {
        let origin = camera.translation.vector;
        let to_camera = camera.inverse();
        let h = self.resolution.height as i32;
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
                // Project the corners; a corner behind the camera leaves the object no
                // outline: every pixel may see it.
                let mut corners = Vec::with_capacity(o.shape.points().len());
                let mut behind = false;
                for p in o.shape.points() {
                    let c = to_camera * (o.pose * p);
                    match self.intrinsics.project(&c) {
                        Some(px) if c.z > 1e-3 => corners.push([px.x, px.y]),
                        _ => behind = true,
                    }
                }
                let (outline, rows) = if behind {
                    (None, [0, h - 1])
                } else {
                    let (v0, v1) = corners
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                            (a.min(c[1]), b.max(c[1]))
                        });
                    (
                        Some(Outline::of(&corners)),
                        [v0.floor() as i32 - 1, v1.ceil() as i32 + 1],
                    )
                };
                PreparedObject {
                    id: o.id as u16,
                    albedo: o.albedo,
                    planes,
                    rows,
                    outline,
                    held: matches!(o.state, ObjectState::Held(_)),
                }
            })
            .collect()
    }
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

    #[test]
    fn a_held_object_is_drawn_but_left_out_of_the_flow_depth() {
        let spec = SceneSpec::preset("single").expect("preset");
        let mut scene = build_scene(&spec, 1, Lighting::Normal, Reach::default()).expect("scene");
        // Held with its top face 25 cm below the camera; nothing else stands on the table.
        let object = &mut scene.objects[0];
        object.pose = Isometry3::translation(0.7, 0.0, 0.2);
        object.state = ObjectState::Held(Isometry3::identity());
        let r = Renderer::new(
            Resolution::DAVIS346,
            flowgrasp_engine::CameraGeometry::davis346_ideal().intrinsics,
        );
        let mut frame = Frame::default();
        r.render(&scene, &looking_down(0.7, 0.0, 0.5), &mut frame);
        assert_eq!(frame.object[130 * 346 + 173], 1);
        // The table, 0.5 m below, is the nearest surface fixed in the world.
        assert!((frame.min_depth - 0.5).abs() < 1e-9, "{}", frame.min_depth);
        scene.objects[0].state = ObjectState::OnTable;
        r.render(&scene, &looking_down(0.7, 0.0, 0.5), &mut frame);
        assert!((frame.min_depth - 0.25).abs() < 1e-9, "{}", frame.min_depth);
    }

    #[test]
    fn frames_do_not_depend_on_threads_or_on_the_frame_reused() {
        let spec = SceneSpec::preset("three_boxes").expect("preset");
        let scene = build_scene(&spec, 7, Lighting::Normal, Reach::default()).expect("scene");
        let geometry = flowgrasp_engine::CameraGeometry::davis346_ideal();
        let renderer = |threads| {
            Renderer::new(Resolution::DAVIS346, geometry.intrinsics).with_threads(threads)
        };
        let (a, b) = (looking_down(0.7, 0.08, 0.5), looking_down(0.71, 0.09, 0.48));
        let mut one = Frame::default();
        renderer(1).render(&scene, &a, &mut one);
        // Three threads, and a frame that held another view before (its logarithms are
        // recomputed only where the intensity changed).
        let mut three = Frame::default();
        renderer(3).render(&scene, &b, &mut three);
        renderer(3).render(&scene, &a, &mut three);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&one.log), bits(&three.log));
        assert_eq!(bits(&one.intensity), bits(&three.intensity));
        assert_eq!(one.object, three.object);
        assert_eq!(one.min_depth, three.min_depth);
        for (l, i) in one.log.iter().zip(&one.intensity) {
            assert_eq!(*l, super::super::log::ln(i + LOG_EPS as f32));
        }
        // The two views differ (else the reuse would prove nothing).
        let mut other = Frame::default();
        renderer(2).render(&scene, &b, &mut other);
        let changed = other
            .log
            .iter()
            .zip(&one.log)
            .filter(|(x, y)| x != y)
            .count();
        assert!(changed > 10_000, "{changed} pixels changed");
    }
}
