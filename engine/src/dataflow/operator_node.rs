//! The one generic adapter that runs any [`Operator`] core as a timely `unary_frontier`
//! operator: it holds capabilities for pending output times, delivers input in arrival or
//! time order, calls `on_frontier` as the frontier moves, and checks kinds and times.

use super::guard::guarded;
use super::stats::{Monitor, WorkerRun};
use super::{Tagged, TaggedStream};
use crate::OpError;
use crate::operator::{Operator, Output};
use crate::payload::{Payload, PortKind};
use crate::spec::{Delivery, Exchange};
use std::collections::BTreeMap;
use std::rc::Rc;
use std::sync::Arc;
use std::time::Instant;
use timely::container::CapacityContainerBuilder;
use timely::dataflow::channels::pact::{
    Exchange as ExchangePact, ParallelizationContract, Pipeline,
};
use timely::dataflow::operators::Capability;
use timely::dataflow::operators::generic::{Operator as _, OutputBuilderSession};
use timely::dataflow::operators::vec::Broadcast;

type Out<'a> = OutputBuilderSession<'a, u64, CapacityContainerBuilder<Vec<Tagged>>>;

/// What the adapter needs to know about the node.
pub(crate) struct NodeInfo {
    pub id: String,
    /// Index of the node in the graph (for statistics).
    pub index: usize,
    pub input_kinds: Vec<PortKind>,
    pub outputs: usize,
    pub exchange: Exchange,
    pub delivery: Delivery,
    /// The worker it is built on (names its holds for a stalled device).
    pub worker: usize,
}

/// Whether `payload` may arrive on input `port` of a node with these input kinds.
pub(crate) fn check_kind(kinds: &[PortKind], port: usize, payload: &Payload) -> Result<(), String> {
    let expected = kinds.get(port).copied().unwrap_or(PortKind::Any);
    if payload.kind().feeds(expected) {
        Ok(())
    } else {
        Err(format!(
            "input {port} expects {expected}, got {}",
            payload.kind()
        ))
    }
}

/// Wraps `core` (absent on workers where the node does not run) into a timely operator.
pub(crate) fn operator_node<'s>(
    input: TaggedStream<'s>,
    info: NodeInfo,
    core: Option<Box<dyn Operator>>,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
) -> TaggedStream<'s> {
    match info.exchange {
        Exchange::Pipeline => with_pact(input, Pipeline, info, core, run, monitor),
        Exchange::Single => with_pact(
            input,
            ExchangePact::new(|_: &Tagged| 0u64),
            info,
            core,
            run,
            monitor,
        ),
        Exchange::Broadcast => with_pact(input.broadcast(), Pipeline, info, core, run, monitor),
    }
}

fn with_pact<'s, P>(
    input: TaggedStream<'s>,
    pact: P,
    info: NodeInfo,
    core: Option<Box<dyn Operator>>,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
) -> TaggedStream<'s>
where
    P: ParallelizationContract<u64, Vec<Tagged>>,
{
    let name = info.id.clone();
    input.unary_frontier::<CapacityContainerBuilder<Vec<Tagged>>, _, _, _>(
        pact,
        &name,
        move |_initial, _| {
            let mut driver = Driver {
                failed: core.is_none(),
                core,
                info,
                run,
                monitor,
                held: None,
                published: None,
                buffer: BTreeMap::new(),
                last_frontier: None,
            };
            move |(input, frontier), output| {
                input.for_each(|cap, data| {
                    let Some(cap) = cap.retain_least(output.output_index()) else {
                        return;
                    };
                    for (port, payload) in data.drain(..) {
                        driver.receive(&cap, port as usize, payload, output);
                    }
                });
                let now = frontier.frontier().first().copied();
                driver.advance(now, output);
            }
        },
    )
}

struct Driver {
    core: Option<Box<dyn Operator>>,
    info: NodeInfo,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
    /// Capability for the time the core holds (`Operator::hold`).
    held: Option<Capability<u64>>,
    /// The hold last told to the monitor (told only when it changes: it takes a lock).
    published: Option<Option<u64>>,
    /// Ordered delivery: input waiting for the frontier to pass its time.
    buffer: BTreeMap<u64, (Capability<u64>, Vec<(usize, Payload)>)>,
    /// The frontier last shown to the core; `Some(None)` once finished.
    last_frontier: Option<Option<u64>>,
    /// After an error (or where the node does not run) input is dropped.
    failed: bool,
}

impl Driver {
    fn receive(
        &mut self,
        cap: &Capability<u64>,
        port: usize,
        payload: Payload,
        output: &mut Out<'_>,
    ) {
        if self.failed {
            return;
        }
        if let Err(message) = check_kind(&self.info.input_kinds, port, &payload) {
            return self.fail(message);
        }
        match self.info.delivery {
            Delivery::Arrival => self.deliver(cap, port, payload, output),
            Delivery::Ordered => {
                let time = *cap.time();
                self.buffer
                    .entry(time)
                    .or_insert_with(|| (cap.clone(), Vec::new()))
                    .1
                    .push((port, payload));
            }
        }
    }

    /// Hands one input to the core and sends what it emits.
    fn deliver(
        &mut self,
        cap: &Capability<u64>,
        port: usize,
        payload: Payload,
        output: &mut Out<'_>,
    ) {
        if self.failed {
            return;
        }
        let Some(core) = self.core.as_mut() else {
            return;
        };
        let time = *cap.time();
        let items = payload.len() as u64;
        let mut out = Output::default();
        let started = Instant::now();
        let result = self
            .monitor
            .in_core_call(|| guarded(|| core.on_data(port, time, payload, &mut out)));
        let busy = started.elapsed();
        self.run.with_stats(self.info.index, |s| {
            s.records_in += 1;
            s.items_in += items;
            s.busy += busy;
        });
        let sent = result
            .and_then(|_| self.send(cap, out, output))
            .and_then(|_| self.update_hold(Some(cap)));
        if let Err(e) = sent {
            self.fail(e);
        }
    }

    /// Releases ordered input the frontier has passed, then tells the core about the frontier.
    fn advance(&mut self, frontier: Option<u64>, output: &mut Out<'_>) {
        if self.failed {
            self.buffer.clear();
            self.held = None;
            return;
        }
        while let Some(entry) = self.buffer.first_entry() {
            if frontier.is_some_and(|f| *entry.key() >= f) {
                break;
            }
            let (cap, mut inputs) = entry.remove();
            // Within a time: by input port, then in arrival order (the sort is stable).
            inputs.sort_by_key(|(port, _)| *port);
            for (port, payload) in inputs {
                self.deliver(&cap, port, payload, output);
            }
        }
        if self.last_frontier == Some(frontier) || self.failed {
            return;
        }
        self.last_frontier = Some(frontier);
        let Some(core) = self.core.as_mut() else {
            return;
        };
        let mut out = Output::default();
        let started = Instant::now();
        let result = self
            .monitor
            .in_core_call(|| guarded(|| core.on_frontier(frontier, &mut out)));
        let busy = started.elapsed();
        self.run.with_stats(self.info.index, |s| s.busy += busy);
        let held = self.held.clone();
        let sent = result.and_then(|_| match (&held, out.is_empty()) {
            (_, true) => Ok(()),
            (Some(cap), false) => self.send(cap, out, output),
            (None, false) => Err(OpError::new(
                "emitted from on_frontier without holding a time (return it from Operator::hold)",
            )),
        });
        let sent = sent.and_then(|_| self.update_hold(None));
        if let Err(e) = sent {
            self.fail(e);
        }
        if frontier.is_none() {
            self.held = None;
            self.publish_hold();
        }
    }

    /// Tells the process's monitor the time this node holds (for a stalled device).
    fn publish_hold(&mut self) {
        let held = self.held.as_ref().map(|c| *c.time());
        if self.published == Some(held) {
            return;
        }
        self.published = Some(held);
        self.monitor
            .set_hold(self.info.index, self.info.worker, &self.info.id, held);
    }

    /// Sends emitted records, each with a capability for its time derived from `basis`.
    fn send(
        &mut self,
        basis: &Capability<u64>,
        mut out: Output,
        output: &mut Out<'_>,
    ) -> Result<(), OpError> {
        let mut items = 0;
        for (port, time, payload) in out.take() {
            if port >= self.info.outputs {
                return Err(OpError::new(format!(
                    "emitted on output {port}, but it has {} outputs",
                    self.info.outputs
                )));
            }
            if time < *basis.time() {
                return Err(OpError::new(format!(
                    "emitted at time {time}, earlier than the time {} it may emit at",
                    basis.time()
                )));
            }
            items += payload.len() as u64;
            if time == *basis.time() {
                output.session(basis).give((port as u8, payload));
            } else {
                output
                    .session(&basis.delayed(&time))
                    .give((port as u8, payload));
            }
        }
        self.run
            .with_stats(self.info.index, |s| s.items_out += items);
        Ok(())
    }

    /// Keeps a capability for the time the core holds, derived from `basis` when needed.
    fn update_hold(&mut self, basis: Option<&Capability<u64>>) -> Result<(), OpError> {
        let Some(core) = self.core.as_ref() else {
            return Ok(());
        };
        match core.hold() {
            None => self.held = None,
            Some(hold) => match (&mut self.held, basis) {
                (Some(held), _) if *held.time() <= hold => held.downgrade(&hold),
                (_, Some(basis)) if *basis.time() <= hold => self.held = Some(basis.delayed(&hold)),
                (held, _) => {
                    let since = held.as_ref().map(|c| *c.time());
                    return Err(OpError::new(format!(
                        "holds time {hold}, earlier than it may emit at ({})",
                        since.map_or("no input yet".to_owned(), |t| t.to_string())
                    )));
                }
            },
        }
        self.publish_hold();
        Ok(())
    }

    fn fail(&mut self, message: impl std::fmt::Display) {
        self.run.fail(&self.info.id, message, &self.monitor);
        self.failed = true;
        self.held = None;
        self.publish_hold();
        self.buffer.clear();
    }
}
