//! `experiments`: summary.html beside summary.md, from the same rows as summary.csv and
//! runs.csv (every number on it is a field of one of them, or the paper's).

use super::page::{self, csv_cell, csv_text, escape};
use super::paper;
use super::seeds::{self, Experiment};
use super::svg::{LOW_LIGHT, NORMAL_LIGHT, css};
use serde_json::Value;

/// The rows of one CSV file: its name, header and fields.
pub struct Csv<'a> {
    pub file: &'a str,
    pub header: &'a str,
    pub rows: &'a [Vec<String>],
}

impl Csv<'_> {
    fn column(&self, name: &str) -> Option<usize> {
        self.header.split(',').position(|c| c == name)
    }

    fn field(&self, row: usize, name: &str) -> &str {
        self.column(name)
            .and_then(|c| self.rows.get(row)?.get(c))
            .map_or("", String::as_str)
    }

    fn cell(&self, row: usize, name: &str) -> String {
        csv_cell(self.file, row, name, self.field(row, name))
    }
}

/// What the page needs of each experiment besides the CSV rows: its name and one of its
/// run reports (for the approach, scene and lighting).
pub struct Described<'a> {
    pub name: &'a str,
    pub report: Option<&'a Value>,
}

impl Described<'_> {
    fn get(&self, pointer: &str) -> &str {
        self.report.map_or("", |r| page::text(r, pointer))
    }
    fn lighting(&self) -> &str {
        match self.get("/summary/lighting") {
            "" => "normal",
            l => l,
        }
    }
}

/// The paper's metric columns, as the CSV files name them.
const METRIC_COLUMNS: [&str; 6] = paper::COLUMNS_KEYS;

pub fn html(experiments: &[Described], summary: &Csv, runs: &Csv) -> String {
    let mut body = String::from("<h1>Experiments</h1>\n");
    body.push_str(&summary_table(experiments, summary));
    body.push_str("<h2>Per seed and mean, per metric</h2>\n");
    body.push_str(&page::legend(&[
        (css(NORMAL_LIGHT), "normal light".into()),
        (css(LOW_LIGHT), "low light".into()),
    ]));
    body.push_str("<p class=\"note\">Bar: the mean over every attempt of every seed (summary.csv); dots: each seed's mean (runs.csv), in seed order from the bottom.</p>\n<div class=\"grid\">\n");
    for (key, heading, _) in &paper::COLUMNS {
        let chart: Vec<Experiment> = experiments
            .iter()
            .enumerate()
            .map(|(i, e)| Experiment {
                name: e.name.to_owned(),
                lighting: e.lighting().to_owned(),
                mean: summary.field(i, key).parse().ok(),
                seeds: (0..runs.rows.len())
                    .filter(|&r| runs.field(r, "experiment") == e.name)
                    .filter_map(|r| runs.field(r, key).parse().ok())
                    .collect(),
            })
            .collect();
        let plain = heading.replace("<sub>", "_").replace("</sub>", "");
        body.push_str(&format!(
            "<figure>{}</figure>\n",
            seeds::figure(&plain, &chart)
        ));
    }
    body.push_str("</div>\n");
    body.push_str(&paper_comparison(experiments, summary));
    body.push_str(&runs_table(runs));
    page::document("flowgrasp experiments", &body)
}

fn summary_table(experiments: &[Described], summary: &Csv) -> String {
    let columns = [
        ("runs", "runs"),
        ("completed", "completed"),
        ("all_placed", "all placed"),
        ("grasps", "attempts"),
    ];
    let tail = [
        ("rtf", "RTF"),
        ("latency_p50_us", "latency p50 (µs)"),
        ("latency_p99_us", "latency p99 (µs)"),
    ];
    let mut head = String::from("<tr><th>experiment</th><th>light</th>");
    for (_, h) in &columns {
        head.push_str(&format!("<th>{h}</th>"));
    }
    for (_, h, _) in &paper::COLUMNS {
        head.push_str(&format!("<th>{h}</th>"));
    }
    for (_, h) in &tail {
        head.push_str(&format!("<th>{h}</th>"));
    }
    let mut html = format!("<table>{head}</tr>\n");
    for (i, e) in experiments.iter().enumerate() {
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}</td>",
            csv_text(summary.file, i, "experiment", e.name),
            escape(e.lighting())
        ));
        let keys = columns
            .iter()
            .map(|c| c.0)
            .chain(METRIC_COLUMNS)
            .chain(tail.iter().map(|c| c.0));
        for key in keys {
            html.push_str(&summary.cell(i, key));
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</table>\n<p class=\"note\">As summary.csv: means over every grasp attempt of every seed; latency: median of the runs' p50, largest run p99.</p>\n");
    html
}

/// Each experiment's overall row beside the paper's for the same approach, study and
/// lighting.
fn paper_comparison(experiments: &[Described], summary: &Csv) -> String {
    let mut html = String::from("<h2>Against the paper's real-robot results</h2>\n<table>\n");
    html.push_str(&paper::header("experiment"));
    for (i, e) in experiments.iter().enumerate() {
        let cells: String = METRIC_COLUMNS.iter().map(|k| summary.cell(i, k)).collect();
        html.push_str(&format!(
            "<tr><td>{} (simulated)</td>{cells}</tr>\n",
            csv_text(summary.file, i, "experiment", e.name)
        ));
        let table = paper::table_for(
            paper::mode(e.get("/name")),
            e.get("/summary/scene"),
            e.lighting(),
        );
        if let Some(t) = table {
            let id = t["id"].as_str().unwrap_or("");
            let cells: String = METRIC_COLUMNS
                .iter()
                .enumerate()
                .map(|(c, key)| {
                    format!(
                        "<td class=\"n\" data-paper=\"{id}/overall/{key}\">{}</td>",
                        t["overall"][c].as_str().unwrap_or("")
                    )
                })
                .collect();
            html.push_str(&format!(
                "<tr class=\"overall\"><td>paper: {}</td>{cells}</tr>\n",
                escape(t["caption"].as_str().unwrap_or(""))
            ));
        }
    }
    html.push_str("</table>\n<p class=\"note\">Paper: the Average/Overall rows of its tables (section Experiments; data/paper_results.json).</p>\n");
    html
}

fn runs_table(runs: &Csv) -> String {
    let keys = ["seed", "placed", "objects", "grasps"];
    let mut html = String::from(
        "<h2>Runs</h2>\n<table><tr><th>experiment</th><th>seed</th><th>status</th><th>placed</th><th>objects</th><th>attempts</th>",
    );
    for (_, h, _) in &paper::COLUMNS {
        html.push_str(&format!("<th>{h}</th>"));
    }
    html.push_str("<th>wall (s)</th></tr>\n");
    for r in 0..runs.rows.len() {
        html.push_str(&format!(
            "<tr><td>{}</td>",
            csv_text(runs.file, r, "experiment", runs.field(r, "experiment"))
        ));
        html.push_str(&runs.cell(r, keys[0]));
        html.push_str(&format!("<td>{}</td>", escape(runs.field(r, "status"))));
        for key in keys[1..]
            .iter()
            .copied()
            .chain(METRIC_COLUMNS)
            .chain(["wall_s"])
        {
            html.push_str(&runs.cell(r, key));
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</table>\n");
    html
}
