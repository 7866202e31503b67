//! Bag fixtures made by tests/fixtures/make_bags.py (rosbags 0.11.9 and mcap 1.6.0 from pip;
//! the script says how each file was made and prints the expected values used here):
//! - evt3_ros2_subset_{zstd,lz4}.mcap: the first 120 messages of the shared ROS 2 sample bag,
//!   copied into MCAP files with zstd and lz4 chunks; expected values from the script's own
//!   EVT 3.0 decoder, which it first checks against the reference decode of the whole bag;
//! - mono_pose_camera_ros2/: a ROS 2 MCAP bag written by rosbags with `mono` EventPacket
//!   messages, PoseStamped and CameraInfo;
//! - dvs_pose_camera_ros1{,_bz2}.bag: ROS 1 bags (lz4, bz2 chunks) written by rosbags with
//!   dvs_msgs/EventArray, PoseStamped and CameraInfo.

#[path = "common_digest.rs"]
mod common;

use common::{Summary, data, read_all, summarise};
use flowgrasp_engine::Resolution;
use flowgrasp_formats::format::{self, Options};

fn options(pairs: &[(&str, &str)]) -> Options {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), serde_json::Value::from(*v)))
        .collect()
}

#[test]
fn mcap_with_zstd_and_lz4_chunks_match_the_reference_prefix() {
    let expected = Summary {
        events: 37_571,
        on: 11_594,
        first: (7_139_845, 479, 441, false),
        last: (7_626_322, 204, 136, true),
        sha256: "c0ba0893f4eafd8d965dac02def9a4b51dbde726c64cf2f3d8aa4fb299cc341a".into(),
    };
    for name in ["evt3_ros2_subset_zstd.mcap", "evt3_ros2_subset_lz4.mcap"] {
        let path = data(name);
        assert_eq!(format::detect(&path).unwrap().name, "rosbag2");
        assert_eq!(
            summarise(&read_all(&path, "auto", &Options::new())),
            expected,
            "{name}"
        );
    }
}

#[test]
fn mono_encoding_in_a_ros2_mcap_bag() {
    let path = data("mono_pose_camera_ros2");
    let events = read_all(&path, "auto", &Options::new());
    let expected = Summary {
        events: 4000,
        on: 1983,
        first: (100_000_000, 29, 46, false),
        last: (100_199_950, 210, 88, true),
        sha256: "0c2c13ba4903fa1a8826fe36a6388645bffe909b892bd5a5903c571e6800b7b0".into(),
    };
    assert_eq!(summarise(&events), expected);
    let reader = format::open(&path, "rosbag2", &options(&[("topic", "/events")])).unwrap();
    assert_eq!(reader.resolution(), Some(Resolution::DAVIS346));
}

#[test]
fn dvs_event_array_in_ros1_bags_with_lz4_and_bz2_chunks() {
    for name in ["dvs_pose_camera_ros1.bag", "dvs_pose_camera_ros1_bz2.bag"] {
        dvs_bag(name);
    }
}

fn dvs_bag(name: &str) {
    let events = read_all(&data(name), "auto", &Options::new());
    let expected = Summary {
        events: 3000,
        on: 1475,
        first: (1_400_000_000_000_000, 158, 41, true),
        last: (1_400_000_000_148_960, 97, 21, true),
        sha256: "f648932393227decbf68624c328adbc4a82581f123b9c1b616b700aebd958f8e".into(),
    };
    assert_eq!(summarise(&events), expected);
}

#[test]
fn a_topic_that_is_not_events_or_missing_is_a_clear_error() {
    let path = data("dvs_pose_camera_ros1.bag");
    let err = format::open(&path, "auto", &options(&[("topic", "/optitrack/pose")]))
        .err()
        .unwrap();
    assert!(
        err.message()
            .contains("topic '/optitrack/pose' has type geometry_msgs/PoseStamped, not events"),
        "{err}"
    );
    let err = format::open(&path, "auto", &options(&[("topic", "/nope")]))
        .err()
        .unwrap();
    assert!(
        err.message()
            .contains("no topic '/nope' (topics: /dvs/events (dvs_msgs/EventArray)"),
        "{err}"
    );
}

#[test]
fn poses_and_camera_info_from_a_ros2_mcap_bag() {
    use flowgrasp_formats::bag_poses::{BagPoseReader, read_camera};
    let path = data("mono_pose_camera_ros2");
    let mut reader = BagPoseReader::open(&path, &Options::new()).unwrap();
    let mut poses = Vec::new();
    while let Some(p) = reader.next_pose().unwrap() {
        poses.push(p);
    }
    assert_eq!(poses.len(), 20);
    assert_eq!(poses[3].t, 100_030_000);
    assert!((poses[3].pose.translation.vector.x - 0.3).abs() < 1e-12);
    let camera = read_camera(&path, &Options::new()).unwrap();
    assert_eq!(camera.resolution, Resolution::DAVIS346);
    assert_eq!((camera.intrinsics.fx, camera.intrinsics.cy), (250.0, 131.0));
    assert_eq!(camera.distortion.k1, -0.1);
}

#[test]
fn poses_and_camera_sources_from_a_ros1_bag() {
    use flowgrasp_engine::operator::{SourceOutput, SourceStatus};
    use flowgrasp_engine::spec::Constructor;
    use flowgrasp_engine::{BuildContext, Payload};
    let path = data("dvs_pose_camera_ros1.bag");
    let build = |spec: flowgrasp_engine::OperatorSpec, params: serde_json::Value| {
        let Constructor::Source(ctor) = spec.constructor else {
            panic!("not a source")
        };
        ctor(&mut BuildContext::for_test("n", params)).unwrap()
    };
    let params = serde_json::json!({ "path": path, "batch_poses": 8 });
    let mut source = build(flowgrasp_formats::bag_poses::replay_poses_spec(), params);
    let mut out = SourceOutput::new(0);
    let mut poses = Vec::new();
    loop {
        let status = source.poll(&mut out).unwrap();
        for (_, time, payload) in out.take() {
            let Payload::Poses(batch) = payload else {
                panic!("not poses")
            };
            assert_eq!(time, batch[0].t);
            poses.extend(batch);
        }
        if status == SourceStatus::Done {
            break;
        }
    }
    assert_eq!(poses.len(), 30);
    assert_eq!(poses[0].t, 1_400_000_000_000_000);
    let r = poses[0].pose.rotation;
    assert!(
        (r.j - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12,
        "{r:?}"
    );

    let params = serde_json::json!({ "path": path, "t_us": 5 });
    let mut source = build(flowgrasp_formats::bag_poses::replay_camera_spec(), params);
    let mut out = SourceOutput::new(0);
    assert_eq!(source.poll(&mut out).unwrap(), SourceStatus::Done);
    let records = out.take();
    let Payload::Camera(camera) = &records[0].2 else {
        panic!("not a camera")
    };
    assert_eq!(records[0].1, 5);
    assert_eq!(camera.resolution, Resolution::DAVIS240);
    assert_eq!(camera.intrinsics.fx, 199.0);
}

#[test]
fn the_replay_sources_are_registered_with_their_parameters() {
    let mut registry = flowgrasp_engine::Registry::new();
    flowgrasp_formats::register(&mut registry);
    for (name, params) in [
        ("replay.evt3", &["path", "on_error", "speed"][..]),
        ("replay.evt2", &["path", "on_error"][..]),
        ("replay.rosbag1", &["path", "topic", "on_error"][..]),
        ("replay.rosbag2", &["path", "topic", "on_error"][..]),
        ("replay.bag_poses", &["path", "topic", "batch_poses"][..]),
        ("replay.bag_camera", &["path", "topic", "t_us"][..]),
    ] {
        let spec = registry
            .get(name)
            .unwrap_or_else(|| panic!("{name} is not registered"));
        for p in params {
            assert!(
                spec.params.iter().any(|s| s.name == *p),
                "{name} has no parameter {p}"
            );
        }
    }
}
