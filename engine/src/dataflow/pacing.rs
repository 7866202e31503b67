//! When a source or device core may be polled: after its wall-clock wait, after its inputs
//! have passed its time (lock-step), and while it is not too far ahead of the sinks.

use crate::operator::SourceStatus;
use std::collections::VecDeque;
use std::time::{Duration, Instant};
use timely::dataflow::ProbeHandle;

/// How far (in records) a source may run ahead of the sinks, per worker: enough to keep
/// every worker busy, few enough to keep memory flat on long replays.
pub(super) const IN_FLIGHT_PER_WORKER: usize = 8;

/// How long the sinks' frontier may stand still while a source waits on its lead bound
/// before the bound is lifted: an operator holding an early time until the end of its input
/// (a whole-stream accumulator) would otherwise deadlock the run.
const STALL: Duration = Duration::from_millis(20);

/// The lead bound over the sinks, with its escape from a frontier that cannot move.
struct LeadBound {
    /// Times of emitted records the sinks have not yet passed.
    in_flight: VecDeque<u64>,
    limit: usize,
    /// The sinks' frontier when it was last seen to change, and since when it stands.
    seen: Option<(Option<u64>, Instant)>,
    /// The frontier at which the bound was lifted: it stays lifted until the frontier moves.
    lifted_at: Option<Option<u64>>,
}

impl LeadBound {
    fn new(limit: usize) -> Self {
        LeadBound {
            in_flight: VecDeque::new(),
            limit,
            seen: None,
            lifted_at: None,
        }
    }

    fn record(&mut self, time: u64) {
        if self.in_flight.back() != Some(&time) {
            self.in_flight.push_back(time);
        }
    }

    /// Whether the source may emit now.
    fn allows(&mut self, probe: &ProbeHandle<u64>) -> bool {
        while self
            .in_flight
            .front()
            .is_some_and(|t| !probe.less_than(&(t + 1)))
        {
            self.in_flight.pop_front();
        }
        if self.in_flight.len() < self.limit {
            return true;
        }
        let frontier = probe.with_frontier(|f| f.first().copied());
        if self.lifted_at == Some(frontier) {
            return true;
        }
        match self.seen {
            Some((seen, since)) if seen == frontier => {
                if since.elapsed() >= STALL {
                    tracing::debug!(
                        "sinks' frontier stands at {frontier:?}: lifting the source's lead bound"
                    );
                    self.lifted_at = Some(frontier);
                    return true;
                }
                false
            }
            _ => {
                self.seen = Some((frontier, Instant::now()));
                false
            }
        }
    }
}

/// Why a core is not polled now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Wait {
    None,
    Until(Instant),
    /// Until the input frontier has passed this time.
    Inputs(u64),
}

/// What the adapter should do instead of polling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum NotYet {
    /// Schedule again after this long (wall-clock pacing).
    After(Duration),
    /// Schedule again at once (spinning on the sinks' lead bound).
    Soon,
    /// Waiting for the input frontier to pass `time`; a frontier change schedules again.
    Inputs(u64),
}

pub(super) struct Pacing {
    lead: LeadBound,
    wait: Wait,
}

impl Pacing {
    pub(super) fn new(peers: usize) -> Self {
        Pacing {
            lead: LeadBound::new(IN_FLIGHT_PER_WORKER * peers),
            wait: Wait::None,
        }
    }

    /// Whether the core may be polled now, given the input frontier (`None`: closed).
    pub(super) fn ready(
        &mut self,
        probe: &ProbeHandle<u64>,
        inputs: Option<u64>,
    ) -> Result<(), NotYet> {
        match self.wait {
            Wait::Until(due) if Instant::now() < due => {
                return Err(NotYet::After(due - Instant::now()));
            }
            Wait::Inputs(time) if inputs.is_some_and(|f| f <= time) => {
                return Err(NotYet::Inputs(time));
            }
            _ => self.wait = Wait::None,
        }
        if !self.lead.allows(probe) {
            return Err(NotYet::Soon);
        }
        Ok(())
    }

    /// A record at `time` was emitted (for the lead bound).
    pub(super) fn emitted(&mut self, time: u64) {
        self.lead.record(time);
    }

    /// The core returned `status` with its time advanced to `frontier`; returns how long
    /// to wait before the next activation (`None`: only when the inputs move).
    pub(super) fn after(
        &mut self,
        status: SourceStatus,
        frontier: u64,
        has_inputs: bool,
    ) -> Option<Duration> {
        match status {
            SourceStatus::WaitUntil(due) => {
                self.wait = Wait::Until(due);
                Some(due.saturating_duration_since(Instant::now()))
            }
            SourceStatus::WaitForInputs if has_inputs => {
                self.wait = Wait::Inputs(frontier);
                None
            }
            _ => Some(Duration::ZERO),
        }
    }
}
