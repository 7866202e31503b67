//! Speed of the perception cores (issue 5 figures). Run with
//! `cargo bench -p flowgrasp-operators --bench perception`.

#[path = "../../plugins/formats/benches/support/thread_cpu.rs"]
mod thread_cpu;

use criterion::measurement::Measurement;
use criterion::{Criterion, Throughput};
use flowgrasp_engine::{Event, Resolution};
use flowgrasp_operators::corners_eharris::detector::{EHarris, EHarrisConfig};
use flowgrasp_operators::mems::{MemsConfig, segment};
use flowgrasp_operators::noise_background_activity::{
    BackgroundActivityFilter, BackgroundActivityOptions,
};
use flowgrasp_operators::synthetic::{
    MovingRect, Rng, SceneConfig, events_of, render, three_objects,
};
use std::hint::black_box;

/// Events of the three-object scene: about 20 000 in each 30 ms window.
fn three_object_events(duration_us: u64) -> Vec<Event> {
    let rects: Vec<MovingRect> = three_objects()
        .into_iter()
        .map(|r| MovingRect {
            vx: r.vx * 1.3,
            vy: r.vy * 1.3,
            ..r
        })
        .collect();
    let scene = SceneConfig::davis346(duration_us, 11);
    events_of(&render(&rects, &scene))
}

/// A realistic mix for the noise filter: object edges plus uniform noise over the sensor.
fn noise_filter_events() -> Vec<Event> {
    let mut events = three_object_events(300_000);
    let mut rng = Rng::new(5);
    for e in events.iter_mut().step_by(3) {
        e.x = rng.below(346) as u16;
        e.y = rng.below(260) as u16;
    }
    events
}

fn noise_filter<M: Measurement>(c: &mut Criterion<M>) {
    let events = noise_filter_events();
    let mut group = c.benchmark_group("noise_filter");
    group.throughput(Throughput::Elements(events.len() as u64));
    let mut kept = Vec::with_capacity(events.len());
    group.bench_function("background_activity_davis346", |b| {
        let mut filter = BackgroundActivityFilter::new(Resolution::DAVIS346, 2000);
        b.iter(|| {
            kept.clear();
            filter.filter_into(black_box(&events), &mut kept).unwrap();
            black_box(kept.len())
        })
    });
    // graphs/model_free.yaml's configuration: support counted over 20 ms, its threshold
    // from the measured noise rate (every event takes the counting path).
    group.bench_function("adaptive_support_davis346", |b| {
        let options = BackgroundActivityOptions {
            max_noise_pass: 0.01,
            ..Default::default()
        };
        let mut filter =
            BackgroundActivityFilter::with_options(Resolution::DAVIS346, 20_000, options);
        b.iter(|| {
            kept.clear();
            filter.filter_into(black_box(&events), &mut kept).unwrap();
            black_box(kept.len())
        })
    });
    group.finish();
}

fn eharris<M: Measurement>(c: &mut Criterion<M>) {
    let events = three_object_events(300_000);
    let mut group = c.benchmark_group("eharris");
    group.throughput(Throughput::Elements(events.len() as u64));
    group.bench_function("score_davis346", |b| {
        let mut detector = EHarris::new(EHarrisConfig::default());
        b.iter(|| {
            let mut corners = 0usize;
            for e in black_box(&events) {
                corners += detector.is_corner(e.x, e.y, e.polarity) as usize;
            }
            black_box(corners)
        })
    });
    group.finish();
}

fn mems<M: Measurement>(c: &mut Criterion<M>) {
    let all = three_object_events(90_000);
    let window: Vec<Event> = all
        .into_iter()
        .filter(|e| e.t >= 30_000 && e.t < 60_000)
        .collect();
    let mut group = c.benchmark_group("mems");
    group.throughput(Throughput::Elements(window.len() as u64));
    group.bench_function(format!("window_30ms_{}_events", window.len()), |b| {
        let config = MemsConfig::default();
        b.iter(|| black_box(segment(black_box(&window), &config).modes.len()))
    });
    group.finish();
}

fn registration<M: Measurement>(c: &mut Criterion<M>) {
    use flowgrasp_operators::register_inexact_model::{RegistrationConfig, register};
    use nalgebra::{Rotation3, Vector3};
    // A 15 x 10 x 12 cm box, yaw 0.5 rad, 6 of its corners with 1 mm noise.
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5);
    let size = Vector3::new(0.15, 0.10, 0.12);
    let mut rng = Rng::new(3);
    let mut points = Vec::new();
    for i in [0usize, 1, 2, 3, 4, 7] {
        let m = Vector3::new(
            (i & 1) as f64 - 0.5,
            ((i >> 1) & 1) as f64 - 0.5,
            ((i >> 2) & 1) as f64 - 0.5,
        );
        let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.001;
        points.push(rotation * m.component_mul(&size) + Vector3::new(0.4, 0.1, 0.06) + noise);
    }
    let mut group = c.benchmark_group("registration");
    group.bench_function("box_6_corners", |b| {
        let config = RegistrationConfig::default();
        b.iter(|| black_box(register(black_box(&points), &config).map(|r| r.residual)))
    });
    group.finish();
}

/// 25 boxes of 8 corner blobs of 10 points: 2 000 points.
fn box_corner_cloud() -> Vec<[f64; 3]> {
    let mut rng = Rng::new(4);
    let mut points = Vec::new();
    for b in 0..25 {
        let origin = [0.3 * (b % 5) as f64, 0.3 * (b / 5) as f64, 0.0];
        for corner in 0..8 {
            let c = [
                (corner & 1) as f64 * 0.1,
                ((corner >> 1) & 1) as f64 * 0.08,
                ((corner >> 2) & 1) as f64 * 0.06,
            ];
            for _ in 0..10 {
                points.push([0, 1, 2].map(|k| origin[k] + c[k] + 0.004 * rng.normal()));
            }
        }
    }
    points
}

fn clustering<M: Measurement>(c: &mut Criterion<M>) {
    use flowgrasp_operators::cloud_cluster::{
        ClusterConfig, IncrementalClusterer, clusters_from_scratch,
    };
    let cloud = box_corner_cloud();
    let config = ClusterConfig {
        tolerance: 0.12,
        min_size: 3,
        max_size: 100_000,
        accumulate: false,
    };
    let mut group = c.benchmark_group("clustering_2000_points");
    group.throughput(Throughput::Elements(cloud.len() as u64));
    group.bench_function("union_find_kd_tree", |b| {
        b.iter(|| black_box(clusters_from_scratch(black_box(&cloud), &config).len()))
    });
    group.bench_function("dataflow_from_scratch", |b| {
        b.iter(|| {
            black_box(
                IncrementalClusterer::new(config)
                    .update(black_box(&cloud))
                    .len(),
            )
        })
    });
    // The incremental case: the cloud changes by one box (80 points) per update.
    let mut moved = cloud.clone();
    for p in moved[..80].iter_mut() {
        p[2] += 0.5;
    }
    group.bench_function("dataflow_update_80_points", |b| {
        let mut clusterer = IncrementalClusterer::new(config);
        clusterer.update(&cloud);
        let mut flip = false;
        b.iter(|| {
            flip = !flip;
            black_box(clusterer.update(if flip { &moved } else { &cloud }).len())
        })
    });
    group.finish();
}

fn emvs<M: Measurement>(c: &mut Criterion<M>) {
    use flowgrasp_engine::CameraGeometry;
    use flowgrasp_operators::emvs::dsi::bearing_table;
    use flowgrasp_operators::emvs::poses::Trajectory;
    use flowgrasp_operators::emvs::{EmvsConfig, plane_share, vote_window};
    use flowgrasp_operators::synthetic::{box_edges, scan_events};
    let camera = CameraGeometry::davis346_ideal();
    let (events, poses) = scan_events(&camera, &box_edges());
    let mut trajectory = Trajectory::default();
    trajectory.extend(&poses);
    let bearings = bearing_table(&camera);
    let config = EmvsConfig {
        min_depth: 0.4,
        max_depth: 1.5,
        ..EmvsConfig::default()
    };
    let mut group = c.benchmark_group("emvs_100_planes");
    group.throughput(Throughput::Elements(events.len() as u64));
    group.bench_function("one_worker_all_planes", |b| {
        b.iter(|| {
            black_box(
                vote_window(&events, &trajectory, &camera, &bearings, &config, 0, 100)
                    .map(|m| m.count),
            )
        })
    });
    // With two workers each votes half the planes on its own core: the rate of the pair is
    // the rate of one share.
    let (first, count) = plane_share(100, 1, 2);
    group.bench_function("share_of_two_workers", |b| {
        b.iter(|| {
            black_box(
                vote_window(
                    &events,
                    &trajectory,
                    &camera,
                    &bearings,
                    &config,
                    first,
                    count,
                )
                .map(|m| m.count),
            )
        })
    });
    group.finish();
}

fn run<M: Measurement>(c: &mut Criterion<M>) {
    noise_filter(c);
    eharris(c);
    mems(c);
    registration(c);
    clustering(c);
    emvs(c);
}

/// CPU time of the benchmark thread by default (the machine is shared); wall-clock time with
/// `FLOWGRASP_BENCH_WALL=1`.
fn main() {
    thread_cpu::run(run, run);
}
