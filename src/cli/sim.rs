//! `flowgrasp sim render` and `flowgrasp sim record`: look at the simulated cell, and record
//! its streams for replay and tests.

use super::Failure;
use crate::engine::recording::FlushPolicy;
use crate::sim::cli::{self, RecordArgs, RenderArgs};
use crate::sim::serve::{self, ServeArgs};
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum SimCommand {
    /// Write PNGs: rendered intensity, an event frame over a time slice, a top view with ids.
    Render(RenderOptions),
    /// Record events, poses and ground truth of a camera trajectory to native recordings.
    Record(RecordOptions),
    /// Run the cell in real time as a Universal Robots controller on loopback (dashboard,
    /// script ports, RTDE; docs/robots.md).
    Serve(ServeOptions),
}

#[derive(Args)]
pub struct Scene {
    /// Scene preset (three_boxes, sizes, shapes, single, cluttered, fixture) or a YAML scene file.
    #[arg(long, default_value = "three_boxes")]
    scene: String,
    /// Seed of the object poses and sensor noise.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Lighting: normal or low.
    #[arg(long, default_value = "normal")]
    lighting: String,
}

#[derive(Args)]
pub struct RenderOptions {
    #[command(flatten)]
    scene: Scene,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Time slice of the event frame, ms.
    #[arg(long, default_value_t = 30.0)]
    window_ms: f64,
    /// Camera speed during the slice, m/s.
    #[arg(long, default_value_t = 0.1)]
    speed: f64,
}

#[derive(Args)]
pub struct RecordOptions {
    #[command(flatten)]
    scene: Scene,
    /// Camera trajectory: linear, slosh (along y) or circle (the sequencer's sloshing, at --speed).
    #[arg(long, default_value = "linear")]
    trajectory: String,
    /// Linear speed, m/s.
    #[arg(long, default_value_t = 0.1)]
    speed: f64,
    /// Simulated duration, s.
    #[arg(long, default_value_t = 1.0)]
    duration: f64,
    /// Simulation slice, µs (a multiple of 2000).
    #[arg(long, default_value_t = 10_000)]
    slice_us: u64,
    /// Events recording (.fgr); the other streams are written beside it.
    #[arg(long)]
    out: PathBuf,
    /// Write each stream's buffered blocks to its file at least every this many µs of event
    /// time (bounds what a killed recording loses).
    #[arg(long, default_value_t = FlushPolicy::default().interval_us)]
    flush_interval_us: u64,
    /// ... and at least every this many bytes.
    #[arg(long, default_value_t = FlushPolicy::default().bytes)]
    flush_bytes: u64,
}

#[derive(Args)]
pub struct ServeOptions {
    #[command(flatten)]
    scene: Scene,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1")]
    bind: String,
    /// Port base P: dashboard P, script ports P+2..P+4, RTDE P+5 (29999: the standard ports).
    #[arg(long, default_value_t = serve::STANDARD_BASE)]
    ports_base: u16,
    /// Serve for this many seconds (default: until the dashboard's `shutdown`).
    #[arg(long)]
    duration_s: Option<f64>,
    /// Write the grasp metrics report (JSON) at the end.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Write every tick's time, joints and TCP pose (CSV).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Answer as a CB3 controller (RTDE output at most 125 Hz).
    #[arg(long)]
    cb3: bool,
    /// Render the camera and serve it as a DV network stream on port P+10 (docs/robots.md).
    #[arg(long)]
    camera: bool,
}

pub fn run(command: SimCommand) -> Result<(), Failure> {
    match command {
        SimCommand::Render(o) => {
            let args = RenderArgs {
                scene: o.scene.scene,
                seed: o.scene.seed,
                lighting: o.scene.lighting,
                out: o.out,
                window_ms: o.window_ms,
                speed: o.speed,
            };
            let report = cli::render(&args).map_err(|e| Failure::runtime(format!("error: {e}")))?;
            for path in [&report.intensity, &report.events, &report.top] {
                println!("{}", path.display());
            }
            eprintln!("event frame: {} events", report.event_count);
            Ok(())
        }
        SimCommand::Record(o) => {
            let args = RecordArgs {
                scene: o.scene.scene,
                seed: o.scene.seed,
                lighting: o.scene.lighting,
                trajectory: o.trajectory,
                speed: o.speed,
                duration_s: o.duration,
                slice_us: o.slice_us,
                out: o.out,
                flush: FlushPolicy {
                    interval_us: o.flush_interval_us,
                    bytes: o.flush_bytes,
                },
            };
            let report = cli::record(&args).map_err(|e| Failure::runtime(format!("error: {e}")))?;
            for (kind, path) in &report.files {
                println!("{kind}: {}", path.display());
            }
            eprintln!("recorded {} events", report.events);
            Ok(())
        }
        SimCommand::Serve(o) => {
            let args = ServeArgs {
                scene: o.scene.scene,
                seed: o.scene.seed,
                lighting: o.scene.lighting,
                bind: o.bind,
                ports_base: o.ports_base,
                duration_s: o.duration_s,
                report: o.report,
                trace: o.trace,
                cb3: o.cb3,
                camera: o.camera,
            };
            let outcome =
                serve::serve(&args).map_err(|e| Failure::runtime(format!("error: {e}")))?;
            eprint!("{}", outcome.text);
            Ok(())
        }
    }
}
