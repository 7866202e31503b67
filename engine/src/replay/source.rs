//! A graph source that replays any [`EventReader`] with its recorded timestamps.

use super::options::ReplayOptions;
use super::pacer::Pacer;
use super::reader::EventReader;
use super::reorder::Monotonic;
use crate::OpError;
use crate::event::Event;
use crate::operator::{Source, SourceOutput, SourceStatus};
use crate::payload::Payload;

/// Replays events in batches whose timely time is their first event's time. A batch never
/// splits a run of events with the same timestamp, so batch times strictly increase: that
/// keeps results independent of how batches are spread over workers.
pub struct ReplaySource {
    reader: Box<dyn EventReader>,
    options: ReplayOptions,
    order: Monotonic,
    /// Decoded, checked events not yet emitted.
    pending: Vec<Event>,
    /// Scratch for reads.
    chunk: Vec<Event>,
    reader_done: bool,
    /// An error from the reader or the order check, raised once `pending` is out.
    error: Option<OpError>,
    pacer: Pacer,
    /// Output port of the events.
    port: usize,
}

impl ReplaySource {
    pub fn new(reader: Box<dyn EventReader>, mut options: ReplayOptions) -> Self {
        options.batch_events = options.batch_events.max(1);
        ReplaySource {
            reader,
            order: Monotonic::new(options.reorder_us),
            options,
            pending: Vec::new(),
            chunk: Vec::new(),
            reader_done: false,
            error: None,
            pacer: Pacer::new(options.speed),
            port: 0,
        }
    }

    /// Emit events on output port `port` (default 0).
    pub fn on_port(mut self, port: usize) -> Self {
        self.port = port;
        self
    }

    /// Reads until `pending` holds a full batch and an event past the run of equal
    /// timestamps that ends it, or the input is exhausted or failed.
    fn fill(&mut self) {
        let want = self.options.batch_events + 1;
        while !self.batch_ready() && !self.reader_done && self.error.is_none() {
            self.chunk.clear();
            let result = self.reader.read(&mut self.chunk, want.max(4096));
            let checked = self
                .order
                .push(&self.chunk, &mut self.pending, self.reader.as_ref());
            match (result, checked) {
                (_, Err(e)) => self.error = Some(e),
                (Err(e), Ok(())) => self.error = Some(e),
                (Ok(more), Ok(())) => self.reader_done = !more,
            }
            if self.reader_done || self.error.is_some() {
                self.order.flush(&mut self.pending);
            }
        }
    }

    /// Whether `pending` holds `batch_events` events and a later timestamp than the last of
    /// them, so the batch (with its run of equal timestamps) is complete. `pending` is in
    /// time order, so its last event tells.
    fn batch_ready(&self) -> bool {
        let n = self.options.batch_events;
        match (self.pending.get(n - 1), self.pending.last()) {
            (Some(end), Some(last)) => last.t > end.t,
            _ => false,
        }
    }

    /// The length of the next batch: `batch_events`, extended over equal timestamps.
    fn batch_len(&self) -> usize {
        let n = self.options.batch_events.min(self.pending.len());
        if n == 0 {
            return 0;
        }
        let last_t = self.pending[n - 1].t;
        n + self.pending[n..]
            .iter()
            .take_while(|e| e.t == last_t)
            .count()
    }

    fn finished(&self) -> bool {
        self.pending.is_empty() && (self.reader_done || self.error.is_some())
    }
}

impl Source for ReplaySource {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        self.fill();
        // `fill` returns with a complete batch unless the input has ended, so the batch
        // never waits for a read that will not come.
        let len = self.batch_len();
        if len > 0 {
            let t0 = self.pending[0].t;
            if let Some(due) = self.pacer.wait_until(t0) {
                return Ok(SourceStatus::WaitUntil(due));
            }
            let rest = self.pending.split_off(len);
            let batch = std::mem::replace(&mut self.pending, rest);
            let last_t = batch[batch.len() - 1].t;
            out.emit(self.port, t0, Payload::Events(batch));
            out.advance_to(last_t + 1);
        }
        if self.finished() {
            let skipped = self.reader.skipped();
            if skipped > 0 {
                tracing::warn!(
                    "skipped {skipped} corrupt packets, messages or words (on_error: skip)"
                );
            }
            return match self.error.take() {
                Some(e) => Err(e),
                None => Ok(SourceStatus::Done),
            };
        }
        Ok(SourceStatus::Continue)
    }
}

#[cfg(test)]
#[path = "source_tests.rs"]
mod tests;
