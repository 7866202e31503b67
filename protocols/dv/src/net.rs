//! The DV network stream: what dv-processing's `dv::io::NetworkWriter` sends each client
//! over TCP or a UNIX socket, and its `NetworkReader` reads (the DV runtime's network
//! outputs and the DV GUI speak the same).
//!
//! A client receives the AEDAT 4 header without the file's version line: an `i32` (LE)
//! length and the IOHeader flatbuffer (`dataTablePosition` -1), whose `infoNode` XML names
//! one stream under `outInfo`, with its `source` (the camera name, which `NetworkReader`
//! refuses when empty) and, for events, `sizeX`/`sizeY`. Then packets exactly as in a file
//! (`i32` stream id, `i32` byte size, that many bytes of one compressed size-prefixed
//! flatbuffer) until the connection closes. There is no sequence number: a packet lost at
//! the sender cannot be seen in the stream, only as a gap in time.

use crate::header::{self, Compression, Header, Stream};
use crate::packet::{self, EVENT_SIZE, MAX_PACKET};
use flowgrasp_engine::{Event, Resolution};
use std::io::Read;

/// The stream description sent to each client when it connects: the size-prefixed
/// IOHeader of one event stream (id 0) of the given geometry.
pub fn event_description(compression: Compression, resolution: Resolution) -> Vec<u8> {
    let streams = [Stream {
        id: 0,
        type_id: "EVTS".into(),
        name: "events".into(),
        size: Some((resolution.width, resolution.height)),
    }];
    let mut bytes = header::write(compression, -1, &streams);
    bytes.drain(..header::MAGIC.len());
    bytes
}

/// One framed event packet of stream 0 (header and compressed flatbuffer), ready to send.
/// `plain` is scratch space.
pub fn event_packet(
    compression: Compression,
    events: &[Event],
    plain: &mut Vec<u8>,
) -> Result<Vec<u8>, String> {
    packet::encode_events(events, plain);
    let mut packed = Vec::new();
    packet::compress(compression, plain, &mut packed)?;
    let mut framed = Vec::with_capacity(8 + packed.len());
    framed.extend_from_slice(&0i32.to_le_bytes());
    framed.extend_from_slice(&(packed.len() as i32).to_le_bytes());
    framed.extend_from_slice(&packed);
    Ok(framed)
}

/// A packet read: its number (0-based, per connection), where it started in the stream,
/// and how many events it appended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PacketRead {
    pub number: u64,
    pub offset: u64,
    pub events: usize,
    /// The time of its last event, if it had any.
    pub last_t: Option<u64>,
}

/// A packet that could not be read. The events of the packet before the fault have been
/// appended. `resync` false: the framing is lost (or the connection broke) and no further
/// packet can be read from this connection.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PacketError {
    pub number: u64,
    pub offset: u64,
    pub what: String,
    pub resync: bool,
}

impl std::fmt::Display for PacketError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "packet {} at byte offset {}: {}",
            self.number, self.offset, self.what
        )
    }
}

/// Reads a DV network event stream: the description at [`StreamReader::new`], then one
/// packet per [`StreamReader::next`]. Events are checked as in a file (time >= 0, inside the
/// sensor) and for time order across packets, which a live stream must keep.
pub struct StreamReader<R: Read> {
    input: R,
    header: Header,
    stream: Stream,
    resolution: Option<Resolution>,
    offset: u64,
    packet: u64,
    raw: Vec<u8>,
    plain: Vec<u8>,
    last_t: Option<u64>,
}

impl<R: Read> StreamReader<R> {
    /// Reads the description. The stream read is the first one (the lowest id), as
    /// `NetworkReader` does; it must be an event stream.
    pub fn new(mut input: R) -> Result<Self, String> {
        let header = header::read_sized(&mut input, 0, u64::MAX)
            .map_err(|e| format!("stream description: {e}"))?;
        let mut streams = header.streams.clone();
        streams.sort_by_key(|s| s.id);
        let stream = streams
            .first()
            .cloned()
            .ok_or("stream description: no stream in the infoNode")?;
        if !stream.is_events() {
            return Err(format!(
                "stream description: stream {} '{}' is of type {}, not events (EVTS)",
                stream.id, stream.name, stream.type_id
            ));
        }
        Ok(StreamReader {
            input,
            offset: header.len,
            resolution: stream
                .size
                .map(|(width, height)| Resolution { width, height }),
            header,
            stream,
            packet: 0,
            raw: Vec::new(),
            plain: Vec::new(),
            last_t: None,
        })
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    pub fn stream(&self) -> &Stream {
        &self.stream
    }

    pub fn resolution(&self) -> Option<Resolution> {
        self.resolution
    }

    /// Bytes read from the connection so far.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Reads the next packet of the stream, appending its events to `out`. `Ok(None)`: the
    /// connection closed between two packets. Packets of other streams are passed over
    /// (with 0 events).
    pub fn next(&mut self, out: &mut Vec<Event>) -> Result<Option<PacketRead>, PacketError> {
        let (number, offset) = (self.packet, self.offset);
        let fail = |what: String, resync: bool| PacketError {
            number,
            offset,
            what,
            resync,
        };
        let mut head = [0u8; 8];
        match read_full(&mut self.input, &mut head) {
            Ok(0) => return Ok(None),
            Ok(8) => {}
            Ok(n) => {
                return Err(fail(
                    format!("the connection closed after {n} of the 8 bytes of the packet header"),
                    false,
                ));
            }
            Err(e) => return Err(fail(format!("read error: {e}"), false)),
        }
        let stream_id = i32::from_le_bytes([head[0], head[1], head[2], head[3]]);
        let size = i32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        self.packet += 1;
        if size < 0 || size as usize > MAX_PACKET {
            return Err(fail(
                format!(
                    "impossible packet size {size} (stream {stream_id}): not a DV stream, or out of step"
                ),
                false,
            ));
        }
        self.raw.resize(size as usize, 0);
        match read_full(&mut self.input, &mut self.raw) {
            Ok(n) if n == size as usize => {}
            Ok(n) => {
                return Err(fail(
                    format!("the connection closed after {n} of the packet's {size} bytes"),
                    false,
                ));
            }
            Err(e) => return Err(fail(format!("read error: {e}"), false)),
        }
        self.offset += 8 + size as u64;
        if stream_id != self.stream.id {
            if self.header.streams.iter().any(|s| s.id == stream_id) {
                return Ok(Some(PacketRead {
                    number,
                    offset,
                    events: 0,
                    last_t: None,
                }));
            }
            return Err(fail(
                format!(
                    "unknown stream id {stream_id} (the description has {})",
                    self.stream.id
                ),
                true,
            ));
        }
        let data: &[u8] = match self.header.compression {
            Compression::None => &self.raw,
            compression => {
                let n = packet::decompress(compression, &self.raw, &mut self.plain)
                    .map_err(|what| fail(what, true))?;
                &self.plain[..n]
            }
        };
        let (bytes, count) = packet::flatbuffer(data, "EVTS")
            .and_then(|body| packet::elements(body, EVENT_SIZE))
            .map_err(|what| fail(what, true))?;
        let start = out.len();
        if let Err(bad) = packet::decode_events(bytes, self.resolution, out) {
            self.note_last(out, start);
            return Err(fail(bad.what, true));
        }
        // Time order, within the packet and from the packet before.
        let mut last = self.last_t;
        for i in 0..out.len() - start {
            let t = out[start + i].t;
            if let Some(before) = last.filter(|&before| t < before) {
                out.truncate(start + i);
                self.note_last(out, start);
                let whence = if i == 0 {
                    "the packet before ended".to_owned()
                } else {
                    format!("event {} of the packet is", i - 1)
                };
                return Err(fail(
                    format!(
                        "event {i} of the packet at t = {t} µs goes back in time ({whence} at {before} µs)"
                    ),
                    true,
                ));
            }
            last = Some(t);
        }
        self.last_t = last;
        Ok(Some(PacketRead {
            number,
            offset,
            events: count,
            last_t: (count > 0).then_some(last).flatten(),
        }))
    }

    /// After a fault: the events kept of the packet count for the time order.
    fn note_last(&mut self, out: &[Event], start: usize) {
        if let Some(e) = out[start..].last() {
            self.last_t = Some(e.t);
        }
    }
}

/// Reads until `buf` is full or the input ends; the bytes read.
fn read_full(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match input.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stream_of(packets: &[&[Event]]) -> Vec<u8> {
        let mut bytes = event_description(Compression::Lz4, Resolution::DAVIS346);
        let mut plain = Vec::new();
        for p in packets {
            bytes.extend(event_packet(Compression::Lz4, p, &mut plain).unwrap());
        }
        bytes
    }

    #[test]
    fn a_served_stream_reads_back_packet_by_packet() {
        let a = [Event::new(10, 1, 2, true), Event::new(12, 345, 259, false)];
        let b = [Event::new(12, 3, 4, true)];
        let bytes = stream_of(&[&a, &b]);
        let mut reader = StreamReader::new(&bytes[..]).unwrap();
        assert_eq!(reader.resolution(), Some(Resolution::DAVIS346));
        let mut out = Vec::new();
        let first = reader.next(&mut out).unwrap().unwrap();
        assert_eq!((first.number, first.events, first.last_t), (0, 2, Some(12)));
        let second = reader.next(&mut out).unwrap().unwrap();
        assert_eq!((second.number, second.events), (1, 1));
        assert_eq!(reader.next(&mut out), Ok(None));
        assert_eq!(out, [&a[..], &b[..]].concat());
        assert_eq!(reader.offset(), bytes.len() as u64);
    }

    #[test]
    fn a_packet_back_in_time_is_named_and_the_events_before_it_are_kept() {
        let a = [Event::new(100, 1, 2, true)];
        let b = [Event::new(101, 1, 1, true), Event::new(99, 1, 1, true)];
        let bytes = stream_of(&[&a, &b]);
        let mut reader = StreamReader::new(&bytes[..]).unwrap();
        let mut out = Vec::new();
        reader.next(&mut out).unwrap();
        let second_at = reader.offset();
        let err = reader.next(&mut out).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "packet 1 at byte offset {second_at}: event 1 of the packet at t = 99 µs goes back in time (event 0 of the packet is at 101 µs)"
            )
        );
        assert!(err.resync);
        assert_eq!(out, vec![a[0], b[0]]);
        assert_eq!(reader.next(&mut out), Ok(None));
    }

    #[test]
    fn garbage_after_the_description_is_an_error_naming_the_packet() {
        let a = [Event::new(5, 1, 2, true)];
        let mut bytes = stream_of(&[&a]);
        let end = bytes.len() as u64;
        bytes.extend_from_slice(&[0xde, 0xad, 0xbe, 0xef, 0xff, 0xff, 0xff, 0x7f]);
        let mut reader = StreamReader::new(&bytes[..]).unwrap();
        let mut out = Vec::new();
        reader.next(&mut out).unwrap();
        let err = reader.next(&mut out).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "packet 1 at byte offset {end}: impossible packet size 2147483647 (stream -272716322): not a DV stream, or out of step"
            )
        );
        assert!(!err.resync);
        assert_eq!(out, a.to_vec());
    }

    #[test]
    fn a_connection_cut_inside_a_packet_is_an_error() {
        let a = [Event::new(5, 1, 2, true)];
        let bytes = stream_of(&[&a, &a]);
        let cut = &bytes[..bytes.len() - 3];
        let mut reader = StreamReader::new(cut).unwrap();
        let mut out = Vec::new();
        reader.next(&mut out).unwrap();
        let err = reader.next(&mut out).unwrap_err();
        assert!(err.what.starts_with("the connection closed after"), "{err}");
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn the_description_is_the_file_header_without_its_version_line() {
        let d = event_description(Compression::Zstd, Resolution::DAVIS240);
        let file = header::write(
            Compression::Zstd,
            -1,
            &[Stream {
                id: 0,
                type_id: "EVTS".into(),
                name: "events".into(),
                size: Some((240, 180)),
            }],
        );
        assert_eq!(&file[14..], &d[..]);
        let reader = StreamReader::new(&d[..]).unwrap();
        assert_eq!(reader.header().compression, Compression::Zstd);
    }
}
