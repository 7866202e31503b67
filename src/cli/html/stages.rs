//! The per-stage cost of one event: each node's busy time per event the sources emitted
//! (the report's `timing.stages` or `nodes`), one bar per node.

use super::svg;
use plotters::prelude::*;
use plotters::style::RGBColor;
use serde_json::Value;

/// The left end of the bars, ns.
const FLOOR: f64 = 0.1;

/// One bar per stage, in graph order.
pub fn figure(stages: &[Stage]) -> String {
    let n = stages.len().max(1);
    let names: Vec<String> = stages.iter().map(|s| s.id.clone()).collect();
    // Log scale: the simulated cell's rendering costs a hundred times a filter's.
    let right = stages.iter().map(|s| s.ns_per_event).fold(10.0, f64::max) * 2.0;
    svg::figure(480, 40 + 26 * n as u32 + 34, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(110)
            .build_cartesian_2d((FLOOR..right).log_scale(), (0..n - 1).into_segmented())?;
        chart
            .configure_mesh()
            .x_desc("ns per event (log scale)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .disable_y_mesh()
            .light_line_style(WHITE)
            .label_style(("sans-serif", 12))
            .y_label_formatter(&|v| svg::row_label(&names, v))
            .draw()?;
        chart.draw_series(stages.iter().enumerate().map(|(k, stage)| {
            let (i, ns) = (svg::row_of(n, k), stage.ns_per_event);
            let mut bar = Rectangle::new(
                [
                    (FLOOR, SegmentValue::Exact(i)),
                    (ns.max(FLOOR), SegmentValue::Exact(i + 1)),
                ],
                RGBColor(90, 130, 190).filled(),
            );
            bar.set_margin(4, 4, 0, 0);
            bar
        }))?;
        Ok(())
    })
}

pub struct Stage {
    pub id: String,
    pub ns_per_event: f64,
    /// Where the report has it (a JSON pointer).
    pub pointer: String,
}

/// Each stage that has a cost per event: the report's `timing.stages` (a run of the cell)
/// or else its `nodes`.
pub fn of(report: &Value) -> Vec<Stage> {
    let (key, list) = match report.pointer("/timing/stages").and_then(Value::as_array) {
        Some(list) => ("/timing/stages", list.as_slice()),
        None => ("/nodes", report["nodes"].as_array().map_or(&[][..], |v| v)),
    };
    list.iter()
        .enumerate()
        .filter_map(|(i, s)| {
            Some(Stage {
                id: s["id"].as_str()?.to_owned(),
                ns_per_event: s["ns_per_event"].as_f64()?,
                pointer: format!("{key}/{i}/ns_per_event"),
            })
        })
        .collect()
}
