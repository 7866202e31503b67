//! The HTML report pages, opened as a person would: headless Chromium (Debian's `chromium`,
//! installed by .ci/browser) renders `run --html`'s page and `experiments`' summary.html;
//! the test checks the screenshot (its size, not blank, not one colour) and that every
//! number on the rendered page is the one in the run report, the summary's CSV files or the
//! paper's tables it names (docs/report.md, "The report pages"). Numbers inside the figures
//! are axis ticks; the test counts the figures' marks instead. Set FLOWGRASP_SHOTS=DIR to
//! keep the screenshots. Fails, never skips, without chromium.

mod common;
use common::*;
use scraper::{ElementRef, Html, Node, Selector};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const WIDTH: u32 = 1280;

fn chromium() -> PathBuf {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join("chromium"))
            .find(|p| p.exists())
    });
    found.unwrap_or_else(|| {
        panic!(
            "chromium not found on PATH: run .ci/browser (apt-get install chromium) to install it"
        )
    })
}

fn browser(page: &Path, args: &[&str]) -> std::process::Output {
    let out = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("start chromium");
    assert!(
        out.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Screenshots `page` in a window `HEIGHT` high and checks the picture: the window's size,
/// many colours (text, figures), each third of it partly inked, none all ink.
fn screenshot<const HEIGHT: u32>(page: &Path, name: &str) {
    let png_path = page.with_extension("png");
    browser(
        page,
        &[
            &format!("--screenshot={}", png_path.display()),
            &format!("--window-size={WIDTH},{HEIGHT}"),
        ],
    );
    if let Some(dir) = std::env::var_os("FLOWGRASP_SHOTS") {
        std::fs::create_dir_all(&dir).expect("shots dir");
        std::fs::copy(&png_path, Path::new(&dir).join(name)).expect("keep the screenshot");
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).expect("screenshot written"),
    ));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut pixels = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut pixels).expect("PNG frame");
    assert_eq!((info.width, info.height), (WIDTH, HEIGHT), "{name}");
    let channels = info.color_type.samples();
    let rgb: Vec<[u8; 3]> = pixels[..info.buffer_size()]
        .chunks(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let colours: std::collections::BTreeSet<[u8; 3]> = rgb.iter().copied().collect();
    assert!(colours.len() > 100, "{name}: {} colours", colours.len());
    let inked = |rows: std::ops::Range<u32>| {
        let px = &rgb[(rows.start * WIDTH) as usize..(rows.end * WIDTH) as usize];
        px.iter().filter(|p| **p != [255, 255, 255]).count() as f64 / px.len() as f64
    };
    for third in 0..3 {
        let rows = third * HEIGHT / 3..(third + 1) * HEIGHT / 3;
        let ink = inked(rows.clone());
        assert!(
            ink > 0.02 && ink < 0.9,
            "{name}: rows {rows:?} {ink:.3} inked"
        );
    }
}

/// The page as Chromium loaded it.
fn rendered(page: &Path) -> Html {
    let out = browser(page, &["--dump-dom"]);
    Html::parse_document(&String::from_utf8_lossy(&out.stdout))
}

fn select<'a>(dom: &'a Html, css: &str) -> Vec<ElementRef<'a>> {
    let selector = Selector::parse(css).expect("selector");
    dom.select(&selector).collect()
}

fn text_of(e: &ElementRef) -> String {
    e.text().collect::<String>()
}

/// Decimal places of a number as shown.
fn decimals(shown: &str) -> i32 {
    shown.split_once('.').map_or(0, |(_, d)| d.len() as i32)
}

/// Checks each `data-json` element against the report: a number rounded as shown (times
/// its `data-scale`), a string equal. Returns how many were checked.
fn check_json_numbers(dom: &Html, report: &Value) -> usize {
    let tagged = select(dom, "[data-json]");
    for e in &tagged {
        let pointer = e.value().attr("data-json").unwrap_or_default();
        let shown = text_of(e);
        let value = report
            .pointer(pointer)
            .unwrap_or_else(|| panic!("{pointer}: not in the report (page shows '{shown}')"));
        if let Some(s) = value.as_str() {
            assert_eq!(shown, s, "{pointer}");
            continue;
        }
        let scale: f64 = e
            .value()
            .attr("data-scale")
            .map_or(1.0, |s| s.parse().expect("scale"));
        let expected = value.as_f64().expect("a number") * scale;
        let number: f64 = shown
            .parse()
            .unwrap_or_else(|_| panic!("{pointer}: '{shown}'"));
        let tolerance = 0.5 * 10f64.powi(-decimals(&shown)) * (1.0 + 1e-9);
        assert!(
            (number - expected).abs() <= tolerance,
            "{pointer}: page {shown}, report {expected}"
        );
    }
    tagged.len()
}

/// Checks each `data-paper` cell against data/paper_results.json (as printed there).
fn check_paper_numbers(dom: &Html) -> usize {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper_results.json");
    let paper: Value = serde_json::from_str(&std::fs::read_to_string(file).expect("paper file"))
        .expect("paper JSON");
    let columns: Vec<&str> = paper["columns"]
        .as_array()
        .expect("columns")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let tagged = select(dom, "[data-paper]");
    for e in &tagged {
        let source = e.value().attr("data-paper").unwrap_or_default();
        let parts: Vec<&str> = source.split('/').collect();
        let table = paper["tables"]
            .as_array()
            .and_then(|t| t.iter().find(|t| t["id"] == parts[0]))
            .unwrap_or_else(|| panic!("{source}: no such table"));
        let values = match parts[1] {
            "overall" => &table["overall"],
            row => &table["rows"][row.parse::<usize>().expect("row")]["values"],
        };
        let column = columns.iter().position(|c| *c == parts[2]).expect("column");
        assert_eq!(
            Some(text_of(e).as_str()),
            values[column].as_str(),
            "{source}"
        );
    }
    tagged.len()
}

/// Checks each `data-csv` element against the field of that CSV file in `dir`.
fn check_csv_fields(dom: &Html, dir: &Path) -> usize {
    let tagged = select(dom, "[data-csv]");
    for e in &tagged {
        let source = e.value().attr("data-csv").unwrap_or_default();
        let parts: Vec<&str> = source.split('/').collect();
        let text = std::fs::read_to_string(dir.join(parts[0])).expect("csv file");
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let row: Vec<&str> = lines
            .nth(parts[1].parse().expect("row"))
            .expect("row")
            .split(',')
            .collect();
        let column = header.iter().position(|c| *c == parts[2]).expect("column");
        assert_eq!(text_of(e), row[column], "{source}");
    }
    tagged.len()
}

/// Text with digits that names no source: none may remain outside the figures (p50, p99 are
/// names, not numbers).
fn untagged_numbers(dom: &Html) -> Vec<String> {
    let body = select(dom, "body");
    let mut found = Vec::new();
    for node in body[0].descendants() {
        let Node::Text(text) = node.value() else {
            continue;
        };
        let tagged_or_figure = node.ancestors().any(|a| {
            a.value().as_element().is_some_and(|e| {
                e.name() == "svg"
                    || ["data-json", "data-csv", "data-paper"]
                        .iter()
                        .any(|k| e.attr(k).is_some())
            })
        });
        let words = text.replace("p50", "").replace("p99", "");
        if !tagged_or_figure && words.chars().any(|c| c.is_ascii_digit()) {
            found.push(text.to_string());
        }
    }
    found
}

/// The ground-truth loop, named as the paper's model-based approach (so the page shows its
/// table beside ours), its metrics on stdout (runs side by side share no file).
fn run_graph(scene: &str) -> String {
    ground_truth_graph(scene)
        .replace("name: ground_truth", "name: model_based_ground_truth")
        .replace("path: metrics.jsonl", "path: \"-\"")
}

#[test]
fn the_run_page_renders_and_shows_the_reports_numbers() {
    let dir = tempfile::tempdir().expect("temp dir");
    let graph = write(dir.path(), "g.yaml", &run_graph("single"));
    let report_path = dir.path().join("run.json");
    let out = flowgrasp(&["run", arg(&graph), "--report", arg(&report_path), "--html"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(&report_path).expect("report"))
            .expect("JSON");
    let page = dir.path().join("run.html");
    let html = std::fs::read_to_string(&page).expect("run.html written");
    // Self-contained: nothing to fetch, no script.
    for outside in ["src=", "href=", "<link", "<script", "url(", "@import"] {
        assert!(!html.contains(outside), "the page has {outside}");
    }
    assert!(!dir.path().join("run.html.partial").exists());
    screenshot::<1500>(&page, "run.png");
    let dom = rendered(&page);

    let grasps = report["grasps"].as_array().expect("grasps");
    assert_eq!(grasps.len(), 1, "{}", stderr(&out));
    // One top view per attempt: the object's footprint (the one polygon), the estimate's
    // centre and the TCP (the two dots).
    let views = select(&dom, ".views figure svg");
    assert_eq!(views.len(), 1);
    for v in &views {
        let svg = v.html();
        assert_eq!(
            (
                svg.matches("<polygon").count(),
                svg.matches("<circle").count()
            ),
            (1, 2)
        );
    }
    // The event rate, the latency histogram, the stage costs.
    assert_eq!(select(&dom, "svg").len(), 1 + 3);

    let checked = check_json_numbers(&dom, &report);
    let stages = report["timing"]["stages"].as_array().map_or(0, Vec::len);
    // Table: rows x (6 metrics + attempts); captions 6 each; stages 2 each; and the rest.
    let rows = report["summary"]["rows"].as_array().map_or(0, Vec::len) + 1;
    assert!(
        checked >= rows * 8 + 7 + stages * 2 + 8,
        "{checked} numbers checked"
    );
    // The paper's model-based table: 3 objects and the overall row.
    assert_eq!(check_paper_numbers(&dom), 4 * 6);
    assert_eq!(untagged_numbers(&dom), Vec::<String>::new());
}

#[test]
fn the_experiments_page_renders_and_shows_the_summarys_numbers() {
    let dir = tempfile::tempdir().expect("temp dir");
    write(dir.path(), "g.yaml", &run_graph("single"));
    let set = write(
        dir.path(),
        "set.yaml",
        "version: 1\nexperiments:\n  - { name: gt_single, graph: g.yaml }\n  - { name: gt_single_low_light, graph: g.yaml, set: [cell.lighting=low] }\n",
    );
    let out_dir = dir.path().join("out");
    let out = flowgrasp(&[
        "experiments",
        arg(&set),
        "--seeds",
        "2",
        "--out",
        arg(&out_dir),
        "-j",
        "2",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let page = out_dir.join("summary.html");
    assert!(page.exists(), "summary.html beside summary.md");
    screenshot::<900>(&page, "summary.png");
    let dom = rendered(&page);

    // Six metrics, each a bar per experiment and a dot per run (a filled circle and its rim).
    let charts = select(&dom, "figure svg");
    assert_eq!(charts.len(), 6);
    for chart in &charts {
        assert_eq!(
            chart.html().matches("<circle").count(),
            4 * 2,
            "{}",
            chart.html()
        );
    }
    let checked = check_csv_fields(&dom, &out_dir);
    // Summary: 2 x (name + 13 fields); paper comparison 2 x (name + 6); runs 4 x (name + 11).
    assert_eq!(checked, 2 * 14 + 2 * 7 + 4 * 12, "{checked}");
    // The model-based tables of normal and low light, their overall rows.
    assert_eq!(check_paper_numbers(&dom), 2 * 6);
    assert_eq!(untagged_numbers(&dom), Vec::<String>::new());
}
