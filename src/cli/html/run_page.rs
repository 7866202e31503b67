//! `run --report FILE.json --html`: the page of one run, from its report alone.

use super::page::{self, json_cell, json_number, json_text, text};
use super::svg::{self, css};
use super::{event_rate, latency, paper, stages, top_view};
use serde_json::Value;

pub fn html(report: &Value) -> String {
    let name = text(report, "/name");
    let mut body = format!(
        "<h1>Run {}</h1>\n<p class=\"note\">{} · {} · {} event(s) · {} s wall</p>\n",
        json_text(report, "/name"),
        json_text(report, "/graph"),
        if report["ok"] == true { "ok" } else { "FAILED" },
        json_number(report, "/events", 0),
        json_number(report, "/wall_s", 2),
    );
    for i in 0..report["errors"].as_array().map_or(0, Vec::len) {
        body.push_str(&format!(
            "<p class=\"error\">{}</p>\n",
            json_text(report, &format!("/errors/{i}"))
        ));
    }
    if report["summary"].is_object() {
        body.push_str(&results(report));
    }
    if report["grasps"].as_array().is_some_and(|g| !g.is_empty()) {
        body.push_str(&attempts(report));
    }
    if report["trace"].is_object() {
        body.push_str(&event_rate_section(report));
    }
    body.push_str(&timing(report));
    page::document(&format!("flowgrasp run {name}"), &body)
}

/// The scene line, our table and the paper's beside it.
fn results(report: &Value) -> String {
    let s = "/summary";
    let mut html = format!(
        "<h2>Grasp results</h2>\n<p class=\"note\">scene {}, {} light, seed {}: {} of {} object(s) placed in {} attempt(s); {} s simulated.</p>\n",
        json_text(report, "/summary/scene"),
        json_text(report, "/summary/lighting"),
        json_number(report, &format!("{s}/seed"), 0),
        json_number(report, &format!("{s}/placed"), 0),
        json_number(report, &format!("{s}/objects_total"), 0),
        json_number(report, &format!("{s}/grasps"), 0),
        json_number(report, &format!("{s}/simulated_s"), 2),
    );
    let mut ours = format!(
        "<table><caption>This run (simulated cell)</caption>\n{}",
        paper::header("object").replace("</tr>", "<th>attempts</th></tr>")
    );
    let rows = report["summary"]["rows"].as_array().map_or(0, Vec::len);
    let row_html = |pointer: String, class: &str| {
        let cells: String = paper::COLUMNS
            .iter()
            .map(|(key, _, decimals)| json_cell(report, &format!("{pointer}/{key}"), *decimals))
            .collect();
        format!(
            "<tr{class}><td>{}</td>{cells}{}</tr>\n",
            json_text(report, &format!("{pointer}/object")),
            json_cell(report, &format!("{pointer}/grasps"), 0)
        )
    };
    for i in 0..rows {
        ours.push_str(&row_html(format!("{s}/rows/{i}"), ""));
    }
    if report["summary"]["overall"].is_object() {
        ours.push_str(&row_html(format!("{s}/overall"), " class=\"overall\""));
    }
    ours.push_str("</table>\n");
    let theirs = paper::table_for(
        paper::mode(text(report, "/name")),
        text(report, "/summary/scene"),
        text(report, "/summary/lighting"),
    )
    .map_or(
        "<p class=\"note\">The paper has no table for this approach, scene and lighting.</p>\n"
            .to_owned(),
        |t| paper::html(&t),
    );
    html.push_str(&format!(
        "<div class=\"pair\"><div>{ours}</div><div>{theirs}</div></div>\n"
    ));
    html.push_str("<p class=\"note\">Means over the attempts per object kind; SS = successful attempts / attempts (held, e<sub>gp</sub> ≤ L<sub>P</sub> and e<sub>gr</sub> ≤ L<sub>R</sub>). The paper's figures: its real-robot tables, section Experiments (data/paper_results.json).</p>\n");
    html
}

/// The sequencer's attempt record for each grasp: the first not yet taken at or after the
/// grasp (the sequencer judges the attempt once the fingers have stopped).
fn pair_attempts<'a>(grasps: &[Value], attempts: &'a [Value]) -> Vec<Option<&'a Value>> {
    let mut next = 0;
    grasps
        .iter()
        .map(|g| {
            let t = g["t"].as_f64()?;
            let k = (next..attempts.len()).find(|&k| attempts[k]["t"].as_f64() >= Some(t))?;
            next = k + 1;
            Some(&attempts[k])
        })
        .collect()
}

fn attempts(report: &Value) -> String {
    let grasps = report["grasps"].as_array().map_or(&[][..], |v| v);
    let attempts = report["sequence"]["attempts"]
        .as_array()
        .map_or(&[][..], |v| v);
    let tcp: Vec<[f64; 3]> = report["trace"]["tcp"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some([p[0].as_f64()?, p[1].as_f64()?, p[2].as_f64()?]))
        .collect();
    let mut html = String::from("<h2>Grasp attempts, top view</h2>\n");
    html.push_str(&page::legend(&[
        (
            css(svg::TRUE_POSE),
            "object (true footprint before the grasp)".into(),
        ),
        (
            css(svg::ESTIMATE),
            "estimate grasped (dashed; dot: centre)".into(),
        ),
        (css(svg::GRASP_AXIS), "closing axis of the hand".into()),
        (
            css(svg::TCP_PATH),
            "TCP path since the attempt before".into(),
        ),
    ]));
    html.push_str("<div class=\"grid views\">\n");
    let mut since = f64::NEG_INFINITY;
    for (i, (g, attempt)) in grasps
        .iter()
        .zip(pair_attempts(grasps, attempts))
        .enumerate()
    {
        let t = g["t"].as_f64().unwrap_or(f64::INFINITY);
        let path: Vec<(f64, f64)> = tcp
            .iter()
            .filter(|p| p[0] > since && p[0] <= t)
            .map(|p| (p[1], p[2]))
            .collect();
        since = t;
        let p = format!("/grasps/{i}");
        html.push_str(&format!(
            "<figure>{}<figcaption>object {} ({}), attempt {}: {}; e<sub>gp</sub> {} cm, e<sub>gr</sub> {}°, Q<sub>G</sub> {}; at {} s</figcaption></figure>\n",
            top_view::figure(g, attempt, &path),
            json_number(report, &format!("{p}/object"), 0),
            json_text(report, &format!("{p}/name")),
            json_number(report, &format!("{p}/attempt"), 0),
            if g["success"] == true { "success" } else { "not a success" },
            json_number(report, &format!("{p}/e_gp_cm"), 2),
            json_number(report, &format!("{p}/e_gr_deg"), 1),
            json_number(report, &format!("{p}/q_g"), 3),
            event_seconds(report, &format!("{p}/t")),
        ));
    }
    html.push_str("</div>\n<p class=\"note\">Axes: cm from the object's true centre (world x right, y up).</p>\n");
    html
}

/// A µs time of the report in seconds, tagged with its pointer (the test divides by 10⁶).
fn event_seconds(report: &Value, pointer: &str) -> String {
    match report.pointer(pointer).and_then(Value::as_f64) {
        Some(t) => format!(
            "<span data-json=\"{pointer}\" data-scale=\"1e-6\">{:.3}</span>",
            t * 1e-6
        ),
        None => "–".into(),
    }
}

fn event_rate_section(report: &Value) -> String {
    let phases: Vec<(f64, String)> = report["sequence"]["phases"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p["t"].as_f64()?, p["phase"].as_str()?.to_owned())))
        .collect();
    let mut seen: Vec<String> = Vec::new();
    for (_, name) in &phases {
        if !seen.contains(name) {
            seen.push(name.clone());
        }
    }
    let legend: Vec<(String, String)> = seen
        .iter()
        .map(|n| (css(event_rate::phase_colour(n)), n.clone()))
        .collect();
    format!(
        "<h2>Event rate</h2>\n{}{}<p class=\"note\">Events the cell emitted per {} ms of event time; shaded: the sequencer's phases.</p>\n",
        page::legend(&legend),
        event_rate::figure(&report["trace"], &phases),
        report["trace"]["period_us"]
            .as_f64()
            .map_or("–".to_owned(), |p| format!(
                "<span data-json=\"/trace/period_us\" data-scale=\"1e-3\">{:.0}</span>",
                p * 1e-3
            )),
    )
}

fn timing(report: &Value) -> String {
    let mut html = String::from("<div class=\"pair\">\n");
    let l = &report["timing"]["latency"];
    if l.is_object() {
        let n = |key: &str, d| json_number(report, &format!("/timing/latency/{key}"), d);
        html.push_str(&format!(
            "<div><h2>Control latency</h2>\n{}<p class=\"note\">Slice emitted by the cell to its last command back, over {} slices: <span style=\"color:{}\">p50 {} µs</span>, <span style=\"color:{}\">p99 {} µs</span>, max {} µs.</p></div>\n",
            latency::figure(l),
            n("samples", 0),
            css(latency::P50),
            n("p50_us", 0),
            css(latency::P99),
            n("p99_us", 0),
            n("max_us", 0),
        ));
    }
    let stages = stages::of(report);
    if !stages.is_empty() {
        let rows: String = stages
            .iter()
            .map(|s| {
                format!(
                    "<tr><td>{}</td>{}</tr>",
                    json_text(report, &s.pointer.replace("/ns_per_event", "/id")),
                    json_cell(report, &s.pointer, 1)
                )
            })
            .collect();
        html.push_str(&format!(
            "<div><h2>Per-stage cost per event</h2>\n{}<table><tr><th>node</th><th>ns per event</th></tr>{rows}</table></div>\n",
            stages::figure(&stages)
        ));
    }
    html.push_str("</div>\n");
    html
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn each_grasp_takes_the_next_attempt_judged_after_it() {
        let grasps = [json!({"t": 100}), json!({"t": 300})];
        // An attempt on nothing (no grasp record) at 50, then one per grasp.
        let attempts = [json!({"t": 50}), json!({"t": 120}), json!({"t": 320})];
        let paired: Vec<Option<f64>> = pair_attempts(&grasps, &attempts)
            .iter()
            .map(|a| a.and_then(|a| a["t"].as_f64()))
            .collect();
        assert_eq!(paired, [Some(120.0), Some(320.0)]);
    }
}
