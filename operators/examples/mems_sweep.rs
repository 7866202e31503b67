//! The paper's MEMS experiments on the simulated three-object scene: the alpha sweep
//! (strategy 1, beta = 1) and the beta sweep (strategy 2, alpha = 0), with time per event,
//! iterations, precision, recall, F1 and the E-score (lambda1 = 0.6, lambda2 = 0.4) against
//! the baselines alpha = 0 and beta = 1. Writes `mems_sweep.csv` and `mems_sweep.png` (time
//! per event in blue and F1 in green, alpha sweep on the left, beta sweep on the right).
//!
//! Run: `cargo run --release -p flowgrasp-operators --example mems_sweep [OUT_DIR]`.

use flowgrasp_engine::Event;
use flowgrasp_engine::picture::Image;
use flowgrasp_operators::mems::metrics::{accuracy, e_score};
use flowgrasp_operators::mems::{MemsConfig, segment};
use flowgrasp_operators::synthetic::{SceneConfig, render, three_objects};
use std::io::Write;
use std::time::Instant;

struct Row {
    sweep: &'static str,
    value: f64,
    time_per_event_us: f64,
    iterations: f64,
    precision: f64,
    recall: f64,
    f1: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out_dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&out_dir)?;
    let scene = SceneConfig::davis346(150_000, 7);
    let labeled = render(&three_objects(), &scene);
    let windows: Vec<(Vec<Event>, Vec<u32>)> = (0..5u64)
        .map(|k| {
            let w: Vec<_> = labeled
                .iter()
                .filter(|l| l.event.t >= k * 30_000 && l.event.t < (k + 1) * 30_000)
                .collect();
            (
                w.iter().map(|l| l.event).collect(),
                w.iter().map(|l| l.label).collect(),
            )
        })
        .collect();
    let measure = |sweep: &'static str, value: f64, config: MemsConfig| {
        let (mut time, mut events, mut iterations, mut seeds) = (0.0, 0usize, 0usize, 0usize);
        let (mut p, mut r, mut f) = (0.0, 0.0, 0.0);
        for (window, truth) in &windows {
            // Best of 5 runs against the machine's noise.
            let mut best = f64::INFINITY;
            let mut seg = segment(window, &config);
            for _ in 0..5 {
                let start = Instant::now();
                seg = segment(window, &config);
                best = best.min(start.elapsed().as_secs_f64());
            }
            time += best;
            events += window.len();
            iterations += seg.iterations;
            seeds += seg.seeds.max(1);
            let a = accuracy(truth, &seg.labels);
            p += a.precision;
            r += a.recall;
            f += a.f1;
        }
        let n = windows.len() as f64;
        Row {
            sweep,
            value,
            time_per_event_us: time * 1e6 / events as f64,
            iterations: iterations as f64 / seeds as f64,
            precision: p / n,
            recall: r / n,
            f1: f / n,
        }
    };
    let mut rows = Vec::new();
    for i in 0..=20 {
        let alpha = i as f64 * 0.05;
        rows.push(measure(
            "alpha",
            alpha,
            MemsConfig {
                alpha,
                beta: 1,
                ..MemsConfig::default()
            },
        ));
    }
    for beta in 1..=10 {
        rows.push(measure(
            "beta",
            beta as f64,
            MemsConfig {
                alpha: 0.0,
                beta,
                ..MemsConfig::default()
            },
        ));
    }
    let mut csv = std::fs::File::create(out_dir.join("mems_sweep.csv"))?;
    writeln!(
        csv,
        "sweep,value,time_per_event_us,iterations_per_seed,precision,recall,f1,e_score"
    )?;
    for row in &rows {
        let base = rows
            .iter()
            .find(|b| {
                b.sweep == row.sweep && b.value == if row.sweep == "alpha" { 0.0 } else { 1.0 }
            })
            .unwrap();
        let e = e_score(
            row.time_per_event_us,
            row.f1,
            base.time_per_event_us,
            base.f1,
            0.6,
            0.4,
        );
        writeln!(
            csv,
            "{},{:.2},{:.5},{:.2},{:.4},{:.4},{:.4},{:.2}",
            row.sweep,
            row.value,
            row.time_per_event_us,
            row.iterations,
            row.precision,
            row.recall,
            row.f1,
            e
        )?;
        println!(
            "{} {:>5.2}: {:.4} us/event, {:.1} it/seed, F1 {:.4}, E-score {:.1}",
            row.sweep, row.value, row.time_per_event_us, row.iterations, row.f1, e
        );
    }
    explain_alpha(&labeled, &MemsConfig::default());
    plot(&rows, &out_dir.join("mems_sweep.png"))?;
    println!(
        "wrote {} and {}",
        out_dir.join("mems_sweep.csv").display(),
        out_dir.join("mems_sweep.png").display()
    );
    Ok(())
}

/// Why the alpha of fewest iterations is the scene's, not the paper's 0.35. Near a mode
/// whose events spread with variance s^2 along an axis, a Gaussian kernel of bandwidth h moves
/// the error e to e (1 - (1 + alpha) h^2 / (s^2 + h^2)): one step converges at
/// alpha* = s^2 / h^2, and the iteration diverges from alpha = 1 + 2 s^2 / h^2 on. The
/// slowest axis sets the iterations, the narrowest the divergence. Prints both from the
/// labelled events of the first 30 ms window (per object and axis, in the segmenter's units).
fn explain_alpha(labeled: &[flowgrasp_engine::payload::LabeledEvent], config: &MemsConfig) {
    let h2 = config.bandwidth * config.bandwidth;
    let scale = config.time_scale * 1e-3;
    let mut labels: Vec<u32> = labeled.iter().map(|l| l.label).filter(|&l| l > 0).collect();
    labels.sort_unstable();
    labels.dedup();
    println!(
        "alpha* = s^2/h^2 per axis (x, y, t) of each object, h = {}:",
        config.bandwidth
    );
    for label in labels {
        let points: Vec<[f64; 3]> = labeled
            .iter()
            .filter(|l| l.label == label && l.event.t < 30_000)
            .map(|l| [l.event.x as f64, l.event.y as f64, l.event.t as f64 * scale])
            .collect();
        let n = points.len().max(1) as f64;
        let ratio: Vec<f64> = (0..3)
            .map(|k| {
                let mean = points.iter().map(|p| p[k]).sum::<f64>() / n;
                points.iter().map(|p| (p[k] - mean).powi(2)).sum::<f64>() / n / h2
            })
            .collect();
        println!(
            "  object {label}: alpha* {:.2} {:.2} {:.2}, diverges from {:.2}",
            ratio[0],
            ratio[1],
            ratio[2],
            1.0 + 2.0 * ratio.iter().cloned().fold(f64::INFINITY, f64::min)
        );
    }
}

/// Two panels, 400 x 300 each: time per event (blue, scaled to the panel's maximum) and F1
/// (green, 0..1) against the swept value.
fn plot(rows: &[Row], path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let (pw, ph) = (400usize, 300usize);
    let w = 2 * pw;
    let mut rgb = vec![255u8; w * ph * 3];
    let mut dot = |x: usize, y: usize, c: [u8; 3]| {
        for dy in 0..3 {
            for dx in 0..3 {
                let (px, py) = (x + dx, y + dy);
                if px < w && py < ph {
                    let i = (py * w + px) * 3;
                    rgb[i..i + 3].copy_from_slice(&c);
                }
            }
        }
    };
    for (panel, sweep) in ["alpha", "beta"].iter().enumerate() {
        let data: Vec<&Row> = rows.iter().filter(|r| r.sweep == *sweep).collect();
        let (lo, hi) = data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                (a.min(r.value), b.max(r.value))
            });
        let tmax = data
            .iter()
            .map(|r| r.time_per_event_us)
            .fold(0.0, f64::max)
            .max(1e-12);
        for r in &data {
            let x = panel * pw
                + 20
                + ((r.value - lo) / (hi - lo).max(1e-12) * (pw - 50) as f64) as usize;
            let yt = ph - 20 - (r.time_per_event_us / tmax * (ph - 50) as f64) as usize;
            let yf = ph - 20 - (r.f1.clamp(0.0, 1.0) * (ph - 50) as f64) as usize;
            dot(x, yt, [30, 80, 230]);
            dot(x, yf, [30, 170, 60]);
        }
        for x in panel * pw + 20..(panel + 1) * pw - 20 {
            dot(x, ph - 18, [120, 120, 120]);
        }
    }
    let picture = Image {
        width: w as u32,
        height: ph as u32,
        channels: 3,
        data: rgb,
    };
    picture.write_png(path)?;
    Ok(())
}
