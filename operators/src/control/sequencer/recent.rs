//! Points of the last span of window time, oldest first: the outline's offsets and the
//! position's table points both keep the target's events of the last dither circles.

use std::collections::VecDeque;

#[derive(Clone, Debug)]
pub struct Recent {
    span_us: u64,
    /// The first window added since the last clear.
    first_us: Option<u64>,
    /// (window time, point).
    points: VecDeque<(u64, [f64; 2])>,
}

impl Recent {
    pub fn new(span_us: u64) -> Self {
        Recent {
            span_us,
            first_us: None,
            points: VecDeque::new(),
        }
    }

    pub fn span_us(&self) -> u64 {
        self.span_us
    }

    /// Adds the points of the window at `now` and drops those of windows older than the span.
    pub fn add(&mut self, now: u64, points: impl IntoIterator<Item = [f64; 2]>) {
        self.first_us.get_or_insert(now);
        self.points.extend(points.into_iter().map(|p| (now, p)));
        let keep_from = now.saturating_sub(self.span_us);
        while self.points.front().is_some_and(|(t, _)| *t < keep_from) {
            self.points.pop_front();
        }
    }

    /// Whether windows have been added over a whole span since the last clear.
    pub fn full(&self, now: u64) -> bool {
        self.first_us
            .is_some_and(|t| now.saturating_sub(t) >= self.span_us)
    }

    pub fn iter(&self) -> impl Iterator<Item = &[f64; 2]> {
        self.points.iter().map(|(_, p)| p)
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn clear(&mut self) {
        self.first_us = None;
        self.points.clear();
    }
}
