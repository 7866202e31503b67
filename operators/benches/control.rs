//! Speed of the control path's per-window work. Run with
//! `cargo bench -p flowgrasp-operators --bench control`.

#[path = "../../plugins/formats/benches/support/thread_cpu.rs"]
mod thread_cpu;

use criterion::measurement::Measurement;
use criterion::{Criterion, Throughput};
use flowgrasp_operators::control::sequencer::smallest_rectangle;
use flowgrasp_operators::synthetic::Rng;
use std::hint::black_box;

/// One dither circle's outline of the medium box seen from the servo height (95 x 65 px,
/// turned 20 degrees), `n` events on its four sides in pixels, with a tenth as many stray
/// events (texture, noise) over a disc around it.
fn box_outline(n: usize) -> Vec<[f64; 2]> {
    let mut rng = Rng::new(9);
    let (w, h, angle) = (95.0, 65.0, 20f64.to_radians());
    let (c, s) = (angle.cos(), angle.sin());
    let mut points = Vec::with_capacity(n + n / 10);
    for i in 0..n {
        let f = rng.uniform() - 0.5;
        let (a, b) = match i % 4 {
            0 => (f * w, -h / 2.0),
            1 => (f * w, h / 2.0),
            2 => (-w / 2.0, f * h),
            _ => (w / 2.0, f * h),
        };
        points.push([(a * c - b * s).round(), (a * s + b * c).round()]);
    }
    for _ in 0..n / 10 {
        let (r, phi) = (60.0 * rng.uniform(), std::f64::consts::TAU * rng.uniform());
        points.push([(r * phi.cos()).round(), (r * phi.sin()).round()]);
    }
    points
}

fn rectangle<M: Measurement>(c: &mut Criterion<M>) {
    let mut group = c.benchmark_group("smallest_rectangle");
    // 800 points: the most a fit takes (larger outlines are subsampled).
    for n in [200, 800] {
        let points = box_outline(n * 10 / 11);
        group.throughput(Throughput::Elements(points.len() as u64));
        group.bench_function(format!("box_outline_{}_points", points.len()), |b| {
            b.iter(|| black_box(smallest_rectangle(black_box(&points)).map(|x| x.angle)))
        });
    }
    group.finish();
}

/// CPU time of the benchmark thread by default (the machine is shared); wall-clock time with
/// `FLOWGRASP_BENCH_WALL=1`.
fn main() {
    thread_cpu::run(rectangle, rectangle);
}
