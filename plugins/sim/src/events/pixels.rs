//! The per-pixel event model.
//!
//! Between two renders at t0 and t1 the log intensity of a pixel is interpolated linearly
//! (ESIM); every crossing of the pixel's ON or OFF threshold from its reference level emits
//! an event at the interpolated crossing time and moves the reference by one threshold.
//! Crossings inside the refractory period move the reference but emit nothing (v2e). Leak
//! lowers the reference at leak_hz thresholds per second, so a static pixel fires ON events
//! at that rate (v2e's leak model); the reference starts at a random phase between the
//! thresholds, so leak events do not fire in sync. Shot noise: Poisson events at random pixels and times
//! that leave the reference alone, so the configured rate is the observed rate.

use super::config::EventConfig;
use crate::rng::{SimRng, stream};
use flowgrasp_engine::Event;
use flowgrasp_engine::payload::LabeledEvent;
use rand::RngExt;
use rand_distr::{Distribution, Normal, Poisson};

pub struct EventSim {
    config: EventConfig,
    width: usize,
    height: usize,
    on: Vec<f32>,
    off: Vec<f32>,
    reference: Vec<f32>,
    /// Log intensity at the last render (after the photoreceptor filter).
    level: Vec<f32>,
    /// Time of each pixel's last event + 1 (0 = never), microseconds.
    last_event: Vec<u64>,
    last_t: u64,
    noise: SimRng,
    seed: u64,
    /// Largest |dL/dt| of the last step, per second.
    max_rate: f64,
    started: bool,
}

/// Pixels per chunk of the event step (its scratch lives on the stack).
const CHUNK: usize = 1024;

/// A pixel that fires in this step: where it is, its ON and OFF thresholds, its log level at
/// the start and at the end of the step.
struct Pixel {
    x: u16,
    y: u16,
    thresholds: (f32, f32),
    levels: (f32, f32),
}

/// Emits the threshold crossings of `pixel` from `reference` over the step (t0, t1,
/// refractory period) into `events`; returns the new reference.
fn crossings(
    pixel: &Pixel,
    mut reference: f32,
    last_event: &mut u64,
    (t0, t1, refractory): (u64, u64, u64),
    events: &mut Vec<Event>,
) -> f32 {
    let (c_on, c_off) = pixel.thresholds;
    let (l0, l1) = pixel.levels;
    let span = (t1 - t0) as f64;
    // A pixel fires at most a few dozen events per step; the cap guards odd inputs.
    for _ in 0..256 {
        let diff = l1 - reference;
        let polarity = if diff >= c_on {
            reference += c_on;
            true
        } else if diff <= -c_off {
            reference -= c_off;
            false
        } else {
            break;
        };
        let tau = if (l1 - l0).abs() > 1e-9 {
            ((reference - l0) / (l1 - l0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let te = (t0 + (tau as f64 * span) as u64).min(t1 - 1);
        let last = *last_event;
        if last == 0 || te + 1 >= last + refractory {
            *last_event = te + 1;
            events.push(Event::new(te, pixel.x, pixel.y, polarity));
        }
    }
    reference
}

impl EventSim {
    pub fn new(
        config: EventConfig,
        width: usize,
        height: usize,
        seed: u64,
    ) -> Result<Self, String> {
        config.validate()?;
        let n = width * height;
        let mut rng = stream(seed, "thresholds");
        let normal = Normal::new(config.threshold, config.threshold_sigma)
            .map_err(|e| format!("thresholds: {e}"))?;
        let draw = |rng: &mut SimRng| normal.sample(rng).max(config.threshold_min) as f32;
        let on = (0..n).map(|_| draw(&mut rng)).collect();
        let off = (0..n).map(|_| draw(&mut rng)).collect();
        Ok(EventSim {
            config,
            width,
            height,
            on,
            off,
            reference: vec![0.0; n],
            level: vec![0.0; n],
            last_event: vec![0; n],
            last_t: 0,
            noise: stream(seed, "event-noise"),
            seed,
            max_rate: 0.0,
            started: false,
        })
    }

    pub fn config(&self) -> &EventConfig {
        &self.config
    }

    pub fn is_started(&self) -> bool {
        self.started
    }

    /// Largest |dL/dt| over the pixels in the last step (1/s), for adaptive sampling.
    pub fn max_rate(&self) -> f64 {
        self.max_rate
    }

    /// Starts the model from the first render at time `t`. Each pixel's reference starts at
    /// a random phase strictly between its OFF and ON thresholds, as a pixel that has been
    /// watching for a while would be: no event fires without a change, leak events do not
    /// fire in sync, and the first ON and OFF events are equally likely.
    #[allow(clippy::needless_range_loop)] // one index into five per-pixel arrays
    pub fn start(&mut self, log: &[f32], t: u64) {
        let mut phase = stream(self.seed, "reference-phase");
        for i in 0..self.level.len() {
            self.level[i] = log[i];
            let u: f32 = phase.random_range(1e-6..1.0 - 1e-6);
            let (c_on, c_off) = (self.on[i], self.off[i]);
            // log - reference lies in (-c_off, c_on).
            self.reference[i] = log[i] - (-c_off + u * (c_on + c_off));
        }
        self.last_t = t;
        self.started = true;
    }

    /// Advances to the render `log` at time `t` and appends the events of [last_t, t), sorted
    /// by time (then row, column, polarity), with their labels from `object`.
    pub fn step(
        &mut self,
        log: &[f32],
        object: &[u16],
        t: u64,
        events: &mut Vec<Event>,
        labels: &mut Vec<LabeledEvent>,
    ) {
        if !self.started {
            self.start(log, t);
            return;
        }
        let (t0, t1) = (self.last_t, t);
        if t1 <= t0 {
            return;
        }
        let span = (t1 - t0) as f64;
        let dt_s = span * 1e-6;
        let leak = (self.config.leak_hz * dt_s) as f32;
        let alpha = if self.config.cutoff_hz > 0.0 {
            (1.0 - (-2.0 * std::f64::consts::PI * self.config.cutoff_hz * dt_s).exp()) as f32
        } else {
            1.0
        };
        let refractory = self.config.refractory_us;
        let start = events.len();
        let mut max_change = 0u32;
        let w = self.width;
        // In chunks: first every pixel's new level, leaked reference and whether it fires
        // (branch-free, so that it vectorises), then the crossings of the few that fire.
        let mut before = [0.0f32; CHUNK];
        let mut fires = [0u8; CHUNK];
        let n = self.level.len().min(log.len());
        for first in (0..n).step_by(CHUNK) {
            let len = CHUNK.min(n - first);
            let range = first..first + len;
            let level = &mut self.level[range.clone()];
            let reference = &mut self.reference[range.clone()];
            let (on, off) = (&self.on[range.clone()], &self.off[range.clone()]);
            let target = &log[range];
            for j in 0..len {
                let l0 = level[j];
                let l1 = l0 + alpha * (target[j] - l0);
                // |x| orders as its bits: an integer maximum, which vectorises.
                max_change = max_change.max((l1 - l0).abs().to_bits());
                let r = reference[j] - leak * on[j];
                let diff = l1 - r;
                before[j] = l0;
                level[j] = l1;
                reference[j] = r;
                fires[j] = !(diff < on[j] && diff > -off[j]) as u8;
            }
            for (word, flags) in fires[..len].chunks(8).enumerate() {
                if flags.iter().all(|&f| f == 0) {
                    continue;
                }
                for (k, _) in flags.iter().enumerate().filter(|(_, f)| **f != 0) {
                    let j = word * 8 + k;
                    let i = first + j;
                    let pixel = Pixel {
                        x: (i % w) as u16,
                        y: (i / w) as u16,
                        thresholds: (on[j], off[j]),
                        levels: (before[j], level[j]),
                    };
                    reference[j] = crossings(
                        &pixel,
                        reference[j],
                        &mut self.last_event[i],
                        (t0, t1, refractory),
                        events,
                    );
                }
            }
        }
        let max_change = f32::from_bits(max_change);
        self.add_shot_noise(t0, t1, events);
        events[start..].sort_unstable_by_key(|e| (e.t, e.y, e.x, e.polarity));
        labels.extend(events[start..].iter().map(|e| {
            LabeledEvent {
                event: *e,
                label: object
                    .get(e.y as usize * w + e.x as usize)
                    .copied()
                    .unwrap_or(0) as u32,
            }
        }));
        self.max_rate = max_change as f64 / dt_s;
        self.last_t = t1;
    }

    fn add_shot_noise(&mut self, t0: u64, t1: u64, events: &mut Vec<Event>) {
        let lambda =
            self.config.shot_noise_hz * (self.width * self.height) as f64 * (t1 - t0) as f64 * 1e-6;
        if lambda <= 0.0 {
            return;
        }
        let count = match Poisson::new(lambda) {
            Ok(p) => p.sample(&mut self.noise) as u64,
            Err(_) => lambda.round() as u64,
        };
        for _ in 0..count {
            let x = self.noise.random_range(0..self.width) as u16;
            let y = self.noise.random_range(0..self.height) as u16;
            let t = self.noise.random_range(t0..t1);
            events.push(Event::new(t, x, y, self.noise.random()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Lighting;

    const W: usize = 64;
    const H: usize = 8;

    /// A vertical edge at column `edge` (sub-pixel, box-filtered): bright left, dark right.
    fn edge_frame(edge: f64, bright: f32, dark: f32) -> Vec<f32> {
        let mut out = vec![0.0; W * H];
        for y in 0..H {
            for x in 0..W {
                let cover = (edge - x as f64 + 0.5).clamp(0.0, 1.0) as f32;
                out[y * W + x] = (dark + cover * (bright - dark) + 1e-3).ln();
            }
        }
        out
    }

    fn run(config: EventConfig, frames: impl Iterator<Item = (u64, Vec<f32>)>) -> Vec<Event> {
        let mut sim = EventSim::new(config, W, H, 11).expect("valid config");
        let (mut events, mut labels) = (Vec::new(), Vec::new());
        let objects = vec![0u16; W * H];
        for (t, frame) in frames {
            sim.step(&frame, &objects, t, &mut events, &mut labels);
        }
        assert_eq!(events.len(), labels.len());
        events
    }

    #[test]
    fn static_scene_without_noise_gives_no_events() {
        let config = EventConfig::for_lighting(Lighting::Normal).noiseless();
        let frame = edge_frame(20.3, 0.8, 0.2);
        let events = run(config, (0..200).map(|k| (k * 5000, frame.clone())));
        assert!(events.is_empty(), "{} events", events.len());
    }

    #[test]
    fn moving_bright_edge_gives_on_events_of_the_expected_count() {
        let config = EventConfig::for_lighting(Lighting::Normal).noiseless();
        // Edge moves right by 20 pixels at 100 px/s, rendered every 0.5 px (ESIM's lambda).
        let frames = (0..=40).map(|k| (k * 5000, edge_frame(10.0 + 0.5 * k as f64, 0.8, 0.2)));
        let events = run(config, frames);
        assert!(
            events.iter().all(|e| e.polarity),
            "a brightening edge must give ON events only"
        );
        // Pixels 11..=29 went fully from dark to bright: log(0.801 / 0.201) / 0.2 = 6.9 each.
        let expected = ((0.801f64 / 0.201).ln() / 0.2) * 19.0 * H as f64;
        let crossed = events.iter().filter(|e| (11..=29).contains(&e.x)).count() as f64;
        assert!(
            (crossed - expected).abs() < 0.12 * expected,
            "{crossed} events, expected {expected:.0}"
        );
        // No events ahead of the edge, and times are sorted.
        assert!(events.iter().all(|e| e.x <= 31));
        assert!(events.windows(2).all(|w| w[0].t <= w[1].t));
        // An event fires where the edge is: pixel x crosses its first threshold after the
        // edge reaches it (x - 0.5 px) and before it leaves (x + 0.5 px), i.e. t in
        // [(x - 10.5) / 100 s, (x - 9.5) / 100 s] plus one render step.
        for e in events.iter().filter(|e| (11..=29).contains(&e.x)) {
            let enter = ((e.x as f64 - 10.5) / 100.0 * 1e6) as u64;
            let leave = ((e.x as f64 - 9.5) / 100.0 * 1e6) as u64 + 5000;
            assert!(
                e.t >= enter && e.t <= leave,
                "event {e:?} outside [{enter}, {leave}]"
            );
        }
    }

    #[test]
    fn darkening_gives_off_events() {
        let config = EventConfig::for_lighting(Lighting::Normal).noiseless();
        let frames = (0..=40).map(|k| (k * 5000, edge_frame(30.0 - 0.5 * k as f64, 0.8, 0.2)));
        let events = run(config, frames);
        assert!(!events.is_empty());
        assert!(events.iter().all(|e| !e.polarity));
    }

    #[test]
    fn shot_noise_rate_is_as_configured() {
        let mut config = EventConfig::for_lighting(Lighting::Normal).noiseless();
        config.shot_noise_hz = 5.0;
        let frame = edge_frame(20.0, 0.8, 0.2);
        // 10 s of a static scene: expected 5 Hz * 512 px * 10 s = 25600 events.
        let events = run(config, (0..=1000).map(|k| (k * 10_000, frame.clone())));
        let expected = 5.0 * (W * H) as f64 * 10.0;
        let got = events.len() as f64;
        // Poisson: sigma = 160; allow 4 sigma.
        assert!(
            (got - expected).abs() < 4.0 * expected.sqrt(),
            "{got} vs {expected}"
        );
        let on = events.iter().filter(|e| e.polarity).count() as f64;
        assert!((on / got - 0.5).abs() < 0.02);
    }

    #[test]
    fn leak_fires_on_events_at_the_leak_rate() {
        let mut config = EventConfig::for_lighting(Lighting::Normal).noiseless();
        config.leak_hz = 0.5;
        let frame = edge_frame(20.0, 0.8, 0.2);
        // 10 s at 0.5 Hz: every pixel's reference drifts down by exactly 5 of its ON
        // thresholds, from a phase d = L - ref uniform in (-C_off, C_on): it fires
        // floor(5 + d / C_on) ON events, 4.5 on average when C_on ~ C_off.
        let events = run(config, (0..=1000).map(|k| (k * 10_000, frame.clone())));
        let per_pixel = events.len() as f64 / (W * H) as f64;
        assert!(
            (4.3..=4.7).contains(&per_pixel),
            "{per_pixel} leak events per pixel"
        );
        assert!(events.iter().all(|e| e.polarity));
    }

    #[test]
    fn bad_config_is_refused() {
        let mut config = EventConfig::for_lighting(Lighting::Normal);
        config.threshold = 0.0;
        assert!(EventSim::new(config, W, H, 1).is_err());
        let mut config = EventConfig::for_lighting(Lighting::Normal);
        config.shot_noise_hz = -1.0;
        assert!(EventSim::new(config, W, H, 1).is_err());
    }

    #[test]
    fn photoreceptor_cutoff_spreads_a_step_over_time() {
        let dark = edge_frame(-10.0, 0.8, 0.2);
        let bright = edge_frame(100.0, 0.8, 0.2);
        let frames = |cutoff: f64| {
            let mut config = EventConfig::for_lighting(Lighting::Normal).noiseless();
            config.cutoff_hz = cutoff;
            // No refractory period: it would drop most of the unfiltered burst.
            config.refractory_us = 0;
            let (dark, bright) = (&dark, &bright);
            let steps = (0..=40u64)
                .map(move |k| (k * 2000, if k == 0 { dark.clone() } else { bright.clone() }));
            run(config, steps)
        };
        let sharp = frames(0.0);
        let filtered = frames(30.0);
        // Without the filter every event falls in the first 2 ms step; with a 30 Hz cutoff
        // (time constant 5.3 ms) they trail over tens of milliseconds, still all ON.
        assert!(sharp.iter().all(|e| e.t < 2000));
        let late = filtered.iter().filter(|e| e.t >= 10_000).count();
        assert!(
            late > filtered.len() / 10,
            "{late} of {} events after 10 ms",
            filtered.len()
        );
        assert!(filtered.iter().all(|e| e.polarity));
        // Same total change, about the same number of events.
        let ratio = filtered.len() as f64 / sharp.len() as f64;
        assert!((0.85..=1.05).contains(&ratio), "{ratio}");
    }

    #[test]
    fn refractory_period_separates_events_of_a_pixel() {
        let config = EventConfig::for_lighting(Lighting::Normal).noiseless();
        let dark = edge_frame(-10.0, 0.8, 0.2);
        let bright = edge_frame(100.0, 0.8, 0.2);
        // A step of about 7 thresholds within 4 ms: crossings about 0.6 ms apart, so some
        // fall inside the refractory period of the one before.
        let events = run(config, [(0, dark), (4000, bright)].into_iter());
        assert!(!events.is_empty());
        let mut last = vec![None::<u64>; W * H];
        for e in &events {
            let i = e.y as usize * W + e.x as usize;
            if let Some(prev) = last[i] {
                assert!(e.t - prev >= 500, "pixel {i}: events at {prev} and {}", e.t);
            }
            last[i] = Some(e.t);
        }
        // 4 ms / 0.5 ms allows at most 8 per pixel; the crossings need ~6.9.
        assert!(events.len() <= 8 * W * H);
    }
}
