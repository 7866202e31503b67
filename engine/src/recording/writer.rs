//! Writes a recording: header first, then one block per record.

use super::MAX_BLOCK_EVENTS;
use super::block;
use super::header::Header;
use crate::OpError;
use crate::event::Event;
use crate::output::{AtomicOutput, Commit};
use crate::payload::Payload;
use std::io::{BufWriter, Write};

/// When buffered blocks go to the file: the header at once, then whenever `interval_us` of
/// event time (block time) or `bytes` have gathered since the last flush, so a killed writer
/// loses less than either (docs/recording-format.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FlushPolicy {
    pub interval_us: u64,
    pub bytes: u64,
}

impl Default for FlushPolicy {
    fn default() -> Self {
        FlushPolicy {
            interval_us: 100_000,
            bytes: 64 << 10,
        }
    }
}

/// A recording being written. Blocks reach the file through a buffer flushed as
/// [`FlushPolicy`] says; `finish` flushes. A crash leaves every complete block readable.
pub struct RecordingWriter<W: Write> {
    out: W,
    name: String,
    offset: u64,
    body: Vec<u8>,
    flush: FlushPolicy,
    /// Bytes written since the last flush, and the block time of that flush (`None`
    /// before the first block, which is flushed at once).
    unflushed: u64,
    flushed_at: Option<u64>,
    /// The last event written: events never go back (readers refuse them).
    last_event_t: Option<u64>,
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
    /// Writes the header and flushes it, so even a writer killed at once leaves a file that
    /// reads as an empty recording.
    pub fn new(mut out: W, name: &str, header: &Header) -> Result<Self, OpError> {
        let offset = header
            .write_to(&mut out)
            .and_then(|offset| out.flush().map(|_| offset))
            .map_err(|e| OpError::new(format!("{name}: write: {e}")))?;
        Ok(RecordingWriter {
            out,
            name: name.to_owned(),
            offset,
            body: Vec::new(),
            flush: FlushPolicy::default(),
            unflushed: 0,
            flushed_at: None,
            last_event_t: None,
        })
    }

    pub fn with_flush(mut self, flush: FlushPolicy) -> Self {
        self.flush = flush;
        self
    }

    /// Writes events stamped with their first event's time (file conversion).
    pub fn write_events(&mut self, events: &[Event]) -> Result<(), OpError> {
        self.write_events_at(None, events)
    }

    /// Writes events, split into blocks that keep every `t - base` within u32. Each block is
    /// stamped with `time`, or with its first event's time when `time` is `None`.
    fn write_events_at(&mut self, time: Option<u64>, events: &[Event]) -> Result<(), OpError> {
        // Readers refuse events that go back: do not write any.
        let mut previous = self.last_event_t;
        for e in events {
            if previous.is_some_and(|p| e.t < p) {
                return Err(OpError::new(format!(
                    "{}: byte offset {}: event time {} µs goes back from {} µs",
                    self.name,
                    self.offset,
                    e.t,
                    previous.unwrap_or(0)
                )));
            }
            previous = Some(e.t);
        }
        self.last_event_t = previous;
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
        self.unflushed += 8 + self.body.len() as u64;
        self.flush_if_due()
    }

    /// Flushes when the policy's bytes or event time have gathered since the last flush.
    fn flush_if_due(&mut self) -> Result<(), OpError> {
        let time = block::time(&self.body);
        let due = self.unflushed >= self.flush.bytes
            || self
                .flushed_at
                .is_none_or(|at| time.saturating_sub(at) >= self.flush.interval_us);
        if !due {
            return Ok(());
        }
        self.out.flush().map_err(|e| {
            OpError::new(format!(
                "{}: byte offset {}: write: {e}",
                self.name, self.offset
            ))
        })?;
        self.unflushed = 0;
        self.flushed_at = Some(time);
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
    use super::{FlushPolicy, RecordingWriter, block_len};
    use crate::event::Event;
    use crate::payload::Payload;
    use crate::recording::Header;
    use std::io::Write;

    /// Counts what reached the "file": bytes written and bytes flushed so far.
    #[derive(Default)]
    struct Flushes {
        written: u64,
        flushed: u64,
    }

    impl Write for Flushes {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.written += buf.len() as u64;
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.flushed = self.written;
            Ok(())
        }
    }

    /// Writes one empty-events block every 10 ms of block time; returns for each block
    /// whether it had reached the file once written.
    fn flushed_blocks(policy: FlushPolicy, blocks: u64, events_per_block: usize) -> Vec<bool> {
        let header = Header::new("events", None, 0);
        let mut writer = RecordingWriter::new(Flushes::default(), "mem", &header)
            .unwrap()
            .with_flush(policy);
        assert_eq!(
            writer.out.flushed,
            writer.offset(),
            "header not flushed at once"
        );
        (0..blocks)
            .map(|k| {
                let t = k * 10_000;
                let events = vec![Event::new(t, 1, 2, true); events_per_block];
                writer.write_payload(t, &Payload::Events(events)).unwrap();
                writer.out.flushed == writer.offset()
            })
            .collect()
    }

    #[test]
    fn blocks_are_flushed_every_interval_of_event_time() {
        let flushed = flushed_blocks(FlushPolicy::default(), 25, 0);
        // Block 0 at once, then the blocks 100 ms after the last flush: 10 and 20.
        let at: Vec<usize> = (0..25).filter(|&k| flushed[k]).collect();
        assert_eq!(at, [0, 10, 20]);
    }

    #[test]
    fn blocks_are_flushed_every_so_many_bytes() {
        // Blocks of 1000 events are 8 154 bytes with their prefix: 64 KiB after 9 blocks.
        let policy = FlushPolicy {
            interval_us: u64::MAX,
            bytes: 64 << 10,
        };
        let at: Vec<usize> = (0..20)
            .filter(|&k| flushed_blocks(policy, 20, 1000)[k])
            .collect();
        assert_eq!(at, [0, 9, 18]);
    }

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
