//! MEMS parameter survey on the simulated three-object scene (the window 30..60 ms of the
//! unit tests' scene, seed 1): modes, F1 against the labels, iterations and time for a grid
//! of bandwidth, mode-merge distance and kernel radius, as a CSV on stdout. A tool for
//! choosing defaults, not a check.
//!
//! Run: `cargo run --release -p flowgrasp-operators --example mems_bandwidth_survey`.

use flowgrasp_engine::Event;
use flowgrasp_operators::mems::metrics::accuracy;
use flowgrasp_operators::mems::{MemsConfig, segment};
use flowgrasp_operators::synthetic::{SceneConfig, render, three_objects};
use std::time::Instant;

fn main() {
    let scene = SceneConfig::davis346(120_000, 1);
    let window: Vec<_> = render(&three_objects(), &scene)
        .into_iter()
        .filter(|l| l.event.t >= 30_000 && l.event.t < 60_000)
        .collect();
    let events: Vec<Event> = window.iter().map(|l| l.event).collect();
    let truth: Vec<u32> = window.iter().map(|l| l.label).collect();
    println!("bandwidth,merge_distance,kernel_radius,modes,f1,iterations,time_ms");
    for bandwidth in [24.0, 28.0, 32.0] {
        for merge_distance in [1.0, 1.5, 2.0] {
            for kernel_radius in [1.5, 2.0, 2.5] {
                let config = MemsConfig {
                    bandwidth,
                    cell_size: bandwidth,
                    merge_distance,
                    kernel_radius,
                    ..MemsConfig::default()
                };
                let start = Instant::now();
                let seg = segment(&events, &config);
                let elapsed = start.elapsed().as_secs_f64() * 1e3;
                let f1 = accuracy(&truth, &seg.labels).f1;
                println!(
                    "{bandwidth},{merge_distance},{kernel_radius},{},{f1:.3},{},{elapsed:.2}",
                    seg.modes.len(),
                    seg.iterations
                );
            }
        }
    }
}
