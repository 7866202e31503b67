//! What `run` prints at the end and writes with `--report` (schema in docs/report.md): the
//! engine's figures, then what the nodes published (JSON sections as top-level keys, text
//! blocks after the summary line).

use flowgrasp_engine::graph::ValidatedGraph;
use flowgrasp_engine::runtime::RunSummary;
use serde_json::{Value, json};

pub fn summary_line(summary: &RunSummary) -> String {
    let seconds = summary.wall.as_secs_f64();
    let rate = if seconds > 0.0 {
        summary.events as f64 / seconds / 1e6
    } else {
        0.0
    };
    format!(
        "flowgrasp: {} events in {seconds:.3} s ({rate:.2} M events/s), event time up to {:.6} s{}",
        summary.events,
        summary.event_time as f64 / 1e6,
        if summary.ok() { "" } else { ", FAILED" }
    )
}

fn ns_per_item(busy_s: f64, items: u64) -> Option<f64> {
    (items > 0).then(|| busy_s * 1e9 / items as f64)
}

/// Each node's figures; `ns_per_event` is its processing time per event emitted by the
/// sources (the per-stage cost of an event through the graph; null without events).
fn node_rows(summary: &RunSummary) -> Vec<Value> {
    summary
        .nodes
        .iter()
        .map(|n| {
            let busy = n.stats.busy.as_secs_f64();
            json!({
                "id": n.id,
                "op": n.op,
                "records_in": n.stats.records_in,
                "items_in": n.stats.items_in,
                "items_out": n.stats.items_out,
                "busy_s": busy,
                "ns_per_item": ns_per_item(busy, n.stats.items_in.max(n.stats.items_out)),
                "ns_per_event": ns_per_item(busy, summary.events),
            })
        })
        .collect()
}

/// The per-stage timing: id, op, busy_s and ns_per_event of each node.
fn stages(summary: &RunSummary) -> Vec<Value> {
    let keep = ["id", "op", "busy_s", "ns_per_event"];
    node_rows(summary)
        .into_iter()
        .map(|mut row| {
            if let Some(map) = row.as_object_mut() {
                map.retain(|k, _| keep.contains(&k.as_str()));
            }
            row
        })
        .collect()
}

/// The text blocks the nodes published, then the per-stage time per event (when a node
/// published results, i.e. the run has a result worth timing).
pub fn text_blocks(summary: &RunSummary) -> String {
    let mut text = String::new();
    for block in &summary.texts {
        text.push_str(&block.text);
        if !block.text.ends_with('\n') {
            text.push('\n');
        }
    }
    if !summary.texts.is_empty() && summary.events > 0 {
        let per: Vec<String> = stages(summary)
            .iter()
            .filter_map(|s| {
                Some(format!(
                    "{} {:.1}",
                    s["id"].as_str()?,
                    s["ns_per_event"].as_f64()?
                ))
            })
            .collect();
        text.push_str(&format!(
            "per-stage time per event (ns): {}\n",
            per.join(", ")
        ));
    }
    text
}

pub fn stats_table(summary: &RunSummary) -> String {
    let mut text = format!(
        "{:16} {:26} {:>12} {:>12} {:>10} {:>10}\n",
        "node", "op", "items in", "items out", "busy ms", "ns/item"
    );
    for node in &summary.nodes {
        let s = &node.stats;
        let busy = s.busy.as_secs_f64();
        let per = ns_per_item(busy, s.items_in.max(s.items_out))
            .map_or("-".into(), |v| format!("{v:.1}"));
        text.push_str(&format!(
            "{:16} {:26} {:>12} {:>12} {:>10.2} {:>10}\n",
            node.id,
            node.op,
            s.items_in,
            s.items_out,
            busy * 1e3,
            per
        ));
    }
    text
}

pub fn json(graph: &ValidatedGraph, summary: &RunSummary, workers: usize) -> Value {
    let nodes = node_rows(summary);
    let mut report = json!({
        "graph": graph.file,
        "name": graph.name,
        "graph_hash": format!("{:016x}", graph.hash),
        "workers": workers,
        "ok": summary.ok(),
        "errors": summary.errors,
        "events": summary.events,
        "event_time_us": summary.event_time,
        "wall_s": summary.wall.as_secs_f64(),
        "nodes": nodes,
    });
    let Some(keys) = report.as_object_mut() else {
        return report;
    };
    for section in &summary.sections {
        if keys.contains_key(&section.name) {
            tracing::warn!(
                "report: section '{}' of node '{}' dropped: '{}' is an engine key",
                section.name,
                section.node,
                section.name
            );
            continue;
        }
        keys.insert(section.name.clone(), section.value.clone());
    }
    if let Some(timing) = keys.get_mut("timing").and_then(Value::as_object_mut) {
        timing.insert("stages".into(), Value::Array(stages(summary)));
    }
    report
}
