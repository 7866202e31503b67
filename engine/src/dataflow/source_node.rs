//! The adapter that runs a [`Source`] core as a timely source on worker 0: it holds the
//! capability, paces polls (wall clock, lock-step with the sinks, bounded lead over the
//! sinks), and spreads the emitted records round-robin over the workers.

use super::guard::guarded;
use super::stats::{Monitor, WorkerRun};
use super::{Tagged, TaggedStream};
use crate::operator::{Source, SourceOutput, SourceStatus};
use crate::payload::Payload;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use timely::container::CapacityContainerBuilder;
use timely::dataflow::operators::core::{Exchange, Map};
use timely::dataflow::operators::generic::operator::source;
use timely::dataflow::{ProbeHandle, Scope};

/// How far (in records) a source may run ahead of the sinks, per worker: enough to keep
/// every worker busy, few enough to keep memory flat on long replays.
const IN_FLIGHT_PER_WORKER: usize = 8;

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

/// Why a source is not polled now.
enum Wait {
    None,
    Until(Instant),
    /// Until the sinks have consumed everything before this time.
    Sinks(u64),
}

pub(crate) struct SourceInfo {
    pub id: String,
    pub index: usize,
    pub outputs: usize,
}

pub(crate) fn source_node<'s>(
    scope: Scope<'s, u64>,
    info: SourceInfo,
    core: Option<Box<dyn Source>>,
    probe: ProbeHandle<u64>,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
) -> TaggedStream<'s> {
    let peers = scope.peers();
    let name = info.id.clone();
    let raw = source::<_, CapacityContainerBuilder<Vec<(u64, u8, Payload)>>, _, _>(
        scope,
        &name,
        move |cap, op| {
            let activator = scope.activator_for(op.address.clone());
            let mut core = core;
            let mut cap = core.is_some().then_some(cap);
            let mut sequence = 0u64;
            let mut lead = LeadBound::new(IN_FLIGHT_PER_WORKER * peers);
            let mut wait = Wait::None;
            move |output| {
                let (Some(capability), Some(core)) = (cap.as_mut(), core.as_mut()) else {
                    cap = None;
                    return;
                };
                if monitor.failed() {
                    cap = None; // another node failed: stop reading
                    return;
                }
                match wait {
                    Wait::Until(due) if Instant::now() < due => {
                        activator.activate_after(due - Instant::now());
                        return;
                    }
                    Wait::Sinks(time) if probe.less_than(&time) => {
                        activator.activate();
                        return;
                    }
                    _ => wait = Wait::None,
                }
                if !lead.allows(&probe) {
                    activator.activate();
                    return;
                }
                let mut out = SourceOutput::new(*capability.time());
                let started = Instant::now();
                let status = guarded(|| core.poll(&mut out));
                let busy = started.elapsed();
                let mut items = 0u64;
                for (port, time, payload) in out.take() {
                    if port >= info.outputs || time < *capability.time() {
                        run.fail(&info.id, format!("emitted on output {port} at time {time}, not allowed (outputs {}, frontier {})", info.outputs, capability.time()), &monitor);
                        cap = None;
                        return;
                    }
                    items += payload.len() as u64;
                    if let Payload::Events(events) = &payload {
                        monitor
                            .add_events(events.len() as u64, events.last().map_or(time, |e| e.t));
                    }
                    lead.record(time);
                    output
                        .session(&capability.delayed(&time))
                        .give((sequence, port as u8, payload));
                    sequence += 1;
                }
                run.with_stats(info.index, |s| {
                    s.items_out += items;
                    s.busy += busy;
                });
                let frontier = out.frontier();
                match status {
                    Ok(SourceStatus::Done) => {
                        tracing::debug!(
                            "source '{}' finished at event time {frontier} µs",
                            info.id
                        );
                        cap = None;
                    }
                    Err(e) => {
                        run.fail(&info.id, e, &monitor);
                        cap = None;
                    }
                    Ok(status) => {
                        if frontier > *capability.time() {
                            capability.downgrade(&frontier);
                        }
                        match status {
                            SourceStatus::WaitUntil(due) => {
                                wait = Wait::Until(due);
                                activator
                                    .activate_after(due.saturating_duration_since(Instant::now()));
                            }
                            SourceStatus::WaitForSinks => {
                                wait = Wait::Sinks(frontier);
                                activator.activate();
                            }
                            _ => activator.activate(),
                        }
                    }
                }
            }
        },
    );
    // Round-robin over the workers: record k goes to worker k mod peers.
    raw.exchange(|(sequence, _, _): &(u64, u8, Payload)| *sequence)
        .map::<Vec<Tagged>, _, _>(|(_, port, payload)| (port, payload))
}
