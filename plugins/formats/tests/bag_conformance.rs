//! Conformance on the real sample bags of ros-event-camera/event_camera_py (see
//! tests/data/NOTICE): the `events` of all messages form one EVT 3.0 stream; the reference
//! decode (an independent EVT3 decoder, stated in shared/data/events/README.md) found
//! 343 474 CD events, 125 183 ON, first t = 7 139 845 µs, last t = 9 218 023 µs, and the
//! sha256 below over `t,x,y,p\n` lines.

#[path = "common_digest.rs"]
mod common;

use common::{data, read_all, summarise};
use flowgrasp_formats::format::Options;

const SHA256: &str = "68954c3df74b6e238b55d1858793ea3f3762a8d617e1936a25417cc76dc2a423";

fn check(path: &std::path::Path, format: &str) {
    let events = read_all(path, format, &Options::new());
    let s = summarise(&events);
    assert_eq!((s.events, s.on), (343_474, 125_183));
    assert_eq!(s.first.0, 7_139_845);
    assert_eq!(s.last.0, 9_218_023);
    assert_eq!(s.sha256, SHA256);
}

#[test]
fn ros1_bag_matches_the_reference_decode() {
    check(&data("evt3_640x480_ros1.bag"), "auto");
}

#[test]
fn ros2_db3_matches_the_reference_decode() {
    check(&data("evt3_640x480_ros2/test_events_1.db3"), "auto");
}

#[test]
fn ros2_bag_directory_matches_the_reference_decode() {
    check(&data("evt3_640x480_ros2"), "auto");
    check(&data("evt3_640x480_ros2"), "rosbag2");
}
