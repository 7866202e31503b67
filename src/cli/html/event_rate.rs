//! The camera's event rate over the run (the cell's `trace`: events per period), with the
//! sequencer's phases shaded behind it.

use super::svg::{self, span};
use plotters::prelude::*;
use plotters::style::RGBColor;
use serde_json::Value;

/// A phase's colour, the same on every page (unknown names share grey).
pub fn phase_colour(phase: &str) -> RGBColor {
    match phase {
        "init" | "explore" => RGBColor(160, 200, 240),
        "slosh" => RGBColor(250, 220, 140),
        "servo" => RGBColor(180, 230, 170),
        "localize" => RGBColor(210, 240, 150),
        "approach" | "pbvs_approach" => RGBColor(200, 180, 240),
        "descend" | "pbvs_grasp" => RGBColor(240, 180, 220),
        "grasp" => RGBColor(245, 140, 130),
        "lift" => RGBColor(150, 220, 220),
        "place" => RGBColor(255, 200, 120),
        "release" | "drop" => RGBColor(205, 185, 150),
        "return" => RGBColor(210, 210, 210),
        _ => RGBColor(235, 235, 235),
    }
}

/// Phase spans [start, end) in seconds from the `phase` records (t µs, name), the last
/// until `end_s`.
pub fn spans(phases: &[(f64, String)], end_s: f64) -> Vec<(f64, f64, String)> {
    phases
        .iter()
        .enumerate()
        .map(|(i, (t, name))| {
            let end = phases.get(i + 1).map_or(end_s, |n| n.0 * 1e-6);
            (t * 1e-6, end.max(t * 1e-6), name.clone())
        })
        .collect()
}

/// The bottom of the rate axis, events/s.
const FLOOR: f64 = 100.0;

pub fn figure(trace: &Value, phases: &[(f64, String)]) -> String {
    let period_s = trace["period_us"].as_f64().unwrap_or(50_000.0) * 1e-6;
    let rates: Vec<(f64, f64)> = trace["events"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
        .map(|(k, n)| (k as f64 * period_s, n.as_f64().unwrap_or(0.0) / period_s))
        .collect();
    let end_s = rates.len() as f64 * period_s;
    // Log scale: the rate spans decades (a still camera, a sweep over the boxes); periods
    // without events sit on the floor.
    // Whole decades: plotters' log axis then ticks at the powers of ten only.
    let highest = rates.iter().map(|r| r.1).fold(FLOOR * 10.0, f64::max);
    let top = 10f64.powf((highest * 1.2).log10().ceil());
    let rates: Vec<(f64, f64)> = rates.into_iter().map(|(t, r)| (t, r.max(FLOOR))).collect();
    svg::figure(1000, 260, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(span(0.0, end_s), (FLOOR..top).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("event time (s)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_desc("events/s (log scale)")
            .y_labels(5)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .light_line_style(WHITE)
            .label_style(("sans-serif", 12))
            .draw()?;
        chart.draw_series(spans(phases, end_s).into_iter().map(|(a, b, name)| {
            Rectangle::new([(a, FLOOR), (b, top)], phase_colour(&name).filled())
        }))?;
        chart.draw_series(LineSeries::new(rates, BLACK.stroke_width(1)))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_phase_lasts_until_the_next_and_the_last_until_the_end() {
        let phases = vec![(0.0, "init".to_string()), (2_500_000.0, "slosh".into())];
        assert_eq!(
            spans(&phases, 4.0),
            [(0.0, 2.5, "init".to_string()), (2.5, 4.0, "slosh".into())]
        );
    }
}
