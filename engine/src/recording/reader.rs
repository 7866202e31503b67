//! Reads a recording block by block, never the whole file.

use super::MAX_BLOCK_BYTES;
use super::block::{self, Decoded};
use super::header::Header;
use crate::OpError;
use crate::event::{Event, Resolution};
use crate::payload::Payload;
use crate::replay::EventReader;
use std::fs::File;
use std::io::{BufReader, ErrorKind, Read};
use std::path::Path;

/// How a recording ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RecordingEnd {
    /// At a block boundary.
    Complete,
    /// Cut off inside the block that starts at `offset` (a crash while recording).
    Truncated { offset: u64, blocks: u64 },
}

/// A recording being read.
pub struct RecordingReader<R: Read> {
    input: R,
    name: String,
    header: Header,
    offset: u64,
    blocks: u64,
    events_read: u64,
    /// Event index at which each block of the current read started, with its offset, for
    /// `locate` (only the last few blocks are kept).
    recent_blocks: Vec<(u64, u64)>,
    end: Option<RecordingEnd>,
    body: Vec<u8>,
    /// The last block's time: block times never go back.
    last_time: Option<u64>,
    /// The last event read, and the offset of its block.
    last_event: Option<(u64, u64)>,
}

impl RecordingReader<BufReader<File>> {
    pub fn open(path: &Path) -> Result<Self, OpError> {
        let file = File::open(path)
            .map_err(|e| OpError::new(format!("{}: cannot open: {e}", path.display())))?;
        RecordingReader::new(
            BufReader::with_capacity(1 << 20, file),
            &path.display().to_string(),
        )
    }
}

impl<R: Read> RecordingReader<R> {
    pub fn new(mut input: R, name: &str) -> Result<Self, OpError> {
        let (header, offset) = Header::read_from(&mut input, name)?;
        Ok(RecordingReader {
            input,
            name: name.to_owned(),
            header,
            offset,
            blocks: 0,
            events_read: 0,
            recent_blocks: Vec::new(),
            end: None,
            body: Vec::new(),
            last_time: None,
            last_event: None,
        })
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    /// How the file ended, once the last block has been read.
    pub fn end(&self) -> Option<&RecordingEnd> {
        self.end.as_ref()
    }

    pub fn blocks(&self) -> u64 {
        self.blocks
    }

    /// Reads the next block. Events are appended to `events` and reported as
    /// `Some((time, None))`; other payloads come back as `Some((time, Some(payload)))`.
    /// `None` at the end of the file (see [`RecordingReader::end`]).
    pub fn next_block(
        &mut self,
        events: &mut Vec<Event>,
    ) -> Result<Option<(u64, Option<Payload>)>, OpError> {
        if self.end.is_some() {
            return Ok(None);
        }
        let start = self.offset;
        let mut prefix = [0u8; 8];
        match read_full(&mut self.input, &mut prefix) {
            Ok(0) => {
                self.end = Some(RecordingEnd::Complete);
                return Ok(None);
            }
            Ok(n) if n < prefix.len() => return Ok(self.truncated(start)),
            Ok(_) => {}
            Err(e) => {
                return Err(OpError::new(format!(
                    "{}: byte offset {start}: {e}",
                    self.name
                )));
            }
        }
        let len = u32::from_le_bytes([prefix[0], prefix[1], prefix[2], prefix[3]]) as usize;
        let crc = u32::from_le_bytes([prefix[4], prefix[5], prefix[6], prefix[7]]);
        if len > MAX_BLOCK_BYTES {
            return Err(OpError::new(format!(
                "{}: byte offset {start}: block {} declares {len} bytes, more than {MAX_BLOCK_BYTES}: corrupt block",
                self.name, self.blocks
            )));
        }
        self.body.resize(len, 0);
        match read_full(&mut self.input, &mut self.body) {
            Ok(n) if n < len => return Ok(self.truncated(start)),
            Ok(_) => {}
            Err(e) => {
                return Err(OpError::new(format!(
                    "{}: byte offset {start}: {e}",
                    self.name
                )));
            }
        }
        if crc32fast::hash(&self.body) != crc {
            return Err(OpError::new(format!(
                "{}: byte offset {start}: block {} checksum mismatch: corrupt block",
                self.name, self.blocks
            )));
        }
        let before = events.len();
        let decoded = block::decode(&self.body, events).map_err(|e| {
            OpError::new(format!(
                "{}: byte offset {start}: block {}: {e}",
                self.name, self.blocks
            ))
        })?;
        let time = match &decoded {
            Decoded::Events { time } | Decoded::Json { time, .. } => *time,
        };
        if let Some(last) = self.last_time.filter(|&last| time < last) {
            events.truncate(before);
            return Err(OpError::new(format!(
                "{}: byte offset {start}: block {}: time {time} µs goes back from {last} µs",
                self.name, self.blocks
            )));
        }
        if let Err(e) = self.check_event_order(start, &events[before..]) {
            events.truncate(before);
            return Err(e);
        }
        self.last_time = Some(time);
        self.offset += 8 + len as u64;
        self.blocks += 1;
        match decoded {
            Decoded::Events { time } => {
                if self.recent_blocks.len() >= 64 {
                    self.recent_blocks.drain(..32);
                }
                self.recent_blocks.push((self.events_read, start));
                self.events_read += (events.len() - before) as u64;
                Ok(Some((time, None)))
            }
            Decoded::Json { time, payload } => Ok(Some((time, Some(payload)))),
        }
    }

    fn truncated(&mut self, offset: u64) -> Option<(u64, Option<Payload>)> {
        self.end = Some(RecordingEnd::Truncated {
            offset,
            blocks: self.blocks,
        });
        tracing::warn!(
            "{}: byte offset {offset}: recording cut off inside block {}; replayed the {} complete blocks before it",
            self.name,
            self.blocks,
            self.blocks
        );
        None
    }
}

impl<R: Read> RecordingReader<R> {
    /// An events block must not start before the previous events block's last event (within
    /// a block, `block::decode` checks): one stream of events is in time order.
    fn check_event_order(&mut self, start: u64, block: &[Event]) -> Result<(), OpError> {
        let (Some(first), Some(last)) = (block.first(), block.last()) else {
            return Ok(());
        };
        if let Some((previous, at)) = self.last_event.filter(|(t, _)| first.t < *t) {
            return Err(OpError::new(format!(
                "{}: byte offset {start}: block {}: event time {} µs goes back from {previous} µs (block at byte offset {at})",
                self.name, self.blocks, first.t
            )));
        }
        self.last_event = Some((last.t, start));
        Ok(())
    }
}

impl<R: Read> EventReader for RecordingReader<R> {
    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        if self.header.kind != "events" {
            return Err(OpError::new(format!(
                "{}: the recording holds '{}', not events",
                self.name, self.header.kind
            )));
        }
        let target = out.len() + max;
        while out.len() < target {
            if self.next_block(out)?.is_none() {
                return Ok(false);
            }
        }
        Ok(true)
    }

    fn locate(&self, index: u64) -> String {
        match self
            .recent_blocks
            .iter()
            .rev()
            .find(|(first, _)| *first <= index)
        {
            Some((first, offset)) => {
                format!(
                    "{}: block at byte offset {offset}, event {}",
                    self.name,
                    index - first
                )
            }
            None => format!("{}: event #{index}", self.name),
        }
    }

    fn resolution(&self) -> Option<Resolution> {
        Some(Resolution {
            width: self.header.width?,
            height: self.header.height?,
        })
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_full(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match input.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}
