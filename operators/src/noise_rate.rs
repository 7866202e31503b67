//! The rate of uncorrelated (shot) noise per pixel, estimated from the events the
//! background-activity filter finds without support, and the support count that lets at
//! most a given fraction of such noise through.
//!
//! Why: the filter's one-supporter rule passes noise of rate r per pixel with probability
//! about 8 r dt, 8% at v2e's noisy preset (5 Hz) and dv-processing's dt of 2 ms, and a
//! shorter dt or a fixed larger count loses the slow edges of a sloshing camera in normal
//! light. Counting supporters over a longer dt and asking for as many as the measured noise
//! makes unlikely keeps both lightings with one graph.
//!
//! Model: a noise event's 8 neighbours each fired within dt with probability
//! p = 1 - exp(-r dt), independently, so the number of supporters is Binomial(8, p) and
//! an event has none with probability exp(-8 r dt). Edges moving across the sensor give
//! their events neighbours, so events without any are nearly all noise: their rate per
//! pixel, rho = r exp(-8 r dt), gives r.

use flowgrasp_engine::Resolution;

/// Length of one estimation block of event time, µs: at 5 Hz per pixel on a DAVIS346, a
/// block holds about 10^4 unsupported events, and the support count follows a change of
/// light within a few windows of the segmentation.
pub const BLOCK_US: u64 = 50_000;

/// Counts unsupported events in blocks of event time and estimates the noise rate.
#[derive(Clone, Debug)]
pub struct NoiseRate {
    pixels: f64,
    /// Fractions of the pixels with 8, 5 (edges) and 3 (corners) neighbours: a border
    /// pixel finds no supporter more often.
    neighbourhoods: [(f64, f64); 3],
    dt_us: u64,
    /// Start of the current block; counting begins one dt after the first event (before
    /// that, every pixel's history is empty and every event looks unsupported).
    block_start: Option<u64>,
    warm_up_end: Option<u64>,
    unsupported: u64,
    rate_hz: Option<f64>,
}

impl NoiseRate {
    pub fn new(resolution: Resolution, dt_us: u64) -> Self {
        let (w, h) = (resolution.width as f64, resolution.height as f64);
        let pixels = (w * h).max(1.0);
        let corners = 4.0f64.min(pixels);
        let edges = (2.0 * (w - 2.0).max(0.0) + 2.0 * (h - 2.0).max(0.0)).min(pixels - corners);
        let inner = pixels - corners - edges;
        NoiseRate {
            pixels,
            neighbourhoods: [
                (8.0, inner / pixels),
                (5.0, edges / pixels),
                (3.0, corners / pixels),
            ],
            dt_us: dt_us.max(1),
            block_start: None,
            warm_up_end: None,
            unsupported: 0,
            rate_hz: None,
        }
    }

    /// Records one event at `t` (in time order) with `support` neighbours that fired within
    /// dt; returns true when a block closed and the estimate changed.
    pub fn record(&mut self, t: u64, support: usize) -> bool {
        let warm_up_end = *self.warm_up_end.get_or_insert(t.saturating_add(self.dt_us));
        if t < warm_up_end {
            return false;
        }
        let start = *self.block_start.get_or_insert(t);
        let mut closed = false;
        if t.saturating_sub(start) >= BLOCK_US {
            let seconds = (t - start) as f64 * 1e-6;
            let rho = self.unsupported as f64 / (self.pixels * seconds);
            self.rate_hz = Some(self.rate_from_unsupported(rho));
            self.block_start = Some(t);
            self.unsupported = 0;
            closed = true;
        }
        if support == 0 {
            self.unsupported += 1;
        }
        closed
    }

    /// The noise rate per pixel of the last closed block, Hz (None before the first).
    pub fn rate_hz(&self) -> Option<f64> {
        self.rate_hz
    }

    /// The rate of unsupported noise events per pixel that noise of `rate_hz` gives:
    /// r times the mean over pixels of exp(-n r dt), n their neighbour count.
    pub fn unsupported_rate(&self, rate_hz: f64) -> f64 {
        let dt = self.dt_us as f64 * 1e-6;
        rate_hz
            * self
                .neighbourhoods
                .iter()
                .map(|&(n, share)| share * (-n * rate_hz * dt).exp())
                .sum::<f64>()
    }

    /// Inverts `unsupported_rate` on r <= 1 / (8 dt), where it rises (its maximum for inner
    /// pixels; above it, more noise leaves fewer events unsupported and the rate is capped
    /// there), by bisection.
    pub fn rate_from_unsupported(&self, rho: f64) -> f64 {
        let cap = 1.0 / (8.0 * self.dt_us as f64 * 1e-6);
        if !(rho > 0.0) {
            return 0.0;
        }
        if rho >= self.unsupported_rate(cap) {
            return cap;
        }
        let (mut lo, mut hi) = (0.0, cap);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.unsupported_rate(mid) < rho {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// The chance that at least `k` of the 8 neighbours fired within dt, for noise of `rate_hz`.
pub fn noise_pass(rate_hz: f64, dt_s: f64, k: u8) -> f64 {
    let p = 1.0 - (-rate_hz.max(0.0) * dt_s).exp();
    (k.max(1)..=8)
        .map(|j| binomial(8, j as u32) * p.powi(j as i32) * (1.0 - p).powi(8 - j as i32))
        .sum()
}

/// The smallest support count (1..=8) that passes at most `max_pass` of the noise.
pub fn support_for(rate_hz: f64, dt_s: f64, max_pass: f64) -> u8 {
    (1..=8u8)
        .find(|&k| noise_pass(rate_hz, dt_s, k) <= max_pass)
        .unwrap_or(8)
}

fn binomial(n: u32, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(width: u16, height: u16) -> Resolution {
        Resolution { width, height }
    }

    #[test]
    fn rate_inversion_round_trips_below_the_cap() {
        let est = NoiseRate::new(sensor(346, 260), 20_000);
        for r in [0.0f64, 0.01, 0.5, 5.0, 6.0] {
            let rho = est.unsupported_rate(r);
            assert!((est.rate_from_unsupported(rho) - r).abs() < 1e-6, "{r}");
        }
        // Inner pixels only: rho = r exp(-8 r dt).
        let inner = 5.0 * (-0.8f64).exp();
        let big = NoiseRate::new(sensor(10_000, 10_000), 20_000);
        assert!((big.unsupported_rate(5.0) - inner).abs() < 1e-3);
        // Above rho's maximum (r = 1 / (8 dt) = 6.25 Hz) the estimate is capped.
        assert_eq!(est.rate_from_unsupported(1e3), 6.25);
    }

    #[test]
    fn noise_pass_is_the_binomial_tail() {
        // p = 1 - exp(-0.1) = 0.0952; P(N >= 1) = 1 - (1 - p)^8 = 1 - exp(-0.8).
        assert!((noise_pass(5.0, 0.02, 1) - (1.0 - (-0.8f64).exp())).abs() < 1e-12);
        let p: f64 = 1.0 - (-0.1f64).exp();
        let exactly_8 = p.powi(8);
        assert!((noise_pass(5.0, 0.02, 8) - exactly_8).abs() < 1e-15);
        assert_eq!(noise_pass(0.0, 0.02, 1), 0.0);
    }

    #[test]
    fn support_count_follows_the_noise_rate() {
        // Normal light (v2e's 0.001 Hz shot noise, 0.01 Hz leak): one supporter, as
        // dv-processing; the noisy preset's 5 Hz over 20 ms: four (P(N>=3) = 0.037).
        assert_eq!(support_for(0.011, 0.02, 0.01), 1);
        assert_eq!(support_for(5.0, 0.02, 0.01), 4);
        assert!(noise_pass(5.0, 0.02, 3) > 0.01);
        assert_eq!(support_for(1e6, 0.02, 0.01), 8);
    }

    #[test]
    fn estimator_measures_unsupported_events_per_pixel() {
        // 1000 pixels, dt 20 ms; 2252 unsupported events per second over the sensor is
        // rho = 2.25 Hz per pixel, which inner pixels reach at 5 Hz (5 exp(-0.8) = 2.247);
        // this sensor's 12.6 % of border pixels get there at a lower rate.
        let mut est = NoiseRate::new(sensor(40, 25), 20_000);
        let mut closed = 0;
        let mut t = 0;
        while t < 20_000 + 2 * BLOCK_US + 1000 {
            closed += est.record(t, 0) as usize;
            t += 444; // 2252 per second
        }
        closed += est.record(t, 3) as usize;
        assert_eq!(closed, 2);
        let r = est.rate_hz().unwrap();
        let expected = est.rate_from_unsupported(1e6 / 444.0 / 1000.0);
        assert!(
            (r - expected).abs() < 0.01 && expected < 4.9,
            "{r} {expected}"
        );
    }

    #[test]
    fn estimator_skips_the_warm_up_and_ignores_supported_events() {
        let mut est = NoiseRate::new(sensor(40, 25), 20_000);
        // Unsupported events during the first dt do not count.
        for t in (0..20_000).step_by(10) {
            est.record(t, 0);
        }
        for t in (20_000..20_000 + BLOCK_US + 1).step_by(10) {
            est.record(t, 2);
        }
        assert_eq!(est.rate_hz(), Some(0.0));
    }
}
