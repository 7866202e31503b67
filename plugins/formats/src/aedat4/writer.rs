//! The AEDAT 4.0 event writer: one event stream (id 0), LZ4, Zstd or no compression.
//!
//! Packets hold up to [`PACKET_EVENTS`] events. No FileDataTable is written
//! (`dataTablePosition = -1`, which readers such as dv-processing accept by scanning the
//! packets). When the resolution is not known up front, the header is rewritten at the end
//! with the size of the events seen; its length does not change (the XML is padded).

use super::header::{self, Compression, Stream};
use super::packet;
use flowgrasp_engine::output::{AtomicOutput, Commit};
use flowgrasp_engine::replay::EventWriter;
use flowgrasp_engine::{Event, OpError, Resolution};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

/// Events per packet: 128 KiB of flatbuffer, small enough to decode with bounded memory.
pub const PACKET_EVENTS: usize = 8192;

pub struct Aedat4Writer<W: Write + Seek> {
    out: W,
    name: String,
    compression: Compression,
    resolution: Option<Resolution>,
    /// Largest x and y written, for a header without declared resolution.
    max: (u16, u16),
    pending: Vec<Event>,
    plain: Vec<u8>,
    packed: Vec<u8>,
    last_t: Option<u64>,
}

impl Aedat4Writer<BufWriter<AtomicOutput>> {
    pub fn create(
        path: &Path,
        resolution: Option<Resolution>,
        compression: Compression,
    ) -> Result<Self, OpError> {
        Aedat4Writer::new(
            BufWriter::with_capacity(1 << 20, AtomicOutput::create(path)?),
            &path.display().to_string(),
            resolution,
            compression,
        )
    }
}

fn stream(size: (u16, u16)) -> Vec<Stream> {
    vec![Stream {
        id: 0,
        type_id: "EVTS".into(),
        name: "events".into(),
        size: Some(size),
    }]
}

/// The header, padded to the length of the longest header (5-digit sizes) so that it can be
/// rewritten in place.
fn padded_header(compression: Compression, size: (u16, u16)) -> Vec<u8> {
    let longest = header::xml_len(compression, &stream((u16::MAX, u16::MAX)));
    header::write_padded(compression, -1, &stream(size), longest)
}

impl<W: Write + Seek> Aedat4Writer<W> {
    pub fn new(
        mut out: W,
        name: &str,
        resolution: Option<Resolution>,
        compression: Compression,
    ) -> Result<Self, OpError> {
        let size = resolution.map_or((0, 0), |r| (r.width, r.height));
        out.write_all(&padded_header(compression, size))
            .map_err(|e| OpError::new(format!("{name}: write: {e}")))?;
        Ok(Aedat4Writer {
            out,
            name: name.to_owned(),
            compression,
            resolution,
            max: (0, 0),
            pending: Vec::with_capacity(PACKET_EVENTS),
            plain: Vec::new(),
            packed: Vec::new(),
            last_t: None,
        })
    }

    fn io(&self, e: impl std::fmt::Display) -> OpError {
        OpError::new(format!("{}: write: {e}", self.name))
    }

    fn flush_packet(&mut self) -> Result<(), OpError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        packet::encode_events(&self.pending, &mut self.plain);
        self.pending.clear();
        packet::compress(self.compression, &self.plain, &mut self.packed)
            .map_err(|e| self.io(e))?;
        let mut head = [0u8; 8];
        head[4..].copy_from_slice(&(self.packed.len() as i32).to_le_bytes()); // stream id 0
        self.out.write_all(&head).map_err(|e| self.io(e))?;
        self.out.write_all(&self.packed).map_err(|e| self.io(e))
    }

    /// The writer's output (for tests writing to memory).
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write + Seek + Commit> EventWriter for Aedat4Writer<W> {
    fn write(&mut self, events: &[Event]) -> Result<(), OpError> {
        for e in events {
            // AEDAT4 holds signed 64-bit µs and 16-bit signed coordinates.
            if e.t > i64::MAX as u64 || e.x > i16::MAX as u16 || e.y > i16::MAX as u16 {
                return Err(OpError::new(format!(
                    "{}: event (t {}, x {}, y {}) does not fit AEDAT4 (t < 2^63, x and y < 32768)",
                    self.name, e.t, e.x, e.y
                )));
            }
            if let Some(r) = self.resolution
                && !r.contains(e.x, e.y)
            {
                return Err(OpError::new(format!(
                    "{}: event at ({}, {}) is outside the {}x{} sensor",
                    self.name, e.x, e.y, r.width, r.height
                )));
            }
            if self.last_t.is_some_and(|last| e.t < last) {
                return Err(OpError::new(format!(
                    "{}: timestamp {} µs goes back from {} µs (AEDAT4 packets are in time order)",
                    self.name,
                    e.t,
                    self.last_t.unwrap_or(0)
                )));
            }
            self.last_t = Some(e.t);
            self.max = (self.max.0.max(e.x), self.max.1.max(e.y));
            self.pending.push(*e);
            if self.pending.len() == PACKET_EVENTS {
                self.flush_packet()?;
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), OpError> {
        self.flush_packet()?;
        if self.resolution.is_none() {
            let size = (self.max.0 + 1, self.max.1 + 1);
            let head = padded_header(self.compression, size);
            self.out.seek(SeekFrom::Start(0)).map_err(|e| self.io(e))?;
            self.out.write_all(&head).map_err(|e| self.io(e))?;
            self.out.seek(SeekFrom::End(0)).map_err(|e| self.io(e))?;
        }
        self.out.commit()
    }
}
