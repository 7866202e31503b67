//! Ray-cast renderer of the scene's log intensity (ESIM's L = log(I + eps), eps = 1e-3).
//!
//! Objects are convex, so a ray meets one as an interval cut by the face planes (entering
//! faces raise the lower bound, leaving faces lower the upper bound); the table is the plane
//! z = 0. Shading is Lambertian with an ambient term. Pixels on a silhouette or face
//! boundary get four rotated-grid sub-samples, so that edges move smoothly across pixels and
//! the event generator sees continuous intensity instead of jumps.

use super::rows;
use super::trace::{AMBIENT, Hit, PreparedObject, TraceEnv};
use crate::scene::{ObjectState, Scene};
use flowgrasp_engine::{Intrinsics, Resolution};
use nalgebra::{Isometry3, Rotation3, Vector3};

pub use super::trace::{SURFACE_DROP_BOX, SURFACE_FLOOR};

/// ESIM's offset inside the logarithm.
pub const LOG_EPS: f64 = 1e-3;

/// One render: log intensity, linear intensity and the object id per pixel (row-major).
/// `log` is always ln(intensity + LOG_EPS) of the same pixel: a render recomputes the
/// logarithm only where the intensity changed.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub log: Vec<f32>,
    pub intensity: Vec<f32>,
    /// Object id at the pixel centre, 0 for table, floor and drop box.
    pub object: Vec<u16>,
    /// Smallest depth of a surface fixed in the world (metres), for the adaptive time step;
    /// held objects ride with the camera, so they do not move in the image and are left out.
    pub min_depth: f64,
    /// What the ray through each pixel centre met (scratch of the render).
    centres: Vec<Sample>,
}

/// The surface key, object and radiance at a pixel centre.
#[derive(Clone, Copy, Debug, Default)]
struct Sample {
    key: u16,
    object: u16,
    radiance: f32,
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

/// Rotated-grid super-sampling pattern (4 samples) of edge pixels.
const OFFSETS: [(f64, f64); 4] = [
    (-0.125, -0.375),
    (0.375, -0.125),
    (0.125, 0.375),
    (-0.375, 0.125),
];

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
        if frame.intensity.len() != n || frame.log.len() != n {
            // NaN matches no intensity, so every logarithm is computed on the first render.
            frame.intensity = vec![f32::NAN; n];
            frame.log = vec![0.0; n];
        }
        frame.object.resize(n, 0);
        frame.centres.resize(n, Sample::default());
        let objects = self.prepare(scene, camera);
        let rotation = camera.rotation.to_rotation_matrix();
        let env = TraceEnv {
            scene,
            objects: &objects,
            origin: camera.translation.vector,
            scale: scene.lighting.scale(),
            table_shade: AMBIENT + (1.0 - AMBIENT) * scene.light_dir.z.max(0.0),
        };
        let blocks = rows::blocks(h, self.threads);
        // Pass 1: the ray through every pixel centre.
        let (env, rotation) = (&env, &rotation);
        let jobs: Vec<_> = blocks
            .iter()
            .zip(rows::split(&mut frame.centres, w, &blocks))
            .map(|(rows, out)| {
                let rows = rows.clone();
                move || self.trace_centres(env, rotation, rows, out)
            })
            .collect();
        frame.min_depth = rows::run(jobs).into_iter().fold(f64::INFINITY, f64::min);
        // Pass 2: anti-aliasing of edge pixels, intensity, logarithm and object id.
        let centres = &frame.centres;
        let outputs = rows::split(&mut frame.intensity, w, &blocks)
            .into_iter()
            .zip(rows::split(&mut frame.log, w, &blocks))
            .zip(rows::split(&mut frame.object, w, &blocks));
        let jobs: Vec<_> = blocks
            .iter()
            .zip(outputs)
            .map(|(rows, ((intensity, log), object))| {
                let rows = rows.clone();
                move || self.resolve(env, rotation, centres, rows, intensity, log, object)
            })
            .collect();
        rows::run(jobs);
    }

    /// Pass 1 over `rows`: key, object and radiance at each pixel centre; the smallest depth
    /// of a world-fixed surface.
    fn trace_centres(
        &self,
        env: &TraceEnv,
        rotation: &Rotation3<f64>,
        rows: std::ops::Range<usize>,
        out: &mut [Sample],
    ) -> f64 {
        let w = self.resolution.width as usize;
        let mut min_depth = f64::INFINITY;
        let mut spans = Vec::new();
        let m = rotation.matrix();
        // The ray through (x, y, 1) is x * column 0 + (y * column 1 + column 2): along a row
        // only x changes.
        let along: Vector3<f64> = m.column(0).into();
        for (r, v) in rows.enumerate() {
            env.spans_in_row(v as i32, &mut spans);
            let (lo, hi) = TraceEnv::covered(&spans);
            let start: Vector3<f64> = m.column(1) * self.rows[v] + m.column(2);
            let out = &mut out[r * w..(r + 1) * w];
            for (u, (&x, sample)) in self.columns.iter().zip(out).enumerate() {
                let dir = start + along * x;
                let u = u as i32;
                let hit: Hit = if u < lo || u > hi {
                    env.background(&dir)
                } else {
                    env.trace(&spans, u, &dir)
                };
                *sample = Sample {
                    key: hit.key,
                    object: hit.object,
                    radiance: hit.radiance as f32,
                };
                if !hit.held {
                    min_depth = min_depth.min(hit.depth);
                }
            }
        }
        min_depth
    }

    /// Pass 2 over `rows`: a pixel whose neighbour (left, right, up or down) shows another
    /// surface gets four sub-samples; the logarithm is recomputed where the intensity changed.
    #[allow(clippy::too_many_arguments)] // the pass's inputs and its three output rows
    fn resolve(
        &self,
        env: &TraceEnv,
        rotation: &Rotation3<f64>,
        centres: &[Sample],
        rows: std::ops::Range<usize>,
        intensity: &mut [f32],
        log: &mut [f32],
        object: &mut [u16],
    ) {
        let (w, h) = (
            self.resolution.width as usize,
            self.resolution.height as usize,
        );
        let first = rows.start;
        let mut spans = Vec::new();
        let mut spans_row = usize::MAX;
        for v in rows {
            for u in 0..w {
                let i = v * w + u;
                let local = i - first * w;
                let key = centres[i].key;
                let edge = (u + 1 < w && centres[i + 1].key != key)
                    || (u > 0 && centres[i - 1].key != key)
                    || (v + 1 < h && centres[i + w].key != key)
                    || (v > 0 && centres[i - w].key != key);
                let value = if edge {
                    if spans_row != v {
                        env.spans_in_row(v as i32, &mut spans);
                        spans_row = v;
                    }
                    let mut sum = 0.0;
                    for (du, dv) in OFFSETS {
                        let b = self.intrinsics.back_project(u as f64 + du, v as f64 + dv);
                        sum += env.trace(&spans, u as i32, &(rotation * b)).radiance;
                    }
                    (sum / 4.0) as f32
                } else {
                    centres[i].radiance
                };
                object[local] = centres[i].object;
                if intensity[local].to_bits() != value.to_bits() {
                    intensity[local] = value;
                    log[local] = (value + LOG_EPS as f32).ln();
                }
            }
        }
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
            assert_eq!(*l, (i + LOG_EPS as f32).ln());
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
