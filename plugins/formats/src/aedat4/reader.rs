//! The streaming AEDAT 4.0 event reader: one packet in memory at a time.

use super::header::{self, Compression, Header, Stream};
use super::packet::{self, EVENT_SIZE, MAX_PACKET};
use flowgrasp_engine::replay::{Anomalies, Anomaly, EventReader};
use flowgrasp_engine::{Event, OpError, Resolution};
use std::collections::{BTreeMap, VecDeque};
use std::io::{BufRead, Seek, SeekFrom};

/// What to do with a corrupt packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnError {
    Fail,
    Skip,
}

/// Packets and elements seen per stream (events and others), and what was skipped.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct StreamCounts {
    pub packets: u64,
    pub bytes: u64,
}

/// Where the events of the packet just read went.
enum Next {
    /// Straight into the caller's batch (this many).
    Direct(usize),
    /// Into `pending`: the packet is larger than the room left in the batch.
    Pending,
    /// No more packets.
    End,
}

/// Input buffer for files: several LZ4 packets of 8192 events (about 64 KiB each), so that
/// most packets lie wholly in the buffer and are decompressed from it.
pub const FILE_BUFFER: usize = 1 << 20;

/// How far back `locate` can map an event index to its packet.
const RECENT_PACKETS: usize = 4096;

/// The input is buffered (`BufRead`): a packet that lies wholly in the input's buffer is
/// decompressed from there, without a copy. A `Cursor` over bytes is its own buffer; a file
/// wants a `BufReader` of [`FILE_BUFFER`] bytes.
pub struct Aedat4Reader<R: BufRead + Seek> {
    name: String,
    input: R,
    header: Header,
    /// The event stream read.
    stream: Stream,
    resolution: Option<Resolution>,
    on_error: OnError,
    /// Byte offset of the next packet, and where packets end.
    offset: u64,
    end: u64,
    /// Number of the next packet (all streams, 0-based).
    packet: u64,
    raw: Vec<u8>,
    /// Decompressed packet bytes (a prefix of it; the buffer only grows).
    plain: Vec<u8>,
    /// Decoded events of the current packet not yet handed out.
    pending: Vec<Event>,
    pending_at: usize,
    /// Events handed out so far.
    delivered: u64,
    /// (index of first event, packet number, byte offset) of recent event packets.
    recent: VecDeque<(u64, u64, u64)>,
    /// Packets per stream id.
    counts: BTreeMap<i32, StreamCounts>,
    /// Corrupt packets skipped (with `on_error: skip`) and a description of the first.
    skipped: u64,
    first_skip: Option<String>,
    /// What was skipped, by kind.
    anomalies: Anomalies,
    done: bool,
}

impl<R: BufRead + Seek> Aedat4Reader<R> {
    /// Opens the stream `stream_id` (or the first event stream when `None`).
    pub fn new(
        mut input: R,
        name: &str,
        stream_id: Option<i32>,
        on_error: OnError,
    ) -> Result<Self, OpError> {
        let file_len = input
            .seek(SeekFrom::End(0))
            .and_then(|len| input.seek(SeekFrom::Start(0)).map(|_| len))
            .map_err(|e| OpError::new(format!("{name}: cannot seek: {e}")))?;
        let header =
            header::read(&mut input, file_len).map_err(|e| OpError::new(format!("{name}: {e}")))?;
        let stream = match stream_id {
            Some(id) => header
                .streams
                .iter()
                .find(|s| s.id == id)
                .cloned()
                .ok_or_else(|| {
                    OpError::new(format!(
                        "{name}: no stream with id {id} (streams: {})",
                        list(&header.streams)
                    ))
                })?,
            None => header
                .streams
                .iter()
                .find(|s| s.is_events())
                .cloned()
                .ok_or_else(|| {
                    OpError::new(format!(
                        "{name}: no event stream (EVTS) in the file (streams: {})",
                        list(&header.streams)
                    ))
                })?,
        };
        if !stream.is_events() {
            return Err(OpError::new(format!(
                "{name}: stream {} is of type {}, not events (EVTS)",
                stream.id, stream.type_id
            )));
        }
        let resolution = stream
            .size
            .map(|(width, height)| Resolution { width, height });
        let end = header
            .data_table
            .filter(|&p| p >= header.len)
            .map_or(file_len, |p| p.min(file_len));
        Ok(Aedat4Reader {
            name: name.to_owned(),
            input,
            offset: header.len,
            header,
            stream,
            resolution,
            on_error,
            end,
            packet: 0,
            raw: Vec::new(),
            plain: Vec::new(),
            pending: Vec::new(),
            pending_at: 0,
            delivered: 0,
            recent: VecDeque::new(),
            counts: BTreeMap::new(),
            skipped: 0,
            first_skip: None,
            anomalies: Anomalies::default(),
            done: false,
        })
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    pub fn compression(&self) -> Compression {
        self.header.compression
    }

    /// Packets seen so far, per stream id.
    pub fn counts(&self) -> &BTreeMap<i32, StreamCounts> {
        &self.counts
    }

    /// Corrupt packets skipped so far (with `on_error: skip`).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    fn error(&self, packet: u64, offset: u64, what: &str) -> OpError {
        OpError::new(format!(
            "{}: packet {packet} at byte offset {offset}: {what}",
            self.name
        ))
    }

    /// A corrupt packet: an error, or (skip) counted, with what was `seen` in it, and
    /// passed over.
    fn corrupt(
        &mut self,
        packet: u64,
        offset: u64,
        what: &str,
        seen: &[(Anomaly, u64)],
    ) -> Result<(), OpError> {
        let error = self.error(packet, offset, what);
        match self.on_error {
            OnError::Fail => Err(error),
            OnError::Skip => {
                self.skipped += 1;
                for &(anomaly, count) in seen {
                    self.anomalies.add(anomaly, count);
                }
                self.first_skip
                    .get_or_insert_with(|| error.message().to_owned());
                Ok(())
            }
        }
    }

    fn read_bytes(&mut self, len: usize) -> std::io::Result<()> {
        self.raw.resize(len, 0);
        self.input.read_exact(&mut self.raw)
    }

    /// Passes over the next `size` bytes: within the buffer when it holds them (a seek
    /// would drop the buffer, and small packets of other streams come often).
    fn skip(&mut self, size: usize) -> std::io::Result<()> {
        if self.input.fill_buf()?.len() >= size {
            self.input.consume(size);
        } else {
            self.input.seek(SeekFrom::Current(size as i64))?;
        }
        Ok(())
    }

    /// Reads the next packet's `size` bytes: into `raw` when the file is uncompressed, else
    /// decompressed into `plain`. `Ok(Ok(n))`: the packet is `raw[..n]` resp. `plain[..n]`;
    /// `Ok(Err(what))`: corrupt compressed data.
    fn load(&mut self, size: usize) -> std::io::Result<Result<usize, String>> {
        let compression = self.header.compression;
        if compression != Compression::None {
            // From the input's buffer when the packet lies wholly in it: no copy.
            if let Some(raw) = self.input.fill_buf()?.get(..size) {
                let result = packet::decompress(compression, raw, &mut self.plain);
                self.input.consume(size);
                return Ok(result);
            }
        }
        self.read_bytes(size)?;
        Ok(match compression {
            Compression::None => Ok(size),
            _ => packet::decompress(compression, &self.raw, &mut self.plain),
        })
    }

    /// Reads packets until one yields events (into `out` when they fit in `room`, else into
    /// `pending`) or the packets end.
    fn next_packet(&mut self, out: &mut Vec<Event>, room: usize) -> Result<Next, OpError> {
        loop {
            if self.offset >= self.end {
                return Ok(Next::End);
            }
            let (number, offset) = (self.packet, self.offset);
            if self.end - offset < 8 {
                self.offset = self.end;
                self.corrupt(
                    number,
                    offset,
                    "file ends inside the packet header (truncated)",
                    &[(Anomaly::Truncated, 1)],
                )?;
                return Ok(Next::End);
            }
            let mut head = [0u8; 8];
            self.input
                .read_exact(&mut head)
                .map_err(|e| self.error(number, offset, &format!("read error: {e}")))?;
            let stream_id = i32::from_le_bytes([head[0], head[1], head[2], head[3]]);
            let size = i32::from_le_bytes([head[4], head[5], head[6], head[7]]);
            self.packet += 1;
            let available = self.end - offset - 8;
            if size < 0 || size as usize > MAX_PACKET {
                // Without a trustworthy size the next packet cannot be found: stop here.
                self.offset = self.end;
                self.corrupt(
                    number,
                    offset,
                    &format!("impossible packet size {size} (stream {stream_id})"),
                    &[(Anomaly::CorruptPacket, 1)],
                )?;
                return Ok(Next::End);
            }
            let size = size as u64;
            if size > available {
                self.offset = self.end;
                self.corrupt(
                    number,
                    offset,
                    &format!("packet of {size} bytes but only {available} remain (truncated file, stream {stream_id})"),
                    &[(Anomaly::Truncated, 1)],
                )?;
                return Ok(Next::End);
            }
            self.offset = offset + 8 + size;
            let counts = self.counts.entry(stream_id).or_default();
            counts.packets += 1;
            counts.bytes += size;
            if stream_id != self.stream.id {
                if !self.header.streams.iter().any(|s| s.id == stream_id) {
                    let what =
                        format!("unknown stream id {stream_id} (not in the header's stream list)");
                    self.skip(size as usize)
                        .map_err(|e| self.error(number, offset, &e.to_string()))?;
                    self.corrupt(number, offset, &what, &[(Anomaly::UnknownStream, 1)])?;
                    continue;
                }
                self.skip(size as usize)
                    .map_err(|e| self.error(number, offset, &e.to_string()))?;
                continue;
            }
            let loaded = self
                .load(size as usize)
                .map_err(|e| self.error(number, offset, &format!("read error: {e}")))?;
            let used = match loaded {
                Ok(n) => n,
                Err(what) => {
                    self.corrupt(number, offset, &what, &[(Anomaly::CorruptPacket, 1)])?;
                    continue;
                }
            };
            let compressed = self.header.compression != Compression::None;
            let data = if compressed {
                std::mem::take(&mut self.plain)
            } else {
                std::mem::take(&mut self.raw)
            };
            let decoded = self.decode(&data[..used], out, room, number, offset);
            if compressed {
                self.plain = data;
            } else {
                self.raw = data;
            }
            match decoded? {
                Some(next) => return Ok(next),
                None => continue,
            }
        }
    }

    /// Decodes a decompressed event packet into `out` when it fits in `room`, else into
    /// `pending`. `None`: the packet was empty or skipped.
    fn decode(
        &mut self,
        data: &[u8],
        out: &mut Vec<Event>,
        room: usize,
        number: u64,
        offset: u64,
    ) -> Result<Option<Next>, OpError> {
        let located =
            packet::flatbuffer(data, "EVTS").and_then(|body| packet::elements(body, EVENT_SIZE));
        let (bytes, count) = match located {
            Ok(found) => found,
            Err(what) => {
                self.corrupt(number, offset, &what, &[(Anomaly::CorruptPacket, 1)])?;
                return Ok(None);
            }
        };
        if count == 0 {
            return Ok(None);
        }
        let direct = count <= room;
        let before = out.len();
        let target = if direct { &mut *out } else { &mut self.pending };
        let result = packet::decode_events(bytes, self.resolution, target);
        self.note_packet(number, offset);
        match result {
            Ok(()) if direct => {
                self.delivered += count as u64;
                Ok(Some(Next::Direct(count)))
            }
            Ok(()) => Ok(Some(Next::Pending)),
            Err(bad) if self.on_error == OnError::Fail => {
                // The events before the bad one are handed out (those in `pending` by `read`).
                if direct {
                    self.delivered += bad.index as u64;
                }
                Err(self.error(number, offset, &bad.what))
            }
            Err(bad) => {
                out.truncate(before);
                self.pending.clear();
                self.recent.pop_back();
                let seen = [
                    (Anomaly::NegativeTime, bad.negative),
                    (Anomaly::OutsideGeometry, bad.outside),
                ];
                self.corrupt(number, offset, &bad.what, &seen)?;
                Ok(None)
            }
        }
    }

    fn note_packet(&mut self, number: u64, offset: u64) {
        if self.recent.len() == RECENT_PACKETS {
            self.recent.pop_front();
        }
        self.recent.push_back((self.delivered, number, offset));
    }

    /// A summary of what was skipped, for logs and `info`.
    pub fn skip_report(&self) -> Option<String> {
        self.first_skip.as_ref().map(|first| {
            format!(
                "skipped {} corrupt packet(s); the first: {first}",
                self.skipped
            )
        })
    }
}

fn list(streams: &[Stream]) -> String {
    let names: Vec<_> = streams
        .iter()
        .map(|s| format!("{} {} '{}'", s.id, s.type_id, s.name))
        .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

impl<R: BufRead + Seek> EventReader for Aedat4Reader<R> {
    fn skipped(&self) -> u64 {
        Self::skipped(self)
    }

    fn anomalies(&self) -> Anomalies {
        self.anomalies
    }

    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        let mut room = max.max(1);
        while room > 0 && !self.done {
            if self.pending_at == self.pending.len() {
                self.pending.clear();
                self.pending_at = 0;
                match self.next_packet(out, room) {
                    Ok(Next::Direct(n)) => room -= n,
                    Ok(Next::Pending) => {}
                    Ok(Next::End) => self.done = true,
                    Err(e) => {
                        // Hand out what the failing packet decoded before its bad event.
                        self.delivered += self.pending.len() as u64;
                        out.append(&mut self.pending);
                        self.done = true;
                        return Err(e);
                    }
                }
                continue;
            }
            let n = room.min(self.pending.len() - self.pending_at);
            out.extend_from_slice(&self.pending[self.pending_at..self.pending_at + n]);
            self.pending_at += n;
            self.delivered += n as u64;
            room -= n;
        }
        Ok(!self.done)
    }

    fn locate(&self, index: u64) -> String {
        let at = self.recent.partition_point(|(first, ..)| *first <= index);
        match at.checked_sub(1).and_then(|i| self.recent.get(i)) {
            Some((first, packet, offset)) => format!(
                "{}: packet {packet} at byte offset {offset} (stream {}), event {} of the packet",
                self.name,
                self.stream.id,
                index - first
            ),
            None => format!("{}: event {index}", self.name),
        }
    }

    fn resolution(&self) -> Option<Resolution> {
        self.resolution
    }
}
