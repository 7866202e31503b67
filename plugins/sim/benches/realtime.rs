//! Real-time factor of the simulated cell: one second of camera motion at 0.1 m/s over the
//! `three_boxes` scene (events included). RTF = simulated time / wall time; the issue's
//! target is RTF >= 1. The renderer uses `FLOWGRASP_SIM_THREADS` threads (default: the
//! cores, at most 4); the timed run's CPU time is the whole process's. The criterion groups
//! measure this thread's CPU time (`FLOWGRASP_BENCH_WALL=1`: wall clock), as the machine is
//! shared: the one-thread render and the event step are all on this thread; the default-thread
//! render then counts only the caller's share (compare it in wall-clock mode).
//! Run: `cargo bench -p flowgrasp-sim --bench realtime`.

#[path = "../../formats/benches/support/thread_cpu.rs"]
mod thread_cpu;

use criterion::Criterion;
use criterion::measurement::Measurement;
use flowgrasp_sim::events::{EventConfig, EventSim};
use flowgrasp_sim::render::{Frame, Renderer};
use flowgrasp_sim::scene::{Lighting, SceneSpec};
use flowgrasp_sim::trajectory::Trajectory;
use flowgrasp_sim::world::{World, WorldConfig};
use std::time::Instant;

fn one_second(lighting: Lighting) -> (usize, u64) {
    let spec = SceneSpec::preset("three_boxes").expect("preset");
    let mut config = WorldConfig::new(spec, 7, lighting);
    config.trajectory = Trajectory::Linear { speed: 0.1 };
    let mut world = World::new(config).expect("world");
    let mut events = 0;
    while world.now_us() < 1_000_000 {
        events += world.step(10_000).events.len();
    }
    (events, world.renders)
}

/// CPU time of this process, all threads (user + system), seconds, from /proc (Linux; 10 ms
/// ticks). The machine is shared, so wall time overstates the cost; both are reported.
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn bench<M: Measurement>(c: &mut Criterion<M>) {
    // One timed run first, for the figures the note reports.
    for lighting in [Lighting::Normal, Lighting::Low] {
        let start = Instant::now();
        let cpu0 = process_cpu_seconds();
        let (events, renders) = one_second(lighting);
        let wall = start.elapsed().as_secs_f64();
        let cpu = cpu0
            .zip(process_cpu_seconds())
            .map(|(a, b)| b - a)
            .unwrap_or(f64::NAN);
        println!(
            "three_boxes {lighting:?} light, 1 s at 0.1 m/s: {events} events ({:.3} Mev/s of simulated time), {renders} renders, wall {wall:.3} s (RTF {:.2}), CPU {cpu:.2} s (RTF {:.2})",
            events as f64 / 1e6,
            1.0 / wall,
            1.0 / cpu
        );
    }
    let mut group = c.benchmark_group("sim_cell");
    group.sample_size(10);
    group.bench_function("three_boxes_1s_linear_0.1mps", |b| {
        b.iter(|| one_second(Lighting::Normal))
    });
    group.finish();

    // The two halves of the per-render cost: the ray-cast render and the pixel event model.
    let spec = SceneSpec::preset("three_boxes").expect("preset");
    let world = World::new(WorldConfig::new(spec, 7, Lighting::Normal)).expect("world");
    let geometry = world.geometry();
    let renderer = Renderer::new(geometry.resolution, geometry.intrinsics);
    let camera = world.camera.true_pose(&world.arm.tcp());
    let mut frame = Frame::default();
    let mut parts = c.benchmark_group("sim_parts");
    // Two views in turn, so that every render changes most pixels (as a moving camera does).
    let nudged = camera * nalgebra::Isometry3::translation(0.0003, 0.0, 0.0);
    let views = [camera, nudged];
    let threads = renderer.threads();
    let single = Renderer::new(geometry.resolution, geometry.intrinsics).with_threads(1);
    for (name, r) in [
        ("render_346x260_three_boxes_1_thread".to_string(), &single),
        (
            format!("render_346x260_three_boxes_{threads}_threads"),
            &renderer,
        ),
    ] {
        let mut k = 0;
        parts.bench_function(&name, |b| {
            b.iter(|| {
                k += 1;
                r.render(&world.scene, &views[k % 2], &mut frame)
            })
        });
    }
    let config = EventConfig::for_lighting(Lighting::Normal);
    let mut sim = EventSim::new(config, 346, 260, 7).expect("event model");
    let mut moved = Frame::default();
    renderer.render(&world.scene, &camera, &mut frame);
    renderer.render(&world.scene, &nudged, &mut moved);
    let (mut events, mut labels) = (Vec::new(), Vec::new());
    let mut t = 0u64;
    parts.bench_function("event_step_346x260", |b| {
        b.iter(|| {
            t += 5000;
            let f = if (t / 5000).is_multiple_of(2) {
                &frame
            } else {
                &moved
            };
            events.clear();
            labels.clear();
            sim.step(&f.log, &f.object, t, &mut events, &mut labels);
        })
    });
    parts.finish();
}

fn main() {
    thread_cpu::run(bench, bench);
}
