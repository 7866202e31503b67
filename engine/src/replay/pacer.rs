//! Wall-clock pacing of a replay: event time t is due at start + (t - t_first) / speed.

use std::time::{Duration, Instant};

/// Paces event times against the wall clock; `speed` 0 means as fast as possible.
#[derive(Clone, Debug)]
pub struct Pacer {
    speed: f64,
    start: Option<(Instant, u64)>,
}

impl Pacer {
    pub fn new(speed: f64) -> Self {
        Pacer { speed, start: None }
    }

    /// When the data of event time `t` may go out: `None` if now.
    pub fn wait_until(&mut self, t: u64) -> Option<Instant> {
        if self.speed <= 0.0 {
            return None;
        }
        let (start, first) = *self.start.get_or_insert((Instant::now(), t));
        let due =
            start + Duration::from_secs_f64(t.saturating_sub(first) as f64 / 1e6 / self.speed);
        (Instant::now() < due).then_some(due)
    }
}
