//! The control latency histogram (the cell's `timing.latency.histogram`: bins of equal
//! width on a log scale), p50 and p99 marked.

use super::svg;
use plotters::prelude::*;
use plotters::style::RGBColor;
use serde_json::Value;

pub const P50: RGBColor = RGBColor(30, 110, 220);
pub const P99: RGBColor = RGBColor(200, 40, 40);

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_f64)
        .collect()
}

pub fn figure(latency: &Value) -> String {
    let edges = numbers(&latency["histogram"]["edges_us"]);
    let counts = numbers(&latency["histogram"]["counts"]);
    if edges.len() != counts.len() + 1 || counts.is_empty() {
        return "<p class=\"error\">no latency histogram in the report</p>".into();
    }
    let (left, right) = (edges[0], edges[edges.len() - 1]);
    let top = counts.iter().copied().fold(0.0, f64::max) * 1.1;
    let marks = [("p50", "p50_us", P50), ("p99", "p99_us", P99)];
    svg::figure(520, 280, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d((left..right).log_scale(), svg::span(0.0, top))?;
        chart
            .configure_mesh()
            .x_desc("latency (µs, log scale)")
            .x_labels(4)
            .y_desc("slices")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE)
            .label_style(("sans-serif", 12))
            .draw()?;
        chart.draw_series(counts.iter().enumerate().map(|(k, n)| {
            Rectangle::new(
                [(edges[k], 0.0), (edges[k + 1], *n)],
                RGBColor(120, 120, 120).filled(),
            )
        }))?;
        for (i, (name, key, colour)) in marks.into_iter().enumerate() {
            let Some(x) = latency[key].as_f64() else {
                continue;
            };
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, 0.0), (x, top)],
                colour.stroke_width(2),
            )))?;
            // Labels one under the other, in case p50 and p99 lie close.
            chart.draw_series(std::iter::once(
                EmptyElement::at((x, top))
                    + Text::new(
                        name,
                        (4, 4 + 16 * i as i32),
                        ("sans-serif", 13).into_font().color(&colour),
                    ),
            ))?;
        }
        Ok(())
    })
}
