//! Truncated containers keep what is intact (issue 16 item 3): an MCAP file, a ROS 1 bag and
//! a ROS 2 `.db3` cut at several points deliver exactly the first events of the whole file's
//! decode, then end with an error line naming the byte offset and how much was read; damage
//! past the messages (index, summary, footer) loses no event and is kept as a warning.

#[path = "common_digest.rs"]
mod common;

use common::data;
use flowgrasp_engine::Event;
use flowgrasp_formats::format::Options;
use std::path::{Path, PathBuf};

const MCAP: &str = "evt3_ros2_subset_lz4.mcap";
const BAG: &str = "evt3_640x480_ros1.bag";
const DB3: &str = "evt3_640x480_ros2/test_events_1.db3";
const TOPIC: &str = "/event_camera/events";
const TOPICS: &str = "/event_camera/events (event_camera_msgs/EventPacket)";

/// Reads until the end or an error: (events, error message).
fn read(path: &Path) -> (Vec<Event>, Option<String>) {
    common::read(path, "auto", &Options::new())
}

/// The first `len` bytes of a fixture, as a file of the same name in `dir`.
fn cut(dir: &tempfile::TempDir, name: &str, len: usize) -> PathBuf {
    let whole = std::fs::read(data(name)).unwrap();
    assert!(len < whole.len());
    let file = Path::new(name).file_name().unwrap();
    let path = dir
        .path()
        .join(format!("cut_{len}_{}", file.to_string_lossy()));
    std::fs::write(&path, &whole[..len]).unwrap();
    path
}

/// Asserts that `events` are the first events of the whole fixture's decode.
fn assert_prefix(events: &[Event], whole: &[Event]) {
    assert!(events.len() <= whole.len());
    assert!(
        events == &whole[..events.len()],
        "the events read are the file's first {} events",
        events.len()
    );
}

fn damage(path: &Path) -> Option<String> {
    flowgrasp_formats::bag::open(path).unwrap().damage()
}

#[test]
fn mcap_cut_in_its_footer_or_summary_keeps_every_event_and_names_the_damage() {
    let dir = tempfile::tempdir().unwrap();
    let whole = common::read_all(&data(MCAP), "auto", &Options::new());
    assert_eq!(whole.len(), 37_571);
    // The file's records: 2 chunks, Data End at 285 607, the summary from 285 620 (a schema
    // record of 181 bytes first), the footer at 286 251 and the closing magic at 286 280.
    for (len, what) in [
        (
            286_287,
            "byte offset 286280: truncated file: closing magic runs past the end",
        ),
        (
            286_260,
            "byte offset 286251: truncated file: footer record of 20 bytes runs past the end of the file (286260 bytes)",
        ),
        (
            285_700,
            "byte offset 285620: truncated file: schema record of 181 bytes runs past the end of the file (285700 bytes)",
        ),
    ] {
        let path = cut(&dir, MCAP, len);
        let (events, err) = read(&path);
        assert_eq!((events.len(), err), (whole.len(), None), "cut at {len}");
        assert_prefix(&events, &whole);
        assert_eq!(damage(&path), Some(format!("{}: {what}", path.display())));
    }
}

#[test]
fn mcap_cut_inside_a_chunk_keeps_the_chunks_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let whole = common::read_all(&data(MCAP), "auto", &Options::new());
    // The second chunk (33 960 bytes at 251 399) is cut; the first chunk's 106 messages (its
    // message index record has 106 entries) remain. 283 425 bytes is 99 % of the file.
    for len in [260_000, 283_425, 285_359] {
        let path = cut(&dir, MCAP, len);
        let (events, err) = read(&path);
        assert_eq!(events.len(), 32_985, "cut at {len}");
        assert_prefix(&events, &whole);
        assert_eq!(
            err.unwrap(),
            format!(
                "{}: byte offset 251399: truncated file: chunk record of 33960 bytes runs past the end of the file ({len} bytes); read before it: 106 messages, 32985 events on {TOPIC}; topics: {TOPICS}",
                path.display()
            )
        );
    }
}

#[test]
fn mcap_cut_in_its_first_chunk_names_the_damage_where_the_topics_stop() {
    let dir = tempfile::tempdir().unwrap();
    let path = cut(&dir, MCAP, 100_000);
    let (events, err) = read(&path);
    assert!(events.is_empty());
    let name = path.display();
    assert_eq!(
        err.unwrap(),
        format!(
            "{name}: no topic of events (event_camera_msgs/EventPacket or dvs_msgs/EventArray); topics: none; the topics stop at {name}: byte offset 41: truncated file: chunk record of 249638 bytes runs past the end of the file (100000 bytes)"
        )
    );
}

#[test]
fn ros1_bag_cut_inside_its_index_keeps_every_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let whole = common::read_all(&data(BAG), "auto", &Options::new());
    assert_eq!(whole.len(), 343_474);
    // The index starts at 2 315 444 (a connection record), then 3 chunk info records, the
    // last one at 2 316 928 of 116 bytes.
    for (len, what) in [
        (
            2_317_043,
            "byte offset 2316928: truncated file: chunk info record data of 8 bytes runs past the end of the file (2317043 bytes)",
        ),
        (
            2_316_000,
            "byte offset 2315444: truncated file: connection record data of 1193 bytes runs past the end of the file (2316000 bytes)",
        ),
    ] {
        let path = cut(&dir, BAG, len);
        let (events, err) = read(&path);
        assert_eq!((events.len(), err), (whole.len(), None), "cut at {len}");
        assert_prefix(&events, &whole);
        assert_eq!(damage(&path), Some(format!("{}: {what}", path.display())));
    }
}

#[test]
fn ros1_bag_cut_inside_a_chunk_keeps_the_chunks_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let whole = common::read_all(&data(BAG), "auto", &Options::new());
    // Chunks at 4 117 (240 messages), 797 605 (109) and 1 586 788 (168), by their index
    // data records; 2 293 873 bytes is 99 % of the file.
    for (len, chunk, size, messages, count) in [
        (1_200_000, 797_605, 787_771, 240, 108_703),
        (2_293_873, 1_586_788, 726_536, 349, 236_116),
    ] {
        let path = cut(&dir, BAG, len);
        let (events, err) = read(&path);
        assert_eq!(events.len(), count, "cut at {len}");
        assert_prefix(&events, &whole);
        assert_eq!(
            err.unwrap(),
            format!(
                "{}: byte offset {chunk}: truncated file: chunk record data of {size} bytes runs past the end of the file ({len} bytes); read before it: {messages} messages, {} events on {TOPIC}; topics: {TOPICS}",
                path.display(),
                events.len()
            )
        );
    }
}

#[test]
fn db3_cut_anywhere_keeps_the_rows_before_the_damaged_page() {
    let dir = tempfile::tempdir().unwrap();
    let whole = common::read_all(&data(DB3), "auto", &Options::new());
    assert_eq!(whole.len(), 343_474);
    let declared = "the 2920448 bytes its header declares (713 pages of 4096)";
    // 2 891 243 bytes is 99 % of the file. The rows stop at the first page that is not
    // whole (the last row's leaf page, for a cut of 1 byte): python's sqlite3 module, reading
    // one row per query by id from the whole pages, stops after the same ids.
    for (len, after, messages, count) in [
        (2_920_447, "after message id 516", 516, 343_177),
        (2_891_243, "after message id 509", 509, 340_755),
        (2_000_000, "after message id 346", 346, 230_323),
        (1_000_000, "after message id 222", 222, 86_560),
        (30_000, "before the first message", 0, 0),
    ] {
        let path = cut(&dir, DB3, len);
        let (events, err) = read(&path);
        assert_prefix(&events, &whole);
        assert_eq!(
            err.unwrap(),
            format!(
                "{}: byte offset {len}: truncated file: {len} of {declared}; sqlite: database disk image is malformed {after}; read before it: {messages} messages, {count} events on {TOPIC}; topics: {TOPICS}",
                path.display(),
            )
        );
        assert_eq!(events.len(), count, "cut at {len}");
    }
    // The copies of the whole pages are gone once the readers are.
    let own = format!("flowgrasp-{}-", std::process::id());
    let left: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(&own))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// A copy of the `.db3` fixture changed by `sql`.
fn changed_db3(dir: &tempfile::TempDir, name: &str, sql: &str) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::copy(data(DB3), &path).unwrap();
    let db = rusqlite::Connection::open(&path).unwrap();
    db.execute_batch(sql).unwrap();
    path
}

#[test]
fn db3_messages_naming_no_topic_are_counted_and_left_out() {
    let dir = tempfile::tempdir().unwrap();
    // Messages 100, 200, ..., 500 name topic 7, which the topics table lacks.
    let orphans = changed_db3(
        &dir,
        "orphans.db3",
        "UPDATE messages SET topic_id = 7 WHERE id % 100 = 0",
    );
    let without = changed_db3(
        &dir,
        "without.db3",
        "DELETE FROM messages WHERE id % 100 = 0",
    );
    let (events, err) = read(&orphans);
    assert_eq!(err, None);
    let expected = common::read_all(&without, "auto", &Options::new());
    assert!(expected.len() < 343_474);
    assert!(events == expected, "as if the 5 messages were not there");
    let info = flowgrasp_formats::tools::info(&orphans, "auto", &Options::new()).unwrap();
    assert_eq!(info["messages_without_topic"], 5);
    assert_eq!(info["events"], expected.len() as u64);
    let info = flowgrasp_formats::tools::info(&data(DB3), "auto", &Options::new()).unwrap();
    assert_eq!(info["messages_without_topic"], 0);
}

#[test]
fn db3_messages_out_of_time_order_end_the_stream_with_their_ids() {
    let dir = tempfile::tempdir().unwrap();
    let path = changed_db3(
        &dir,
        "order.db3",
        "UPDATE messages SET timestamp = timestamp - 1000000000 WHERE id = 300",
    );
    let db = rusqlite::Connection::open(&path).unwrap();
    let time = |id: i64| -> i64 {
        db.query_row("SELECT timestamp FROM messages WHERE id = ?1", [id], |r| {
            r.get(0)
        })
        .unwrap()
    };
    let whole = common::read_all(&data(DB3), "auto", &Options::new());
    let (events, err) = read(&path);
    assert_prefix(&events, &whole);
    assert_eq!(
        err.unwrap(),
        format!(
            "{}: message id 300 on {TOPIC} has timestamp {} ns, before message id 299's {} ns: messages out of time order are not supported; read before it: 299 messages, {} events on {TOPIC}; topics: {TOPICS}",
            path.display(),
            time(300),
            time(299),
            events.len()
        )
    );
}
