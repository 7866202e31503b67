//! Graph-level tests: YAML graphs of the perception operators run end to end on the engine's
//! timely runtime, fed by a synthetic source and read by a capturing sink defined here.

use flowgrasp_engine::payload::{PointCloud, StampedPose};
use flowgrasp_engine::runtime::{self, RunOptions};
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{
    CameraGeometry, Event, OpError, Operator, Output, Payload, PortKind, Registry, Source,
    SourceOutput, SourceStatus,
};
use flowgrasp_operators::synthetic::{
    SceneConfig, box_edges, events_of, render, scan_events, three_objects,
};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// What the capture sinks saw, by their `key` parameter: (time, payload).
static CAPTURED: Mutex<Option<HashMap<String, Vec<(u64, Payload)>>>> = Mutex::new(None);

fn captured(key: &str) -> Vec<(u64, Payload)> {
    let mut all = CAPTURED.lock().unwrap().take().unwrap_or_default();
    let mine = all.remove(key).unwrap_or_default();
    *CAPTURED.lock().unwrap() = Some(all);
    let mut mine = mine;
    mine.sort_by_key(|r| r.0);
    mine
}

struct Capture {
    key: String,
}

impl Operator for Capture {
    fn on_data(
        &mut self,
        _input: usize,
        time: u64,
        data: Payload,
        _out: &mut Output,
    ) -> Result<(), OpError> {
        let mut all = CAPTURED.lock().unwrap();
        all.get_or_insert_with(HashMap::new)
            .entry(self.key.clone())
            .or_default()
            .push((time, data));
        Ok(())
    }
}

fn capture_spec() -> OperatorSpec {
    OperatorSpec::operator("test.capture", "captures its input for the test", |ctx| {
        let key = ctx
            .params
            .get("key")
            .and_then(|k| k.as_str())
            .unwrap_or("")
            .to_owned();
        Ok(Box::new(Capture { key }) as Box<dyn Operator>)
    })
    .input(PortSpec::new("in", PortKind::Any, "anything"))
    .param(ParamSpec::string("key", "", "capture key"))
    .exchange(flowgrasp_engine::Exchange::Single)
}

/// Emits a synthetic scene in batches of 2 000 events: the three-object scene, or the EMVS
/// linear scan with its poses and camera, or a cloud of box corners.
struct SceneSource {
    batches: Vec<(usize, u64, Payload)>,
    next: usize,
}

impl Source for SceneSource {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        for _ in 0..4 {
            let Some((port, time, payload)) = self.batches.get(self.next).cloned() else {
                return Ok(SourceStatus::Done);
            };
            out.advance_to(time);
            out.emit(port, time, payload);
            self.next += 1;
        }
        Ok(SourceStatus::Continue)
    }
}

fn scene_batches(scene: &str) -> Vec<(usize, u64, Payload)> {
    let mut batches = Vec::new();
    match scene {
        "three_objects" => {
            let config = SceneConfig::davis346(120_000, 1);
            for chunk in events_of(&render(&three_objects(), &config)).chunks(2000) {
                batches.push((0, chunk[0].t, Payload::Events(chunk.to_vec())));
            }
        }
        "scan" => {
            let camera = CameraGeometry::davis346_ideal();
            let (events, poses) = scan_events(&camera, &box_edges());
            batches.push((2, 0, Payload::Camera(camera)));
            let mut poses: Vec<StampedPose> = poses;
            poses.sort_by_key(|p| p.t);
            let mut pose_iter = poses.into_iter().peekable();
            for chunk in events.chunks(2000) {
                let t = chunk[0].t;
                // Poses up to a little past the batch, so that every event has its pose.
                let mut due = Vec::new();
                while let Some(p) = pose_iter.next_if(|p| p.t <= t + 20_000) {
                    due.push(p);
                }
                if !due.is_empty() {
                    batches.push((1, t, Payload::Poses(due)));
                }
                batches.push((0, t, Payload::Events(chunk.to_vec())));
            }
            let rest: Vec<StampedPose> = pose_iter.collect();
            if !rest.is_empty() {
                let t = batches.last().map_or(0, |b| b.1);
                batches.push((1, t, Payload::Poses(rest)));
            }
        }
        _ => {
            // Two cubes of 10 cm and one box, 8 corners each, plus two stray points.
            let mut points = Vec::new();
            for (ox, size) in [
                (0.0, [0.1, 0.1, 0.1]),
                (0.4, [0.1, 0.1, 0.1]),
                (0.8, [0.15, 0.1, 0.12]),
            ] {
                for i in 0..8 {
                    let c = [
                        ox + (i & 1) as f64 * size[0],
                        ((i >> 1) & 1) as f64 * size[1],
                        ((i >> 2) & 1) as f64 * size[2],
                    ];
                    points.push(c);
                }
            }
            points.push([3.0, 3.0, 3.0]);
            points.push([-2.0, 1.0, 0.5]);
            batches.push((3, 1000, Payload::PointCloud(PointCloud { points })));
        }
    }
    batches
}

fn scene_spec() -> OperatorSpec {
    OperatorSpec::source("test.scene", "a synthetic scene", |ctx| {
        let scene = ctx
            .params
            .get("scene")
            .and_then(|s| s.as_str())
            .unwrap_or("three_objects")
            .to_owned();
        Ok(Box::new(SceneSource {
            batches: scene_batches(&scene),
            next: 0,
        }) as Box<dyn Source>)
    })
    .output(PortSpec::new("events", PortKind::Events, "events"))
    .output(PortSpec::new("poses", PortKind::Poses, "camera poses"))
    .output(PortSpec::new("camera", PortKind::Camera, "camera geometry"))
    .output(PortSpec::new(
        "cloud",
        PortKind::PointCloud,
        "a point cloud",
    ))
    .param(ParamSpec::choice(
        "scene",
        &["three_objects", "scan", "cloud"],
        "three_objects",
        "which scene",
    ))
}

fn registry() -> Arc<Registry> {
    let mut registry = Registry::new();
    flowgrasp_operators::register(&mut registry);
    registry.register(scene_spec());
    registry.register(capture_spec());
    Arc::new(registry)
}

fn run(yaml: &str, workers: usize) {
    let registry = registry();
    let graph =
        flowgrasp_engine::graph::load_str(yaml, "<test>", std::path::Path::new(""), &registry, &[])
            .unwrap_or_else(|d| panic!("bad graph:\n{d}"));
    let summary = runtime::run(&graph, registry, &RunOptions::workers(workers)).unwrap();
    assert!(summary.ok(), "{:?}", summary.errors);
}

#[test]
fn model_free_segmentation_graph() {
    run(
        r#"
version: 1
name: segmentation
nodes:
  - { id: scene, op: test.scene, params: { scene: three_objects } }
  - { id: denoise, op: noise.background_activity, inputs: { events: scene.events } }
  - { id: segment, op: mems, inputs: { events: denoise.events } }
  - { id: pca, op: orientation.pca, inputs: { clusters: segment.clusters } }
  - { id: corners, op: corners.eharris, inputs: { events: denoise.events, clusters: segment.clusters } }
  - { id: out, op: test.capture, inputs: { in: pca.clusters }, params: { key: segmentation } }
  - { id: centroid, op: test.capture, inputs: { in: corners.centroid }, params: { key: centroid } }
"#,
        2,
    );
    let windows = captured("segmentation");
    let times: Vec<u64> = windows.iter().map(|w| w.0).collect();
    assert_eq!(times, vec![30_000, 60_000, 90_000, 120_000]);
    let mut ids = Vec::new();
    for (_, payload) in &windows {
        let Payload::Clusters(clusters) = payload else {
            panic!("{payload:?}")
        };
        assert_eq!(clusters.len(), 3);
        assert!(
            clusters
                .iter()
                .all(|c| c.orientation_deg.is_some_and(|a| a.is_finite()))
        );
        let mut these: Vec<u32> = clusters.iter().map(|c| c.id).collect();
        these.sort();
        ids.push(these);
    }
    assert!(ids.iter().all(|i| *i == vec![1, 2, 3]), "{ids:?}");
    assert!(!captured("centroid").is_empty());
}

fn emvs_graph(key: &str) -> String {
    format!(
        r#"
version: 1
name: emvs
nodes:
  - {{ id: scene, op: test.scene, params: {{ scene: scan }} }}
  - {{ id: vote, op: emvs, inputs: {{ events: scene.events, poses: scene.poses, camera: scene.camera }}, params: {{ min_depth: 0.4, max_depth: 1.5 }} }}
  - {{ id: depth, op: emvs.merge, inputs: {{ partial: vote.partial }} }}
  - {{ id: out, op: test.capture, inputs: {{ in: depth.depth_map }}, params: {{ key: {key} }} }}
"#
    )
}

#[test]
fn emvs_graph_gives_the_same_depth_on_one_and_two_workers() {
    run(&emvs_graph("emvs1"), 1);
    run(&emvs_graph("emvs2"), 2);
    let (one, two) = (captured("emvs1"), captured("emvs2"));
    assert_eq!(one.len(), 1);
    assert_eq!(one, two);
    let Payload::DepthMap(map) = &one[0].1 else {
        panic!()
    };
    assert!(map.depth.iter().filter(|d| **d > 0.0).count() > 300);
}

#[test]
fn model_based_cloud_graph() {
    run(
        r#"
version: 1
name: clouds
nodes:
  - { id: scene, op: test.scene, params: { scene: cloud } }
  - { id: clean, op: cloud.outlier, inputs: { cloud: scene.cloud }, params: { radius: 0.2, min_neighbors: 3 } }
  - { id: cluster, op: cloud.cluster, inputs: { cloud: clean.cloud }, params: { tolerance: 0.2 } }
  - { id: register, op: register.inexact_model, inputs: { clusters: cluster.clusters } }
  - { id: out, op: test.capture, inputs: { in: register.objects }, params: { key: objects } }
"#,
        1,
    );
    let objects: Vec<_> = captured("objects")
        .into_iter()
        .flat_map(|(_, p)| match p {
            Payload::Objects(o) => o,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(objects.len(), 3);
    let mut centres: Vec<[f64; 3]> = objects
        .iter()
        .map(|o| o.pose.translation.vector.into())
        .collect();
    centres.sort_by(|a, b| a[0].total_cmp(&b[0]));
    for (c, truth) in
        centres
            .iter()
            .zip([[0.05, 0.05, 0.05], [0.45, 0.05, 0.05], [0.875, 0.05, 0.06]])
    {
        let error = (0..3)
            .map(|k| (c[k] - truth[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(error < 0.003, "centre {c:?} vs {truth:?}");
    }
}

#[test]
fn events_outside_the_sensor_fail_the_node_with_a_clear_error() {
    let registry = registry();
    let yaml = r#"
version: 1
name: small
nodes:
  - { id: scene, op: test.scene, params: { scene: three_objects } }
  - { id: denoise, op: noise.background_activity, inputs: { events: scene.events }, params: { width: 100, height: 100 } }
  - { id: out, op: test.capture, inputs: { in: denoise.events }, params: { key: small } }
"#;
    let graph =
        flowgrasp_engine::graph::load_str(yaml, "<test>", std::path::Path::new(""), &registry, &[])
            .unwrap();
    let summary = runtime::run(&graph, registry, &RunOptions::workers(1)).unwrap();
    assert!(
        summary
            .errors
            .iter()
            .any(|e| e.contains("outside the 100x100 sensor")),
        "{:?}",
        summary.errors
    );
    let _ = captured("small");
    let _: Vec<Event> = Vec::new();
}
