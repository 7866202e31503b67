//! Recordings give back exactly what was written: events batch for batch, other payloads,
//! empty batches; and the order check / reorder buffer keep or sort as promised.

use flowgrasp_engine::payload::{Record, StampedPose};
use flowgrasp_engine::recording::{Header, RecordingReader, RecordingWriter};
use flowgrasp_engine::replay::{EventReader, Monotonic};
use flowgrasp_engine::{Event, Payload, Resolution};
use proptest::prelude::*;

fn arb_batches() -> impl Strategy<Value = Vec<Vec<Event>>> {
    prop::collection::vec(
        prop::collection::vec(
            (
                0u64..5_000_000_000,
                any::<u16>(),
                any::<u16>(),
                any::<bool>(),
            ),
            0..300,
        ),
        0..12,
    )
    .prop_map(|batches| {
        // Sorted and increasing across batches, with large gaps to cross the u32 range.
        let mut t = 0u64;
        batches
            .into_iter()
            .map(|b| {
                let mut b: Vec<Event> = b
                    .into_iter()
                    .map(|(dt, x, y, p)| Event::new(dt, x, y, p))
                    .collect();
                b.sort_by_key(|e| e.t);
                for e in &mut b {
                    e.t += t;
                }
                t = b.last().map_or(t, |e| e.t);
                b
            })
            .collect()
    })
}

proptest! {
    #[test]
    fn events_round_trip_block_for_block(batches in arb_batches()) {
        let header = Header::new("events", Some(Resolution::DAVIS346), 42);
        let mut writer = RecordingWriter::new(Vec::new(), "mem", &header).unwrap();
        // Block times never go back: an empty batch keeps the time of the one before.
        let mut time = 0;
        for b in &batches {
            time = b.first().map_or(time, |e| e.t);
            writer.write_payload(time, &Payload::Events(b.clone())).unwrap();
        }
        let bytes = writer.into_inner();
        let mut reader = RecordingReader::new(bytes.as_slice(), "mem").unwrap();
        prop_assert_eq!(reader.header(), &header);
        let mut back = Vec::new();
        let mut all = Vec::new();
        while let Some((_, payload)) = reader.next_block(&mut all).unwrap() {
            prop_assert!(payload.is_none());
            back.push(all.len());
        }
        let expected: Vec<Event> = batches.concat();
        prop_assert_eq!(all, expected);
    }

    #[test]
    fn reorder_within_the_bound_sorts_stably(times in prop::collection::vec(0u64..1000, 1..400), bound in 0u64..50) {
        // Build a stream that is sorted except for steps back of at most `bound`.
        let mut sorted = times.clone();
        sorted.sort();
        let mut jittered: Vec<Event> = sorted
            .iter()
            .enumerate()
            .map(|(i, t)| Event::new(*t, i as u16, 0, true))
            .collect();
        // Swap neighbours whose times differ by at most the bound.
        for i in (1..jittered.len()).step_by(2) {
            if jittered[i].t - jittered[i - 1].t <= bound {
                jittered.swap(i, i - 1);
            }
        }
        struct Nowhere;
        impl EventReader for Nowhere {
            fn read(&mut self, _: &mut Vec<Event>, _: usize) -> Result<bool, flowgrasp_engine::OpError> { Ok(false) }
            fn locate(&self, index: u64) -> String { format!("#{index}") }
        }
        let mut order = Monotonic::new(bound.max(1));
        let mut out = Vec::new();
        order.push(&jittered, &mut out, &Nowhere).unwrap();
        order.flush(&mut out);
        let times_out: Vec<u64> = out.iter().map(|e| e.t).collect();
        prop_assert_eq!(times_out, sorted);
        // Equal times keep their read order.
        for w in out.windows(2) {
            if w[0].t == w[1].t {
                let read_pos = |e: &Event| jittered.iter().position(|j| j == e).unwrap();
                prop_assert!(read_pos(&w[0]) < read_pos(&w[1]));
            }
        }
    }
}

#[test]
fn other_payloads_and_empty_batches_round_trip_with_their_times() {
    let header = Header::new("records", None, 0);
    let mut writer = RecordingWriter::new(Vec::new(), "mem", &header).unwrap();
    let records = Payload::Records(vec![Record(serde_json::json!({"a": 1, "b": [1.5, "x"]}))]);
    let poses = Payload::Poses(vec![StampedPose {
        t: 7,
        pose: nalgebra::Isometry3::translation(1.0, 2.0, 3.0),
    }]);
    writer.write_payload(5, &records).unwrap();
    writer
        .write_payload(9, &Payload::Events(Vec::new()))
        .unwrap();
    writer.write_payload(11, &poses).unwrap();
    let bytes = writer.into_inner();
    let mut reader = RecordingReader::new(bytes.as_slice(), "mem").unwrap();
    let mut events = Vec::new();
    assert_eq!(
        reader.next_block(&mut events).unwrap(),
        Some((5, Some(records)))
    );
    assert_eq!(reader.next_block(&mut events).unwrap(), Some((9, None)));
    assert!(events.is_empty());
    assert_eq!(
        reader.next_block(&mut events).unwrap(),
        Some((11, Some(poses)))
    );
    assert_eq!(reader.next_block(&mut events).unwrap(), None);
    assert_eq!(
        reader.end(),
        Some(&flowgrasp_engine::recording::RecordingEnd::Complete)
    );
}

#[test]
fn header_problems_name_their_offset() {
    let header = Header::new("events", None, 0);
    let mut bytes = RecordingWriter::new(Vec::new(), "mem", &header)
        .unwrap()
        .into_inner();
    bytes[8] = 9; // version 9
    let err = RecordingReader::new(bytes.as_slice(), "f.fgr")
        .err()
        .unwrap();
    assert_eq!(
        err.message(),
        "f.fgr: byte offset 8: recording format version 9, this flowgrasp reads version 1"
    );
    let err = RecordingReader::new(&bytes[..12], "f.fgr").err().unwrap();
    assert_eq!(
        err.message(),
        "f.fgr: byte offset 8: file ends inside the header"
    );
    bytes[8] = 1;
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    let err = RecordingReader::new(bytes.as_slice(), "f.fgr")
        .err()
        .unwrap();
    assert_eq!(
        err.message(),
        "f.fgr: byte offset 8: header checksum mismatch: corrupt header"
    );
}
