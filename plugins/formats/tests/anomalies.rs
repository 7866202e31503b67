//! `info`'s anomaly counts: crafted damaged EVT 2.0, EVT 3.0 and AEDAT4 files with known
//! counts, and zero on every undamaged fixture (whose decodes the conformance tests compare
//! with faery, dv-processing and the ROS tools event for event).

#[path = "common_digest.rs"]
mod common;

use common::{data, read_all};
use flowgrasp_engine::Event;
use flowgrasp_formats::aedat4::{Compression, header, packet};
use flowgrasp_formats::format::Options;
use flowgrasp_formats::prophesee_header;
use flowgrasp_formats::tools;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

fn skip() -> Options {
    [("on_error".to_string(), Value::from("skip"))]
        .into_iter()
        .collect()
}

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// The `anomalies` object `info` should report.
fn anomalies(
    time_backwards: u64,
    outside_geometry: u64,
    negative_times: u64,
    unknown_word_types: u64,
    unknown_streams: u64,
    corrupt_packets: u64,
    truncated: u64,
) -> Value {
    json!({
        "time_backwards": time_backwards,
        "outside_geometry": outside_geometry,
        "negative_times": negative_times,
        "unknown_word_types": unknown_word_types,
        "unknown_streams": unknown_streams,
        "corrupt_packets": corrupt_packets,
        "truncated": truncated,
    })
}

fn info(path: &Path, options: &Options) -> Value {
    tools::info(path, "auto", options).unwrap()
}

fn none() -> Value {
    anomalies(0, 0, 0, 0, 0, 0, 0)
}

#[test]
fn undamaged_fixtures_report_no_anomaly() {
    for (file, events) in [
        ("faery_evt3_640x480.raw", 112_639),
        ("faery_evt2_640x480.raw", 112_639),
        ("aedat4_lz4_346x260.aedat4", 20_000),
        ("aedat4_zstd_346x260.aedat4", 20_000),
        ("es_dvs_346x260.es", 5_000),
        ("evt3_640x480_ros1.bag", 343_474),
        ("evt3_ros2_subset_zstd.mcap", 37_571),
    ] {
        let info = info(&data(file), &Options::new());
        assert_eq!(info["events"], events, "{file}");
        assert_eq!(info["anomalies"], none(), "{file}");
        assert_eq!(info["skipped"], 0, "{file}");
    }
}

const EVT3_HEADER: &[u8] = b"% evt 3.0\n% format EVT3;height=480;width=640\n% end\n";

fn evt3(words: &[u16]) -> Vec<u8> {
    let mut bytes = EVT3_HEADER.to_vec();
    bytes.extend(words.iter().flat_map(|w| w.to_le_bytes()));
    bytes
}

/// Valid EVT 3.0 words whose time goes back twice: a smaller TIME_LOW under the same
/// TIME_HIGH, and a TIME_HIGH one step back (not a wrap).
const EVT3_BACKWARDS: [u16; 15] = [
    0x8001, 0x0005, 0x2001, // t 4096
    0x6100, 0x2002, // 4352
    0x6050, 0x2003, // 4176: back
    0x8000, 0x2004, // 0: back
    0x6001, 0x3010, 0x4005, // two events at 1
    0x8003, 0x2005, 0x2806, // two at 12288
];

#[test]
fn evt3_time_going_back_is_counted_and_decodes_with_success() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(&dir, "back.raw", &evt3(&EVT3_BACKWARDS));
    let info = info(&path, &Options::new());
    assert_eq!(info["events"], 8);
    assert_eq!(
        (info["t_first_us"].as_u64(), info["t_last_us"].as_u64()),
        (Some(4096), Some(12288))
    );
    assert_eq!(info["anomalies"], anomalies(2, 0, 0, 0, 0, 0, 0));
}

#[test]
fn evt3_words_skipped_are_counted_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    let mut words = EVT3_BACKWARDS.to_vec();
    words.extend([
        0x9000, // unknown type
        0x2280, // x = 640: outside
        0xB123, // unknown type
        0x327C, 0x4010, // VECT_12 at x = 636 + 4 = 640: outside
        0x2007, // a good event
    ]);
    let mut bytes = evt3(&words);
    bytes.push(0x20); // half a word at the end
    let path = write(&dir, "damaged.raw", &bytes);
    let info = info(&path, &skip());
    assert_eq!(info["events"], 9);
    assert_eq!(info["skipped"], 5);
    assert_eq!(info["anomalies"], anomalies(2, 2, 0, 2, 0, 0, 1));
    // Without skip, info stops at the first of them.
    let err = tools::info(&path, "auto", &Options::new()).unwrap_err();
    assert_eq!(
        err.message(),
        format!(
            "{}: byte offset {}: unknown EVT 3.0 word type 0x9 (word 0x9000)",
            path.display(),
            EVT3_HEADER.len() + 2 * EVT3_BACKWARDS.len()
        )
    );
}

#[test]
fn unknown_words_in_the_evt3_fixture_are_counted_and_lose_no_event() {
    let dir = tempfile::tempdir().unwrap();
    let whole = std::fs::read(data("faery_evt3_640x480.raw")).unwrap();
    let (raw_header, _) = prophesee_header::read(&mut &whole[..], "fixture").unwrap();
    // Halfway through the words, at a word boundary.
    let middle = raw_header.len + (whole.len() - raw_header.len) / 4 * 2;
    let (header, words) = whole.split_at(middle);
    let mut damaged = header.to_vec();
    damaged.extend([0x00, 0x90, 0x34, 0xC2]); // words 0x9000 and 0xC234
    damaged.extend_from_slice(words);
    let path = write(&dir, "damaged.raw", &damaged);
    let info = info(&path, &skip());
    assert_eq!(info["anomalies"], anomalies(0, 0, 0, 2, 0, 0, 0));
    assert_eq!(info["skipped"], 2);
    assert_eq!(
        read_all(&path, "auto", &skip()),
        read_all(&data("faery_evt3_640x480.raw"), "auto", &Options::new())
    );
}

fn cd(on: bool, t_low: u32, x: u32, y: u32) -> u32 {
    ((on as u32) << 28) | (t_low << 22) | (x << 11) | y
}

#[test]
fn evt2_anomalies_are_counted_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = b"% evt 2.0\n% format EVT2;height=480;width=640\n% end\n".to_vec();
    let words = [
        0x8000_0002,
        cd(true, 3, 5, 6),   // t 131
        cd(false, 1, 5, 6),  // 129: back
        0x8000_0001,         // a step back, not a wrap
        cd(true, 0, 1, 1),   // 64: back
        0x5000_0000,         // unknown type
        cd(true, 0, 640, 1), // outside
        0x3000_0000,         // unknown type
        cd(true, 0, 1, 480), // outside
        0x8000_0005,
        cd(true, 0, 2, 2), // 320
    ];
    bytes.extend(words.iter().flat_map(|w| w.to_le_bytes()));
    bytes.extend([0, 0]); // half a word
    let path = write(&dir, "damaged.raw", &bytes);
    let info = info(&path, &skip());
    assert_eq!(info["format"], "evt2");
    assert_eq!(info["events"], 4);
    assert_eq!(info["skipped"], 5);
    assert_eq!(info["anomalies"], anomalies(2, 2, 0, 2, 0, 0, 1));
}

/// An uncompressed AEDAT4 file of one 32x24 event stream (id 0) and the given packets.
fn aedat4(packets: &[(i32, Vec<u8>)]) -> Vec<u8> {
    let streams = [header::Stream {
        id: 0,
        type_id: "EVTS".into(),
        name: "events".into(),
        size: Some((32, 24)),
    }];
    let mut bytes = header::write(Compression::None, -1, &streams);
    for (stream, packet) in packets {
        bytes.extend_from_slice(&stream.to_le_bytes());
        bytes.extend_from_slice(&(packet.len() as i32).to_le_bytes());
        bytes.extend_from_slice(packet);
    }
    bytes
}

fn events_packet(events: &[(i64, u16, u16)]) -> Vec<u8> {
    let events: Vec<_> = events
        .iter()
        .map(|&(t, x, y)| Event::new(t as u64, x, y, true))
        .collect();
    let mut bytes = Vec::new();
    packet::encode_events(&events, &mut bytes);
    bytes
}

#[test]
fn aedat4_anomalies_are_counted_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    let mut wrong_type = events_packet(&[(60, 1, 1)]);
    wrong_type[8..12].copy_from_slice(b"FRME");
    let mut bytes = aedat4(&[
        (0, events_packet(&[(10, 1, 1), (20, 2, 2), (30, 3, 3)])),
        (0, events_packet(&[(25, 1, 1), (26, 2, 2), (40, 3, 3)])), // 25: back
        (7, vec![0; 16]), // a stream the header does not list
        // Dropped whole: two events outside 32x24, one with a negative time.
        (
            0,
            events_packet(&[(50, 1, 1), (51, 40, 1), (-1, 1, 1), (52, 1, 30)]),
        ),
        (0, wrong_type),                               // corrupt
        (0, events_packet(&[(35, 1, 1), (45, 2, 2)])), // 35: back
    ]);
    // A last packet cut short.
    bytes.extend_from_slice(&0i32.to_le_bytes());
    bytes.extend_from_slice(&100i32.to_le_bytes());
    bytes.extend_from_slice(&[0; 10]);
    let path = write(&dir, "damaged.aedat4", &bytes);
    let info = info(&path, &skip());
    assert_eq!(info["format"], "aedat4");
    assert_eq!(info["events"], 8);
    // Four packets skipped (unknown stream, bad events, corrupt, cut); time going back is
    // no reason to skip.
    assert_eq!(info["skipped"], 4);
    assert_eq!(info["skipped_packets"], 4);
    assert_eq!(info["anomalies"], anomalies(2, 2, 1, 0, 1, 1, 1));
}
