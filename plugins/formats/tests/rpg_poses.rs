//! The RPG/UZH `groundtruth.txt` and `calib.txt` inputs as graph sources, built through the
//! registry like a graph would (`replay.poses`, `replay.camera`, `replay.aedat4`, `replay.es`).

use flowgrasp_engine::spec::Constructor;
use flowgrasp_engine::{
    BuildContext, Payload, PortKind, Registry, Source, SourceOutput, SourceStatus,
};
use serde_json::json;

fn registry() -> Registry {
    let mut registry = Registry::new();
    flowgrasp_formats::register(&mut registry);
    registry
}

fn build(name: &str, params: serde_json::Value) -> Box<dyn Source> {
    let registry = registry();
    let spec = registry
        .get(name)
        .unwrap_or_else(|| panic!("{name} is not registered"));
    let Constructor::Source(build) = &spec.constructor else {
        panic!("{name} is not a source")
    };
    let mut ctx = BuildContext::for_test("n", params);
    build(&mut ctx).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn drain(source: &mut dyn Source) -> Vec<(u64, Payload)> {
    let mut out = SourceOutput::new(0);
    let mut all = Vec::new();
    loop {
        let status = source.poll(&mut out).unwrap();
        all.extend(out.take().into_iter().map(|(_, t, p)| (t, p)));
        if status == SourceStatus::Done {
            return all;
        }
    }
}

#[test]
fn sources_are_registered_with_their_port_kinds() {
    let registry = registry();
    for (name, kind) in [
        ("replay.poses", PortKind::Poses),
        ("replay.camera", PortKind::Camera),
        ("replay.aedat4", PortKind::Events),
        ("replay.es", PortKind::Events),
    ] {
        let spec = registry.get(name).unwrap_or_else(|| panic!("{name}"));
        assert_eq!(spec.outputs[0].kind, kind, "{name}");
    }
    assert!(
        registry
            .get("replay.aedat4")
            .unwrap()
            .find_param("on_error")
            .is_some()
    );
}

#[test]
fn replay_poses_streams_groundtruth() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("groundtruth.txt");
    let mut text = String::from("# timestamp px py pz qx qy qz qw\n");
    for i in 0..10 {
        text += &format!(
            "{}.{:09} {} 0.5 1.0 0 0 0.3826834 0.9238795\n",
            1 + i / 5,
            (i % 5) * 200_000_000,
            i
        );
    }
    std::fs::write(&path, text).unwrap();
    let mut source = build("replay.poses", json!({ "path": path, "batch_poses": 4 }));
    let batches = drain(source.as_mut());
    let times: Vec<u64> = batches.iter().map(|(t, _)| *t).collect();
    assert_eq!(times, [1_000_000, 1_800_000, 2_600_000]);
    let poses: Vec<_> = batches
        .into_iter()
        .flat_map(|(_, p)| match p {
            Payload::Poses(poses) => poses,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(poses.len(), 10);
    assert_eq!(poses[9].t, 2_800_000);
    assert_eq!(poses[9].pose.translation.vector.x, 9.0);
    let angle = poses[0].pose.rotation.angle();
    assert!(
        (angle - std::f64::consts::FRAC_PI_4).abs() < 1e-6,
        "{angle}"
    );
}

#[test]
fn replay_camera_emits_calib_with_resolution_and_hand_eye() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calib.txt");
    std::fs::write(
        &path,
        "199.09 198.83 132.19 110.71 -0.3684 0.1509 -0.0003 -0.0008 0.0\n",
    )
    .unwrap();
    let mut source = build(
        "replay.camera",
        json!({ "path": path, "width": 240, "height": 180, "t_us": 0, "hand_eye": [0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0] }),
    );
    let records = drain(source.as_mut());
    assert_eq!(records.len(), 1);
    let Payload::Camera(camera) = &records[0].1 else {
        panic!("not a camera")
    };
    assert_eq!(camera.intrinsics.fx, 199.09);
    assert_eq!(camera.distortion.k1, -0.3684);
    assert_eq!(
        (camera.resolution.width, camera.resolution.height),
        (240, 180)
    );
    assert_eq!(camera.hand_eye.unwrap().translation.vector.z, 0.05);
}

#[test]
fn replay_aedat4_skips_a_corrupt_packet_when_asked() {
    let fixture = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/aedat4_lz4_346x260.aedat4");
    let mut source = build(
        "replay.aedat4",
        json!({ "path": fixture, "on_error": "skip", "stream": -1, "speed": 0.0, "reorder_us": 0, "batch_events": 4096 }),
    );
    let events: usize = drain(source.as_mut()).iter().map(|(_, p)| p.len()).sum();
    assert_eq!(events, 20_000);
}
