//! One metric over an experiment set: per experiment a bar at the mean over every attempt
//! of every seed and a dot per seed (that seed's mean), coloured by the lighting, so low
//! light stands beside normal light.

use super::svg::{self, lighting_colour, span};
use plotters::prelude::*;

pub struct Experiment {
    pub name: String,
    pub lighting: String,
    pub mean: Option<f64>,
    pub seeds: Vec<f64>,
}

pub fn figure(metric: &str, experiments: &[Experiment]) -> String {
    let n = experiments.len().max(1);
    let names: Vec<String> = experiments.iter().map(|e| e.name.clone()).collect();
    let values = experiments
        .iter()
        .flat_map(|e| e.mean.iter().chain(&e.seeds).copied());
    let right = values.fold(0.0, f64::max) * 1.1;
    svg::figure(560, 50 + 34 * n as u32 + 40, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(8)
            .caption(metric, ("sans-serif", 15))
            .x_label_area_size(30)
            .y_label_area_size(200)
            .build_cartesian_2d(span(0.0, right), (0..n - 1).into_segmented())?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .light_line_style(WHITE)
            .label_style(("sans-serif", 12))
            .y_label_formatter(&|v| svg::row_label(&names, v))
            .draw()?;
        let row = |k: usize| svg::row_of(n, k);
        chart.draw_series(experiments.iter().enumerate().filter_map(|(k, e)| {
            let i = row(k);
            let mut bar = Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(i)),
                    (e.mean?, SegmentValue::Exact(i + 1)),
                ],
                lighting_colour(&e.lighting).mix(0.45).filled(),
            );
            bar.set_margin(5, 5, 0, 0);
            Some(bar)
        }))?;
        // The seeds spread up the bar's height, in seed order (pixel offsets up from the
        // bottom of the experiment's row).
        let row_px = chart.plotting_area().dim_in_pixel().1 as f64 / n as f64;
        for (k, e) in experiments.iter().enumerate() {
            let i = row(k);
            let seeds = e.seeds.len().max(1) as f64;
            let colour = lighting_colour(&e.lighting);
            chart.draw_series(e.seeds.iter().enumerate().map(|(j, v)| {
                let dy = -(row_px * (0.2 + 0.6 * (j as f64 + 0.5) / seeds)) as i32;
                EmptyElement::at((*v, SegmentValue::Exact(i)))
                    + Circle::new((0, dy), 4, colour.filled())
                    + Circle::new((0, dy), 4, BLACK.stroke_width(1))
            }))?;
        }
        Ok(())
    })
}
