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
