//! What `sim.cell` contributes to the run's result (docs/report.md): the sections `grasps`
//! (one record per grasp attempt, as emitted on the `metrics` port), `summary` (the paper's
//! table per object kind and overall, object outcomes, refusals, stops) and `timing`
//! (simulated and wall time, events, control latency), and a text block with the table and
//! the timing for the end of `run`.

use super::latency::LatencyStats;
use super::trace::Trace;
use crate::metrics::{L_P_M, L_R_DEG};
use crate::scene::ObjectState;
use crate::table::{object_label, paper_table, record_label, rows};
use crate::world::World;
use flowgrasp_engine::Results;
use flowgrasp_engine::payload::Record;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// A run's result as `RunLog::sections` builds it.
pub(crate) struct Sections {
    pub text: String,
    pub grasps: Value,
    pub summary: Value,
    pub timing: Value,
    pub trace: Value,
}

/// What the cell saw during the run.
#[derive(Debug, Default)]
pub struct RunLog {
    /// The grasp records as emitted (annotated by `observe`).
    grasps: Vec<Value>,
    refused: u64,
    protective_stops: u64,
    events: u64,
    slices: u64,
    started: Option<Instant>,
    trace: Trace,
}

/// Why an attempt did not count as a success (the paper's limits L_P, L_R).
fn failure_reason(g: &Value) -> Option<String> {
    if g["success"] == true {
        return None;
    }
    if g["held"] != true {
        return Some(
            g["reason"]
                .as_str()
                .map_or("the object was not held".into(), |r| r.to_owned()),
        );
    }
    let (e_gp, e_gr) = (g["e_gp_cm"].as_f64(), g["e_gr_deg"].as_f64());
    let mut why = Vec::new();
    if let Some(e) = e_gp.filter(|e| *e > L_P_M * 100.0) {
        why.push(format!("e_gp {e:.2} cm > L_P {:.0} cm", L_P_M * 100.0));
    }
    if let Some(e) = e_gr.filter(|e| *e > L_R_DEG) {
        why.push(format!("e_gr {e:.1} deg > L_R {L_R_DEG:.0} deg"));
    }
    Some(why.join(", "))
}

impl RunLog {
    /// The cell starts polling (the wall time of the run is counted from here).
    pub fn start(&mut self) {
        self.started.get_or_insert_with(Instant::now);
    }

    /// A slice went out with these events and robot states.
    pub fn slice(
        &mut self,
        events: &[flowgrasp_engine::Event],
        states: &[flowgrasp_engine::payload::RobotState],
    ) {
        self.slices += 1;
        self.events += events.len() as u64;
        self.trace.observe(events, states);
    }

    /// Counts refusals and protective stops and annotates grasp records with the object's
    /// name, the attempt number on that object and, when unsuccessful, the reason; the
    /// records then go out on the `metrics` port as annotated.
    pub fn observe(&mut self, records: &mut [Record]) {
        for record in records {
            let r = &mut record.0;
            match r["type"].as_str() {
                Some("refused") => self.refused += 1,
                Some("notice")
                    if r["message"]
                        .as_str()
                        .is_some_and(|m| m.starts_with("protective stop")) =>
                {
                    self.protective_stops += 1
                }
                Some("grasp") => {
                    let attempt = 1 + self
                        .grasps
                        .iter()
                        .filter(|g| g["object"] == r["object"])
                        .count();
                    let name = record_label(r);
                    let reason = failure_reason(r);
                    if let Some(map) = r.as_object_mut() {
                        map.insert("name".into(), name.into());
                        map.insert("attempt".into(), attempt.into());
                        if let Some(reason) = reason {
                            map.insert("reason".into(), reason.into());
                        }
                    }
                    self.grasps.push(r.clone());
                }
                _ => {}
            }
        }
    }

    /// The `grasps` section: the grasp records without their `type`.
    fn grasps_section(&self) -> Value {
        let list = self.grasps.iter().map(|g| {
            let mut g = g.clone();
            if let Some(map) = g.as_object_mut() {
                map.shift_remove("type");
            }
            g
        });
        Value::Array(list.collect())
    }

    /// Each object's outcome: placed, held (when the run ended), failed (attempted, not
    /// placed) or not_attempted, with the reason when not placed.
    fn objects(&self, world: &World) -> Vec<Value> {
        world
            .scene
            .objects
            .iter()
            .map(|o| {
                let size_cm = o.size.map(|s| s * 100.0);
                let kind = serde_json::to_value(o.kind).unwrap_or(Value::Null);
                let name = object_label(kind.as_str().unwrap_or("object"), &size_cm);
                let attempts: Vec<&Value> =
                    self.grasps.iter().filter(|g| g["object"] == o.id).collect();
                let short = o.size[0].min(o.size[1]);
                let (outcome, reason) = match (o.state, attempts.last()) {
                    (ObjectState::Placed, _) => ("placed", None),
                    (ObjectState::Held(_), _) => {
                        ("held", Some("still held when the run ended".to_owned()))
                    }
                    (ObjectState::OnTable, Some(last)) => (
                        "failed",
                        Some(
                            last["reason"]
                                .as_str()
                                .map_or("released outside the drop box".to_owned(), |r| {
                                    format!("last attempt: {r}")
                                }),
                        ),
                    ),
                    (ObjectState::OnTable, None) if short > world.config.max_aperture => (
                        "not_attempted",
                        Some(format!(
                            "too wide for the hand: {:.1} cm > opening {:.1} cm",
                            short * 100.0,
                            world.config.max_aperture * 100.0
                        )),
                    ),
                    (ObjectState::OnTable, None) => (
                        "not_attempted",
                        Some("no grasp attempted before the run ended".to_owned()),
                    ),
                };
                let mut v = json!({
                    "object": o.id,
                    "name": name,
                    "shape": kind,
                    "size_cm": size_cm,
                    "outcome": outcome,
                    "attempts": attempts.len(),
                });
                if let (Some(reason), Some(map)) = (reason, v.as_object_mut()) {
                    map.insert("reason".into(), reason.into());
                }
                v
            })
            .collect()
    }

    fn summary_section(&self, world: &World) -> Value {
        let objects = self.objects(world);
        let count = |outcome: &str| objects.iter().filter(|o| o["outcome"] == outcome).count();
        let (rows, overall) = rows(&self.grasps);
        // Fields the world's own summary adds (e.g. collisions), when it has them.
        let world_summary = world.summary().0;
        json!({
            "scene": world.scene.name,
            "seed": world.config.seed,
            "lighting": serde_json::to_value(world.scene.lighting).unwrap_or(Value::Null),
            "objects_total": objects.len(),
            "placed": count("placed"),
            "failed": count("failed") + count("held"),
            "not_attempted": count("not_attempted"),
            "all_placed": world.all_placed(),
            "grasps": self.grasps.len(),
            "rows": rows.iter().map(|r| r.to_json()).collect::<Vec<_>>(),
            "overall": overall.map(|r| r.to_json()),
            "refused": self.refused,
            "protective_stops": self.protective_stops,
            "collisions": world_summary.get("collisions").cloned().unwrap_or(Value::Null),
            "simulated_s": world.now_us() as f64 * 1e-6,
            "objects": objects,
        })
    }

    fn timing_section(
        &self,
        world: &World,
        wall: Duration,
        latency: Option<LatencyStats>,
    ) -> Value {
        let simulated = world.now_us() as f64 * 1e-6;
        let wall_s = wall.as_secs_f64();
        json!({
            "simulated_s": simulated,
            "wall_s": wall_s,
            "real_time_factor": if wall_s > 0.0 { simulated / wall_s } else { 0.0 },
            "events": self.events,
            "slices": self.slices,
            "latency": latency.map(|l| json!({
                "samples": l.samples,
                "p50_us": l.p50_us,
                "p99_us": l.p99_us,
                "max_us": l.max_us,
                "cpu_p50_us": l.cpu_p50_us,
                "cpu_p99_us": l.cpu_p99_us,
                "histogram": {"edges_us": l.histogram.edges_us, "counts": l.histogram.counts},
            })),
        })
    }

    fn text(&self, summary: &Value, timing: &Value) -> String {
        let mut text = format!(
            "grasps: scene {}, {} light, seed {}: {} attempt(s), {} of {} object(s) placed\n",
            summary["scene"].as_str().unwrap_or("?"),
            summary["lighting"].as_str().unwrap_or("?"),
            summary["seed"],
            summary["grasps"],
            summary["placed"],
            summary["objects_total"],
        );
        if !self.grasps.is_empty() {
            text.push_str(&paper_table(&self.grasps));
        }
        for o in summary["objects"].as_array().into_iter().flatten() {
            let reason = o["reason"]
                .as_str()
                .map_or(String::new(), |r| format!(": {r}"));
            text.push_str(&format!(
                "  object {} ({}): {}, {} attempt(s){reason}\n",
                o["object"],
                o["name"].as_str().unwrap_or("?"),
                o["outcome"].as_str().unwrap_or("?"),
                o["attempts"],
            ));
        }
        let collisions = match &summary["collisions"] {
            Value::Null => String::new(),
            n => format!(", collisions {n}"),
        };
        text.push_str(&format!(
            "refused commands {}, protective stops {}{collisions}\n",
            summary["refused"], summary["protective_stops"]
        ));
        let num = |v: &Value| v.as_f64().unwrap_or(0.0);
        text.push_str(&format!(
            "timing: {:.2} s simulated in {:.2} s wall (real-time factor {:.2}), {} events in {} slices\n",
            num(&timing["simulated_s"]),
            num(&timing["wall_s"]),
            num(&timing["real_time_factor"]),
            timing["events"],
            timing["slices"],
        ));
        let l = &timing["latency"];
        if l.is_null() {
            text.push_str("control latency: no command was produced\n");
        } else {
            let cpu = match (l["cpu_p50_us"].as_f64(), l["cpu_p99_us"].as_f64()) {
                (Some(p50), Some(p99)) => {
                    format!(
                        "; worker thread CPU over the same span p50 {p50:.0} us, p99 {p99:.0} us"
                    )
                }
                _ => String::new(),
            };
            text.push_str(&format!(
                "control latency (slice emitted -> its last command back at sim.cell): p50 {:.0} us, p99 {:.0} us, max {:.0} us over {} slices{cpu}\n",
                num(&l["p50_us"]),
                num(&l["p99_us"]),
                num(&l["max_us"]),
                l["samples"]
            ));
        }
        text
    }

    /// The report's sections `grasps`, `summary` and `timing`, and the text block (the
    /// served cell writes them itself: it has no engine run to publish through).
    pub(crate) fn sections(&self, world: &World, latency: Option<LatencyStats>) -> Sections {
        let wall = self.started.map_or(Duration::ZERO, |s| s.elapsed());
        let summary = self.summary_section(world);
        let timing = self.timing_section(world, wall, latency);
        Sections {
            text: self.text(&summary, &timing),
            grasps: self.grasps_section(),
            summary,
            timing,
            trace: self.trace.to_json(),
        }
    }

    /// Publishes the sections and the text block (called when the cell finishes).
    pub fn publish(&self, results: &Results, world: &World, latency: Option<LatencyStats>) {
        let s = self.sections(world, latency);
        results.text("sim", s.text);
        results.section("grasps", s.grasps);
        results.section("summary", s.summary);
        results.section("timing", s.timing);
        results.section("trace", s.trace);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grasp(object: u32, held: bool, e_gp: f64, success: bool) -> Record {
        Record::new(
            json!({"type": "grasp", "object": object, "held": held, "e_gp_cm": e_gp,
            "e_gr_deg": 3.0, "success": success, "shape": "box", "size_cm": [15.0, 10.0, 10.0],
            "d_p_cm": 0.5, "d_r_deg": 1.0, "q_g": 0.8}),
        )
    }

    #[test]
    fn observe_numbers_attempts_names_objects_and_counts_refusals_and_stops() {
        let mut log = RunLog::default();
        let mut records = vec![
            grasp(2, true, 2.5, false),
            Record::new(json!({"type": "refused", "reason": "too fast"})),
            Record::new(json!({"type": "notice", "message": "protective stop: joint limit"})),
            Record::new(json!({"type": "notice", "message": "something else"})),
            grasp(1, false, 0.4, false),
            grasp(2, true, 0.3, true),
        ];
        log.observe(&mut records);
        assert_eq!((log.refused, log.protective_stops), (1, 1));
        let attempts: Vec<(u64, u64)> = log
            .grasps
            .iter()
            .map(|g| {
                (
                    g["object"].as_u64().unwrap_or(0),
                    g["attempt"].as_u64().unwrap_or(0),
                )
            })
            .collect();
        assert_eq!(attempts, [(2, 1), (1, 1), (2, 2)]);
        assert_eq!(records[0].0["name"], "medium box 15x10x10");
        assert_eq!(records[0].0["reason"], "e_gp 2.50 cm > L_P 2 cm");
        assert_eq!(records[4].0["reason"], "the object was not held");
        assert!(records[5].0.get("reason").is_none());
        let section = log.grasps_section();
        assert_eq!(section.as_array().map(Vec::len), Some(3));
        assert!(section[0].get("type").is_none());
        assert_eq!(section[2]["e_gp_cm"], 0.3);
    }
}
