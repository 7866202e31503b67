//! Synthetic event data with ground truth, for the accuracy tests and the benchmarks: an
//! ideal event camera watching bright rectangles move over a dark background. A pixel fires
//! when its centre enters (ON) or leaves (OFF) a rectangle, `events_per_crossing` times spread
//! over the time step, as a contrast threshold crossed several times would. Deterministic
//! for a seed.

use flowgrasp_engine::Event;
use flowgrasp_engine::payload::LabeledEvent;

/// A small deterministic generator (xorshift64*), so that data needs no crate.
#[derive(Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % n }
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// An axis-aligned rectangle moving at constant velocity (pixels, pixels per second).
#[derive(Clone, Copy, Debug)]
pub struct MovingRect {
    pub label: u32,
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
    pub vx: f64,
    pub vy: f64,
}

impl MovingRect {
    /// Top-left corner at time `t` µs.
    pub fn origin(&self, t: u64) -> (f64, f64) {
        let s = t as f64 * 1e-6;
        (self.x + self.vx * s, self.y + self.vy * s)
    }

    /// The four corners at time `t`.
    pub fn corners(&self, t: u64) -> [(f64, f64); 4] {
        let (x, y) = self.origin(t);
        [
            (x, y),
            (x + self.w, y),
            (x, y + self.h),
            (x + self.w, y + self.h),
        ]
    }

    fn contains(&self, t: u64, px: f64, py: f64) -> bool {
        let (x, y) = self.origin(t);
        px >= x && px < x + self.w && py >= y && py < y + self.h
    }
}

/// How to render a scene.
#[derive(Clone, Debug)]
pub struct SceneConfig {
    pub width: u16,
    pub height: u16,
    pub duration_us: u64,
    pub step_us: u64,
    pub events_per_crossing: u32,
    /// Uniform background noise, events per second over the whole sensor (label 0).
    pub noise_rate_hz: f64,
    pub seed: u64,
}

impl SceneConfig {
    /// The DAVIS346 sensor, 100 µs steps, one event per edge crossing and 20 kHz of
    /// background noise: the scene the MEMS tests, examples and benchmarks share.
    pub fn davis346(duration_us: u64, seed: u64) -> Self {
        SceneConfig {
            width: 346,
            height: 260,
            duration_us,
            step_us: 100,
            events_per_crossing: 1,
            noise_rate_hz: 20_000.0,
            seed,
        }
    }
}

/// Renders the events of `rects` over the scene's duration, sorted by time; each event
/// carries the label of the rectangle that caused it (0 for noise).
pub fn render(rects: &[MovingRect], scene: &SceneConfig) -> Vec<LabeledEvent> {
    let mut rng = Rng::new(scene.seed);
    let (w, h) = (scene.width as usize, scene.height as usize);
    let mut owner = vec![0u32; w * h];
    let paint = |t: u64, owner: &mut Vec<u32>| {
        owner.iter_mut().for_each(|o| *o = 0);
        for r in rects {
            let (x0, y0) = r.origin(t);
            let (xa, xb) = (
                (x0.floor().max(0.0)) as usize,
                ((x0 + r.w).ceil().max(0.0) as usize).min(w),
            );
            let (ya, yb) = (
                (y0.floor().max(0.0)) as usize,
                ((y0 + r.h).ceil().max(0.0) as usize).min(h),
            );
            for y in ya..yb {
                for x in xa..xb {
                    if r.contains(t, x as f64 + 0.5, y as f64 + 0.5) {
                        owner[y * w + x] = r.label;
                    }
                }
            }
        }
    };
    paint(0, &mut owner);
    let mut previous = owner.clone();
    let mut events = Vec::new();
    let step = scene.step_us.max(1);
    let mut t = step;
    while t <= scene.duration_us {
        paint(t, &mut owner);
        let mut step_events = Vec::new();
        for i in 0..w * h {
            if owner[i] == previous[i] {
                continue;
            }
            let (x, y) = ((i % w) as u16, (i / w) as u16);
            let label = if owner[i] != 0 { owner[i] } else { previous[i] };
            let on = owner[i] != 0;
            for _ in 0..scene.events_per_crossing {
                let et = t - step + rng.below(step);
                step_events.push(LabeledEvent {
                    event: Event::new(et, x, y, on),
                    label,
                });
            }
        }
        let expected_noise = scene.noise_rate_hz * step as f64 * 1e-6;
        let mut noise = expected_noise.floor() as u64;
        if rng.uniform() < expected_noise.fract() {
            noise += 1;
        }
        for _ in 0..noise {
            let x = rng.below(w as u64) as u16;
            let y = rng.below(h as u64) as u16;
            let et = t - step + rng.below(step);
            step_events.push(LabeledEvent {
                event: Event::new(et, x, y, rng.below(2) == 1),
                label: 0,
            });
        }
        step_events.sort_by_key(|e| e.event.t);
        events.extend(step_events);
        std::mem::swap(&mut previous, &mut owner);
        t += step;
    }
    events
}

/// Three rectangles (labels 1..3) of the paper's scale on a DAVIS346, moving together as an
/// eye-in-hand camera would see them.
pub fn three_objects() -> Vec<MovingRect> {
    let (vx, vy) = (900.0, 500.0);
    vec![
        MovingRect {
            label: 1,
            x: 40.0,
            y: 50.0,
            w: 70.0,
            h: 50.0,
            vx,
            vy,
        },
        MovingRect {
            label: 2,
            x: 170.0,
            y: 40.0,
            w: 60.0,
            h: 60.0,
            vx,
            vy,
        },
        MovingRect {
            label: 3,
            x: 100.0,
            y: 150.0,
            w: 80.0,
            h: 45.0,
            vx,
            vy,
        },
    ]
}

/// Strips the labels.
pub fn events_of(labeled: &[LabeledEvent]) -> Vec<Event> {
    labeled.iter().map(|l| l.event).collect()
}

// ---------------------------------------------------------------------------------------
// A linear scan for EMVS: an eye-in-hand camera moving 0.2 m along x in 1 s, looking along
// +z at the edges of two boxes at 0.6-0.7 m and 0.8-0.95 m.

use flowgrasp_engine::CameraGeometry;
use flowgrasp_engine::payload::{Pose, StampedPose};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

/// Samples (1 mm apart) of the 12 edges of two boxes at 0.6-0.7 m and 0.8-0.95 m depth.
pub fn box_edges() -> Vec<Vector3<f64>> {
    let boxes = [
        ([-0.15, -0.05, 0.6], [-0.05, 0.05, 0.7]),
        ([0.05, -0.10, 0.8], [0.15, 0.0, 0.95]),
    ];
    let mut points = Vec::new();
    for (lo, hi) in boxes {
        let corner = |i: usize| {
            Vector3::new(
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            )
        };
        for a in 0..8usize {
            for bit in [1usize, 2, 4] {
                if a & bit == 0 {
                    let (p, q): (Vector3<f64>, Vector3<f64>) = (corner(a), corner(a | bit));
                    let n = ((q - p).norm() / 0.001).ceil() as usize;
                    for k in 0..=n {
                        points.push(p + (q - p) * (k as f64 / n as f64));
                    }
                }
            }
        }
    }
    points
}

pub fn scan_camera_at(t: u64) -> Pose {
    // A linear scan along x, 0.2 m in 1 s, looking along +z.
    let x = -0.1 + 0.2 * t as f64 * 1e-6;
    Pose::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity())
}

/// Ideal edge events: a pixel fires when an edge enters it (ON) or leaves it (OFF), as the
/// brightness changes; an edge sliding along itself changes nothing and fires nothing (as
/// with a real camera, whose edges parallel to the motion are invisible to EMVS too).
pub fn scan_events(
    camera: &CameraGeometry,
    points: &[Vector3<f64>],
) -> (Vec<Event>, Vec<StampedPose>) {
    // The scans of the tests are all the same: render once.
    static SCAN: std::sync::OnceLock<(Vec<Event>, Vec<StampedPose>)> = std::sync::OnceLock::new();
    if *camera == CameraGeometry::davis346_ideal() && points.len() == box_edges().len() {
        return SCAN.get_or_init(|| render_scan(camera, points)).clone();
    }
    render_scan(camera, points)
}

fn render_scan(camera: &CameraGeometry, points: &[Vector3<f64>]) -> (Vec<Event>, Vec<StampedPose>) {
    let k = camera.intrinsics;
    let (w, h) = (
        camera.resolution.width as usize,
        camera.resolution.height as usize,
    );
    let mut previous: Vec<usize> = Vec::new();
    let mut events = Vec::new();
    for step in 0..=1000u64 {
        let t = step * 1000;
        let inverse = scan_camera_at(t).inverse();
        let mut occupied: Vec<usize> = points
            .iter()
            .filter_map(|p| {
                let c = inverse * nalgebra::Point3::from(*p);
                let (u, v) = (
                    (k.fx * c.x / c.z + k.cx).floor() as i64,
                    (k.fy * c.y / c.z + k.cy).floor() as i64,
                );
                (u >= 0 && v >= 0 && (u as usize) < w && (v as usize) < h)
                    .then(|| v as usize * w + u as usize)
            })
            .collect();
        occupied.sort_unstable();
        occupied.dedup();
        if step > 0 {
            // Pixels in exactly one of the two sets changed, in pixel order.
            let mut changed: Vec<(usize, bool)> = occupied
                .iter()
                .filter(|i| previous.binary_search(i).is_err())
                .map(|&i| (i, true))
                .collect();
            changed.extend(
                previous
                    .iter()
                    .filter(|i| occupied.binary_search(i).is_err())
                    .map(|&i| (i, false)),
            );
            changed.sort_unstable();
            events.extend(
                changed
                    .into_iter()
                    .map(|(i, on)| Event::new(t, (i % w) as u16, (i / w) as u16, on)),
            );
        }
        previous = occupied;
    }
    let poses = (0..=100u64)
        .map(|i| StampedPose {
            t: i * 10_000,
            pose: scan_camera_at(i * 10_000),
        })
        .collect();
    (events, poses)
}
