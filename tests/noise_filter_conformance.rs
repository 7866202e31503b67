//! Conformance of `noise.background_activity` with dv-processing 2.0.4's
//! `BackgroundActivityNoiseFilter` on a real recording: the ROS 1 bag of the repository's
//! fixtures (EVT 3.0, 640x480, Apache-2.0, from ros-event-camera/event_camera_py, see
//! plugins/formats/tests/data/NOTICE) filtered with duration 2000 us keeps 96 224 events,
//! whose lines `t,x,y,p\n` hash to the sha256 stated in shared/data/events/README.md.

use flowgrasp::engine::{Event, Resolution};
use flowgrasp::operators::noise_background_activity::BackgroundActivityFilter;
use sha2::{Digest, Sha256};
use std::path::Path;

/// The repository's copy, so the check runs on a plain clone.
const BAG: &str = "plugins/formats/tests/data/evt3_640x480_ros1.bag";
const KEPT: usize = 96_224;
const KEPT_SHA256: &str = "cf76989f53edea73dbe00f971a3158f3d694e1fe054d85cdb6490218df1c1bf3";
const DECODED: usize = 343_474;

fn lines_sha256(events: &[Event]) -> String {
    let mut hasher = Sha256::new();
    for e in events {
        hasher.update(format!("{},{},{},{}\n", e.t, e.x, e.y, e.polarity as u8).as_bytes());
    }
    hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn background_activity_filter_matches_dv_processing_on_the_real_bag() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(BAG);
    let mut reader = flowgrasp::formats::open(&path).expect("the bag opens");
    let mut events = Vec::new();
    while reader.read(&mut events, 1 << 16).expect("the bag decodes") {}
    assert_eq!(events.len(), DECODED, "decoded CD events");
    let mut filter = BackgroundActivityFilter::new(
        Resolution {
            width: 640,
            height: 480,
        },
        2000,
    );
    // Fed in uneven batches, as a replay would.
    let mut kept = Vec::new();
    for chunk in events.chunks(4093) {
        filter
            .filter_into(chunk, &mut kept)
            .expect("events inside the sensor");
    }
    assert_eq!(kept.len(), KEPT);
    assert_eq!(lines_sha256(&kept), KEPT_SHA256);
}
