//! `noise.background_activity`: the background-activity (8-neighbour) noise filter.
//!
//! The rule is dv-processing's `BackgroundActivityNoiseFilter` (2.0.4), as stated in
//! `ALGORITHMS.md` and checked there against the real recording: an event is kept when at
//! least one of its 8 neighbours (the pixel itself excluded, pixels outside the sensor
//! ignored) has fired before and `t - t_last < dt` (strictly); then the event's own pixel
//! records `t`, kept or not. Polarity plays no part.
//!
//! Options (all off by default, so the default output is exactly dv-processing's): a support
//! count, `min_support` neighbours that fired within `dt` instead of one (uncorrelated noise
//! at rate r per pixel finds one supporter with probability about 8 r dt but two with about
//! (8 r dt)^2 / 2, while a moving edge's pixel has its neighbours along the edge and behind
//! it), or, with `max_noise_pass`, the count that the measured noise rate reaches with at
//! most that chance (`noise_rate`), and two from libcaer's filter: a refractory period that drops an event whose own pixel fired less than
//! `refractory_us` before, and hot-pixel learning that counts events per pixel during the
//! first `hot_pixel_learn_us` of the stream and from then on drops every event of a pixel
//! that fired at least `hot_pixel_count` times in that time.

use crate::noise_rate::{NoiseRate, support_for};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{
    BuildContext, Event, OpError, Operator, Output, Payload, PortKind, Resolution,
};
use serde::Deserialize;

/// Options of the filter beyond the neighbourhood rule.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BackgroundActivityOptions {
    /// Keep an event when at least this many of its 8 neighbours fired within dt (0 and 1
    /// both mean one, dv-processing's rule).
    pub min_support: u8,
    /// When > 0: the support count adapts to the measured noise rate, the smallest that
    /// passes at most this fraction of uncorrelated noise (never below `min_support`).
    pub max_noise_pass: f64,
    /// Drop an event whose own pixel fired less than this many µs before (0 = off).
    pub refractory_us: u64,
    /// Pixels with at least this many events during the learning time are hot (0 = off).
    pub hot_pixel_count: u32,
    /// Length of the hot-pixel learning time from the first event, µs.
    pub hot_pixel_learn_us: u64,
}

/// The pure core: a per-pixel "deadline" map, one row and column of padding on every side so
/// the 8 neighbour reads need no bounds checks.
///
/// The map stores `t_last + dt` (0 = never fired), so "fired before and `t - t_last < dt`"
/// becomes the single comparison `t < deadline`, also for events older than the neighbour
/// (a negative difference passes, as in dv-processing's signed arithmetic).
pub struct BackgroundActivityFilter {
    resolution: Resolution,
    dt_us: u64,
    stride: usize,
    deadlines: Vec<u64>,
    options: BackgroundActivityOptions,
    hot: HotPixels,
    /// The noise estimate and the support count it gives (adaptive mode only).
    noise: Option<NoiseRate>,
    support: u8,
}

/// Hot-pixel learning state.
struct HotPixels {
    counts: Vec<u32>,
    hot: Vec<bool>,
    learn_end: Option<u64>,
    learned: bool,
}

impl BackgroundActivityFilter {
    pub fn new(resolution: Resolution, dt_us: u64) -> Self {
        Self::with_options(resolution, dt_us, BackgroundActivityOptions::default())
    }

    pub fn with_options(
        resolution: Resolution,
        dt_us: u64,
        options: BackgroundActivityOptions,
    ) -> Self {
        let stride = resolution.width as usize + 2;
        let rows = resolution.height as usize + 2;
        let hot_len = if options.hot_pixel_count > 0 {
            resolution.pixels()
        } else {
            0
        };
        BackgroundActivityFilter {
            resolution,
            dt_us,
            stride,
            deadlines: vec![0; stride * rows],
            options,
            noise: (options.max_noise_pass > 0.0).then(|| NoiseRate::new(resolution, dt_us)),
            support: options.min_support.max(1),
            hot: HotPixels {
                counts: vec![0; hot_len],
                hot: vec![false; hot_len],
                learn_end: None,
                learned: false,
            },
        }
    }

    pub fn resolution(&self) -> Resolution {
        self.resolution
    }

    /// Filters `events` in order, appending the kept ones to `kept`. Errors (before touching
    /// any state) if an event lies outside the sensor.
    pub fn filter_into(&mut self, events: &[Event], kept: &mut Vec<Event>) -> Result<(), OpError> {
        if let Some(e) = events.iter().find(|e| !self.resolution.contains(e.x, e.y)) {
            return Err(OpError::new(format!(
                "noise.background_activity: event at ({}, {}) lies outside the {}x{} sensor; set width and height",
                e.x, e.y, self.resolution.width, self.resolution.height
            )));
        }
        let plain = self.options.min_support <= 1
            && self.noise.is_none()
            && self.options.refractory_us == 0
            && self.options.hot_pixel_count == 0;
        if plain {
            self.filter_plain(events, kept);
        } else {
            for e in events {
                if self.keep_with_options(e) {
                    kept.push(*e);
                }
            }
        }
        Ok(())
    }

    /// Convenience: the kept events of `events`.
    pub fn filter(&mut self, events: &[Event]) -> Result<Vec<Event>, OpError> {
        let mut kept = Vec::new();
        self.filter_into(events, &mut kept)?;
        Ok(kept)
    }

    /// The hot loop of the default configuration: branch-free neighbour test and a
    /// branch-free append (every event is written, the length advances only when it passes),
    /// since half the events pass and a branch on that mispredicts.
    fn filter_plain(&mut self, events: &[Event], kept: &mut Vec<Event>) {
        let stride = self.stride;
        let dt = self.dt_us;
        let map = &mut self.deadlines[..];
        let start = kept.len();
        kept.resize(start + events.len(), Event::default());
        let out = &mut kept[start..];
        let mut n = 0usize;
        for e in events {
            let centre = (e.y as usize + 1) * stride + e.x as usize + 1;
            let t = e.t;
            let up = centre - stride;
            let down = centre + stride;
            let pass = (t < map[up - 1])
                | (t < map[up])
                | (t < map[up + 1])
                | (t < map[centre - 1])
                | (t < map[centre + 1])
                | (t < map[down - 1])
                | (t < map[down])
                | (t < map[down + 1]);
            map[centre] = t.saturating_add(dt);
            out[n] = *e;
            n += pass as usize;
        }
        kept.truncate(start + n);
    }

    fn keep_with_options(&mut self, e: &Event) -> bool {
        if self.is_hot(e) {
            return false;
        }
        let stride = self.stride;
        let centre = (e.y as usize + 1) * stride + e.x as usize + 1;
        let t = e.t;
        let map = &self.deadlines;
        let neighbours = [
            centre - stride - 1,
            centre - stride,
            centre - stride + 1,
            centre - 1,
            centre + 1,
            centre + stride - 1,
            centre + stride,
            centre + stride + 1,
        ];
        let support = neighbours.iter().filter(|&&i| t < map[i]).count();
        if let Some(noise) = &mut self.noise {
            if noise.record(t, support) {
                let rate = noise.rate_hz().unwrap_or(0.0);
                let adaptive =
                    support_for(rate, self.dt_us as f64 * 1e-6, self.options.max_noise_pass);
                self.support = adaptive.max(self.options.min_support.max(1));
            }
        }
        let pass = support >= self.support as usize;
        let own = map[centre];
        // The own pixel's previous time is deadline - dt; 0 means it never fired.
        let refractory = self.options.refractory_us > 0
            && own != 0
            && t < (own - self.dt_us.min(own)).saturating_add(self.options.refractory_us);
        self.deadlines[centre] = t.saturating_add(self.dt_us);
        pass && !refractory
    }

    /// Learns hot pixels during the first `hot_pixel_learn_us`; afterwards reports them.
    fn is_hot(&mut self, e: &Event) -> bool {
        if self.options.hot_pixel_count == 0 {
            return false;
        }
        let index = e.y as usize * self.resolution.width as usize + e.x as usize;
        let learn_end = *self
            .hot
            .learn_end
            .get_or_insert(e.t.saturating_add(self.options.hot_pixel_learn_us));
        if e.t < learn_end {
            self.hot.counts[index] = self.hot.counts[index].saturating_add(1);
            return false;
        }
        if !self.hot.learned {
            let threshold = self.options.hot_pixel_count;
            for (hot, &count) in self.hot.hot.iter_mut().zip(&self.hot.counts) {
                *hot = count >= threshold;
            }
            self.hot.learned = true;
        }
        self.hot.hot[index]
    }

    /// The support count in force (adaptive mode: from the last noise estimate).
    pub fn support(&self) -> u8 {
        self.support
    }

    /// The measured noise rate per pixel, Hz (adaptive mode, after the first block).
    pub fn noise_rate_hz(&self) -> Option<f64> {
        self.noise.as_ref().and_then(NoiseRate::rate_hz)
    }

    /// Pixels found hot so far (after the learning time).
    pub fn hot_pixels(&self) -> usize {
        self.hot.hot.iter().filter(|&&h| h).count()
    }
}

#[derive(Deserialize)]
struct Params {
    dt_us: u64,
    min_support: u8,
    max_noise_pass: f64,
    width: u16,
    height: u16,
    refractory_us: u64,
    hot_pixel_count: u32,
    hot_pixel_learn_us: u64,
}

struct NoiseOperator {
    filter: BackgroundActivityFilter,
}

impl Operator for NoiseOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::Events(events) = data else {
            return Err(OpError::unexpected_input(
                "noise.background_activity",
                input,
                data.kind(),
            ));
        };
        let mut kept = Vec::with_capacity(events.len());
        self.filter.filter_into(&events, &mut kept)?;
        if !kept.is_empty() {
            out.emit(0, time, Payload::Events(kept));
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    let options = BackgroundActivityOptions {
        min_support: p.min_support,
        max_noise_pass: p.max_noise_pass,
        refractory_us: p.refractory_us,
        hot_pixel_count: p.hot_pixel_count,
        hot_pixel_learn_us: p.hot_pixel_learn_us,
    };
    let resolution = Resolution {
        width: p.width,
        height: p.height,
    };
    Ok(Box::new(NoiseOperator {
        filter: BackgroundActivityFilter::with_options(resolution, p.dt_us, options),
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "noise.background_activity",
        "Background-activity noise filter: keeps an event when one of its 8 neighbours fired less than dt before (dv-processing semantics)",
        build,
    )
    .input(PortSpec::new("events", PortKind::Events, "events in time order"))
    .output(PortSpec::new("events", PortKind::Events, "the events that passed"))
    .param(ParamSpec::int("dt_us", 2000, "neighbour support time, µs (dv-processing default 2000)").range(1.0, 1e9))
    .param(
        ParamSpec::int("min_support", 1, "neighbours that must have fired within dt (1 = dv-processing; 2 passes about 8 r dt / 2 as much uncorrelated noise of rate r per pixel)")
            .range(1.0, 8.0),
    )
    .param(
        ParamSpec::float("max_noise_pass", 0.0, "when > 0, the support count adapts to the measured noise rate: the smallest passing at most this fraction of uncorrelated noise (0 = off, min_support alone)")
            .range(0.0, 1.0),
    )
    .param(ParamSpec::int("width", 346, "sensor width, pixels").range(1.0, 65535.0))
    .param(ParamSpec::int("height", 260, "sensor height, pixels").range(1.0, 65535.0))
    .param(
        ParamSpec::int("refractory_us", 0, "drop an event whose own pixel fired less than this before, µs (0 = off; libcaer uses 100)")
            .range(0.0, 1e9),
    )
    .param(
        ParamSpec::int("hot_pixel_count", 0, "pixels with this many events in the learning time are dropped (0 = off; libcaer uses 10000)")
            .range(0.0, 4e9),
    )
    .param(ParamSpec::int("hot_pixel_learn_us", 1_000_000, "hot-pixel learning time from the first event, µs").range(1.0, 1e12))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(t: u64, x: u16, y: u16) -> Event {
        Event::new(t, x, y, true)
    }

    fn small_with(options: BackgroundActivityOptions) -> BackgroundActivityFilter {
        BackgroundActivityFilter::with_options(
            Resolution {
                width: 10,
                height: 8,
            },
            2000,
            options,
        )
    }

    fn small() -> BackgroundActivityFilter {
        BackgroundActivityFilter::new(
            Resolution {
                width: 10,
                height: 8,
            },
            2000,
        )
    }

    #[test]
    fn first_event_is_dropped_and_supports_its_neighbours() {
        let mut f = small();
        let kept = f
            .filter(&[ev(100, 5, 5), ev(200, 6, 5), ev(300, 5, 5)])
            .unwrap();
        assert_eq!(kept, vec![ev(200, 6, 5), ev(300, 5, 5)]);
    }

    #[test]
    fn own_pixel_does_not_support_itself() {
        let mut f = small();
        let kept = f
            .filter(&[ev(100, 5, 5), ev(150, 5, 5), ev(160, 5, 5)])
            .unwrap();
        assert!(kept.is_empty());
    }

    #[test]
    fn support_is_strictly_less_than_dt() {
        let mut f = small();
        let kept = f
            .filter(&[ev(0, 3, 3), ev(2000, 4, 4), ev(3999, 3, 3)])
            .unwrap();
        // 2000 - 0 = dt: not kept; 3999 - 2000 < dt: kept.
        assert_eq!(kept, vec![ev(3999, 3, 3)]);
    }

    #[test]
    fn timestamp_is_written_even_when_dropped() {
        let mut f = small();
        // (1,1) at 0 dropped, but it supports (2,2) at 1500; (2,2) then supports (1,1) at 3000.
        let kept = f
            .filter(&[ev(0, 1, 1), ev(1500, 2, 2), ev(3000, 1, 1)])
            .unwrap();
        assert_eq!(kept, vec![ev(1500, 2, 2), ev(3000, 1, 1)]);
    }

    #[test]
    fn corners_and_edges_of_the_sensor() {
        let mut f = small();
        let kept = f
            .filter(&[
                ev(0, 0, 0),
                ev(10, 1, 1),
                ev(20, 9, 7),
                ev(30, 8, 6),
                ev(40, 9, 0),
            ])
            .unwrap();
        assert_eq!(kept, vec![ev(10, 1, 1), ev(30, 8, 6)]);
    }

    #[test]
    fn polarity_is_ignored() {
        let mut f = small();
        let kept = f
            .filter(&[Event::new(0, 4, 4, true), Event::new(10, 5, 4, false)])
            .unwrap();
        assert_eq!(kept.len(), 1);
    }

    #[test]
    fn out_of_sensor_event_is_a_clear_error() {
        let mut f = small();
        let err = f.filter(&[ev(0, 10, 0)]).unwrap_err();
        assert!(err.message().contains("outside the 10x8 sensor"), "{err}");
    }

    #[test]
    fn empty_batch_and_one_pixel_storm() {
        let mut f = small();
        assert!(f.filter(&[]).unwrap().is_empty());
        let storm: Vec<Event> = (0..1000).map(|i| ev(i, 2, 2)).collect();
        assert!(f.filter(&storm).unwrap().is_empty());
    }

    #[test]
    fn batches_split_anywhere_give_the_same_result() {
        let events: Vec<Event> = (0..5000u64)
            .map(|i| ev(i * 7, ((i * 13) % 10) as u16, ((i * 7) % 8) as u16))
            .collect();
        let whole = small().filter(&events).unwrap();
        let mut f = small();
        let mut parts = Vec::new();
        for chunk in events.chunks(333) {
            parts.extend(f.filter(chunk).unwrap());
        }
        assert_eq!(whole, parts);
    }

    #[test]
    fn refractory_period_drops_fast_repeats() {
        let options = BackgroundActivityOptions {
            refractory_us: 100,
            ..Default::default()
        };
        let mut f = small_with(options);
        let kept = f
            .filter(&[ev(0, 4, 4), ev(10, 5, 4), ev(50, 5, 4), ev(500, 5, 4)])
            .unwrap();
        assert_eq!(kept, vec![ev(10, 5, 4), ev(500, 5, 4)]);
    }

    #[test]
    fn min_support_counts_the_neighbours_that_fired_within_dt() {
        let options = BackgroundActivityOptions {
            min_support: 2,
            ..Default::default()
        };
        let mut f = small_with(options);
        let kept = f
            .filter(&[
                ev(0, 4, 4),
                ev(10, 5, 4),   // one supporter, (4,4): dropped
                ev(20, 6, 4),   // one, (5,4): dropped
                ev(30, 5, 5),   // (4,4), (5,4) and (6,4): kept
                ev(2015, 5, 3), // (4,4) and (5,4) fired dt or more before, (6,4) not: dropped
                ev(2016, 6, 3), // (6,4) and the dropped (5,3), which still supports: kept
            ])
            .unwrap();
        assert_eq!(kept, vec![ev(30, 5, 5), ev(2016, 6, 3)]);
    }

    /// Uniform noise of `rate_hz` per pixel for `seconds` on a `w` x `h` sensor (an LCG, so
    /// the test is reproducible).
    fn shot_noise(w: u16, h: u16, rate_hz: f64, seconds: f64) -> Vec<Event> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let total = rate_hz * w as f64 * h as f64;
        let (mut t, mut events) = (0.0, Vec::new());
        loop {
            t += -uniform().ln() / total;
            if t >= seconds {
                return events;
            }
            let x = (uniform() * w as f64) as u16;
            let y = (uniform() * h as f64) as u16;
            events.push(ev((t * 1e6) as u64, x.min(w - 1), y.min(h - 1)));
        }
    }

    #[test]
    fn adaptive_support_measures_the_noise_and_drops_it() {
        let resolution = Resolution {
            width: 100,
            height: 80,
        };
        let options = BackgroundActivityOptions {
            max_noise_pass: 0.01,
            ..Default::default()
        };
        let mut f = BackgroundActivityFilter::with_options(resolution, 20_000, options);
        let noise = shot_noise(100, 80, 5.0, 0.5);
        let split = noise.partition_point(|e| e.t < 100_000);
        f.filter(&noise[..split]).unwrap();
        let rate = f.noise_rate_hz().unwrap();
        assert!((rate - 5.0).abs() < 0.5, "{rate} Hz");
        assert_eq!(f.support(), 4);
        let kept = f.filter(&noise[split..]).unwrap();
        let pass = kept.len() as f64 / (noise.len() - split) as f64;
        assert!(
            pass < 0.01,
            "{} of {} passed",
            kept.len(),
            noise.len() - split
        );
        // One supporter would have passed 1 - exp(-8 r dt) = 55% of it.
        let mut plain = BackgroundActivityFilter::new(resolution, 20_000);
        let plain_pass = plain.filter(&noise).unwrap().len() as f64 / noise.len() as f64;
        assert!(plain_pass > 0.5, "{plain_pass}");
    }

    #[test]
    fn adaptive_support_stays_at_one_without_noise() {
        let options = BackgroundActivityOptions {
            max_noise_pass: 0.01,
            ..Default::default()
        };
        let mut f = BackgroundActivityFilter::with_options(
            Resolution {
                width: 100,
                height: 80,
            },
            20_000,
            options,
        );
        // A vertical edge sweeping right at 1 px per 5 ms: every event has its neighbours
        // along the edge and behind it.
        let edge: Vec<Event> = (0..400u64)
            .flat_map(|i| (10..70u16).map(move |y| ev(i * 1000 + y as u64, (i / 5) as u16, y)))
            .collect();
        let kept = f.filter(&edge).unwrap();
        assert_eq!(f.noise_rate_hz(), Some(0.0));
        assert_eq!(f.support(), 1);
        assert!(
            kept.len() * 100 >= edge.len() * 95,
            "{} of {}",
            kept.len(),
            edge.len()
        );
    }

    #[test]
    fn hot_pixels_are_learned_then_dropped() {
        let options = BackgroundActivityOptions {
            hot_pixel_count: 5,
            hot_pixel_learn_us: 1000,
            ..Default::default()
        };
        let mut f = small_with(options);
        let mut events: Vec<Event> = (0..10).map(|i| ev(i * 10, 3, 3)).collect();
        events.push(ev(1100, 4, 4)); // supported by (3,3) but not hot itself
        events.push(ev(1200, 3, 3)); // hot: dropped though (4,4) supports it
        let kept = f.filter(&events).unwrap();
        assert_eq!(kept, vec![ev(1100, 4, 4)]);
        assert_eq!(f.hot_pixels(), 1);
    }

    #[test]
    fn operator_builds_with_defaults_and_filters() {
        let mut ctx = BuildContext::for_test(
            "denoise",
            serde_json::json!({"dt_us": 2000, "min_support": 1, "max_noise_pass": 0.0, "width": 346, "height": 260, "refractory_us": 0,
                "hot_pixel_count": 0, "hot_pixel_learn_us": 1000000}),
        );
        let mut op = build(&mut ctx).unwrap();
        let mut out = Output::default();
        op.on_data(
            0,
            0,
            Payload::Events(vec![ev(0, 10, 10), ev(5, 11, 10)]),
            &mut out,
        )
        .unwrap();
        let records = out.take();
        assert_eq!(records.len(), 1);
        assert_eq!(records[0].2, Payload::Events(vec![ev(5, 11, 10)]));
    }
}
