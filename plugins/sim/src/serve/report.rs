//! The served session's report: the same `grasps`, `summary` and `timing` sections as
//! `run --report` (built by the cell's `RunLog`), and a `serve` section with what the
//! controller did.

use super::controller::Controller;
use super::ports::Service;
use serde_json::{Value, json};

pub fn build(c: &Controller, base: u16, bind: &str) -> (Value, String) {
    let sections = c.log.sections(&c.world, None);
    let snapshot = c.snapshot();
    let ports: serde_json::Map<String, Value> = Service::ALL
        .iter()
        .map(|s| (s.to_string(), s.port(base).map_or(Value::Null, Value::from)))
        .collect();
    let s = &c.stats;
    let serve = json!({
        "bind": bind,
        "ports": ports,
        "ticks": snapshot.tick,
        "late_ticks": s.late_ticks,
        "programs": s.programs,
        "commands": s.commands,
        "refused": s.refused,
        "protocol_errors": s.protocol_errors,
        "errors": s.errors,
        "dropped_samples": s.dropped_samples,
        "hand": hand(c),
        "final": {
            "timestamp": snapshot.timestamp,
            "actual_q": snapshot.q,
            "actual_TCP_pose": snapshot.tcp_pose,
            "safety_mode": snapshot.safety_mode,
        },
    });
    let text = format!(
        "{}serve: {} ticks ({} late), {} program(s), {} command(s), {} refused, {} protocol error(s), {} stream sample(s) dropped\n",
        sections.text,
        snapshot.tick,
        s.late_ticks,
        s.programs,
        s.commands,
        s.refused,
        s.protocol_errors,
        s.dropped_samples
    );
    let report = json!({
        "grasps": sections.grasps,
        "summary": sections.summary,
        "timing": sections.timing,
        "serve": serve,
    });
    (report, text)
}

/// The hand's part: what its clients asked and where its fingers ended, in the protocol's
/// encoder counts as `FGET P` reads them.
fn hand(c: &Controller) -> Value {
    use flowgrasp_bh8_protocol::units::{FINGERS, SPREAD};
    let (hand, stats) = (&c.world.hand, &c.hand.stats);
    json!({
        "commands": stats.commands,
        "errors": stats.errors,
        "stalls": stats.stalls,
        "final": {
            "closure": hand.closure,
            "spread": hand.spread,
            "holding": hand.holding,
            "positions": [
                FINGERS.to_counts(hand.closure),
                FINGERS.to_counts(hand.closure),
                FINGERS.to_counts(hand.closure),
                SPREAD.to_counts(hand.spread),
            ],
        },
    })
}
