//! Writes the `sim render` PNGs without the CLI binary:
//! `cargo run -p flowgrasp-sim --example sim_render -- SCENE SEED OUT_DIR [LIGHTING]`.

use flowgrasp_sim::cli::{RenderArgs, render};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut render_args = RenderArgs::default();
    if let Some(scene) = args.first() {
        render_args.scene = scene.clone();
    }
    if let Some(seed) = args.get(1) {
        match seed.parse() {
            Ok(s) => render_args.seed = s,
            Err(e) => {
                eprintln!("seed '{seed}': {e}");
                std::process::exit(2);
            }
        }
    }
    if let Some(out) = args.get(2) {
        render_args.out = out.into();
    }
    if let Some(lighting) = args.get(3) {
        render_args.lighting = lighting.clone();
    }
    match render(&render_args) {
        Ok(report) => println!(
            "{} events; wrote {:?}, {:?}, {:?}",
            report.event_count, report.intensity, report.events, report.top
        ),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
