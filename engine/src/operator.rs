//! The traits an operator author implements: pure logic, no timely capabilities.

use crate::OpError;
use crate::payload::Payload;
use std::time::Instant;

/// Collects what a core emits; the engine's adapter sends it with the right capabilities.
///
/// A record's time must not be earlier than the input time that caused it (in `on_data`) or
/// than the time the core holds (`Operator::hold`, in `on_frontier`).
#[derive(Default)]
pub struct Output {
    pub(crate) records: Vec<(usize, u64, Payload)>,
}

impl Output {
    /// Emits `payload` on output port `port` (index into the declared outputs) at `time`.
    pub fn emit(&mut self, port: usize, time: u64, payload: Payload) {
        self.records.push((port, time, payload));
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Takes the emitted records (used by the adapter and by tests of cores).
    pub fn take(&mut self) -> Vec<(usize, u64, Payload)> {
        std::mem::take(&mut self.records)
    }
}

/// An operator's core. Sinks are operators without outputs.
pub trait Operator {
    /// Data for `time` arrived on input port `input` (index into the declared inputs).
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError>;

    /// The input frontier moved: no data with a time earlier than `frontier` will arrive.
    /// `None` means every input is exhausted (flush and finish).
    fn on_frontier(&mut self, _frontier: Option<u64>, _out: &mut Output) -> Result<(), OpError> {
        Ok(())
    }

    /// The earliest time at which this core may still emit from `on_frontier` (for example
    /// the end of its oldest open window), or `None`. The adapter keeps a capability for it.
    fn hold(&self) -> Option<u64> {
        None
    }
}

/// What a source wants after a poll.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceStatus {
    /// Poll again as soon as the sinks are not too far behind.
    Continue,
    /// Poll again at this instant (wall-clock pacing).
    WaitUntil(Instant),
    /// Poll again once the input frontier has passed the time the core advanced to, so that
    /// every input stamped at or before it has been delivered: a device's lock-step with a
    /// controller behind a feedback edge. A source has no inputs: the same as `Continue`.
    WaitForInputs,
    /// No more data.
    Done,
}

/// What a source emits during one poll, and how far its time has advanced.
pub struct SourceOutput {
    pub(crate) records: Vec<(usize, u64, Payload)>,
    pub(crate) frontier: u64,
}

impl SourceOutput {
    pub fn new(frontier: u64) -> Self {
        SourceOutput {
            records: Vec::new(),
            frontier,
        }
    }

    /// Emits `payload` on output port `port` at `time` (not earlier than the frontier).
    pub fn emit(&mut self, port: usize, time: u64, payload: Payload) {
        self.records.push((port, time, payload));
    }

    /// Promises that nothing earlier than `time` will be emitted any more.
    pub fn advance_to(&mut self, time: u64) {
        self.frontier = self.frontier.max(time);
    }

    pub fn frontier(&self) -> u64 {
        self.frontier
    }

    pub fn take(&mut self) -> Vec<(usize, u64, Payload)> {
        std::mem::take(&mut self.records)
    }
}

/// A source's core: polled by the engine on worker 0.
pub trait Source {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError>;
}

/// A device's core: it owns an external world (a simulated cell, a robot controller),
/// advances its own time like a source, and takes inputs like an operator, typically
/// commands fed back from a controller through a feedback edge. Built on worker 0 only; its
/// inputs are exchanged there.
pub trait Device {
    /// Input for `time` on port `input` (index into the declared inputs). Delivered in time
    /// order once the input frontier has passed `time` and the device's own time has reached
    /// it; within a time by input port, then in arrival order. Only `poll` emits.
    fn on_data(&mut self, input: usize, time: u64, data: Payload) -> Result<(), OpError>;

    /// Advances the device from its time (`out.frontier()`). Every input stamped before
    /// `inputs` has been delivered (`None`: every input is closed and delivered). With
    /// `WaitForInputs` the next poll comes once the inputs have passed the time the device
    /// advanced to.
    fn poll(
        &mut self,
        inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError>;
}
