//! Native recordings: record any stream, replay it in place of its producer, survive a cut
//! file, refuse a corrupt one; `info` and `convert`.

mod common;
use common::*;
use std::path::{Path, PathBuf};

/// The sample through a crop, recorded, and logged directly for comparison.
fn record_graph(fgr: &str, direct: &str) -> String {
    format!(
        "version: 1\nname: rec\nnodes:\n  - id: src\n    op: replay.text\n    params: {{ path: {sample}, batch_events: 1000 }}\n  - id: crop\n    op: filter.roi\n    inputs: {{ events: src.events }}\n    params: {{ x: 40, width: 200 }}\n  - id: win\n    op: window.tumbling\n    inputs: {{ events: crop.events }}\n    params: {{ length_us: 50000 }}\n  - id: rec\n    op: record\n    inputs: {{ in: crop.events }}\n    params: {{ path: {fgr}, width: 346, height: 260 }}\n  - id: rec_counts\n    op: record\n    inputs: {{ in: win.counts }}\n    params: {{ path: counts.fgr }}\n  - id: log\n    op: sink.jsonl\n    inputs: {{ in: crop.events }}\n    params: {{ path: {direct} }}\n  - id: log_counts\n    op: sink.jsonl\n    inputs: {{ in: win.counts }}\n    params: {{ path: counts_direct.jsonl }}\n",
        sample = std::fs::canonicalize("data/sample.txt").unwrap().display()
    )
}

fn replay_graph_native(fgr: &str, out: &str) -> String {
    format!(
        "version: 1\nname: rep\nnodes:\n  - id: src\n    op: replay.native\n    params: {{ path: {fgr} }}\n  - id: log\n    op: sink.jsonl\n    inputs: {{ in: src.out }}\n    params: {{ path: {out} }}\n  - id: n\n    op: sink.count\n    inputs: {{ in: src.out }}\n"
    )
}

fn run(dir: &Path, name: &str, graph: &str) -> std::process::Output {
    let g = write(dir, name, graph);
    flowgrasp(&["run", arg(&g)])
}

#[test]
fn a_recording_replays_byte_identically_in_place_of_its_producer() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        dir.path(),
        "rec.yaml",
        &record_graph("crop.fgr", "direct.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let out = run(
        dir.path(),
        "rep.yaml",
        &replay_graph_native("crop.fgr", "replayed.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let direct = std::fs::read(dir.path().join("direct.jsonl")).unwrap();
    let replayed = std::fs::read(dir.path().join("replayed.jsonl")).unwrap();
    assert!(direct.len() > 100_000);
    assert!(
        direct == replayed,
        "replayed events differ from the recorded stream"
    );
    assert_eq!(
        stdout(&out),
        "n: 41707 events (20851 on) in 63 records, times 47..984212 µs\n"
    );

    // A non-event stream (window counts) replays too, with its timestamps.
    let out = run(
        dir.path(),
        "rep2.yaml",
        &replay_graph_native("counts.fgr", "counts_replayed.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let direct = std::fs::read_to_string(dir.path().join("counts_direct.jsonl")).unwrap();
    let replayed = std::fs::read_to_string(dir.path().join("counts_replayed.jsonl")).unwrap();
    assert_eq!(direct.lines().count(), 20);
    assert_eq!(direct, replayed);

    let info = flowgrasp(&["info", arg(&dir.path().join("crop.fgr"))]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["format"], "native");
    assert_eq!(info["kind"], "events");
    assert_eq!(
        (info["width"].as_u64(), info["height"].as_u64()),
        (Some(346), Some(260))
    );
    assert_eq!(info["events"], 41707);
    assert_eq!(
        (info["t_first_us"].as_u64(), info["t_last_us"].as_u64()),
        (Some(733), Some(999810))
    );
}

/// Byte offsets of the blocks of a recording (after the header).
fn block_offsets(bytes: &[u8]) -> Vec<usize> {
    let header_len = u32::from_le_bytes(bytes[10..14].try_into().unwrap()) as usize;
    let mut offset = 18 + header_len;
    let mut offsets = Vec::new();
    while offset + 8 <= bytes.len() {
        offsets.push(offset);
        offset += 8 + u32::from_le_bytes(bytes[offset..offset + 4].try_into().unwrap()) as usize;
    }
    offsets
}

#[test]
fn a_cut_recording_replays_every_complete_block_and_says_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        dir.path(),
        "rec.yaml",
        &record_graph("crop.fgr", "direct.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let bytes = std::fs::read(dir.path().join("crop.fgr")).unwrap();
    let blocks = block_offsets(&bytes);
    assert_eq!(blocks.len(), 63);
    // Cut in the middle of block 10.
    let cut = blocks[10] + 100;
    std::fs::write(dir.path().join("cut.fgr"), &bytes[..cut]).unwrap();
    let out = run(
        dir.path(),
        "rep.yaml",
        &replay_graph_native("cut.fgr", "replayed.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let direct = std::fs::read_to_string(dir.path().join("direct.jsonl")).unwrap();
    let replayed = std::fs::read_to_string(dir.path().join("replayed.jsonl")).unwrap();
    let first_ten: String = direct.lines().take(10).map(|l| format!("{l}\n")).collect();
    assert!(
        replayed == first_ten,
        "replayed {} lines, not the 10 complete blocks",
        replayed.lines().count()
    );
    let cut_path = dir.path().join("cut.fgr");
    assert!(
        stderr(&out).contains(&format!(
            "{}: byte offset {}: recording cut off inside block 10; replayed the 10 complete blocks before it",
            cut_path.display(),
            blocks[10]
        )),
        "{}",
        stderr(&out)
    );
    let info: serde_json::Value =
        serde_json::from_slice(&flowgrasp(&["info", arg(&cut_path)]).stdout).unwrap();
    assert_eq!(info["truncated_at"].as_u64(), Some(blocks[10] as u64));
    assert_eq!(info["blocks"], 10);
}

#[test]
fn a_corrupt_block_is_an_error_with_its_byte_offset() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        dir.path(),
        "rec.yaml",
        &record_graph("crop.fgr", "direct.jsonl"),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let mut bytes = std::fs::read(dir.path().join("crop.fgr")).unwrap();
    let blocks = block_offsets(&bytes);
    bytes[blocks[5] + 40] ^= 0x10;
    let bad = write(dir.path(), "bad.fgr", "");
    std::fs::write(&bad, &bytes).unwrap();
    let out = run(
        dir.path(),
        "rep.yaml",
        &replay_graph_native("bad.fgr", "replayed.jsonl"),
    );
    assert_eq!(out.status.code(), Some(1));
    let replayed = dir.path().join("replayed.jsonl");
    assert!(
        stderr(&out).ends_with(&format!(
            "error: node 'src': {}: byte offset {}: block 5 checksum mismatch: corrupt block\nerror: {}: left as it was (the run failed); what was written is in {}.partial\n",
            bad.display(),
            blocks[5],
            replayed.display(),
            replayed.display()
        )),
        "{}",
        stderr(&out)
    );
    // The five blocks before the corrupt one were delivered (to the kept partial output).
    assert!(!replayed.exists());
    let partial = std::fs::read_to_string(dir.path().join("replayed.jsonl.partial")).unwrap();
    assert_eq!(partial.lines().count(), 5);

    // A length field claiming more than the limit must not allocate it.
    let mut huge = std::fs::read(dir.path().join("crop.fgr")).unwrap();
    huge[blocks[2]..blocks[2] + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(&bad, &huge).unwrap();
    let out = run(
        dir.path(),
        "rep.yaml",
        &replay_graph_native("bad.fgr", "replayed.jsonl"),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains(&format!(
            "byte offset {}: block 2 declares 4294967295 bytes",
            blocks[2]
        )),
        "{}",
        stderr(&out)
    );
}

#[test]
fn not_a_recording_is_refused_with_the_magic_it_found() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "x.fgr", "this is text, not a recording\n");
    let out = flowgrasp(&["info", arg(&bad), "--format", "native"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: byte offset 0: not a flowgrasp recording (bad magic [74, 68, 69, 73, 20, 69, 73, 20])\n",
            bad.display()
        )
    );
}

#[test]
fn convert_between_text_csv_and_native_is_lossless() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let fgr = dir.path().join("s.fgr");
    let txt = dir.path().join("back.txt");
    for (from, to) in [
        (Path::new("data/sample.txt"), &csv),
        (&csv, &fgr),
        (&fgr, &txt),
    ] {
        let out = flowgrasp(&["convert", arg(from), arg(to)]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert_eq!(
            stderr(&out),
            format!(
                "converted 63000 events: {} -> {}\n",
                from.display(),
                to.display()
            )
        );
    }
    let csv_text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        csv_text.starts_with("t,x,y,p\n47,20,158,1\n49,20,52,1\n"),
        "{}",
        &csv_text[..60]
    );
    // The text written back has 6 decimals; the events are the same.
    let original: Vec<String> = std::fs::read_to_string("data/sample.txt")
        .unwrap()
        .lines()
        .map(|l| l.replacen("000 ", " ", 1))
        .collect();
    let back: Vec<String> = std::fs::read_to_string(&txt)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(back.len(), 63000);
    assert_eq!(back, original);

    let info: serde_json::Value =
        serde_json::from_slice(&flowgrasp(&["info", "data/sample.txt"]).stdout).unwrap();
    assert_eq!(info["format"], "text");
    assert_eq!(info["events"], 63000);
    assert_eq!(
        (info["t_first_us"].as_u64(), info["t_last_us"].as_u64()),
        (Some(47), Some(999985))
    );
    assert!(info["width"].is_null() && info["height"].is_null());
}

#[test]
fn convert_of_a_malformed_file_keeps_the_old_output_and_what_came_before_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.txt", "0.1 1 1 1\n0.2 2 2 0\n0.3 x 3 1\n");
    let csv = write(dir.path(), "out.csv", "t,x,y,p\n7,7,7,1\n");
    let out = flowgrasp(&["convert", arg(&bad), arg(&csv)]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}:3: malformed event line \"0.3 x 3 1\": expected 't x y p' with t in seconds, x and y pixel numbers, p 0 or 1\nwrote the 2 events read before the error to {}.partial; {} is left as it was\n",
            bad.display(),
            csv.display(),
            csv.display()
        )
    );
    // The earlier output is intact; what was read is beside it.
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "t,x,y,p\n7,7,7,1\n");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.csv.partial")).unwrap(),
        "t,x,y,p\n100000,1,1,1\n200000,2,2,0\n"
    );
}

#[test]
fn info_of_the_shared_ros1_bag_with_reader_options() {
    let bag = "plugins/formats/tests/data/evt3_640x480_ros1.bag";
    let out = flowgrasp(&[
        "info",
        bag,
        "--opt",
        "topic=/event_camera/events",
        "--opt",
        "on_error=skip",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The reference decode of ../shared/data/events/README.md.
    assert_eq!(info["format"], "rosbag1");
    assert_eq!(
        (info["events"].as_u64(), info["on_events"].as_u64()),
        (Some(343_474), Some(125_183))
    );
    assert_eq!(
        (info["t_first_us"].as_u64(), info["t_last_us"].as_u64()),
        (Some(7_139_845), Some(9_218_023))
    );
    assert_eq!(info["skipped"], 0);

    let out = flowgrasp(&["info", bag, "--opt", "topic=/nope"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {bag}: no topic '/nope' (topics: /event_camera/events (event_camera_msgs/EventPacket))\n"
        )
    );
    let out = flowgrasp(&["info", bag, "--opt", "topic"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr(&out), "error: --opt topic: expected KEY=VALUE\n");
}

/// A recording with one valid event before a block whose CRC is valid but whose events do
/// not come in time order (`base + dts`, at block time `time`); returns the file and the
/// byte offsets of both blocks.
fn crafted_recording(
    dir: &std::path::Path,
    time: u64,
    base: u64,
    dts: &[u32],
) -> (PathBuf, usize, usize) {
    use flowgrasp::engine::recording::{Header, RecordingWriter};
    let header = Header::new("events", None, 0);
    let mut writer = RecordingWriter::new(Vec::new(), "mem", &header).unwrap();
    writer
        .write_events(&[flowgrasp::engine::Event::new(1_000, 1, 1, true)])
        .unwrap();
    let mut bytes = writer.into_inner();
    let first = 18 + u32::from_le_bytes(bytes[10..14].try_into().unwrap()) as usize;
    let offset = bytes.len();
    let n = dts.len();
    let mut body = vec![1u8];
    body.extend_from_slice(&time.to_le_bytes());
    body.extend_from_slice(&(n as u32).to_le_bytes());
    body.extend_from_slice(&base.to_le_bytes());
    for dt in dts {
        body.extend_from_slice(&dt.to_le_bytes());
    }
    body.extend(std::iter::repeat_n(0u8, 4 * n)); // x and y
    body.extend(std::iter::repeat_n(0u8, n.div_ceil(8)));
    bytes.extend_from_slice(&(body.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    bytes.extend_from_slice(&body);
    let path = dir.join("crafted.fgr");
    std::fs::write(&path, &bytes).unwrap();
    (path, first, offset)
}

#[test]
fn a_block_whose_timestamps_wrap_is_refused_by_info_convert_and_replay_naming_its_offset() {
    let dir = tempfile::tempdir().unwrap();
    let (fgr, _, offset) = crafted_recording(dir.path(), u64::MAX, u64::MAX, &[0, 5, 10]);
    let expected = format!(
        "{}: byte offset {offset}: block 1: base {} µs + 10 µs wraps past the largest timestamp",
        fgr.display(),
        u64::MAX
    );
    let out = flowgrasp(&["info", arg(&fgr)]);
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    assert_eq!(stderr(&out), format!("error: {expected}\n"));

    let csv = dir.path().join("out.csv");
    let out = flowgrasp(&["convert", arg(&fgr), arg(&csv)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).starts_with(&format!("error: {expected}\nwrote the 1 events")),
        "{}",
        stderr(&out)
    );

    let out = run(
        dir.path(),
        "rep.yaml",
        &replay_graph_native("crafted.fgr", "replayed.jsonl"),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains(&format!("error: node 'src': {expected}\n")),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_block_whose_events_go_back_or_start_before_the_last_block_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (fgr, _, offset) = crafted_recording(dir.path(), 5_000, 5_000, &[0, 7, 3]);
    let out = flowgrasp(&["info", arg(&fgr)]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: byte offset {offset}: block 1: event 2: time goes back (3 µs after the base, event 1 was 7 µs after)\n",
            fgr.display()
        )
    );
    // A block time before the first block's, 1 000 µs.
    let (fgr, _, offset) = crafted_recording(dir.path(), 500, 500, &[0, 1]);
    let out = flowgrasp(&["info", arg(&fgr)]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: byte offset {offset}: block 1: time 500 µs goes back from 1000 µs\n",
            fgr.display()
        )
    );
    // A later block time, but events before the first block's event at 1 000 µs.
    let (fgr, first, offset) = crafted_recording(dir.path(), 2_000, 500, &[0, 1]);
    let out = flowgrasp(&["info", arg(&fgr)]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: byte offset {offset}: block 1: event time 500 µs goes back from 1000 µs (block at byte offset {first})\n",
            fgr.display()
        )
    );
}
