//! The adapter that runs a [`Device`] core on worker 0: its inputs are exchanged there and
//! delivered in time order as their frontier passes; it holds the capability for the
//! device's time, polls the core under the shared [`Pacing`] (wall clock, lock-step with the
//! inputs, bounded lead over the sinks), and spreads what it emits round-robin over the
//! workers. Sources run through the same adapter with no inputs (`source_node`).

use super::guard::guarded;
use super::operator_node::check_kind;
use super::pacing::{NotYet, Pacing};
use super::stall::StallWatch;
use super::stats::{Monitor, WorkerRun};
use super::{Tagged, TaggedStream};
use crate::operator::{Device, SourceOutput, SourceStatus};
use crate::payload::{Payload, PortKind};
use std::collections::BTreeMap;
use std::rc::Rc;
use std::sync::Arc;
use std::time::Instant;
use timely::container::CapacityContainerBuilder;
use timely::dataflow::ProbeHandle;
use timely::dataflow::channels::pact::Exchange as ExchangePact;
use timely::dataflow::operators::Capability;
use timely::dataflow::operators::core::{Exchange, Map};
use timely::dataflow::operators::generic::builder_rc::OperatorBuilder;
use timely::dataflow::operators::generic::{OutputBuilder, OutputBuilderSession};
use timely::progress::Antichain;
use timely::scheduling::Activator;

/// A record as the adapter emits it: its sequence number picks the worker it goes to.
type Numbered = (u64, u8, Payload);
type Out<'a> = OutputBuilderSession<'a, u64, CapacityContainerBuilder<Vec<Numbered>>>;

pub(crate) struct DeviceInfo {
    pub id: String,
    /// Index of the node in the graph (for statistics).
    pub index: usize,
    pub input_kinds: Vec<PortKind>,
    pub outputs: usize,
}

/// Wraps `core` (absent on workers other than 0, or after a constructor error) into a timely
/// operator fed by `input`.
pub(crate) fn device_node<'s>(
    input: TaggedStream<'s>,
    info: DeviceInfo,
    core: Option<Box<dyn Device>>,
    probe: ProbeHandle<u64>,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
) -> TaggedStream<'s> {
    let scope = input.scope();
    let mut builder = OperatorBuilder::new(info.id.clone(), scope);
    let address = builder.operator_info().address;
    let (output, raw) = builder.new_output::<Vec<Numbered>>();
    let mut output = OutputBuilder::<u64, CapacityContainerBuilder<Vec<Numbered>>>::from(output);
    // No connection from the input to the output: the device emits only at its own time,
    // so the frontier of what it emits is its capability alone. This is what lets a loop
    // through it close once the device is done, whatever operators on the loop still hold.
    let no_connection: [(usize, Antichain<u64>); 0] = [];
    let mut input =
        builder.new_input_connection(input, ExchangePact::new(|_: &Tagged| 0u64), no_connection);
    builder.build(move |mut capabilities| {
        let activator = scope.activator_for(address);
        let mut driver = Driver {
            cap: if core.is_some() {
                capabilities.pop()
            } else {
                None
            },
            core,
            pacing: Pacing::new(scope.peers()),
            stall: StallWatch::default(),
            buffer: BTreeMap::new(),
            sequence: 0,
            info,
            probe,
            run,
            monitor,
        };
        move |frontiers| {
            let mut output = output.activate();
            input.for_each(|cap, data| {
                let Some(&time) = cap.least() else {
                    return; // an empty stamp carries no data
                };
                for (port, payload) in data.drain(..) {
                    driver.receive(time, port as usize, payload);
                }
            });
            let frontier = frontiers[0].frontier().first().copied();
            driver.step(frontier, &mut output, &activator);
        }
    });
    // Round-robin over the workers: record k goes to worker k mod peers.
    raw.exchange(|(sequence, _, _): &Numbered| *sequence)
        .map::<Vec<Tagged>, _, _>(|(_, port, payload)| (port, payload))
}

struct Driver {
    core: Option<Box<dyn Device>>,
    /// The device's time; dropped when it is done, fails, or does not run here.
    cap: Option<Capability<u64>>,
    pacing: Pacing,
    stall: StallWatch,
    /// Input waiting for the frontier to pass its time: per time, (port, payload) in
    /// arrival order.
    buffer: BTreeMap<u64, Vec<(usize, Payload)>>,
    sequence: u64,
    info: DeviceInfo,
    probe: ProbeHandle<u64>,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
}

impl Driver {
    fn receive(&mut self, time: u64, port: usize, payload: Payload) {
        if self.cap.is_none() {
            return; // done, failed, or not here: input is dropped
        }
        if let Err(message) = check_kind(&self.info.input_kinds, port, &payload) {
            return self.fail(message);
        }
        self.buffer.entry(time).or_default().push((port, payload));
    }

    fn step(&mut self, frontier: Option<u64>, output: &mut Out<'_>, activator: &Activator) {
        if self.cap.is_none() || self.monitor.failed() {
            self.stop();
            return;
        }
        let Some(now) = self.cap.as_ref().map(|c| *c.time()) else {
            return;
        };
        self.deliver(frontier, now);
        if self.cap.is_none() {
            return;
        }
        // Everything before this has been delivered: the oldest input still buffered, or
        // the inputs' frontier.
        let delivered = self
            .buffer
            .keys()
            .next()
            .copied()
            .into_iter()
            .chain(frontier)
            .min();
        match self.pacing.ready(&self.probe, frontier) {
            Ok(()) => self.stall.clear(),
            Err(NotYet::After(wait)) => return activator.activate_after(wait),
            Err(NotYet::Soon) => return activator.activate(),
            Err(NotYet::Inputs(time)) => {
                // Look again at once, as a source waiting for its sinks did: the lock-step
                // runs a slice per wait, so any sleep here is paid every slice.
                match self.stall.check(time, frontier, &self.monitor) {
                    Ok(()) => activator.activate(),
                    Err(message) => self.fail(message),
                }
                return;
            }
        }
        self.poll(delivered, output, activator);
    }

    /// Hands the core every buffered input the frontier has passed and that is not later
    /// than the device's time `now`, in time order; within a time by input port, then in
    /// arrival order (the sort is stable). An input ahead of the device waits for its step,
    /// whatever the scheduling, so the run is the same on any worker count.
    fn deliver(&mut self, frontier: Option<u64>, now: u64) {
        while let Some(entry) = self.buffer.first_entry() {
            if *entry.key() > now || frontier.is_some_and(|f| *entry.key() >= f) {
                break;
            }
            let time = *entry.key();
            let mut inputs = entry.remove();
            inputs.sort_by_key(|(port, _)| *port);
            for (port, payload) in inputs {
                let Some(core) = self.core.as_mut() else {
                    return;
                };
                let items = payload.len() as u64;
                let started = Instant::now();
                let result = guarded(|| core.on_data(port, time, payload));
                let busy = started.elapsed();
                self.run.with_stats(self.info.index, |s| {
                    s.records_in += 1;
                    s.items_in += items;
                    s.busy += busy;
                });
                if let Err(e) = result {
                    return self.fail(e);
                }
            }
        }
    }

    fn poll(&mut self, delivered: Option<u64>, output: &mut Out<'_>, activator: &Activator) {
        let (Some(capability), Some(core)) = (self.cap.as_mut(), self.core.as_mut()) else {
            return;
        };
        let now = *capability.time();
        let mut out = SourceOutput::new(now);
        let started = Instant::now();
        let status = guarded(|| core.poll(delivered, &mut out));
        let busy = started.elapsed();
        let mut items = 0u64;
        for (port, time, payload) in out.take() {
            if port >= self.info.outputs || time < now {
                let message = format!(
                    "emitted on output {port} at time {time}, not allowed (outputs {}, frontier {now})",
                    self.info.outputs
                );
                return self.fail(message);
            }
            items += payload.len() as u64;
            if let Payload::Events(events) = &payload {
                self.monitor
                    .add_events(events.len() as u64, events.last().map_or(time, |e| e.t));
            }
            self.pacing.emitted(time);
            output
                .session(&capability.delayed(&time))
                .give((self.sequence, port as u8, payload));
            self.sequence += 1;
        }
        self.run.with_stats(self.info.index, |s| {
            s.items_out += items;
            s.busy += busy;
        });
        let advanced = out.frontier();
        match status {
            Ok(SourceStatus::Done) => {
                tracing::debug!(
                    "node '{}' finished at event time {advanced} µs",
                    self.info.id
                );
                self.stop();
            }
            Err(e) => self.fail(e),
            Ok(status) => {
                if advanced > now {
                    capability.downgrade(&advanced);
                }
                let has_inputs = !self.info.input_kinds.is_empty();
                match self.pacing.after(status, advanced, has_inputs) {
                    Some(wait) if wait.is_zero() => activator.activate(),
                    Some(wait) => activator.activate_after(wait),
                    // The inputs' frontier moving schedules the next step; a frontier
                    // already past the new time needs one now.
                    None => activator.activate(),
                }
            }
        }
    }

    fn stop(&mut self) {
        self.cap = None;
        self.buffer.clear();
    }

    fn fail(&mut self, message: impl std::fmt::Display) {
        self.run.fail(&self.info.id, message, &self.monitor);
        self.stop();
    }
}
