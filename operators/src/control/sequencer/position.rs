//! The target's position on the table when the servo has aligned: the median of the table
//! points under its centroid, one per servo window, over the last span.
//!
//! Each window's point comes through that window's own camera pose, so the dither, which
//! keeps moving the camera on a 3 mm circle, cancels out over whole circles. The smoothed
//! centroid of the last window, read through the last camera pose, lags the dither by about
//! half its radius (smoothing 0.6 on a circle of ten windows: 1 px, 1.7 mm at 0.55 m), and a
//! single window with a wrong box moves it: in low light a window holds 70 to 120 events of
//! the medium and small boxes of `sizes`, their box centres scatter by 1 to 2 cm, and seed
//! 5's medium box was grasped 0.94 cm off along its long side after one such window.

use super::target::median;
use std::collections::VecDeque;

#[derive(Clone, Debug)]
pub struct Position {
    span_us: u64,
    /// (window time, table point x, y).
    samples: VecDeque<(u64, [f64; 2])>,
}

impl Position {
    pub fn new(span_us: u64) -> Self {
        Position {
            span_us,
            samples: VecDeque::new(),
        }
    }

    /// Adds the point of the window at `now` and drops those older than the span.
    pub fn add(&mut self, now: u64, xy: [f64; 2]) {
        if !xy.iter().all(|v| v.is_finite()) {
            return;
        }
        self.samples.push_back((now, xy));
        let keep_from = now.saturating_sub(self.span_us);
        while self.samples.front().is_some_and(|(t, _)| *t < keep_from) {
            self.samples.pop_front();
        }
    }

    /// The median of x and of y over the span; None with no samples or a span of 0 (then
    /// the caller uses the smoothed centroid).
    pub fn median(&self) -> Option<[f64; 2]> {
        if self.span_us == 0 || self.samples.is_empty() {
            return None;
        }
        let coordinate = |i: usize| median(self.samples.iter().map(|(_, p)| p[i]).collect());
        Some([coordinate(0), coordinate(1)])
    }

    /// Starts again (a new target, or the target left the middle of the image).
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_keeps_the_span_and_ignores_a_stray_window() {
        let mut p = Position::new(600_000);
        assert_eq!(p.median(), None);
        // Points on a 2 mm circle around (0.7, 0.1), one per 30 ms window, ten a circle,
        // and one window 1 cm off.
        for w in 0..30u64 {
            let a = w as f64 * std::f64::consts::TAU / 10.0;
            let xy = if w == 25 {
                [0.71, 0.1]
            } else {
                [0.7 + 0.002 * a.cos(), 0.1 + 0.002 * a.sin()]
            };
            p.add(w * 30_000, xy);
        }
        // Windows 9..=29 (270..=870 ms) are within 600 ms of the last.
        assert_eq!(p.len(), 21);
        let [x, y] = p.median().expect("samples");
        assert!((x - 0.7).abs() < 1e-3 && (y - 0.1).abs() < 1e-3, "{x} {y}");
        p.add(900_000, [f64::NAN, 0.0]);
        assert_eq!(p.len(), 21);
        p.clear();
        assert_eq!(p.median(), None);
        // A span of 0 gives no position.
        let mut off = Position::new(0);
        off.add(0, [0.7, 0.1]);
        assert_eq!(off.median(), None);
    }
}
