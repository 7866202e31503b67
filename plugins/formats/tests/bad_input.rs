//! Bad input for the EVT 2.0 / EVT 3.0 and bag readers: a clear error naming the file and the
//! byte offset or message number, after every event decoded before it; `on_error: skip` goes
//! on and counts.

#[path = "common_digest.rs"]
mod common;

use common::{data, read};
use flowgrasp_engine::Event;
use flowgrasp_formats::format::{self, Options};

fn skip() -> Options {
    [("on_error".to_string(), serde_json::Value::from("skip"))]
        .into_iter()
        .collect()
}

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn evt3(words: &[u16]) -> Vec<u8> {
    let mut bytes = b"% evt 3.0\n% format EVT3;height=480;width=640\n% end\n".to_vec();
    bytes.extend(words.iter().flat_map(|w| w.to_le_bytes()));
    bytes
}

const HEADER3: usize = 51;

#[test]
fn truncated_evt3_file_keeps_every_event_and_names_the_offset() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = evt3(&[0x8001, 0x6002, 0x0005, 0x2001, 0x2002]);
    bytes.push(0x20); // half a word
    let path = write(&dir, "cut.raw", &bytes);
    let (events, err) = read(&path, "auto", &Options::new());
    assert_eq!(events.len(), 2);
    let err = err.unwrap();
    assert!(
        err.starts_with(&format!(
            "{}: byte offset {}: truncated file",
            path.display(),
            HEADER3 + 10
        )),
        "{err}"
    );
    let (events, err) = read(&path, "auto", &skip());
    assert_eq!((events.len(), err), (2, None));
}

#[test]
fn evt3_coordinates_outside_the_geometry_and_unknown_words() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        &dir,
        "x.raw",
        &evt3(&[0x8001, 0x0005, 0x2001, 0x2280, 0x2003]),
    );
    let (events, err) = read(&path, "evt3", &Options::new());
    assert_eq!(events.len(), 1);
    assert_eq!(
        err.unwrap(),
        format!(
            "{}: byte offset {}: event at x=640, y=5 outside the declared 640x480 geometry",
            path.display(),
            HEADER3 + 6
        )
    );
    let (events, err) = read(&path, "evt3", &skip());
    assert_eq!(
        (events.len(), err),
        (2, None),
        "the bad word is skipped, the next event kept"
    );

    let path = write(
        &dir,
        "u.raw",
        &evt3(&[0x8001, 0x0005, 0x2001, 0xB123, 0x2003]),
    );
    let (events, err) = read(&path, "evt3", &Options::new());
    assert_eq!(events.len(), 1);
    assert!(err.unwrap().contains(&format!(
        "byte offset {}: unknown EVT 3.0 word type 0xb",
        HEADER3 + 6
    )));
}

#[test]
fn evt2_without_geometry_and_with_bad_words() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = b"% evt 2.0\n% end\n".to_vec();
    for w in [
        0x8000_0001u32,
        0x1000_0000 | (5 << 22) | (1500 << 11) | 1000,
        0x3000_0000,
    ] {
        bytes.extend(w.to_le_bytes());
    }
    let path = write(&dir, "g.raw", &bytes);
    let reader = format::open(&path, "auto", &Options::new()).unwrap();
    assert_eq!(reader.resolution(), None);
    let (events, err) = read(&path, "auto", &Options::new());
    assert_eq!(
        events,
        vec![Event::new(69, 1500, 1000, true)],
        "no geometry: coordinates are not limited"
    );
    assert!(
        err.unwrap()
            .ends_with("byte offset 24: unknown EVT 2.0 word type 0x3 (word 0x30000000)")
    );
    let info = flowgrasp_formats::tools::info(
        &write(&dir, "ok.raw", &bytes[..24]),
        "auto",
        &Default::default(),
    )
    .unwrap();
    assert_eq!(info["width"], serde_json::Value::Null);
    assert_eq!(info["events"], 1);
}

#[test]
fn bad_magic_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(&dir, "n.raw", b"\x00\x80\x00\x60");
    let (_, err) = read(&path, "evt3", &Options::new());
    assert!(
        err.unwrap()
            .ends_with("bad magic: no `%` header lines, not a Prophesee RAW file")
    );
    let path = write(&dir, "n.bag", b"#ROSBAG V1.2\nxxxxxxxx");
    let (_, err) = read(&path, "rosbag1", &Options::new());
    assert!(err.unwrap().contains("bad magic: not a ROS 1 bag"));
    let path = write(&dir, "n.mcap", b"\x89MCAX0\r\nxxxxxxxxxxxxxxxx");
    let (_, err) = read(&path, "rosbag2", &Options::new());
    assert!(
        err.unwrap()
            .contains("bad magic: neither a rosbag2 sqlite3 (.db3) nor an MCAP file")
    );
}

#[test]
fn truncated_ros1_bag_keeps_the_events_before_the_cut() {
    let dir = tempfile::tempdir().unwrap();
    let whole = std::fs::read(data("evt3_640x480_ros1.bag")).unwrap();
    // Cut inside the second chunk: the index is lost, the first chunk's events remain.
    let path = write(&dir, "cut.bag", &whole[..1_200_000]);
    let (events, err) = read(&path, "auto", &Options::new());
    let err = err.unwrap();
    assert!(err.contains("truncated file"), "{err}");
    assert!(
        err.starts_with(&format!("{}: byte offset ", path.display())),
        "{err}"
    );
    assert!(events.len() > 100_000, "{}", events.len());
    let all = common::read_all(&data("evt3_640x480_ros1.bag"), "auto", &Options::new());
    let differ = events.iter().zip(&all).position(|(a, b)| a != b);
    assert_eq!(
        differ,
        None,
        "the events before the cut are the file's events ({} of {})",
        events.len(),
        all.len()
    );
}

#[test]
fn corrupt_mcap_chunk_is_detected_by_its_crc() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(data("evt3_ros2_subset_lz4.mcap")).unwrap();
    bytes[100_000] ^= 0xFF; // inside the first chunk's compressed data
    let path = write(&dir, "bad.mcap", &bytes);
    let (events, err) = read(&path, "auto", &Options::new());
    let err = err.unwrap();
    assert!(
        err.contains("corrupt lz4 chunk") || err.contains("CRC mismatch"),
        "{err}"
    );
    assert!(
        err.starts_with(&format!("{}: byte offset ", path.display())),
        "{err}"
    );
    assert!(events.len() < 37_571);
}

#[test]
fn corrupt_bag_message_fails_with_its_number_or_is_skipped() {
    // A ROS 2 bag whose messages carry evt3 words of an unknown type in message 3.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.db3");
    let db = rusqlite::Connection::open(&path).unwrap();
    db.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB);
         INSERT INTO topics VALUES (1, '/ev', 'event_camera_msgs/msg/EventPacket', 'cdr');",
    )
    .unwrap();
    for (i, words) in [
        [0x8001u16, 0x0001, 0x2001],
        [0x0002, 0x2002, 0x2003],
        [0x0003, 0x9000, 0x2004],
        [0x0004, 0x2005, 0x2006],
    ]
    .iter()
    .enumerate()
    {
        let payload: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let msg = cdr_packet(&payload);
        db.execute(
            "INSERT INTO messages VALUES (?1, 1, ?2, ?3)",
            rusqlite::params![i as i64 + 1, i as i64, msg],
        )
        .unwrap();
    }
    drop(db);
    let (events, err) = read(&path, "auto", &Options::new());
    assert_eq!(events.len(), 3);
    assert_eq!(
        err.unwrap(),
        format!(
            "{}: message 3 on /ev: byte 2 of its events: unknown EVT 3.0 word type 0x9 (word 0x9000)",
            path.display()
        )
    );
    let (events, err) = read(&path, "auto", &skip());
    assert_eq!(
        (events.len(), err),
        (5, None),
        "message 3 is skipped, 4 is read"
    );
}

/// A CDR EventPacket (640x480, evt3) around `events`.
fn cdr_packet(events: &[u8]) -> Vec<u8> {
    let mut b = vec![0, 1, 0, 0];
    b.extend(0u32.to_le_bytes()); // stamp.sec
    b.extend(0u32.to_le_bytes()); // stamp.nanosec
    b.extend(1u32.to_le_bytes()); // frame_id: "" with its NUL
    b.push(0);
    while (b.len() - 4) % 4 != 0 {
        b.push(0);
    }
    b.extend(480u32.to_le_bytes());
    b.extend(640u32.to_le_bytes());
    while (b.len() - 4) % 8 != 0 {
        b.push(0);
    }
    b.extend(0u64.to_le_bytes()); // seq
    b.extend(0u64.to_le_bytes()); // time_base
    b.extend(5u32.to_le_bytes());
    b.extend(b"evt3\0");
    b.push(0); // is_bigendian
    while (b.len() - 4) % 4 != 0 {
        b.push(0);
    }
    b.extend((events.len() as u32).to_le_bytes());
    b.extend(events);
    b
}
