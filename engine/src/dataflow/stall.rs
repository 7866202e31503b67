//! The stall of a closed loop: a device waits for its inputs to pass its time, and an
//! operator upstream holds an earlier time (an accumulator that emits only at the end of its
//! input) that nothing will release. Instead of a hang, the device fails naming the holders.

use super::stats::Monitor;
use std::time::{Duration, Instant};

/// How long nothing in the process may move while a node holds a time the device needs
/// before the run fails. Long against one slice of computation, short against a person.
const STALL: Duration = Duration::from_secs(3);

/// With no holder found in this process (it may be in another), the wait is this many
/// times longer before the run fails.
const UNSEEN_HOLDER_FACTOR: u32 = 10;

/// What a waiting device last saw, and since when.
#[derive(Default)]
pub(super) struct StallWatch {
    seen: Option<(u64, Option<u64>, u64, Instant)>,
}

impl StallWatch {
    /// The device is no longer waiting.
    pub(super) fn clear(&mut self) {
        self.seen = None;
    }

    /// The device waits for its input frontier (`frontier`) to pass `time`: the error of a
    /// stall, if it is one (the adapter prefixes the node).
    pub(super) fn check(
        &mut self,
        time: u64,
        frontier: Option<u64>,
        monitor: &Monitor,
    ) -> Result<(), String> {
        let activity = monitor.activity();
        let now = Instant::now();
        let since = match self.seen {
            Some((t, f, a, since)) if (t, f, a) == (time, frontier, activity) => since,
            _ => {
                self.seen = Some((time, frontier, activity, now));
                return Ok(());
            }
        };
        let stood = now.duration_since(since);
        if stood < STALL || monitor.in_core() {
            return Ok(());
        }
        let holders = monitor.holders_at_or_before(time);
        let at = frontier.map_or("closed".to_owned(), |f| format!("{f} µs"));
        if holders.is_empty() {
            if stood < STALL * UNSEEN_HOLDER_FACTOR {
                return Ok(());
            }
            return Err(format!(
                "device stalled at {time} µs: its inputs stand at {at} for {:.0} s and no node of this process holds an earlier time (one of another process may)",
                stood.as_secs_f64()
            ));
        }
        let named: Vec<String> = holders
            .iter()
            .map(|(node, held)| format!("node '{node}' holds time {held} µs"))
            .collect();
        Err(format!(
            "device stalled at {time} µs: {} and its inputs stand at {at}; an operator on the loop must not hold a time it releases only at the end of its input",
            named.join(", ")
        ))
    }
}
