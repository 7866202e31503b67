//! The target's outline over one dither circle, and the axis of its smallest enclosing
//! rectangle.
//!
//! One 30 ms window holds only the edges that cross the motion of that moment, 50 to 150
//! events of a low-contrast box; over a full circle every edge has moved across itself once
//! and the outline is whole. Its principal axis (PCA) is still a poor estimate for a box
//! whose sides differ by 1.5x: on the `sizes` scene's medium box (15 x 10 cm, seed 2) the
//! outline's PCA yaw scattered over +-70 degrees from sample to sample, while the axis of
//! the smallest robust rectangle around the same points stayed within 1 degree of the truth
//! in 95 % of them. A rectangle's area grows with |sin 2 phi| away from its axes, sharply,
//! whatever its aspect ratio; its variance along an axis changes only by (W^2 - H^2) phi^2.

use super::super::geometry::wrap_half_pi;
use super::target::{Extent, percentile_span};
use flowgrasp_engine::Event;
use std::collections::VecDeque;

/// Recent target events as offsets from the track's pixel when they arrived, so that the
/// outline stays put while the target moves a little in the image.
#[derive(Clone, Debug)]
pub struct Outline {
    span_us: u64,
    first_us: Option<u64>,
    /// (window time, offset) per event.
    offsets: VecDeque<(u64, [f64; 2])>,
}

impl Outline {
    pub fn new(span_us: u64) -> Self {
        Outline {
            span_us,
            first_us: None,
            offsets: VecDeque::new(),
        }
    }

    /// Adds a window's target events seen around the track at `pixel` at window time `now`,
    /// drops the windows older than the span.
    pub fn add(&mut self, events: &[Event], pixel: [f64; 2], now: u64) {
        self.first_us.get_or_insert(now);
        self.offsets.extend(
            events
                .iter()
                .map(|e| (now, [e.x as f64 - pixel[0], e.y as f64 - pixel[1]])),
        );
        let keep_from = now.saturating_sub(self.span_us);
        while self.offsets.front().is_some_and(|(t, _)| *t < keep_from) {
            self.offsets.pop_front();
        }
    }

    /// The outline's extent (centroid relative to the track), once a whole span has been
    /// gathered; None before.
    pub fn extent(&self, now: u64) -> Option<Extent> {
        let full = self
            .first_us
            .is_some_and(|t| now.saturating_sub(t) >= self.span_us);
        if !full {
            return None;
        }
        let points: Vec<[f64; 2]> = self.offsets.iter().map(|(_, p)| *p).collect();
        smallest_rectangle(&points)
    }

    /// Starts again (the target moved across the image: old offsets no longer line up).
    pub fn clear(&mut self) {
        self.first_us = None;
        self.offsets.clear();
    }
}

/// Coarse search step over the quarter turn, and the refined step, degrees.
const COARSE_STEP_DEG: f64 = 3.0;
const FINE_STEP_DEG: f64 = 0.25;
/// At most this many points are fitted: a bounded cost per window (one circle of the boxes
/// of the `sizes` scene holds 50 to 1 200 events).
const MAX_POINTS: usize = 800;

/// Robust (5th..95th percentile) spans of the points along `deg` and across it, so stray
/// events (texture, noise) do not widen the box; scratch buffers reused.
fn spans(points: &[[f64; 2]], deg: f64, a: &mut Vec<f64>, b: &mut Vec<f64>) -> (f64, f64) {
    let (s, c) = deg.to_radians().sin_cos();
    a.clear();
    b.clear();
    for p in points {
        a.push(p[0] * c + p[1] * s);
        b.push(-p[0] * s + p[1] * c);
    }
    (percentile_span(a), percentile_span(b))
}

/// The angle (degrees) of the smallest-area rectangle among `degs`, with its spans.
fn smallest_among(points: &[[f64; 2]], degs: impl Iterator<Item = f64>) -> Option<(f64, f64, f64)> {
    let (mut a, mut b) = (
        Vec::with_capacity(points.len()),
        Vec::with_capacity(points.len()),
    );
    degs.map(|deg| {
        let (u, v) = spans(points, deg, &mut a, &mut b);
        (deg, u, v)
    })
    .min_by(|x, y| (x.1 * x.2).total_cmp(&(y.1 * y.2)))
}

/// At most `max` of the points, picked by the golden-ratio sequence: spread over the whole
/// set whatever its order (a plain stride aliases with periodic orders, e.g. one point per
/// side in turn, and keeps two sides only).
fn subsample(points: &[[f64; 2]], max: usize) -> Vec<[f64; 2]> {
    if points.len() <= max {
        return points.to_vec();
    }
    const GOLDEN: f64 = 0.618_033_988_749_894_8;
    (0..max)
        .map(|i| points[((i as f64 * GOLDEN).fract() * points.len() as f64) as usize])
        .collect()
}

/// The smallest robust rectangle around the points: its axis along the longer side (in
/// [-pi/2, pi/2)), the spans along and across it, and the points' centroid. None below 10
/// points or for non-finite points.
pub fn smallest_rectangle(points: &[[f64; 2]]) -> Option<Extent> {
    if points.len() < 10 || points.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let points = subsample(points, MAX_POINTS);
    let n = points.len() as f64;
    let centroid = points
        .iter()
        .fold([0.0, 0.0], |c, p| [c[0] + p[0] / n, c[1] + p[1] / n]);
    // A rectangle repeats every quarter turn (its spans swap): search [0, 90) coarsely, then
    // finely around the best coarse angle.
    let coarse_steps = (90.0 / COARSE_STEP_DEG) as i32;
    let (coarse, _, _) = smallest_among(
        &points,
        (0..coarse_steps).map(|i| i as f64 * COARSE_STEP_DEG),
    )?;
    let fine_steps = (COARSE_STEP_DEG / FINE_STEP_DEG) as i32;
    let (deg, u, v) = smallest_among(
        &points,
        (-fine_steps..=fine_steps).map(|i| coarse + i as f64 * FINE_STEP_DEG),
    )?;
    let (deg, major, minor) = if u >= v {
        (deg, u, v)
    } else {
        (deg + 90.0, v, u)
    };
    Some(Extent {
        centroid,
        angle: wrap_half_pi(deg.to_radians()),
        major,
        minor,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Events of one side of a 60 x 30 rectangle centred on (100, 100) at time t: the
    /// long sides for even k, the short sides for odd k (as a window sees only the edges
    /// crossing its motion).
    fn side(k: usize, t: u64) -> Vec<Event> {
        let mut v = Vec::new();
        for i in 0..=30 {
            let f = i as f64 / 30.0 - 0.5;
            let (a, b) = if k % 2 == 0 {
                ((f * 60.0, -15.0), (f * 60.0, 15.0))
            } else {
                ((-30.0, f * 30.0), (30.0, f * 30.0))
            };
            for (x, y) in [a, b] {
                v.push(Event::new(t, (100.0 + x) as u16, (100.0 + y) as u16, true));
            }
        }
        v
    }

    #[test]
    fn the_outline_over_a_span_has_the_rectangles_axis_and_spans() {
        let mut o = Outline::new(300_000);
        // Windows alternate between the two pairs of sides; the track wobbles by 2 px,
        // and the events move with it.
        for w in 0..12u64 {
            let t = w * 30_000;
            let shift = if w % 2 == 0 { 2.0 } else { 0.0 };
            let events: Vec<Event> = side(w as usize, t)
                .into_iter()
                .map(|e| Event::new(e.t, e.x + shift as u16, e.y, e.polarity))
                .collect();
            o.add(&events, [100.0 + shift, 100.0], t);
            if t < 300_000 {
                assert!(o.extent(t).is_none(), "no outline before a whole span");
            }
        }
        let x = o.extent(330_000).expect("outline");
        assert!(x.angle.abs() < 0.02, "axis {}", x.angle);
        assert!(
            (x.major - 60.0).abs() < 4.0 && (x.minor - 30.0).abs() < 4.0,
            "{x:?}"
        );
        // Only the last span is kept: 11 windows of 62 events (t >= 30 ms).
        assert_eq!(o.offsets.len(), 11 * 62);
        o.clear();
        assert!(o.extent(330_000).is_none());
    }

    /// The outline of a w x h rectangle at `angle` around (cx, cy), 200 points a side.
    fn outline(cx: f64, cy: f64, w: f64, h: f64, angle: f64) -> Vec<[f64; 2]> {
        let (c, s) = (angle.cos(), angle.sin());
        let mut v = Vec::new();
        for i in 0..200 {
            let f = i as f64 / 199.0 - 0.5;
            for (a, b) in [
                (f * w, -h / 2.0),
                (f * w, h / 2.0),
                (-w / 2.0, f * h),
                (w / 2.0, f * h),
            ] {
                v.push([cx + a * c - b * s, cy + a * s + b * c]);
            }
        }
        v
    }

    #[test]
    fn the_smallest_rectangle_finds_the_axis_of_a_nearly_square_box_with_clutter() {
        // 95 x 65 px, the medium box seen from the servo height, with a tenth as many
        // stray points scattered over a disc around it (texture, noise), in a fixed pattern.
        for deg in [-80.0, -33.0, 0.0, 12.5, 47.0, 89.0] {
            let angle = f64::to_radians(deg);
            let mut points = outline(170.0, 130.0, 95.0, 65.0, angle);
            for i in 0..80 {
                let (r, phi) = (60.0 * ((i * 37 % 80) as f64 / 80.0).sqrt(), i as f64 * 2.4);
                points.push([170.0 + r * phi.cos(), 130.0 + r * phi.sin()]);
            }
            let x = smallest_rectangle(&points).expect("rectangle");
            let err = wrap_half_pi(x.angle - angle).to_degrees();
            assert!(err.abs() < 0.5, "{deg} degrees: axis off by {err}");
            // A quarter of an outline's points lie on each end: the 5..95 percentile spans reach
            // its sides.
            assert!((x.major - 95.0).abs() < 1.0, "{deg}: major {}", x.major);
            assert!((x.minor - 65.0).abs() < 1.0, "{deg}: minor {}", x.minor);
        }
    }

    #[test]
    fn the_smallest_rectangle_needs_ten_finite_points() {
        let points = outline(0.0, 0.0, 10.0, 5.0, 0.0);
        assert!(smallest_rectangle(&points[..9]).is_none());
        let mut bad = points.clone();
        bad[3] = [f64::NAN, 1.0];
        assert!(smallest_rectangle(&bad).is_none());
        // All on one pixel: a defined, degenerate rectangle.
        let x = smallest_rectangle(&[[4.0, 4.0]; 12]).expect("one pixel");
        assert_eq!((x.major, x.minor, x.centroid), (0.0, 0.0, [4.0, 4.0]));
    }
}
