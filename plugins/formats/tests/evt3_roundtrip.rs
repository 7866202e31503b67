//! EVT 3.0 writer → reader round trips: property tests over event sequences (runs that become
//! VECT_12 words, long gaps across 24-bit wraps, absolute times far past 2^24 µs) and a
//! `convert` of the real ROS 1 sample bag to EVT 3.0.

#[path = "common_digest.rs"]
mod common;

use flowgrasp_engine::replay::EventWriter;
use flowgrasp_engine::{Event, Resolution};
use flowgrasp_formats::evt3_writer::Evt3Writer;
use flowgrasp_formats::format::{self, Options};
use proptest::prelude::*;

const VGA: Resolution = Resolution {
    width: 640,
    height: 480,
};

/// Steps between events: mostly small, sometimes one or many TIME_HIGH periods, rarely
/// hours (crossed in sparse steps).
fn step() -> impl Strategy<Value = u64> {
    prop_oneof![
        20 => 0u64..40,
        4 => 0u64..20_000,
        2 => 0u64..40_000_000,
        1 => 0u64..20_000_000_000,
    ]
}

/// A group of events at one time: one event, or a run on one row (a vector candidate).
fn group() -> impl Strategy<Value = Group> {
    let single = (0u16..640, 0u16..480, any::<bool>()).prop_map(|e| vec![e]);
    let run = (
        0u16..600,
        0u16..480,
        any::<bool>(),
        proptest::collection::vec(any::<bool>(), 1..30),
    )
        .prop_map(|(x0, y, p, keep)| {
            keep.iter()
                .enumerate()
                .filter(|(_, k)| **k)
                .map(|(i, _)| (x0 + i as u16, y, p))
                .collect()
        });
    (step(), prop_oneof![3 => single, 1 => run])
}

/// (time step, events at that time as (x, y, polarity)).
type Group = (u64, Vec<(u16, u16, bool)>);

fn events_of(groups: &[Group], start: u64) -> Vec<Event> {
    let mut t = start;
    let mut out = Vec::new();
    for (dt, group) in groups {
        t += dt;
        out.extend(group.iter().map(|&(x, y, p)| Event::new(t, x, y, p)));
    }
    out
}

fn round_trip(events: &[Event], chunk: usize) -> Vec<Event> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rt.raw");
    let mut writer = Evt3Writer::create(&path, Some(VGA)).unwrap();
    for part in events.chunks(chunk.max(1)) {
        writer.write(part).unwrap();
    }
    writer.finish().unwrap();
    drop(writer);
    common::read_all(&path, "auto", &Options::new())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn evt3_writer_then_reader_gives_the_events_back(
        groups in proptest::collection::vec(group(), 1..300),
        start in prop_oneof![0u64..5000, 0u64..100_000_000_000],
        chunk in 1usize..500,
    ) {
        let events = events_of(&groups, start);
        prop_assert_eq!(round_trip(&events, chunk), events);
    }
}

#[test]
fn the_writer_refuses_events_out_of_order_or_outside_the_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = Evt3Writer::create(&dir.path().join("a.raw"), Some(VGA)).unwrap();
    let err = writer
        .write(&[Event::new(5, 1, 1, true), Event::new(4, 1, 1, true)])
        .unwrap_err();
    assert!(
        err.message()
            .contains("event 1: t=4 µs goes back from 5 µs"),
        "{err}"
    );
    let mut writer = Evt3Writer::create(&dir.path().join("b.raw"), Some(VGA)).unwrap();
    let err = writer.write(&[Event::new(5, 640, 1, true)]).unwrap_err();
    assert!(
        err.message().contains("outside the 640x480 geometry"),
        "{err}"
    );
}

#[test]
fn convert_of_the_sample_bag_to_evt3_is_lossless() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bag.raw");
    let done = flowgrasp_formats::tools::convert(
        &common::data("evt3_640x480_ros1.bag"),
        "auto",
        &Default::default(),
        &out,
    )
    .unwrap();
    assert_eq!(done.events, 343_474);
    assert_eq!(format::detect(&out).unwrap().name, "evt3");
    let reader = format::open(&out, "auto", &Options::new()).unwrap();
    assert_eq!(reader.resolution(), Some(VGA));
    let s = common::summarise(&common::read_all(&out, "auto", &Options::new()));
    assert_eq!(
        s.sha256,
        "68954c3df74b6e238b55d1858793ea3f3762a8d617e1936a25417cc76dc2a423"
    );
}
