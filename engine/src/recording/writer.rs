//! Writes a recording: header first, then one block per record.

use super::MAX_BLOCK_EVENTS;
use super::block;
use super::header::Header;
use crate::OpError;
use crate::event::Event;
use crate::payload::Payload;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// A recording being written. Blocks reach the file as they are written (through a buffer);
/// `finish` flushes. A crash leaves every complete block readable.
pub struct RecordingWriter<W: Write> {
    out: W,
    name: String,
    offset: u64,
    body: Vec<u8>,
}

impl RecordingWriter<BufWriter<File>> {
    /// Creates (or truncates) a recording file.
    pub fn create(path: &Path, header: &Header) -> Result<Self, OpError> {
        let file = File::create(path)
            .map_err(|e| OpError::new(format!("{}: cannot create: {e}", path.display())))?;
        RecordingWriter::new(
            BufWriter::with_capacity(1 << 20, file),
            &path.display().to_string(),
            header,
        )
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
            let fits = rest
                .iter()
                .take(MAX_BLOCK_EVENTS)
                .position(|e| e.t < base || e.t - base > u32::MAX as u64)
                .unwrap_or(rest.len().min(MAX_BLOCK_EVENTS));
            let (head, tail) = rest.split_at(fits.max(1));
            if head.iter().any(|e| e.t < base) {
                return Err(OpError::new(format!(
                    "{}: events out of time order at t = {} µs",
                    self.name, head[0].t
                )));
            }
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
