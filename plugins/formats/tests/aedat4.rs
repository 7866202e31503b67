//! AEDAT 4.0: conformance with the reference decoders on fixtures, round trips, bad input.
//!
//! The fixtures in `tests/data/aedat4_*.aedat4` were written by dv-processing 2.0.4
//! (`MonoCameraWriter`) from the event arrays of `tests/fixtures/make_aedat4_es.py`, with an
//! IMU and a trigger stream besides the events; that script decoded them with dv-processing
//! (`MonoCameraRecording`) and with faery 0.7.1, which agree, and printed the values below
//! (also in `tests/data/aedat4_es_expected.json`): the sha256 is over the lines `t,x,y,p\n`.

use flowgrasp_engine::replay::{EventReader, EventWriter, Monotonic};
use flowgrasp_engine::{Event, OpError, Resolution};
use flowgrasp_formats::aedat4::{
    self, Aedat4Reader, Aedat4Writer, Compression, OnError, header, packet,
};
use sha2::{Digest, Sha256};
use std::io::Cursor;
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn read_all(reader: &mut dyn EventReader) -> (Vec<Event>, Option<OpError>) {
    let mut out = Vec::new();
    loop {
        match reader.read(&mut out, 777) {
            Ok(true) => {}
            Ok(false) => return (out, None),
            Err(e) => return (out, Some(e)),
        }
    }
}

fn sha256(events: &[Event]) -> String {
    let mut h = Sha256::new();
    for e in events {
        h.update(format!("{},{},{},{}\n", e.t, e.x, e.y, e.polarity as u8));
    }
    format!("{:x}", h.finalize())
}

fn memory_reader(
    bytes: Vec<u8>,
    on_error: OnError,
) -> Result<Aedat4Reader<Cursor<Vec<u8>>>, OpError> {
    Aedat4Reader::new(Cursor::new(bytes), "mem.aedat4", None, on_error)
}

const FIXTURE_SHA: &str = "beff8c0d3257b4168e7472d511405c82060d9bab3a0aecbe2c3104f234c1ad71";

#[test]
fn lz4_and_zstd_fixtures_decode_like_dv_processing_and_faery() {
    for name in ["aedat4_lz4_346x260.aedat4", "aedat4_zstd_346x260.aedat4"] {
        let mut reader = flowgrasp_formats::open(&data(name)).unwrap();
        let (events, error) = read_all(reader.as_mut());
        assert!(error.is_none(), "{name}: {error:?}");
        assert_eq!(reader.resolution(), Some(Resolution::DAVIS346));
        assert_eq!(events.len(), 20_000, "{name}");
        assert_eq!(events[0], Event::new(1_700_000_000_000_021, 0, 0, true));
        assert_eq!(
            events[19_999],
            Event::new(1_700_000_000_387_720, 345, 259, true)
        );
        assert_eq!(sha256(&events), FIXTURE_SHA, "{name}");
    }
}

#[test]
fn streams_report_lists_imu_and_triggers() {
    let report =
        aedat4::aedat4_streams(&data("aedat4_lz4_346x260.aedat4"), &Default::default()).unwrap();
    assert_eq!(report["compression"], "LZ4");
    let streams = report["streams"].as_array().unwrap();
    let types: Vec<_> = streams
        .iter()
        .map(|s| s["type"].as_str().unwrap())
        .collect();
    assert_eq!(types, ["EVTS", "IMUS", "TRIG"]);
    assert_eq!(streams[0]["elements"], 20_000);
    assert_eq!(streams[0]["packets"], 20);
    assert_eq!(streams[1]["elements"], 40);
    assert_eq!(streams[2]["elements"], 10);
    assert_eq!(report["skipped_packets"], 0);
}

#[test]
fn info_reports_the_exact_time_span() {
    let info = flowgrasp_formats::tools::info(
        &data("aedat4_zstd_346x260.aedat4"),
        "auto",
        &Default::default(),
    )
    .unwrap();
    assert_eq!(info["format"], "aedat4");
    assert_eq!(info["events"], 20_000);
    assert_eq!(info["t_first_us"], 1_700_000_000_000_021u64);
    assert_eq!(info["t_last_us"], 1_700_000_000_387_720u64);
    assert_eq!(info["width"], 346);
    // The non-event streams are reported too (merged from aedat4_streams).
    assert_eq!(info["compression"], "ZSTD");
    assert_eq!(info["streams"][1]["type"], "IMUS");
    assert_eq!(info["streams"][2]["elements"], 10);
}

fn sample_events(n: usize) -> Vec<Event> {
    (0..n as u64)
        .map(|i| {
            Event::new(
                1_000_000_000 + i * 3 / 2,
                (i % 346) as u16,
                (i * 7 % 260) as u16,
                i % 3 == 0,
            )
        })
        .collect()
}

fn write_memory(
    events: &[Event],
    compression: Compression,
    resolution: Option<Resolution>,
) -> Vec<u8> {
    let mut writer = Aedat4Writer::new(
        Cursor::new(Vec::new()),
        "mem.aedat4",
        resolution,
        compression,
    )
    .unwrap();
    writer.write(events).unwrap();
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}

#[test]
fn writer_round_trips_in_every_compression() {
    let events = sample_events(20_000);
    for compression in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let bytes = write_memory(&events, compression, None);
        let mut reader = memory_reader(bytes, OnError::Fail).unwrap();
        assert_eq!(reader.compression(), compression);
        let (back, error) = read_all(&mut reader);
        assert!(error.is_none());
        assert_eq!(back, events);
        // The resolution was computed from the events and written into the padded header.
        assert_eq!(
            reader.resolution(),
            Some(Resolution {
                width: 346,
                height: 260
            })
        );
    }
}

/// Byte offsets of every packet of an AEDAT4 file.
fn packet_offsets(bytes: &[u8]) -> Vec<usize> {
    let header = header::read(&mut &bytes[..], bytes.len() as u64).unwrap();
    let mut at = header.len as usize;
    let mut offsets = Vec::new();
    while at + 8 <= bytes.len() && header.data_table.is_none_or(|p| (at as u64) < p) {
        offsets.push(at);
        at += 8 + i32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()) as usize;
    }
    offsets
}

#[test]
fn bad_magic_is_named() {
    let mut bytes = std::fs::read(data("aedat4_lz4_346x260.aedat4")).unwrap();
    bytes[9] = b'3';
    let err = memory_reader(bytes, OnError::Fail).err().unwrap();
    assert!(
        err.message()
            .starts_with("mem.aedat4: byte offset 0: bad magic \"#!AER-DAT3.0"),
        "{err}"
    );
}

#[test]
fn truncated_file_keeps_every_complete_packet() {
    let bytes = write_memory(&sample_events(30_000), Compression::Lz4, None);
    let offsets = packet_offsets(&bytes);
    assert_eq!(offsets.len(), 4); // 8192-event packets
    let cut = offsets[2] + 100;
    let (events, error) =
        read_all(&mut memory_reader(bytes[..cut].to_vec(), OnError::Fail).unwrap());
    assert_eq!(events.len(), 2 * 8192);
    let error = error.unwrap();
    assert!(
        error.message().starts_with(&format!(
            "mem.aedat4: packet 2 at byte offset {}: packet of",
            offsets[2]
        )),
        "{error}"
    );
    assert!(error.message().contains("truncated"), "{error}");
    // Cut inside a packet header.
    let (events, error) =
        read_all(&mut memory_reader(bytes[..offsets[1] + 5].to_vec(), OnError::Fail).unwrap());
    assert_eq!(events.len(), 8192);
    assert!(
        error
            .unwrap()
            .message()
            .contains("file ends inside the packet header")
    );
    // With on_error: skip, the cut packet is counted and the rest is kept.
    let mut reader = memory_reader(bytes[..cut].to_vec(), OnError::Skip).unwrap();
    let (events, error) = read_all(&mut reader);
    assert!(error.is_none());
    assert_eq!((events.len(), reader.skipped()), (2 * 8192, 1));
}

#[test]
fn corrupt_compressed_packet_fails_or_is_skipped() {
    let events = sample_events(30_000);
    let mut bytes = write_memory(&events, Compression::Lz4, None);
    let offsets = packet_offsets(&bytes);
    // Overwrite the middle of packet 1's LZ4 frame. Without LZ4 checksums (dv-processing
    // writes none) the damage shows as bad LZ4 sequences or a flatbuffer that does not fit.
    let mid = (offsets[1] + offsets[2]) / 2;
    bytes[mid..mid + 64].fill(0xa5);
    let (got, error) = read_all(&mut memory_reader(bytes.clone(), OnError::Fail).unwrap());
    assert_eq!(got, events[..8192]);
    let error = error.unwrap();
    assert!(
        error.message().starts_with(&format!(
            "mem.aedat4: packet 1 at byte offset {}: ",
            offsets[1]
        )),
        "{error}"
    );
    let mut reader = memory_reader(bytes, OnError::Skip).unwrap();
    let (got, error) = read_all(&mut reader);
    assert!(error.is_none());
    assert_eq!(reader.skipped(), 1);
    assert_eq!(got.len(), 30_000 - 8192);
    assert_eq!(got[..8192], events[..8192]);
    assert_eq!(got[8192..], events[2 * 8192..]);
    assert!(reader.skip_report().unwrap().contains("packet 1"));
}

/// Events, error message and skip count of `bytes` read through a buffer of `capacity`
/// bytes (`None`: the `Cursor` itself, which holds the whole file).
fn read_buffered(
    bytes: &[u8],
    capacity: Option<usize>,
    on_error: OnError,
) -> (Vec<Event>, Option<String>, u64) {
    fn run<R: std::io::BufRead + std::io::Seek>(
        input: R,
        on_error: OnError,
    ) -> (Vec<Event>, Option<String>, u64) {
        let mut reader = Aedat4Reader::new(input, "mem.aedat4", None, on_error).unwrap();
        let (events, error) = read_all(&mut reader);
        let message = error.map(|e| e.message().to_owned());
        (events, message, reader.skipped())
    }
    match capacity {
        None => run(Cursor::new(bytes), on_error),
        Some(n) => run(
            std::io::BufReader::with_capacity(n, Cursor::new(bytes)),
            on_error,
        ),
    }
}

#[test]
fn input_buffer_size_changes_no_event_and_no_error() {
    // Packets are decompressed from the input's buffer when they lie wholly in it and copied
    // out otherwise; skipped packets are passed within the buffer or sought over. Every
    // buffer size, from smaller than a packet header to the whole file, must read the same.
    let events = sample_events(30_000);
    let mut files = vec![std::fs::read(data("aedat4_lz4_346x260.aedat4")).unwrap()];
    for compression in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let good = write_memory(&events, compression, None);
        let offsets = packet_offsets(&good);
        let mut bad = good.clone();
        let mid = (offsets[2] + offsets[3]) / 2;
        bad[mid..mid + 64].fill(0xa5);
        files.extend([good, bad]);
    }
    let mut errors = 0;
    for (i, bytes) in files.iter().enumerate() {
        for on_error in [OnError::Fail, OnError::Skip] {
            let whole = read_buffered(bytes, None, on_error);
            errors += whole.1.is_some() as usize;
            for capacity in [5, 100, 4096, 70_000, 1 << 20] {
                let got = read_buffered(bytes, Some(capacity), on_error);
                assert!(
                    got == whole,
                    "file {i}, {on_error:?}, {capacity}-byte buffer: {} events, {:?}, {} skipped; \
                     the whole buffer: {} events, {:?}, {} skipped",
                    got.0.len(),
                    got.1,
                    got.2,
                    whole.0.len(),
                    whole.1,
                    whole.2
                );
            }
        }
    }
    // The damaged LZ4 and Zstd packets fail (the uncompressed damage lies in event data).
    assert!(errors >= 2, "{errors} errors");
    let lz4_bad = read_buffered(&files[4], Some(4096), OnError::Fail);
    assert_eq!(lz4_bad.0, events[..2 * 8192]);
    let offset = packet_offsets(&files[4])[2];
    assert!(
        lz4_bad
            .1
            .unwrap()
            .starts_with(&format!("mem.aedat4: packet 2 at byte offset {offset}: ")),
    );
    let skipped = read_buffered(&files[4], Some(4096), OnError::Skip);
    assert_eq!((skipped.0.len(), skipped.2), (30_000 - 8192, 1));
}

#[test]
fn corrupt_zstd_packet_is_named() {
    let events = sample_events(10_000);
    let mut bytes = write_memory(&events, Compression::Zstd, None);
    let offsets = packet_offsets(&bytes);
    let at = offsets[1] + 8 + 20;
    bytes[at..at + 16].fill(0x5a);
    let (got, error) = read_all(&mut memory_reader(bytes, OnError::Fail).unwrap());
    assert_eq!(got.len(), 8192);
    assert!(error.unwrap().message().contains("packet 1 at byte offset"));
}

/// A file with an uncompressed packet whose flatbuffer bytes `patch` changes.
fn patched_packet(events: &[Event], size: (u16, u16), patch: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    let streams = vec![header::Stream {
        id: 0,
        type_id: "EVTS".into(),
        name: "events".into(),
        size: Some(size),
    }];
    let mut bytes = header::write(Compression::None, -1, &streams);
    let mut plain = Vec::new();
    packet::encode_events(events, &mut plain);
    patch(&mut plain);
    bytes.extend_from_slice(&0i32.to_le_bytes());
    bytes.extend_from_slice(&(plain.len() as i32).to_le_bytes());
    bytes.extend_from_slice(&plain);
    bytes
}

#[test]
fn flatbuffer_with_out_of_range_offsets_is_named() {
    let events = sample_events(10);
    let cases: [(&str, fn(&mut Vec<u8>), &str); 4] = [
        (
            "root offset",
            |p| p[4..8].copy_from_slice(&0xffffu32.to_le_bytes()),
            "table offset",
        ),
        (
            "vtable offset",
            |p| p[20..24].copy_from_slice(&(-1000i32).to_le_bytes()),
            "vtable offset",
        ),
        (
            "vector offset",
            |p| p[24..28].copy_from_slice(&0x7fff_0000u32.to_le_bytes()),
            "points outside",
        ),
        (
            "vector length",
            |p| p[28..32].copy_from_slice(&1_000_000u32.to_le_bytes()),
            "runs past the end",
        ),
    ];
    for (what, patch, expected) in cases {
        let bytes = patched_packet(&events, (346, 260), patch);
        let (got, error) = read_all(&mut memory_reader(bytes.clone(), OnError::Fail).unwrap());
        assert!(got.is_empty());
        let error = error.unwrap();
        assert!(
            error.message().contains("packet 0 at byte offset"),
            "{what}: {error}"
        );
        assert!(error.message().contains(expected), "{what}: {error}");
        let mut reader = memory_reader(bytes, OnError::Skip).unwrap();
        assert!(read_all(&mut reader).1.is_none());
        assert_eq!(reader.skipped(), 1);
    }
    // A wrong file identifier.
    let bytes = patched_packet(&events, (346, 260), |p| p[8..12].copy_from_slice(b"FRME"));
    let error = read_all(&mut memory_reader(bytes, OnError::Fail).unwrap())
        .1
        .unwrap();
    assert!(error.message().contains("identifier \"FRME\""), "{error}");
}

#[test]
fn coordinates_outside_the_geometry_are_named_after_the_events_before() {
    let events = vec![
        Event::new(10, 1, 1, true),
        Event::new(11, 2, 2, false),
        Event::new(12, 40, 3, true),
    ];
    let bytes = patched_packet(&events, (32, 24), |_| {});
    let (got, error) = read_all(&mut memory_reader(bytes.clone(), OnError::Fail).unwrap());
    assert_eq!(got, events[..2]);
    let error = error.unwrap();
    assert!(
        error
            .message()
            .ends_with("event 2 of the packet at (40, 3) is outside the 32x24 sensor"),
        "{error}"
    );
    assert!(
        error
            .message()
            .starts_with("mem.aedat4: packet 0 at byte offset "),
        "{error}"
    );
    let mut reader = memory_reader(bytes, OnError::Skip).unwrap();
    let (got, error) = read_all(&mut reader);
    assert!(got.is_empty() && error.is_none());
    assert_eq!(reader.skipped(), 1);
}

#[test]
fn timestamps_going_backwards_are_located_by_packet() {
    let events = vec![Event::new(100, 1, 1, true), Event::new(90, 2, 2, false)];
    let bytes = patched_packet(&events, (32, 24), |_| {});
    let mut reader = memory_reader(bytes, OnError::Fail).unwrap();
    let (got, _) = read_all(&mut reader);
    let mut order = Monotonic::new(0);
    let mut out = Vec::new();
    let error = order.push(&got, &mut out, &reader).unwrap_err();
    assert_eq!(out, events[..1]);
    assert!(
        error
            .message()
            .starts_with("mem.aedat4: packet 0 at byte offset ")
            && error
                .message()
                .contains("event 1 of the packet: timestamp 90 µs goes back from 100 µs"),
        "{error}"
    );
}

#[test]
fn convert_csv_to_aedat4_and_back_is_lossless() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("in.csv");
    let events = sample_events(5000);
    let mut text = String::from("t,x,y,p\n");
    for e in &events {
        text += &format!("{},{},{},{}\n", e.t, e.x, e.y, e.polarity as u8);
    }
    std::fs::write(&csv, text.as_bytes()).unwrap();
    let aedat = dir.path().join("mid.aedat4");
    let back = dir.path().join("back.csv");
    assert_eq!(
        flowgrasp_formats::tools::convert(&csv, "auto", &Default::default(), &aedat)
            .unwrap()
            .events,
        5000
    );
    assert_eq!(
        flowgrasp_formats::tools::convert(&aedat, "auto", &Default::default(), &back)
            .unwrap()
            .events,
        5000
    );
    assert_eq!(std::fs::read_to_string(&back).unwrap(), text);
}

mod round_trip {
    use super::*;
    use proptest::prelude::*;

    fn events() -> impl Strategy<Value = Vec<Event>> {
        (
            0u64..1 << 62,
            prop::collection::vec(
                (0u64..1000, 0u16..32768, 0u16..32768, any::<bool>()),
                0..20_000,
            ),
        )
            .prop_map(|(t0, steps)| {
                let mut t = t0;
                steps
                    .into_iter()
                    .map(|(dt, x, y, p)| {
                        t += dt;
                        Event::new(t, x, y, p)
                    })
                    .collect()
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn any_events_round_trip(events in events(), compression in 0..3usize) {
            let compression = [Compression::None, Compression::Lz4, Compression::Zstd][compression];
            let bytes = write_memory(&events, compression, None);
            let (back, error) = read_all(&mut memory_reader(bytes, OnError::Fail).unwrap());
            prop_assert!(error.is_none());
            prop_assert_eq!(back, events);
        }
    }
}
