//! Writing a new operator: a hot-pixel filter in one file.
//!
//! A hot pixel fires far more often than the scene explains. This operator counts events
//! per pixel over tumbling windows of event time and drops the events of a pixel beyond
//! `max_events` in a window. It shows the three things an operator author writes — a
//! descriptor, a params struct, the core — then registers it and runs a YAML graph.
//!
//! Run: `cargo run --release --example custom_operator [EVENT_FILE]` (default: a generated
//! recording with one hot pixel).

use flowgrasp::engine::operator::{Operator, Output};
use flowgrasp::engine::runtime::RunOptions;
use flowgrasp::engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp::engine::{Event, OpError, Payload, PortKind};
use serde::Deserialize;
use std::collections::HashMap;

/// 1. The params: the engine fills in defaults from the descriptor before deserialising.
#[derive(Deserialize)]
struct HotPixelParams {
    window_us: u64,
    max_events: u32,
}

/// 2. The core: plain Rust, no timely. State is per pixel, so input must come in time order
///    (`.ordered()`) and to one worker (`Exchange::Single`).
struct HotPixelFilter {
    params: HotPixelParams,
    window: u64,
    counts: HashMap<(u16, u16), u32>,
    dropped: u64,
}

impl HotPixelFilter {
    fn keep(&mut self, e: &Event) -> bool {
        let window = e.t / self.params.window_us;
        if window != self.window {
            self.window = window;
            self.counts.clear();
        }
        let count = self.counts.entry((e.x, e.y)).or_insert(0);
        *count += 1;
        *count <= self.params.max_events
    }
}

impl Operator for HotPixelFilter {
    fn on_data(
        &mut self,
        _input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::Events(mut events) = data else {
            return Ok(());
        };
        let before = events.len();
        events.retain(|e| self.keep(e));
        self.dropped += (before - events.len()) as u64;
        out.emit(0, time, Payload::Events(events));
        Ok(())
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _out: &mut Output) -> Result<(), OpError> {
        if frontier.is_none() {
            eprintln!("filter.hot_pixel: dropped {} events", self.dropped);
        }
        Ok(())
    }
}

/// 3. The descriptor: name, doc, ports, parameters; `flowgrasp describe` and the graph
///    checker read it.
fn hot_pixel_spec() -> OperatorSpec {
    OperatorSpec::operator(
        "filter.hot_pixel",
        "drop events of pixels firing more than max_events per window",
        |ctx| {
            let params: HotPixelParams = ctx.params()?;
            Ok(Box::new(HotPixelFilter {
                params,
                window: 0,
                counts: HashMap::new(),
                dropped: 0,
            }) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new("events", PortKind::Events, "events"))
    .output(PortSpec::new(
        "events",
        PortKind::Events,
        "events of pixels that are not hot",
    ))
    .param(ParamSpec::int("window_us", 100_000, "counting window, µs").range(1.0, 1e12))
    .param(ParamSpec::int("max_events", 20, "events a pixel may fire per window").range(1.0, 1e9))
    .exchange(Exchange::Single)
    .ordered()
}

const GRAPH: &str = "
version: 1
name: hot_pixel_demo
nodes:
  - id: replay
    op: replay.text
    params: { path: EVENTS }
  - id: cool
    op: filter.hot_pixel
    inputs: { events: replay.events }
    params: { window_us: 100000, max_events: 20 }
  - id: total
    op: sink.count
    inputs: { in: cool.events }
";

/// A recording with background events (rows 150..200) and one hot pixel at (100, 100)
/// firing every 100 µs.
fn write_demo_events(path: &std::path::Path) -> std::io::Result<()> {
    let mut text = String::new();
    for i in 0..10_000u64 {
        let t = i * 100;
        text.push_str(&format!(
            "{}.{:06} 100 100 1\n",
            t / 1_000_000,
            t % 1_000_000
        ));
        if i % 10 == 0 {
            text.push_str(&format!(
                "{}.{:06} {} {} 0\n",
                t / 1_000_000,
                t % 1_000_000,
                (i / 10) % 346,
                150 + (i / 10) % 50
            ));
        }
    }
    std::fs::write(path, text)
}

/// Registers the new operator beside the built-in ones and runs the graph on `events`.
fn run(events: &std::path::Path) -> Result<flowgrasp::engine::runtime::RunSummary, String> {
    let mut registry = flowgrasp::registry();
    registry.register(hot_pixel_spec());
    let yaml = GRAPH.replace("EVENTS", &events.display().to_string());
    flowgrasp::run_graph_str(&yaml, registry, &[], &RunOptions::default())
        .map_err(|e| e.to_string())
}

fn main() {
    let events = match std::env::args().nth(1) {
        Some(path) => std::path::PathBuf::from(path),
        None => {
            let path = std::env::temp_dir().join("flowgrasp_hot_pixel_demo.txt");
            if let Err(e) = write_demo_events(&path) {
                eprintln!("error: {}: {e}", path.display());
                std::process::exit(1);
            }
            path
        }
    };
    match run(&events) {
        Ok(summary) => eprintln!("ran {} events", summary.events),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hot_pixel_is_capped_per_window_and_the_rest_passes() {
        let dir = std::env::temp_dir().join(format!("flowgrasp_example_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("events.txt");
        write_demo_events(&path).unwrap();
        let summary = run(&path).unwrap();
        assert_eq!(summary.events, 11_000);
        let cool = summary.nodes.iter().find(|n| n.id == "cool").unwrap();
        // 1 s = 10 windows of 100 ms: the hot pixel keeps 20 events per window (200 of
        // 10 000); all 1 000 background events pass.
        assert_eq!(cool.stats.items_in, 11_000);
        assert_eq!(cool.stats.items_out, 1_200);
    }

    #[test]
    fn the_graph_checker_knows_the_new_operator() {
        let mut registry = flowgrasp::registry();
        registry.register(hot_pixel_spec());
        let yaml = GRAPH
            .replace(
                "EVENTS",
                concat!(env!("CARGO_MANIFEST_DIR"), "/data/sample.txt"),
            )
            .replace("max_events: 20", "max_events: 0");
        let err = flowgrasp::engine::graph::load_str(
            &yaml,
            "demo.yaml",
            std::path::Path::new(""),
            &registry,
            &[],
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "demo.yaml:11:46: error: node 'cool': parameter 'max_events' = 0 is out of range [1, 1000000000]\n"
        );
    }
}
