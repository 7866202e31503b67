//! The page around the figures: one self-contained HTML file (inline SVG and CSS, no
//! script, nothing fetched), and the tagged numbers in it. Every number outside a figure
//! names where it comes from, so a reader (and tests/html_report.rs) can check it:
//! `data-json` is a JSON pointer into the run report, `data-csv` is `FILE/ROW/COLUMN` of
//! the experiment summary's CSV files, `data-paper` is `TABLE/ROW/COLUMN` of
//! data/paper_results.json. A `data-scale` says the number shown is the source's times
//! that factor (µs shown as s). Numbers inside a figure are its axis ticks only.

use serde_json::Value;

pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = "
body { font-family: sans-serif; margin: 16px 24px; color: #222; max-width: 1240px; }
h1 { font-size: 22px; margin: 4px 0 8px; } h2 { font-size: 18px; margin: 20px 0 6px; }
h3 { font-size: 15px; margin: 10px 0 4px; }
p.note { font-size: 13px; color: #555; margin: 4px 0; }
table { border-collapse: collapse; font-size: 13px; margin: 4px 0; }
th, td { border: 1px solid #ccc; padding: 2px 7px; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f0f0f0; }
tr.overall td { font-weight: bold; }
.pair { display: flex; flex-wrap: wrap; gap: 18px; align-items: flex-start; }
.grid { display: flex; flex-wrap: wrap; gap: 10px; }
figure { margin: 0; } figcaption { font-size: 12px; color: #444; }
.views figure { width: 250px; } .pair > div { max-width: 600px; }
.legend { font-size: 12px; margin: 2px 0 6px; }
.legend span.swatch { display: inline-block; width: 12px; height: 12px; margin: 0 4px -2px 10px; }
p.error { color: #b00; }
";

/// The whole page: title and body.
pub fn document(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head>\n<body>\n{body}</body></html>\n",
        escape(title)
    )
}

/// A number of the run report at `pointer`, with `decimals`, as a table cell (a dash when
/// the report has none there).
pub fn json_cell(report: &Value, pointer: &str, decimals: usize) -> String {
    match report.pointer(pointer).and_then(Value::as_f64) {
        Some(v) => format!("<td class=\"n\" data-json=\"{pointer}\">{v:.decimals$}</td>"),
        None => "<td class=\"n\">–</td>".into(),
    }
}

/// The same, inline in a sentence.
pub fn json_number(report: &Value, pointer: &str, decimals: usize) -> String {
    match report.pointer(pointer).and_then(Value::as_f64) {
        Some(v) => format!("<span data-json=\"{pointer}\">{v:.decimals$}</span>"),
        None => "–".into(),
    }
}

/// A field of one of the experiment summary's CSV files, as written there.
pub fn csv_cell(file: &str, row: usize, column: &str, text: &str) -> String {
    if text.is_empty() {
        "<td class=\"n\">–</td>".into()
    } else {
        format!("<td class=\"n\">{}</td>", csv_text(file, row, column, text))
    }
}

/// The same, inline.
pub fn csv_text(file: &str, row: usize, column: &str, text: &str) -> String {
    format!(
        "<span data-csv=\"{file}/{row}/{column}\">{}</span>",
        escape(text)
    )
}

/// A legend line: coloured swatches and their names.
pub fn legend(entries: &[(String, String)]) -> String {
    let items: String = entries
        .iter()
        .map(|(colour, name)| {
            format!(
                "<span class=\"swatch\" style=\"background:{colour}\"></span>{}",
                escape(name)
            )
        })
        .collect();
    format!("<div class=\"legend\">{items}</div>\n")
}

/// A string of the run report at `pointer`, tagged as its numbers are (names hold digits:
/// `medium box 15x10x10`).
pub fn json_text(report: &Value, pointer: &str) -> String {
    match report.pointer(pointer).and_then(Value::as_str) {
        Some(t) => format!("<span data-json=\"{pointer}\">{}</span>", escape(t)),
        None => String::new(),
    }
}

/// A string field of the report (empty when absent).
pub fn text<'a>(report: &'a Value, pointer: &str) -> &'a str {
    report
        .pointer(pointer)
        .and_then(Value::as_str)
        .unwrap_or("")
}
