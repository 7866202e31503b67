//! The sequencer's account of the run for the report (the `sequence` section): what it did
//! that the cell cannot see — objects skipped and why, lost targets, views sloshed again for
//! want of anything new, phases timed out, lifts lowered within the reach, lifts and places
//! that failed and where the object was let go — and how the sequence ended. The cell's
//! `summary` says where each object is; this says why.

use flowgrasp_engine::Results;
use flowgrasp_engine::payload::Record;
use serde_json::{Value, json};

/// The progress records that go into the account (phases, targets and servo lines do not).
const KINDS: [&str; 8] = [
    "skip",
    "lost",
    "search",
    "timeout",
    "lift_lowered",
    "carry_failed",
    "rejected_registrations",
    "sequence_done",
];

pub struct Account {
    results: Results,
    events: Vec<Value>,
    /// Every phase change and grasp attempt (with the estimate grasped), for the report page.
    phases: Vec<Value>,
    attempts: Vec<Value>,
    done: Option<Value>,
    /// Objects started and placed so far.
    counts: (u32, u32),
}

impl Account {
    /// Publishes the empty account: a run that ends before the sequence does (the cell stops
    /// once every object is placed) still has one.
    pub fn new(results: Results) -> Self {
        let account = Account {
            results,
            events: Vec::new(),
            phases: Vec::new(),
            attempts: Vec::new(),
            done: None,
            counts: (0, 0),
        };
        account.publish();
        account
    }

    /// Takes note of the records the sequencer emitted and of its counts (objects started,
    /// placed), and publishes the account again when they change it.
    pub fn note(&mut self, records: &[Record], counts: (u32, u32)) {
        let mut changed = counts != self.counts;
        self.counts = counts;
        for r in records {
            let kind = r.0["type"].as_str().unwrap_or_default();
            let timeline = match kind {
                "phase" => Some(&mut self.phases),
                "attempt" => Some(&mut self.attempts),
                _ => None,
            };
            if let Some(list) = timeline {
                let mut entry = r.0.clone();
                if let Some(map) = entry.as_object_mut() {
                    map.shift_remove("type");
                }
                list.push(entry);
                changed = true;
                continue;
            }
            if !KINDS.contains(&kind) {
                continue;
            }
            changed = true;
            if kind == "sequence_done" {
                self.done = Some(r.0.clone());
            } else {
                self.events.push(r.0.clone());
            }
        }
        if changed {
            self.publish();
        }
    }

    fn publish(&self) {
        let reason = self.done.as_ref().map(|d| d["reason"].clone());
        let (objects, placed) = self.counts;
        self.results.section(
            "sequence",
            json!({"reason": reason, "objects": objects, "placed": placed, "events": self.events,
                "phases": self.phases, "attempts": self.attempts}),
        );
        let ended = reason
            .as_ref()
            .and_then(|r| r.as_str())
            .unwrap_or("the run ended first");
        let mut text = format!("sequence: {ended} ({objects} object(s) started, {placed} placed)");
        for e in &self.events {
            text.push_str(&format!("\n  {}", describe(e)));
        }
        self.results.text("sequence", text);
    }
}

/// One line for an event: its object, kind and what says why.
fn describe(e: &Value) -> String {
    let object = match &e["object"] {
        Value::Null => String::new(),
        n => format!("object {n}: "),
    };
    let kind = e["type"].as_str().unwrap_or("?");
    let detail = match kind {
        "lift_lowered" => format!(
            "to {:.3} m (reach {:.3} m)",
            f(&e["z"]),
            f(&e["reachable_z"])
        ),
        "timeout" => format!("in {}", e["phase"].as_str().unwrap_or("?")),
        "carry_failed" => format!(
            "{} {}, hand at z {:.3} m{}",
            e["phase"].as_str().unwrap_or("?"),
            e["reason"].as_str().unwrap_or("?"),
            f(&e["tcp"][2]),
            if e["released"] == true {
                ", released"
            } else {
                ""
            }
        ),
        "lost" => format!("search {}", e["search"]),
        "search" => format!("{}: {}", e["search"], e["reason"].as_str().unwrap_or("?")),
        "rejected_registrations" => format!("{}", e["count"]),
        _ => e["reason"].as_str().unwrap_or_default().to_owned(),
    };
    format!("{object}{kind} {detail}")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flowgrasp_engine::results::Content;

    #[test]
    fn the_account_keeps_the_outcome_records_in_order_and_the_end() {
        let results = Results::detached("sequencer");
        let mut account = Account::new(results.clone());
        let rec = |v: Value| Record::new(v);
        let section = || {
            results.published().iter().find_map(|c| match &c.content {
                Content::Section(v) if c.name == "sequence" => Some(v.clone()),
                _ => None,
            })
        };
        let empty = json!({"reason": null, "objects": 0, "placed": 0, "events": [], "phases": [], "attempts": []});
        assert_eq!(section(), Some(empty));
        account.note(
            &[
                rec(json!({"type": "phase", "phase": "lift", "object": 2})),
                rec(json!({"type": "lift_lowered", "object": 2, "z": 0.351, "reachable_z": 0.381})),
            ],
            (2, 1),
        );
        account.note(
            &[
                rec(json!({"type": "servo", "stage": "Translate"})),
                rec(json!({"type": "attempt", "t": 9, "object": 2, "held": true, "xy": [0.7, 0.1], "axis_deg": 90.0, "size_cm": [15.0, 10.0]})),
                rec(json!({"type": "search", "reason": "nothing new in view", "search": 1})),
            ],
            (2, 1),
        );
        account.note(
            &[
            rec(json!({"type": "carry_failed", "object": 3, "phase": "place", "reason": "timed out", "tcp": [0.5, -0.2, 0.4], "released": true})),
            rec(json!({"type": "sequence_done", "reason": "no objects left", "objects": 3, "placed": 2})),
            ],
            (3, 2),
        );
        let published = results.published();
        let section = section().expect("a sequence section");
        assert_eq!(section["reason"], "no objects left");
        assert_eq!(
            (&section["objects"], &section["placed"]),
            (&json!(3), &json!(2))
        );
        let kinds: Vec<&str> = section["events"]
            .as_array()
            .expect("events")
            .iter()
            .filter_map(|e| e["type"].as_str())
            .collect();
        assert_eq!(kinds, ["lift_lowered", "search", "carry_failed"]);
        // Phases and attempts go to their own lists, in order, without their type.
        assert_eq!(section["phases"], json!([{"phase": "lift", "object": 2}]));
        assert_eq!(
            section["attempts"],
            json!([{"t": 9, "object": 2, "held": true, "xy": [0.7, 0.1], "axis_deg": 90.0, "size_cm": [15.0, 10.0]}])
        );
        let text = published.iter().find_map(|c| match &c.content {
            Content::Text(t) if c.name == "sequence" => Some(t.clone()),
            _ => None,
        });
        assert_eq!(
            text.expect("a sequence text").lines().collect::<Vec<_>>(),
            [
                "sequence: no objects left (3 object(s) started, 2 placed)",
                "  object 2: lift_lowered to 0.351 m (reach 0.381 m)",
                "  search 1: nothing new in view",
                "  object 3: carry_failed place timed out, hand at z 0.400 m, released",
            ]
        );
    }
}
