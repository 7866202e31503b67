//! ROS 1 bags (format 2.0, ROS wiki "Bags/Format/2.0"): `#ROSBAG V2.0\n`, then records of
//! `u32 header length, header fields (u32 length, name=value), u32 data length, data`.
//! Record `op`s: 0x03 bag header (`index_pos`), 0x05 chunk (`compression`, `size`; its data
//! holds connection and message records), 0x07 connection (`conn`, `topic`; data: the
//! connection header with `type`), 0x02 message (`conn`, `time`), 0x04 index and 0x06 chunk
//! info (skipped).
//!
//! Chunks may be uncompressed, lz4 (LZ4 frame format) or bz2. Messages stream in file order,
//! one chunk in memory at a time; the connection records of the
//! index (at `index_pos`) give the topics before streaming. Without a usable index (a
//! recording cut short, a damaged index), a first pass over the chunks from the start finds
//! the connections, as `rosbag reindex` does; it stops at the first damaged record, which
//! [`MessageSource::damage`] then names.

use crate::bag::{Message, MessageSource, Topic, normalise_type};
use crate::ros_msgs::Wire;
use flowgrasp_engine::OpError;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
/// Largest record header, and largest uncompressed chunk, accepted (bounds memory).
const MAX_HEADER: u32 = 1 << 20;
const MAX_CHUNK: u64 = 1 << 30;

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// A ROS 1 bag read as a stream of messages.
pub struct Bag1<R = BufReader<File>> {
    input: R,
    name: String,
    file_len: u64,
    /// File offset of the next top-level record.
    pos: u64,
    /// End of the chunk area (the index position), or the file length.
    end: u64,
    topics: Vec<Topic>,
    /// Connection id to topic index.
    connections: HashMap<u32, usize>,
    selected: Vec<bool>,
    chunk: Vec<u8>,
    scratch: Vec<u8>,
    /// Next record inside `chunk`, and the file offset of the chunk record.
    chunk_pos: usize,
    chunk_offset: u64,
    in_chunk: bool,
    /// Data of a message outside a chunk.
    record: Vec<u8>,
    /// The current message's bytes: a range of `chunk`, or `record` when `None`.
    current: Option<std::ops::Range<usize>>,
    number: u64,
    /// The first damaged record found while opening, as an error line.
    damage: Option<String>,
}

/// One record's header fields and where its data is.
struct Record {
    fields: Fields,
    data_len: u32,
}

impl Record {
    fn field(&self, name: &[u8]) -> Option<&[u8]> {
        self.fields
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_slice())
    }
    fn op(&self) -> Option<u8> {
        self.field(b"op").and_then(|v| v.first().copied())
    }
    fn u32(&self, name: &[u8]) -> Option<u32> {
        self.field(name)
            .and_then(|v| v.try_into().ok())
            .map(u32::from_le_bytes)
    }
    fn u64(&self, name: &[u8]) -> Option<u64> {
        self.field(name)
            .and_then(|v| v.try_into().ok())
            .map(u64::from_le_bytes)
    }
}

/// Header fields as (name, value) pairs.
type Fields = Vec<(Vec<u8>, Vec<u8>)>;

fn parse_fields(header: &[u8]) -> Result<Fields, String> {
    let mut fields = Vec::new();
    let mut at = 0;
    while at < header.len() {
        let len = header
            .get(at..at + 4)
            .ok_or("truncated header field length")?;
        let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]) as usize;
        let field = header
            .get(at + 4..at + 4 + len)
            .ok_or_else(|| format!("header field of {len} bytes overruns the header"))?;
        let eq = field
            .iter()
            .position(|b| *b == b'=')
            .ok_or("header field without '='")?;
        fields.push((field[..eq].to_vec(), field[eq + 1..].to_vec()));
        at += 4 + len;
    }
    Ok(fields)
}

/// Reads one record at `bytes[*at..]` (inside a chunk): (fields, data range).
fn record_in(bytes: &[u8], at: &mut usize) -> Result<(Record, std::ops::Range<usize>), String> {
    let read_u32 = |pos: usize| -> Result<u32, String> {
        bytes
            .get(pos..pos + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or_else(|| "truncated record".into())
    };
    let header_len = read_u32(*at)? as usize;
    let header = bytes
        .get(*at + 4..*at + 4 + header_len)
        .ok_or("record header overruns the chunk")?;
    let fields = parse_fields(header)?;
    let data_at = *at + 4 + header_len;
    let data_len = read_u32(data_at)?;
    let data = data_at + 4..data_at + 4 + data_len as usize;
    if data.end > bytes.len() {
        return Err(format!(
            "record data of {data_len} bytes overruns the chunk"
        ));
    }
    *at = data.end;
    Ok((Record { fields, data_len }, data))
}

impl Bag1 {
    pub fn open(path: &Path) -> Result<Bag1, OpError> {
        let name = path.display().to_string();
        let file = crate::format::open_file(path)?;
        let file_len = file
            .metadata()
            .map(|m| m.len())
            .map_err(|e| OpError::new(format!("{name}: {e}")))?;
        Bag1::from_reader(BufReader::with_capacity(1 << 20, file), &name, file_len)
    }
}

impl<R: Read + Seek> Bag1<R> {
    /// Reads from any seekable input of `file_len` bytes (`name` is used in errors).
    pub fn from_reader(input: R, name: &str, file_len: u64) -> Result<Bag1<R>, OpError> {
        let name = name.to_owned();
        let mut bag = Bag1 {
            input,
            name,
            file_len,
            pos: 0,
            end: file_len,
            topics: Vec::new(),
            connections: HashMap::new(),
            selected: Vec::new(),
            chunk: Vec::new(),
            scratch: Vec::new(),
            chunk_pos: 0,
            chunk_offset: 0,
            in_chunk: false,
            record: Vec::new(),
            current: None,
            number: 0,
            damage: None,
        };
        let mut magic = [0u8; 13];
        bag.input
            .read_exact(&mut magic)
            .map_err(|_| bag.error(0, "file shorter than the ROS bag magic"))?;
        if magic != MAGIC {
            return Err(bag.error(0, "bad magic: not a ROS 1 bag (expected '#ROSBAG V2.0')"));
        }
        bag.pos = 13;
        let header = bag.read_record_header()?;
        if header.op() != Some(OP_BAG_HEADER) {
            return Err(bag.error(13, "the first record is not the bag header"));
        }
        let index_pos = header.u64(b"index_pos").unwrap_or(0);
        bag.skip_data(header.data_len)?;
        let data_start = bag.pos;
        let indexed = index_pos >= data_start && index_pos < file_len;
        if indexed {
            // The chunks end where the index starts, whether or not the index is whole.
            bag.end = index_pos;
            if let Err(e) = bag.read_index(index_pos) {
                bag.damage = Some(e.message().to_owned());
                // The topics then come from the chunks alone, in the order they appear.
                bag.topics.clear();
                bag.connections.clear();
            }
        }
        if !indexed || bag.damage.is_some() {
            // Streaming reports damage among the chunks where the events stop.
            if let Err(e) = bag.scan_connections(data_start) {
                bag.damage.get_or_insert(e.message().to_owned());
            }
            bag.in_chunk = false;
        }
        bag.seek(data_start)?;
        bag.selected = vec![true; bag.topics.len()];
        Ok(bag)
    }

    fn error(&self, offset: u64, what: impl std::fmt::Display) -> OpError {
        OpError::new(format!("{}: byte offset {offset}: {what}", self.name))
    }

    fn seek(&mut self, pos: u64) -> Result<(), OpError> {
        self.input
            .seek(SeekFrom::Start(pos))
            .map_err(|e| self.error(pos, format!("seek: {e}")))?;
        self.pos = pos;
        Ok(())
    }

    fn read_exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), OpError> {
        let at = self.pos;
        self.input.read_exact(buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                self.error(
                    at,
                    format!(
                        "truncated file: {what} of {} bytes runs past the end",
                        buf.len()
                    ),
                )
            } else {
                self.error(at, format!("read error: {e}"))
            }
        })?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    fn read_u32(&mut self, what: &str) -> Result<u32, OpError> {
        let mut b = [0u8; 4];
        self.read_exact(&mut b, what)?;
        Ok(u32::from_le_bytes(b))
    }

    fn read_record_header(&mut self) -> Result<Record, OpError> {
        let at = self.pos;
        let header_len = self.read_u32("record header length")?;
        if header_len > MAX_HEADER || self.pos + header_len as u64 > self.file_len {
            return Err(self.error(
                at,
                format!(
                    "record header length {header_len} is past the end of the file or too large"
                ),
            ));
        }
        let mut header = vec![0u8; header_len as usize];
        self.read_exact(&mut header, "record header")?;
        let fields = parse_fields(&header).map_err(|e| self.error(at, e))?;
        let data_len = self.read_u32("record data length")?;
        if self.pos + data_len as u64 > self.file_len {
            return Err(self.error(
                at,
                format!(
                    "truncated file: {} record data of {data_len} bytes runs past the end of the file ({} bytes)",
                    record_name(fields.iter().find(|(k, _)| k == b"op").and_then(|(_, v)| v.first().copied())),
                    self.file_len
                ),
            ));
        }
        Ok(Record { fields, data_len })
    }

    fn read_data(&mut self, len: u32) -> Result<Vec<u8>, OpError> {
        let mut data = vec![0u8; len as usize];
        self.read_exact(&mut data, "record data")?;
        Ok(data)
    }

    fn skip_data(&mut self, len: u32) -> Result<(), OpError> {
        let to = self.pos + len as u64;
        self.seek(to)
    }

    fn add_connection(&mut self, record: &Record, data: &[u8]) -> Result<(), OpError> {
        let Some(conn) = record.u32(b"conn") else {
            return Ok(());
        };
        if self.connections.contains_key(&conn) {
            return Ok(());
        }
        let fields = parse_fields(data)
            .map_err(|e| self.error(self.pos, format!("connection header: {e}")))?;
        let get = |k: &[u8]| {
            fields
                .iter()
                .find(|(n, _)| n == k)
                .map(|(_, v)| String::from_utf8_lossy(v).into_owned())
        };
        let topic = record
            .field(b"topic")
            .map(|v| String::from_utf8_lossy(v).into_owned())
            .or_else(|| get(b"topic"));
        let topic = topic.unwrap_or_default();
        let msg_type = normalise_type(&get(b"type").unwrap_or_default());
        let index = match self
            .topics
            .iter()
            .position(|t| t.name == topic && t.msg_type == msg_type)
        {
            Some(i) => i,
            None => {
                self.topics.push(Topic {
                    name: topic,
                    msg_type,
                    messages: None,
                });
                self.selected.push(true);
                self.topics.len() - 1
            }
        };
        self.connections.insert(conn, index);
        Ok(())
    }

    /// The connections of the index at `index_pos`.
    fn read_index(&mut self, index_pos: u64) -> Result<(), OpError> {
        self.seek(index_pos)?;
        while self.pos < self.file_len {
            let record = self.read_record_header()?;
            if record.op() == Some(OP_CONNECTION) {
                let data = self.read_data(record.data_len)?;
                self.add_connection(&record, &data)?;
            } else {
                self.skip_data(record.data_len)?;
            }
        }
        Ok(())
    }

    /// The connections of the records and chunks from `from` to the end of the chunks.
    fn scan_connections(&mut self, from: u64) -> Result<(), OpError> {
        self.seek(from)?;
        while self.pos < self.end {
            let at = self.pos;
            let record = self.read_record_header()?;
            match record.op() {
                Some(OP_CONNECTION) => {
                    let data = self.read_data(record.data_len)?;
                    self.add_connection(&record, &data)?;
                }
                Some(OP_CHUNK) => {
                    self.load_chunk(&record, at)?;
                    let mut pos = 0;
                    while pos < self.chunk.len() {
                        let (inner, range) = record_in(&self.chunk, &mut pos)
                            .map_err(|e| self.error(at, format!("in chunk: {e}")))?;
                        if inner.op() == Some(OP_CONNECTION) {
                            let data = self.chunk[range].to_vec();
                            self.add_connection(&inner, &data)?;
                        }
                    }
                }
                _ => self.skip_data(record.data_len)?,
            }
        }
        Ok(())
    }

    /// Reads and decompresses the data of a chunk record into `self.chunk`.
    fn load_chunk(&mut self, record: &Record, at: u64) -> Result<(), OpError> {
        let compression = record.field(b"compression").unwrap_or(b"none").to_vec();
        let size = record.u32(b"size").unwrap_or(record.data_len) as u64;
        if size > MAX_CHUNK {
            return Err(self.error(
                at,
                format!("chunk of {size} bytes is larger than the {MAX_CHUNK} accepted"),
            ));
        }
        let mut raw = std::mem::take(&mut self.scratch);
        raw.resize(record.data_len as usize, 0);
        self.read_exact(&mut raw, "chunk data")?;
        match compression.as_slice() {
            b"none" => std::mem::swap(&mut self.chunk, &mut raw),
            b"lz4" => {
                self.chunk.clear();
                let decoder = lz4_flex::frame::FrameDecoder::new(raw.as_slice());
                decoder
                    .take(size + 1)
                    .read_to_end(&mut self.chunk)
                    .map_err(|e| self.error(at, format!("corrupt lz4 chunk: {e}")))?;
                if self.chunk.len() as u64 != size {
                    return Err(self.error(
                        at,
                        format!(
                            "lz4 chunk holds {} bytes, its header says {size}",
                            self.chunk.len()
                        ),
                    ));
                }
            }
            b"bz2" => {
                self.chunk.clear();
                let decoder = bzip2::read::BzDecoder::new(raw.as_slice());
                decoder
                    .take(size + 1)
                    .read_to_end(&mut self.chunk)
                    .map_err(|e| self.error(at, format!("corrupt bz2 chunk: {e}")))?;
                if self.chunk.len() as u64 != size {
                    return Err(self.error(
                        at,
                        format!(
                            "bz2 chunk holds {} bytes, its header says {size}",
                            self.chunk.len()
                        ),
                    ));
                }
            }
            other => {
                return Err(self.error(
                    at,
                    format!(
                        "chunk compression '{}' is not supported (none, lz4, bz2)",
                        String::from_utf8_lossy(other)
                    ),
                ));
            }
        }
        self.scratch = raw;
        self.chunk_pos = 0;
        self.chunk_offset = at;
        self.in_chunk = true;
        Ok(())
    }
}

impl<R: Read + Seek> MessageSource for Bag1<R> {
    fn name(&self) -> &str {
        &self.name
    }

    fn wire(&self) -> Wire {
        Wire::Ros1
    }

    fn topics(&self) -> &[Topic] {
        &self.topics
    }

    fn select(&mut self, topics: &[usize]) {
        self.selected = (0..self.topics.len())
            .map(|i| topics.contains(&i))
            .collect();
    }

    fn data(&self) -> &[u8] {
        match &self.current {
            Some(range) => &self.chunk[range.clone()],
            None => &self.record,
        }
    }

    fn damage(&self) -> Option<String> {
        self.damage.clone()
    }

    fn next(&mut self) -> Result<Option<Message>, OpError> {
        loop {
            if self.in_chunk {
                if self.chunk_pos >= self.chunk.len() {
                    self.in_chunk = false;
                    continue;
                }
                let (record, range) = record_in(&self.chunk, &mut self.chunk_pos)
                    .map_err(|e| self.error(self.chunk_offset, format!("in chunk: {e}")))?;
                match record.op() {
                    Some(OP_CONNECTION) => {
                        let data = self.chunk[range].to_vec();
                        self.add_connection(&record, &data)?;
                    }
                    Some(OP_MESSAGE) => {
                        let number = self.number;
                        self.number += 1;
                        let topic = record
                            .u32(b"conn")
                            .and_then(|c| self.connections.get(&c).copied());
                        let Some(topic) = topic else {
                            return Err(self.error(
                                self.chunk_offset,
                                format!("message {number} names an unknown connection"),
                            ));
                        };
                        if self.selected.get(topic) == Some(&true) {
                            let log_time_ns = record.u64(b"time").map_or(0, ros1_time_ns);
                            self.current = Some(range);
                            return Ok(Some(Message {
                                topic,
                                number,
                                log_time_ns,
                            }));
                        }
                    }
                    _ => {}
                }
                continue;
            }
            if self.pos >= self.end {
                return Ok(None);
            }
            let at = self.pos;
            let record = self.read_record_header()?;
            match record.op() {
                Some(OP_CHUNK) => self.load_chunk(&record, at)?,
                Some(OP_CONNECTION) => {
                    let data = self.read_data(record.data_len)?;
                    self.add_connection(&record, &data)?;
                }
                Some(OP_MESSAGE) => {
                    let number = self.number;
                    self.number += 1;
                    let topic = record
                        .u32(b"conn")
                        .and_then(|c| self.connections.get(&c).copied());
                    let Some(topic) = topic else {
                        return Err(
                            self.error(at, format!("message {number} names an unknown connection"))
                        );
                    };
                    let mut data = std::mem::take(&mut self.record);
                    data.resize(record.data_len as usize, 0);
                    self.read_exact(&mut data, "message data")?;
                    self.record = data;
                    if self.selected.get(topic) == Some(&true) {
                        let log_time_ns = record.u64(b"time").map_or(0, ros1_time_ns);
                        self.current = None;
                        return Ok(Some(Message {
                            topic,
                            number,
                            log_time_ns,
                        }));
                    }
                }
                _ => self.skip_data(record.data_len)?,
            }
        }
    }
}

/// The record kinds named in errors.
fn record_name(op: Option<u8>) -> &'static str {
    match op {
        Some(OP_MESSAGE) => "message",
        Some(OP_BAG_HEADER) => "bag header",
        Some(0x04) => "index data",
        Some(OP_CHUNK) => "chunk",
        Some(0x06) => "chunk info",
        Some(OP_CONNECTION) => "connection",
        _ => "unknown",
    }
}

/// A ROS 1 `time` field (u32 s, u32 ns, little-endian in one u64) in ns.
fn ros1_time_ns(raw: u64) -> u64 {
    (raw & 0xFFFF_FFFF) * 1_000_000_000 + (raw >> 32)
}

/// The `rosbag1` format: events from a ROS 1 bag.
pub fn format() -> crate::format::Format {
    crate::format::Format {
        name: "rosbag1",
        source: "replay.rosbag1",
        doc: "ROS 1 bag: events of an event_camera_msgs/EventPacket (evt3, mono) or dvs_msgs/EventArray topic",
        extensions: &["bag"],
        sniff: |head| head.starts_with(MAGIC),
        open: |path, options| {
            let bag = Bag1::open(path)?;
            Ok(Box::new(crate::bag_events::BagEventReader::new(
                Box::new(bag),
                options,
            )?))
        },
        create: None,
        params: crate::bag_events::params,
    }
}
