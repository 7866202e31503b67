//! The target's outline over one dither circle, whose smallest enclosing rectangle
//! (`rectangle`) gives the grasp axis.
//!
//! One 30 ms window holds only the edges that cross the motion of that moment, 50 to 150
//! events of a low-contrast box; over a full circle every edge has moved across itself once
//! and the outline is whole. Its principal axis (PCA) is still a poor estimate for a box
//! whose sides differ by 1.5x (docs/tuning.md), where the smallest robust rectangle's axis
//! holds: a rectangle's area grows with |sin 2 phi| away from its axes, sharply,
//! whatever its aspect ratio; its variance along an axis changes only by (W^2 - H^2) phi^2.

use super::recent::Recent;
use flowgrasp_engine::Event;

/// Recent target events as offsets from the track's pixel when they arrived, so that the
/// outline stays put while the target moves a little in the image.
#[derive(Clone, Debug)]
pub struct Outline {
    offsets: Recent,
}

impl Outline {
    pub fn new(span_us: u64) -> Self {
        Outline {
            offsets: Recent::new(span_us),
        }
    }

    /// Adds a window's target events seen around the track at `pixel` at window time `now`,
    /// drops the windows older than the span.
    pub fn add(&mut self, events: &[Event], pixel: [f64; 2], now: u64) {
        self.offsets.add(
            now,
            events
                .iter()
                .map(|e| [e.x as f64 - pixel[0], e.y as f64 - pixel[1]]),
        );
    }

    /// The outline's points (offsets from the track), once a whole span has been gathered;
    /// None before.
    pub fn points(&self, now: u64) -> Option<Vec<[f64; 2]>> {
        self.offsets
            .full(now)
            .then(|| self.offsets.iter().copied().collect())
    }

    /// Starts again (the target moved across the image: old offsets no longer line up).
    pub fn clear(&mut self) {
        self.offsets.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::super::rectangle::smallest_rectangle;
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
                assert!(o.points(t).is_none(), "no outline before a whole span");
            }
        }
        let x = smallest_rectangle(&o.points(330_000).expect("outline")).expect("rectangle");
        assert!(x.angle.abs() < 0.02, "axis {}", x.angle);
        assert!(
            (x.major - 60.0).abs() < 4.0 && (x.minor - 30.0).abs() < 4.0,
            "{x:?}"
        );
        // Only the last span is kept: 11 windows of 62 events (t >= 30 ms).
        assert_eq!(o.offsets.len(), 11 * 62);
        o.clear();
        assert!(o.points(330_000).is_none());
    }
}
