//! Event Stream (.es): conformance with faery on fixtures, and bad input.
//!
//! The fixtures `tests/data/es_*.es` were made by `tests/fixtures/make_aedat4_es.py` with
//! faery 0.7.1 from event arrays chosen there: the DVS file by faery's
//! `events_stream_from_array(...).to_file`, the ATIS and generic files by faery's low-level
//! `es.Encoder`. The expected values below are what faery decodes (its
//! `events_stream_from_file`, which drops ATIS exposure events and turns the bottom-up ES y
//! into `height - 1 - y`; for generic, its low-level decoder and the payload x, y, p), as the
//! script printed them into `tests/data/aedat4_es_expected.json`. The sha256 is over the lines
//! `t,x,y,p\n`.

use flowgrasp_engine::replay::{EventReader, Monotonic};
use flowgrasp_engine::{Event, OpError, Resolution};
use flowgrasp_formats::aedat4::OnError;
use flowgrasp_formats::es::{EsReader, EsType};
use sha2::{Digest, Sha256};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn read_all(reader: &mut dyn EventReader) -> (Vec<Event>, Option<OpError>) {
    let mut out = Vec::new();
    loop {
        match reader.read(&mut out, 333) {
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

fn check(name: &str, count: usize, first: Event, last: Event, digest: &str) {
    let mut reader = flowgrasp_formats::open(&data(name)).unwrap();
    let (events, error) = read_all(reader.as_mut());
    assert!(error.is_none(), "{name}: {error:?}");
    assert_eq!(events.len(), count, "{name}");
    assert_eq!(events[0], first, "{name}");
    assert_eq!(events[count - 1], last, "{name}");
    assert_eq!(sha256(&events), digest, "{name}");
}

#[test]
fn dvs_fixture_decodes_like_faery() {
    check(
        "es_dvs_346x260.es",
        5000,
        Event::new(1167, 333, 185, true),
        Event::new(6_122_289, 278, 76, true),
        "8e0cbbfaed9a31163dda47840d9fc7e7526e67016431d9535f3d71e512416c26",
    );
}

#[test]
fn atis_fixture_decodes_like_faery_without_exposure_events() {
    check(
        "es_atis_64x48.es",
        2103,
        Event::new(81, 48, 39, false),
        Event::new(898_331, 54, 9, true),
        "93e2fa00a902b71f69b347a520a555d3bf85d769dda6f97a34cdb0be7388419e",
    );
    let file = std::fs::File::open(data("es_atis_64x48.es")).unwrap();
    let mut reader = EsReader::new(file, "atis.es", true, OnError::Fail).unwrap();
    read_all(&mut reader);
    assert_eq!(reader.kind(), EsType::Atis);
    assert_eq!(reader.exposures(), 3000 - 2103);
    assert_eq!(
        reader.resolution(),
        Some(Resolution {
            width: 64,
            height: 48
        })
    );
}

#[test]
fn generic_fixture_decodes_its_xyp_payloads() {
    check(
        "es_generic.es",
        1000,
        Event::new(217, 229, 274, true),
        Event::new(525_561, 388, 37, false),
        "2a8837dc1f826437a5a92c2af3c04fcc07c1454ee97fbdff2ed85e8663290b47",
    );
}

#[test]
fn info_reports_the_exact_time_span() {
    let info =
        flowgrasp_formats::tools::info(&data("es_dvs_346x260.es"), "auto", &Default::default())
            .unwrap();
    assert_eq!(info["format"], "es");
    assert_eq!(info["events"], 5000);
    assert_eq!(info["t_first_us"], 1167);
    assert_eq!(info["t_last_us"], 6_122_289);
    assert_eq!(info["width"], 346);
}

fn dvs_header(width: u16, height: u16) -> Vec<u8> {
    let mut bytes = b"Event Stream\x02\x00\x00\x01".to_vec();
    bytes.extend_from_slice(&width.to_le_bytes());
    bytes.extend_from_slice(&height.to_le_bytes());
    bytes
}

/// A DVS event: overflow bytes for long gaps, then the 5 bytes.
fn dvs_event(bytes: &mut Vec<u8>, dt: u64, x: u16, y: u16, on: bool) {
    let mut dt = dt;
    while dt >= 127 {
        bytes.push(0xff);
        dt -= 127;
    }
    bytes.push((dt as u8) << 1 | on as u8);
    bytes.extend_from_slice(&x.to_le_bytes());
    bytes.extend_from_slice(&y.to_le_bytes());
}

fn reader(
    bytes: Vec<u8>,
    on_error: OnError,
) -> Result<EsReader<std::io::Cursor<Vec<u8>>>, OpError> {
    EsReader::new(std::io::Cursor::new(bytes), "mem.es", false, on_error)
}

#[test]
fn overflow_and_reset_bytes() {
    let mut bytes = dvs_header(10, 10);
    dvs_event(&mut bytes, 5, 1, 2, true);
    bytes.extend_from_slice(&[0xfe; 5]); // reset bytes between events are ignored
    dvs_event(&mut bytes, 1000, 3, 4, false);
    let (events, error) = read_all(&mut reader(bytes, OnError::Fail).unwrap());
    assert!(error.is_none());
    assert_eq!(
        events,
        [Event::new(5, 1, 2, true), Event::new(1005, 3, 4, false)]
    );
}

#[test]
fn bad_magic_and_version_are_named() {
    let mut bytes = dvs_header(10, 10);
    bytes[0] = b'e';
    let err = reader(bytes, OnError::Fail).err().unwrap();
    assert!(
        err.message()
            .starts_with("mem.es: byte offset 0: bad magic"),
        "{err}"
    );
    let mut bytes = dvs_header(10, 10);
    bytes[12] = 1;
    let err = reader(bytes, OnError::Fail).err().unwrap();
    assert!(
        err.message().contains("version 1.0.0 is not supported"),
        "{err}"
    );
    let err = reader(b"Event Str".to_vec(), OnError::Fail).err().unwrap();
    assert!(err.message().contains("truncated"), "{err}");
}

#[test]
fn truncated_event_is_named_after_the_events_before() {
    let mut bytes = dvs_header(10, 10);
    dvs_event(&mut bytes, 5, 1, 2, true);
    dvs_event(&mut bytes, 5, 3, 4, true);
    bytes.truncate(bytes.len() - 2);
    let (events, error) = read_all(&mut reader(bytes.clone(), OnError::Fail).unwrap());
    assert_eq!(events, [Event::new(5, 1, 2, true)]);
    let error = error.unwrap();
    assert_eq!(
        error.message(),
        "mem.es: byte offset 28: the file ends inside the event that starts at byte offset 25 (truncated)"
    );
    let mut skipping = reader(bytes, OnError::Skip).unwrap();
    let (events, error) = read_all(&mut skipping);
    assert!(error.is_none());
    assert_eq!((events.len(), skipping.skipped()), (1, 1));
}

#[test]
fn coordinates_outside_the_geometry_fail_or_are_skipped() {
    let mut bytes = dvs_header(10, 10);
    dvs_event(&mut bytes, 5, 1, 2, true);
    dvs_event(&mut bytes, 5, 12, 4, true);
    dvs_event(&mut bytes, 5, 3, 3, false);
    let (events, error) = read_all(&mut reader(bytes.clone(), OnError::Fail).unwrap());
    assert_eq!(events, [Event::new(5, 1, 2, true)]);
    assert_eq!(
        error.unwrap().message(),
        "mem.es: byte offset 25: event at (12, 4) is outside the 10x10 sensor"
    );
    let mut skipping = reader(bytes, OnError::Skip).unwrap();
    let (events, _) = read_all(&mut skipping);
    assert_eq!(
        events,
        [Event::new(5, 1, 2, true), Event::new(15, 3, 3, false)]
    );
    assert_eq!(skipping.skipped(), 1);
}

#[test]
fn flip_y_follows_the_bottom_up_convention() {
    let mut bytes = dvs_header(10, 10);
    dvs_event(&mut bytes, 5, 1, 0, true);
    let mut flipped =
        EsReader::new(std::io::Cursor::new(bytes), "mem.es", true, OnError::Fail).unwrap();
    assert_eq!(read_all(&mut flipped).0, [Event::new(5, 1, 9, true)]);
}

#[test]
fn locate_names_the_byte_offset_for_the_order_check() {
    let mut bytes = dvs_header(10, 10);
    for i in 0..5 {
        dvs_event(&mut bytes, 1, i, i, true);
    }
    let mut es = reader(bytes, OnError::Fail).unwrap();
    let mut out = Vec::new();
    es.read(&mut out, 100).unwrap();
    assert_eq!(es.locate(3), "mem.es: byte offset 35");
    // ES times only move forward; the order check passes and names nothing.
    let mut checked = Vec::new();
    Monotonic::new(0).push(&out, &mut checked, &es).unwrap();
    assert_eq!(checked.len(), 5);
}

#[test]
fn generic_payloads_of_other_sizes_are_refused() {
    let mut bytes = b"Event Stream\x02\x00\x00\x00".to_vec();
    bytes.extend_from_slice(&[7, 2 << 1, 0xaa, 0xbb]); // t = 7, 2 data bytes
    let (events, error) = read_all(&mut reader(bytes, OnError::Fail).unwrap());
    assert!(events.is_empty());
    assert!(error.unwrap().message().contains("2-byte payload"));
}

mod never_panics {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn any_bytes_after_a_header(kind in 0u8..3, body in prop::collection::vec(any::<u8>(), 0..2000)) {
            let mut bytes = b"Event Stream\x02\x00\x00".to_vec();
            bytes.push(kind);
            if kind != 0 {
                bytes.extend_from_slice(&[64, 0, 48, 0]);
            }
            bytes.extend_from_slice(&body);
            for on_error in [OnError::Fail, OnError::Skip] {
                let (events, _) = read_all(&mut reader(bytes.clone(), on_error).unwrap());
                prop_assert!(events.windows(2).all(|w| w[0].t <= w[1].t));
            }
        }
    }
}
