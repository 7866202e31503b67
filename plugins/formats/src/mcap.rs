//! A streaming reader of MCAP files (mcap.dev specification, version 0): the magic
//! `\x89MCAP0\r\n`, then records `u8 opcode, u64 length, content`: 0x01 Header, 0x02 Footer
//! (`summary_start`), 0x03 Schema (`u16 id`, name, encoding, data), 0x04 Channel (`u16 id`,
//! `u16 schema_id`, topic, message_encoding, metadata), 0x05 Message (`u16 channel_id`,
//! `u32 sequence`, `u64 log_time`, `u64 publish_time`, data), 0x06 Chunk (start and end
//! time, `u64 uncompressed_size`, `u32 uncompressed_crc`, compression `""`/`lz4`/`zstd`,
//! `u64` length of records), 0x0F Data End; the others are skipped. Strings are `u32` length +
//! UTF-8. Channels come from the summary section (found through the footer) or, in files
//! without one (a recording cut short, a damaged summary), from a first linear pass over the
//! data as `mcap recover` reads it: every record up to the first damaged one counts, and the
//! damage is kept for [`MessageSource::damage`].

use crate::bag::{Message, MessageSource, Topic, normalise_type};
use crate::ros_msgs::Wire;
use flowgrasp_engine::OpError;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

pub const MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// Largest record read into memory (a chunk, uncompressed): bounds memory from size fields.
const MAX_RECORD: u64 = 1 << 30;

const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_DATA_END: u8 = 0x0F;

pub struct Mcap<R = BufReader<File>> {
    input: R,
    name: String,
    file_len: u64,
    pos: u64,
    /// End of the data section (the summary start, or the footer).
    end: u64,
    schemas: HashMap<u16, String>,
    topics: Vec<Topic>,
    channels: HashMap<u16, usize>,
    selected: Vec<bool>,
    record: Vec<u8>,
    chunk: Vec<u8>,
    chunk_pos: usize,
    chunk_offset: u64,
    in_chunk: bool,
    /// The current message's data: a range of `chunk` (or of `record` when `!in_chunk_msg`).
    current: std::ops::Range<usize>,
    current_in_chunk: bool,
    number: u64,
    /// The first damaged record found while opening, as an error line.
    damage: Option<String>,
}

/// A little-endian reader over one record's content.
struct Fields<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.data.len());
        let end = end
            .ok_or_else(|| format!("record content truncated: {n} bytes needed at {}", self.at))?;
        let bytes = &self.data[self.at..end];
        self.at = end;
        Ok(bytes)
    }
    fn u16(&mut self) -> Result<u16, String> {
        self.take(2).map(|b| u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Result<u32, String> {
        self.take(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Result<u64, String> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| "string is not UTF-8".to_string())
    }
}

/// Reads one record at `bytes[*at..]` inside a chunk: (opcode, content range).
fn record_in(bytes: &[u8], at: &mut usize) -> Result<(u8, std::ops::Range<usize>), String> {
    let mut f = Fields {
        data: bytes,
        at: *at,
    };
    let op = f.take(1)?[0];
    let len = f.u64()?;
    let start = f.at;
    let end = (start as u64)
        .checked_add(len)
        .filter(|e| *e <= bytes.len() as u64);
    let end = end.ok_or_else(|| format!("record of {len} bytes overruns the chunk"))? as usize;
    *at = end;
    Ok((op, start..end))
}

impl Mcap {
    pub fn open(path: &Path) -> Result<Mcap, OpError> {
        let name = path.display().to_string();
        let file = crate::format::open_file(path)?;
        let file_len = file
            .metadata()
            .map(|m| m.len())
            .map_err(|e| OpError::new(format!("{name}: {e}")))?;
        Mcap::from_reader(BufReader::with_capacity(1 << 20, file), &name, file_len)
    }
}

impl<R: Read + Seek> Mcap<R> {
    /// Reads from any seekable input of `file_len` bytes (`name` is used in errors).
    pub fn from_reader(input: R, name: &str, file_len: u64) -> Result<Mcap<R>, OpError> {
        let name = name.to_owned();
        let mut m = Mcap {
            input,
            name,
            file_len,
            pos: 0,
            end: file_len,
            schemas: HashMap::new(),
            topics: Vec::new(),
            channels: HashMap::new(),
            selected: Vec::new(),
            record: Vec::new(),
            chunk: Vec::new(),
            chunk_pos: 0,
            chunk_offset: 0,
            in_chunk: false,
            current: 0..0,
            current_in_chunk: false,
            number: 0,
            damage: None,
        };
        let mut magic = [0u8; 8];
        m.read_exact(&mut magic, "magic")?;
        if magic != MAGIC {
            return Err(m.error(0, "bad magic: not an MCAP file"));
        }
        let data_start = m.pos;
        let summary = m
            .summary_start()
            .filter(|s| *s >= data_start && *s < file_len);
        let from_summary = match summary {
            Some(summary) => {
                m.end = summary;
                m.seek(summary)?;
                m.scan(false)
                    .map_err(|e| m.damage = Some(e.message().to_owned()))
            }
            None => Err(()),
        };
        if from_summary.is_err() {
            m.end = file_len;
            m.seek(data_start)?;
            match m.scan(true) {
                Ok(true) => {}
                Ok(false) => {
                    let end = m.error(file_len, "truncated file: it ends without a footer");
                    m.damage.get_or_insert(end.message().to_owned());
                }
                Err(e) => m.damage = Some(e.message().to_owned()),
            }
            m.in_chunk = false;
        }
        m.seek(data_start)?;
        m.selected = vec![true; m.topics.len()];
        Ok(m)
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
        self.input.read_exact(buf).map_err(|e| match e.kind() {
            std::io::ErrorKind::UnexpectedEof => {
                self.error(at, format!("truncated file: {what} runs past the end"))
            }
            _ => self.error(at, format!("read error: {e}")),
        })?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    /// `summary_start` from the footer at the end of the file, if it is there.
    fn summary_start(&mut self) -> Option<u64> {
        let footer_at = self.file_len.checked_sub(8 + 29)?;
        self.seek(footer_at).ok()?;
        let mut footer = [0u8; 29 + 8];
        self.read_exact(&mut footer, "footer").ok()?;
        if footer[0] != OP_FOOTER || &footer[29..] != MAGIC {
            return None;
        }
        Some(u64::from_le_bytes(footer[9..17].try_into().ok()?))
    }

    /// Reads a record header: (opcode, content length), checked against the file length.
    fn record_header(&mut self) -> Result<(u8, u64), OpError> {
        let at = self.pos;
        let mut head = [0u8; 9];
        self.read_exact(&mut head, "record header")?;
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        if len > self.file_len.saturating_sub(self.pos) {
            return Err(self.error(
                at,
                format!(
                    "truncated file: {} record of {len} bytes runs past the end of the file ({} bytes)",
                    record_name(head[0]),
                    self.file_len
                ),
            ));
        }
        Ok((head[0], len))
    }

    fn read_record(&mut self, len: u64) -> Result<Vec<u8>, OpError> {
        if len > MAX_RECORD {
            return Err(self.error(
                self.pos,
                format!("record of {len} bytes is larger than the {MAX_RECORD} accepted"),
            ));
        }
        let mut buf = std::mem::take(&mut self.record);
        buf.resize(len as usize, 0);
        self.read_exact(&mut buf, "record")?;
        Ok(buf)
    }

    /// Collects schemas and channels: from the summary (`whole_file` false) or the whole data.
    /// Returns whether the footer was reached.
    fn scan(&mut self, whole_file: bool) -> Result<bool, OpError> {
        let stop = self.file_len.saturating_sub(8);
        while self.pos < stop {
            let at = self.pos;
            let (op, len) = self.record_header()?;
            match op {
                OP_SCHEMA | OP_CHANNEL => {
                    let content = self.read_record(len)?;
                    self.definition(op, &content, at)?;
                    self.record = content;
                }
                OP_CHUNK if whole_file => {
                    let content = self.read_record(len)?;
                    self.load_chunk(&content, at)?;
                    self.record = content;
                    let mut pos = 0;
                    while pos < self.chunk.len() {
                        let (op, range) = record_in(&self.chunk, &mut pos)
                            .map_err(|e| self.error(at, format!("in chunk: {e}")))?;
                        if op == OP_SCHEMA || op == OP_CHANNEL {
                            let content = self.chunk[range].to_vec();
                            self.definition(op, &content, at)?;
                        }
                    }
                    self.in_chunk = false;
                }
                OP_FOOTER => {
                    self.seek(self.pos + len)?;
                    let mut magic = [0u8; 8];
                    self.read_exact(&mut magic, "closing magic")?;
                    if magic != MAGIC {
                        return Err(self.error(self.pos - 8, "bad closing magic after the footer"));
                    }
                    return Ok(true);
                }
                OP_DATA_END if !whole_file => return Ok(false),
                _ => self.seek(self.pos + len)?,
            }
        }
        Ok(false)
    }

    /// Adds a schema or channel record.
    fn definition(&mut self, op: u8, content: &[u8], at: u64) -> Result<(), OpError> {
        let mut f = Fields {
            data: content,
            at: 0,
        };
        let bad = |e: String| {
            self.error(
                at,
                format!(
                    "bad {} record: {e}",
                    if op == OP_SCHEMA { "schema" } else { "channel" }
                ),
            )
        };
        if op == OP_SCHEMA {
            let id = f.u16().map_err(bad)?;
            let name = f.string().map_err(bad)?;
            self.schemas.insert(id, normalise_type(&name));
            return Ok(());
        }
        let id = f.u16().map_err(bad)?;
        let schema = f.u16().map_err(bad)?;
        let topic = f.string().map_err(bad)?;
        let encoding = f.string().map_err(bad)?;
        if self.channels.contains_key(&id) {
            return Ok(());
        }
        let msg_type = self.schemas.get(&schema).cloned().unwrap_or_default();
        // Only CDR channels can be decoded; others are listed under their encoding.
        let msg_type = if encoding == "cdr" {
            msg_type
        } else {
            format!("{msg_type} ({encoding})")
        };
        self.topics.push(Topic {
            name: topic,
            msg_type,
            messages: None,
        });
        self.selected.push(true);
        self.channels.insert(id, self.topics.len() - 1);
        Ok(())
    }

    /// Decompresses the records of a chunk record's content into `self.chunk`.
    fn load_chunk(&mut self, content: &[u8], at: u64) -> Result<(), OpError> {
        let mut f = Fields {
            data: content,
            at: 0,
        };
        let bad = |e: String| self.error(at, format!("bad chunk: {e}"));
        f.u64().map_err(bad)?;
        f.u64().map_err(bad)?;
        let size = f.u64().map_err(bad)?;
        let crc = f.u32().map_err(bad)?;
        let compression = f.string().map_err(bad)?;
        let len = f.u64().map_err(bad)?;
        let records = f
            .take(usize::try_from(len).unwrap_or(usize::MAX))
            .map_err(bad)?;
        if size > MAX_RECORD {
            return Err(self.error(
                at,
                format!("chunk of {size} bytes is larger than the {MAX_RECORD} accepted"),
            ));
        }
        self.chunk.clear();
        match compression.as_str() {
            "" => self.chunk.extend_from_slice(records),
            "lz4" => {
                let decoder = lz4_flex::frame::FrameDecoder::new(records);
                decoder
                    .take(size + 1)
                    .read_to_end(&mut self.chunk)
                    .map_err(|e| self.error(at, format!("corrupt lz4 chunk: {e}")))?;
            }
            "zstd" => {
                // Streamed, so memory follows the real output, not the declared size.
                let decoder = zstd::stream::read::Decoder::new(records)
                    .map_err(|e| self.error(at, format!("zstd: {e}")))?;
                decoder
                    .take(size + 1)
                    .read_to_end(&mut self.chunk)
                    .map_err(|e| self.error(at, format!("corrupt zstd chunk: {e}")))?;
            }
            other => {
                return Err(self.error(
                    at,
                    format!("chunk compression '{other}' is not supported (none, lz4, zstd)"),
                ));
            }
        }
        if self.chunk.len() as u64 != size {
            return Err(self.error(
                at,
                format!(
                    "chunk holds {} bytes, its header says {size}",
                    self.chunk.len()
                ),
            ));
        }
        if crc != 0 && crc32fast::hash(&self.chunk) != crc {
            return Err(self.error(at, "chunk CRC mismatch: corrupt chunk"));
        }
        self.chunk_pos = 0;
        self.chunk_offset = at;
        self.in_chunk = true;
        Ok(())
    }

    /// Handles a message record's content at `range` of the chunk or record buffer.
    fn message(
        &mut self,
        in_chunk: bool,
        range: std::ops::Range<usize>,
        at: u64,
    ) -> Result<Option<Message>, OpError> {
        let number = self.number;
        self.number += 1;
        let bytes = if in_chunk {
            &self.chunk[range.clone()]
        } else {
            &self.record[range.clone()]
        };
        let mut f = Fields { data: bytes, at: 0 };
        let head = (|| Ok::<_, String>((f.u16()?, f.u32()?, f.u64()?, f.u64()?)))();
        let (channel, _, log_time_ns, _) =
            head.map_err(|e| self.error(at, format!("message {number}: {e}")))?;
        let data_start = range.start + f.at;
        let Some(&topic) = self.channels.get(&channel) else {
            return Err(self.error(
                at,
                format!("message {number} names unknown channel {channel}"),
            ));
        };
        if self.selected.get(topic) != Some(&true) {
            return Ok(None);
        }
        self.current = data_start..range.end;
        self.current_in_chunk = in_chunk;
        Ok(Some(Message {
            topic,
            number,
            log_time_ns,
        }))
    }
}

/// The record kinds named in errors.
fn record_name(op: u8) -> &'static str {
    match op {
        0x01 => "header",
        OP_FOOTER => "footer",
        OP_SCHEMA => "schema",
        OP_CHANNEL => "channel",
        OP_MESSAGE => "message",
        OP_CHUNK => "chunk",
        0x07 => "message index",
        0x08 => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        0x0C => "metadata",
        0x0D => "metadata index",
        0x0E => "summary offset",
        OP_DATA_END => "data end",
        _ => "unknown",
    }
}

impl<R: Read + Seek> MessageSource for Mcap<R> {
    fn name(&self) -> &str {
        &self.name
    }

    fn wire(&self) -> Wire {
        Wire::Cdr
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
        let buf = if self.current_in_chunk {
            &self.chunk
        } else {
            &self.record
        };
        buf.get(self.current.clone()).unwrap_or(&[])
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
                let at = self.chunk_offset;
                let (op, range) = match record_in(&self.chunk, &mut self.chunk_pos) {
                    Ok(r) => r,
                    Err(e) => return Err(self.error(at, format!("in chunk: {e}"))),
                };
                match op {
                    OP_SCHEMA | OP_CHANNEL => {
                        let content = self.chunk[range].to_vec();
                        self.definition(op, &content, at)?;
                    }
                    OP_MESSAGE => {
                        if let Some(m) = self.message(true, range, at)? {
                            return Ok(Some(m));
                        }
                    }
                    _ => {}
                }
                continue;
            }
            if self.pos >= self.end.min(self.file_len.saturating_sub(8)) {
                return Ok(None);
            }
            let at = self.pos;
            let (op, len) = self.record_header()?;
            match op {
                OP_CHUNK => {
                    let content = self.read_record(len)?;
                    let loaded = self.load_chunk(&content, at);
                    self.record = content;
                    loaded?;
                }
                OP_SCHEMA | OP_CHANNEL => {
                    let content = self.read_record(len)?;
                    let added = self.definition(op, &content, at);
                    self.record = content;
                    added?;
                }
                OP_MESSAGE => {
                    self.record = self.read_record(len)?;
                    if let Some(m) = self.message(false, 0..len as usize, at)? {
                        return Ok(Some(m));
                    }
                }
                OP_DATA_END | OP_FOOTER => return Ok(None),
                _ => self.seek(self.pos + len)?,
            }
        }
    }
}
