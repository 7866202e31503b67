//! The HTML report pages (docs/report.md): `run --report FILE.json --html` writes FILE.html
//! beside the report, `experiments` writes summary.html beside summary.md. One
//! self-contained file each, drawn with plotters' SVG backend; one file here per kind of
//! figure.

mod event_rate;
mod latency;
mod page;
mod paper;
mod run_page;
mod seeds;
mod stages;
mod summary_page;
mod svg;
mod top_view;

pub use summary_page::{Csv, Described};

use serde_json::Value;
use std::path::{Path, PathBuf};

/// Where the page of a report goes: the report's path with `.html` for its extension.
pub fn run_page_path(report: &Path) -> PathBuf {
    report.with_extension("html")
}

/// The page of one run, from its report.
pub fn run_page(report: &Value) -> String {
    run_page::html(report)
}

/// The page of an experiment set, from its summary.csv and runs.csv rows.
pub fn summary_page(experiments: &[Described], summary: &Csv, runs: &Csv) -> String {
    summary_page::html(experiments, summary, runs)
}

/// Writes a page whole (through a `.partial` file, as every output).
pub fn write(path: &Path, html: &str) -> Result<(), String> {
    flowgrasp_engine::output::write_file(path, html.as_bytes()).map_err(|e| e.to_string())
}
