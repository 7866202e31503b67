//! Writes a recording: header first, then one block per record.

use super::MAX_BLOCK_EVENTS;
use super::block;
use super::header::Header;
use crate::OpError;
use crate::event::Event;
use crate::output::{AtomicOutput, Commit};
use crate::payload::Payload;
use std::io::{BufWriter, Write};

/// A recording being written. Blocks reach the file as they are written (through a buffer);
/// `finish` flushes. A crash leaves every complete block readable.
pub struct RecordingWriter<W: Write> {
    out: W,
    name: String,
    offset: u64,
    body: Vec<u8>,
}

/// How many leading events (at least one, at most `MAX_BLOCK_EVENTS`) go in one block with
/// `base`: up to the first event before `base` (a later one starts its own block) or more than
/// u32::MAX µs after it.
fn block_len(events: &[Event], base: u64) -> usize {
    let candidates = &events[..events.len().min(MAX_BLOCK_EVENTS)];
    // `wrapping_sub` maps an event before `base` above u32::MAX too, so one branch-free
    // maximum (which the compiler vectorises) settles the common case of a sorted batch.
    let offset = |e: &Event| e.t.wrapping_sub(base);
    if candidates.iter().map(offset).max().unwrap_or(0) <= u32::MAX as u64 {
        return candidates.len();
    }
    let fits = candidates.iter().position(|e| offset(e) > u32::MAX as u64);
    fits.unwrap_or(candidates.len()).max(1)
}

impl RecordingWriter<BufWriter<AtomicOutput>> {
    /// Starts a recording file (written under its `.partial` name until [`Self::commit`]).
    pub fn create(output: AtomicOutput, header: &Header) -> Result<Self, OpError> {
        let name = output.target().display().to_string();
        RecordingWriter::new(BufWriter::with_capacity(1 << 20, output), &name, header)
    }

    /// Ends a complete recording: it replaces its target (see `output`).
    pub fn commit(&mut self) -> Result<(), OpError> {
        self.out.commit()
    }
}

impl<W: Write> RecordingWriter<W> {
    pub fn new(mut out: W, name: &str, header: &Header) -> Result<Self, OpError> {
        let offset = header
            .write_to(&mut out)
            .map_err(|e| OpError::new(format!("{name}: write: {e}")))?;
        Ok(RecordingWriter {
            out,
            name: name.to_owned(),
            offset,
            body: Vec::new(),
        })
    }

    /// Writes events stamped with their first event's time (file conversion).
    pub fn write_events(&mut self, events: &[Event]) -> Result<(), OpError> {
        self.write_events_at(None, events)
    }

    /// Writes events, split into blocks that keep every `t - base` within u32. Each block is
    /// stamped with `time`, or with its first event's time when `time` is `None`.
    fn write_events_at(&mut self, time: Option<u64>, events: &[Event]) -> Result<(), OpError> {
        if let (true, Some(time)) = (events.is_empty(), time) {
            // An empty batch is still a record (an empty window): keep it.
            self.body.clear();
            block::encode_events(time, time, &[], &mut self.body);
            return self.write_body();
        }
        let mut rest = events;
        while let Some(first) = rest.first() {
            let base = first.t;
            let (head, tail) = rest.split_at(block_len(rest, base));
            self.body.clear();
            block::encode_events(time.unwrap_or(base), base, head, &mut self.body);
            self.write_body()?;
            rest = tail;
        }
        Ok(())
    }

    /// Writes any payload at a time; events go in columns, everything else as JSON.
    pub fn write_payload(&mut self, time: u64, payload: &Payload) -> Result<(), OpError> {
        if let Payload::Events(events) = payload {
            return self.write_events_at(Some(time), events);
        }
        self.body.clear();
        block::encode_json(time, payload, &mut self.body)
            .map_err(|e| OpError::new(format!("{}: {e}", self.name)))?;
        self.write_body()
    }

    fn write_body(&mut self) -> Result<(), OpError> {
        let len = self.body.len() as u32;
        let crc = crc32fast::hash(&self.body);
        let result = self
            .out
            .write_all(&len.to_le_bytes())
            .and_then(|_| self.out.write_all(&crc.to_le_bytes()))
            .and_then(|_| self.out.write_all(&self.body));
        result.map_err(|e| {
            OpError::new(format!(
                "{}: byte offset {}: write: {e}",
                self.name, self.offset
            ))
        })?;
        self.offset += 8 + self.body.len() as u64;
        Ok(())
    }

    /// Bytes written so far.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Flushes buffered blocks to the file.
    pub fn finish(&mut self) -> Result<(), OpError> {
        self.out
            .flush()
            .map_err(|e| OpError::new(format!("{}: flush: {e}", self.name)))
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::block_len;
    use crate::event::Event;

    fn at(times: &[u64]) -> Vec<Event> {
        times.iter().map(|&t| Event::new(t, 0, 0, true)).collect()
    }

    #[test]
    fn a_block_ends_before_a_step_back_or_a_gap_beyond_u32() {
        let max = u32::MAX as u64;
        assert_eq!(block_len(&at(&[5, 5, 9, 100]), 5), 4);
        // A step back ends the block; the earlier event starts the next one.
        assert_eq!(block_len(&at(&[5, 9, 4, 100]), 5), 2);
        // The last offset that fits is u32::MAX exactly.
        assert_eq!(block_len(&at(&[10, 10 + max, 11 + max]), 10), 2);
        // Never empty, even when the next event already cannot share the base.
        assert_eq!(block_len(&at(&[7]), 7), 1);
    }
}
