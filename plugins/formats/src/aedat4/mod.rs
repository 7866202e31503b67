//! AEDAT 4.0 (iniVation DV): reader of one event stream, writer, and a stream report for
//! `info`. Spec: iniVation "AEDAT 4.0" file format documentation and the DV flatbuffer
//! schemas (`IOHeader`, `EventPacket`, `FileDataTable`).

// The wire codec is shared with the DV network nodes and the served cell's camera.
pub use flowgrasp_dv_protocol::{header, packet};
mod reader;
mod writer;

pub use header::Compression;
pub use reader::{Aedat4Reader, FILE_BUFFER, OnError, StreamCounts};
pub use writer::{Aedat4Writer, PACKET_EVENTS};

use crate::format::{Format, Options};
use flowgrasp_engine::OpError;
use flowgrasp_engine::replay::EventReader;
use flowgrasp_engine::spec::ParamSpec;
use serde_json::{Value, json};
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

pub fn format() -> Format {
    Format {
        name: "aedat4",
        source: "replay.aedat4",
        doc: "iniVation AEDAT 4.0 (DV) recording: one event stream; frames, IMU and triggers are skipped",
        extensions: &["aedat4"],
        sniff: |head| head.starts_with(header::MAGIC),
        open: |path, options| Ok(Box::new(open(path, options)?) as Box<dyn EventReader>),
        create: Some(|path, resolution| {
            Ok(Box::new(Aedat4Writer::create(
                path,
                resolution,
                Compression::Lz4,
            )?))
        }),
        params,
    }
}

/// The `on_error` parameter shared by the formats of this crate that can skip bad packets.
pub fn on_error_param() -> ParamSpec {
    ParamSpec::choice(
        "on_error",
        &["fail", "skip"],
        "fail",
        "a corrupt packet: fail with an error naming it, or skip it and count it",
    )
}

/// `on_error` from the options.
pub fn on_error(options: &Options) -> OnError {
    match options.get("on_error").and_then(|v| v.as_str()) {
        Some("skip") => OnError::Skip,
        _ => OnError::Fail,
    }
}

fn params() -> Vec<ParamSpec> {
    vec![
        ParamSpec::int(
            "stream",
            -1,
            "id of the event stream to read; -1 = the first event (EVTS) stream",
        )
        .range(-1.0, 2147483647.0),
        on_error_param(),
    ]
}

pub fn open(path: &Path, options: &Options) -> Result<Aedat4Reader<BufReader<File>>, OpError> {
    let file = BufReader::with_capacity(FILE_BUFFER, crate::format::open_file(path)?);
    let stream = options
        .get("stream")
        .and_then(|v| v.as_i64())
        .filter(|id| *id >= 0)
        .map(|id| id as i32);
    Aedat4Reader::new(file, &path.display().to_string(), stream, on_error(options))
}

/// Every stream of an AEDAT4 file, events or not, with its packet count, bytes and (when its
/// packets decode) element count, as JSON for `info`: `{"compression", "streams": [{"id",
/// "type", "name", "width", "height", "packets", "bytes", "elements"}], "skipped_packets"}`.
/// Reads every packet header; decompresses the non-event packets only to count elements.
/// `options` are the reader's (`stream`, `on_error`).
pub fn aedat4_streams(path: &Path, options: &Options) -> Result<Value, OpError> {
    let name = path.display().to_string();
    let mut reader = open(path, options)?;
    let header = reader.header().clone();
    // Count events through the reader (the event stream), other streams by walking packets.
    let mut events = Vec::new();
    let mut total = 0u64;
    loop {
        events.clear();
        let more = reader.read(&mut events, 1 << 16)?;
        total += events.len() as u64;
        if !more {
            break;
        }
    }
    let counts = reader.counts().clone();
    let elements =
        count_elements(path, &header).map_err(|e| OpError::new(format!("{name}: {e}")))?;
    let event_stream = reader
        .header()
        .streams
        .iter()
        .find(|s| s.is_events())
        .map(|s| s.id);
    let streams: Vec<Value> = header
        .streams
        .iter()
        .map(|s| {
            let c = counts.get(&s.id).cloned().unwrap_or_default();
            let n = if Some(s.id) == event_stream {
                Some(total)
            } else {
                elements.get(&s.id).copied()
            };
            json!({
                "id": s.id, "type": s.type_id, "name": s.name,
                "width": s.size.map(|z| z.0), "height": s.size.map(|z| z.1),
                "packets": c.packets, "bytes": c.bytes, "elements": n,
            })
        })
        .collect();
    Ok(
        json!({ "compression": header.compression.name(), "streams": streams, "skipped_packets": reader.skipped() }),
    )
}

/// Element counts of the non-event streams (packets that fail to decode are not counted).
fn count_elements(
    path: &Path,
    header: &header::Header,
) -> Result<std::collections::BTreeMap<i32, u64>, String> {
    use std::io::{BufReader, Read, Seek, SeekFrom};
    let file = File::open(path).map_err(|e| e.to_string())?;
    let file_len = file.metadata().map_err(|e| e.to_string())?.len();
    let end = header
        .data_table
        .filter(|&p| p >= header.len)
        .map_or(file_len, |p| p.min(file_len));
    let mut input = BufReader::new(file);
    input
        .seek(SeekFrom::Start(header.len))
        .map_err(|e| e.to_string())?;
    let (mut offset, mut counts) = (header.len, std::collections::BTreeMap::new());
    let (mut raw, mut plain) = (Vec::new(), Vec::new());
    while offset + 8 <= end {
        let mut head = [0u8; 8];
        input.read_exact(&mut head).map_err(|e| e.to_string())?;
        let id = i32::from_le_bytes([head[0], head[1], head[2], head[3]]);
        let size = i32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        if size < 0 || size as usize > packet::MAX_PACKET || offset + 8 + size as u64 > end {
            break;
        }
        offset += 8 + size as u64;
        let Some(stream) = header.streams.iter().find(|s| s.id == id && !s.is_events()) else {
            input
                .seek_relative(size as i64)
                .map_err(|e| e.to_string())?;
            continue;
        };
        raw.resize(size as usize, 0);
        input.read_exact(&mut raw).map_err(|e| e.to_string())?;
        let n = packet::decompress(header.compression, &raw, &mut plain)
            .and_then(|used| {
                packet::flatbuffer(&plain[..used], &stream.type_id).map(|b| b.to_vec())
            })
            .and_then(|body| {
                if stream.type_id == "FRME" {
                    Ok(1)
                } else {
                    packet::element_count(&body)
                }
            });
        if let Ok(n) = n {
            *counts.entry(id).or_insert(0) += n as u64;
        }
    }
    Ok(counts)
}
