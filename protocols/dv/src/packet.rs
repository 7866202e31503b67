//! AEDAT 4.0 packets: the 8-byte packet header, decompression, and the `EventPacket`
//! flatbuffer.
//!
//! After the file header come packets until the FileDataTable (or the end of the file): an
//! `i32` stream id, an `i32` byte size, then that many bytes of one size-prefixed flatbuffer,
//! compressed as a whole with the file's compression (one LZ4 frame or one Zstd frame per
//! packet). An `EventPacket` (file identifier `EVTS`) has one field, `elements: [Event]`,
//! where `struct Event { t: int64; x: int16; y: int16; on: bool }` takes 16 bytes (3 bytes of
//! padding). Timestamps are absolute microseconds.

use crate::header::Compression;
use crate::{events, flatbuf};
use flowgrasp_engine::{Event, Resolution};
use std::io::Read;

/// Largest compressed or decompressed packet accepted (dv-processing packets are a few MiB);
/// a larger size field is treated as corruption rather than allocated.
pub const MAX_PACKET: usize = 256 << 20;

/// Bytes of one `Event` struct.
pub const EVENT_SIZE: usize = 16;

/// Decompresses one packet's bytes into `out[..n]` and returns `n`. `out` is a reused
/// scratch buffer: it only grows, and its bytes past `n` mean nothing.
pub fn decompress(
    compression: Compression,
    raw: &[u8],
    out: &mut Vec<u8>,
) -> Result<usize, String> {
    let n = match compression {
        Compression::None => {
            out.clear();
            out.extend_from_slice(raw);
            raw.len()
        }
        Compression::Lz4 => crate::lz4frame::decompress(raw, out, MAX_PACKET)?,
        Compression::Zstd => zstd_decompress(raw, out)?,
    };
    if n > MAX_PACKET {
        return Err(format!("decompresses to more than {MAX_PACKET} bytes"));
    }
    Ok(n)
}

thread_local! {
    /// One Zstd context per thread, reused: creating one per packet costs as much as the
    /// packet's decompression.
    static ZSTD: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> = const { std::cell::RefCell::new(None) };
}

/// Zstd into `out[..n]`: in one call when the frame header gives its size (dv-processing
/// and flowgrasp write it), else streaming.
fn zstd_decompress(raw: &[u8], out: &mut Vec<u8>) -> Result<usize, String> {
    if let Ok(Some(size)) = zstd::zstd_safe::get_frame_content_size(raw)
        && size as usize <= MAX_PACKET
        // Do not allocate from a size field alone: a claim far beyond what the input could
        // plausibly hold goes the streaming way, which grows with the real output.
        && size as usize <= raw.len().saturating_mul(32).saturating_add(1 << 16)
    {
        let size = size as usize;
        if out.len() < size {
            out.resize(size, 0);
        }
        let fast = ZSTD.with(|cell| {
            let mut context = cell.borrow_mut();
            if context.is_none() {
                *context = zstd::bulk::Decompressor::new().ok();
            }
            context
                .as_mut()
                .map(|c| c.decompress_to_buffer(raw, &mut out[..size]))
        });
        if let Some(Ok(n)) = fast {
            return Ok(n);
        }
    }
    out.clear();
    zstd::stream::read::Decoder::with_buffer(raw)
        .and_then(|decoder| decoder.take(MAX_PACKET as u64 + 1).read_to_end(out))
        .map_err(|e| format!("corrupt ZSTD data: {e}"))
}

/// The flatbuffer inside a decompressed packet (without its size prefix), checking the
/// size prefix and the file identifier.
pub fn flatbuffer<'a>(data: &'a [u8], type_id: &str) -> Result<&'a [u8], String> {
    let size =
        flatbuf::u32_at(data, 0).ok_or("packet shorter than its flatbuffer size prefix")? as usize;
    let body = data.get(4..4usize.saturating_add(size)).ok_or_else(|| {
        format!(
            "flatbuffer size prefix {size} exceeds the {}-byte packet",
            data.len()
        )
    })?;
    let id = flatbuf::identifier(body).unwrap_or(b"");
    if id != type_id.as_bytes() {
        return Err(format!(
            "flatbuffer identifier {:?} is not the stream's {type_id}",
            String::from_utf8_lossy(id)
        ));
    }
    Ok(body)
}

/// The `elements` vector of a packet flatbuffer: raw bytes of the structs and their count.
pub fn elements(body: &[u8], elem_size: usize) -> Result<(&[u8], usize), String> {
    let table = flatbuf::root(body)?;
    Ok(table.vector(0, elem_size)?.unwrap_or((&[], 0)))
}

/// Number of elements of a non-event packet (any vector in field 0), for `info`.
pub fn element_count(body: &[u8]) -> Result<usize, String> {
    let table = flatbuf::root(body)?;
    Ok(table.vector(0, 0)?.map_or(0, |(_, n)| n))
}

/// A bad event inside a packet.
pub struct BadEvent {
    /// Index of the event within the packet.
    pub index: usize,
    pub what: String,
    /// Events of the whole packet with a negative timestamp, and (of the others) at
    /// coordinates outside the sensor.
    pub negative: u64,
    pub outside: u64,
}

/// Decodes the Event structs of `bytes` into `out`, checking timestamps (>= 0) and
/// coordinates (inside `resolution`, when known). On a bad event, `out` has the events
/// before it.
pub fn decode_events(
    bytes: &[u8],
    resolution: Option<Resolution>,
    out: &mut Vec<Event>,
) -> Result<(), BadEvent> {
    let limit = i16::MAX as u32 + 1;
    let (w, h) = resolution.map_or((limit, limit), |r| (r.width as u32, r.height as u32));
    let start = out.len();
    let (structs, _) = bytes.as_chunks::<EVENT_SIZE>();
    if events::append_checked(structs, w, h, out) {
        return Ok(());
    }
    // Rare: find the first bad event again to say which and why, and count them all.
    let decoded = &out[start..];
    let index = decoded
        .iter()
        .position(|e| !events::valid(e, w, h))
        .unwrap_or(0);
    let negative = decoded.iter().filter(|e| e.t > i64::MAX as u64).count() as u64;
    let bad = decoded.iter().filter(|e| !events::valid(e, w, h)).count() as u64;
    let e = out[start + index];
    out.truncate(start + index);
    let what = if e.t > i64::MAX as u64 {
        format!(
            "event {index} of the packet has a negative timestamp {}",
            e.t as i64
        )
    } else {
        format!(
            "event {index} of the packet at ({}, {}) is outside the {w}x{h} sensor",
            e.x as i16, e.y as i16
        )
    };
    Err(BadEvent {
        index,
        what,
        negative,
        outside: bad - negative,
    })
}

/// Encodes events as one size-prefixed `EventPacket` flatbuffer, laid out as dv-processing
/// lays it out (vector data 8-byte aligned from the start of the size prefix).
pub fn encode_events(events: &[Event], out: &mut Vec<u8>) {
    out.clear();
    let body = 28 + EVENT_SIZE * events.len();
    out.reserve(4 + body);
    out.extend_from_slice(&(body as u32).to_le_bytes());
    out.extend_from_slice(&16u32.to_le_bytes()); // root table at 16
    out.extend_from_slice(b"EVTS");
    out.extend_from_slice(&[0, 0]);
    for v in [6u16, 8, 4] {
        out.extend_from_slice(&v.to_le_bytes()); // vtable: 6 bytes, table 8 bytes, field 0 at +4
    }
    out.extend_from_slice(&6i32.to_le_bytes()); // table at 16 -> vtable at 10
    out.extend_from_slice(&4u32.to_le_bytes()); // elements at 20 + 4 = 24
    out.extend_from_slice(&(events.len() as u32).to_le_bytes());
    for e in events {
        out.extend_from_slice(&(e.t as i64).to_le_bytes());
        out.extend_from_slice(&(e.x as i16).to_le_bytes());
        out.extend_from_slice(&(e.y as i16).to_le_bytes());
        out.extend_from_slice(&[e.polarity as u8, 0, 0, 0]);
    }
}

/// Compresses one packet with the file's compression.
pub fn compress(compression: Compression, data: &[u8], out: &mut Vec<u8>) -> Result<(), String> {
    out.clear();
    match compression {
        Compression::None => out.extend_from_slice(data),
        Compression::Lz4 => {
            // One independent 256 KiB block holds a whole 128 KiB packet: the fast decode path.
            let info = lz4_flex::frame::FrameInfo::new()
                .block_mode(lz4_flex::frame::BlockMode::Independent)
                .block_size(lz4_flex::frame::BlockSize::Max256KB);
            let mut encoder =
                lz4_flex::frame::FrameEncoder::with_frame_info(info, std::mem::take(out));
            std::io::Write::write_all(&mut encoder, data).map_err(|e| e.to_string())?;
            *out = encoder.finish().map_err(|e| e.to_string())?;
        }
        Compression::Zstd => {
            *out = zstd::bulk::compress(data, 3).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_then_decode_in_every_compression() {
        let events = vec![
            Event::new(1_700_000_000_000_000, 1, 2, true),
            Event::new(1_700_000_000_000_005, 3, 4, false),
        ];
        let mut packet = Vec::new();
        encode_events(&events, &mut packet);
        for compression in [Compression::None, Compression::Lz4, Compression::Zstd] {
            let (mut raw, mut plain) = (Vec::new(), Vec::new());
            compress(compression, &packet, &mut raw).unwrap();
            let n = decompress(compression, &raw, &mut plain).unwrap();
            let body = flatbuffer(&plain[..n], "EVTS").unwrap();
            let (bytes, count) = elements(body, EVENT_SIZE).unwrap();
            assert_eq!(count, 2);
            let mut out = Vec::new();
            assert!(
                decode_events(
                    bytes,
                    Some(Resolution {
                        width: 5,
                        height: 5
                    }),
                    &mut out
                )
                .is_ok()
            );
            assert_eq!(out, events);
        }
    }

    #[test]
    fn coordinates_outside_the_sensor_keep_the_events_before_and_all_are_counted() {
        let events = vec![
            Event::new(1, 1, 2, true),
            Event::new(2, 9, 4, false),
            Event::new(3, 1, 1, false),
            Event::new(-7i64 as u64, 1, 1, false),
            Event::new(4, 7, 7, false),
        ];
        let mut packet = Vec::new();
        encode_events(&events, &mut packet);
        let body = flatbuffer(&packet, "EVTS").unwrap();
        let (bytes, _) = elements(body, EVENT_SIZE).unwrap();
        let mut out = Vec::new();
        let bad = decode_events(
            bytes,
            Some(Resolution {
                width: 5,
                height: 5,
            }),
            &mut out,
        )
        .err()
        .unwrap();
        assert_eq!((bad.index, out.len()), (1, 1));
        assert_eq!((bad.negative, bad.outside), (1, 2));
        assert_eq!(
            bad.what,
            "event 1 of the packet at (9, 4) is outside the 5x5 sensor"
        );
    }

    #[test]
    fn corrupt_lz4_is_an_error() {
        let mut raw = Vec::new();
        compress(Compression::Lz4, &[7u8; 1000], &mut raw).unwrap();
        let n = raw.len();
        raw[n / 2] ^= 0xff;
        raw.truncate(n - 3);
        let mut out = Vec::new();
        assert!(decompress(Compression::Lz4, &raw, &mut out).is_err());
    }
}
