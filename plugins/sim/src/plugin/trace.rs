//! The run over time, for the report page (the `trace` section, docs/report.md): the events
//! the cell emitted per period of simulated time and the TCP's position at the start of
//! each period. One period is 50 ms, so a 100 s run adds 2 000 counts and points.

use flowgrasp_engine::Event;
use flowgrasp_engine::payload::RobotState;
use serde_json::{Value, json};

/// The period of the trace, µs of simulated time.
pub const TRACE_PERIOD_US: u64 = 50_000;

#[derive(Debug, Default)]
pub struct Trace {
    /// Events with t in [k P, (k + 1) P), for each period k.
    events: Vec<u64>,
    /// [t µs, x, y, z m]: the first robot state at or after each period's start.
    tcp: Vec<[f64; 4]>,
}

impl Trace {
    /// A slice went out with these events and robot states.
    pub fn observe(&mut self, events: &[Event], states: &[RobotState]) {
        for e in events {
            let k = (e.t / TRACE_PERIOD_US) as usize;
            if self.events.len() <= k {
                self.events.resize(k + 1, 0);
            }
            self.events[k] += 1;
        }
        for s in states {
            let next = self.tcp.len() as u64 * TRACE_PERIOD_US;
            if s.t >= next {
                let p = s.tcp_pose.translation.vector;
                // Rounded to 0.1 mm: the page draws it, the report stays small.
                let mm = |v: f64| (v * 1e4).round() / 1e4;
                self.tcp.push([s.t as f64, mm(p.x), mm(p.y), mm(p.z)]);
            }
        }
    }

    pub fn to_json(&self) -> Value {
        json!({
            "period_us": TRACE_PERIOD_US,
            "events": self.events,
            "tcp": self.tcp,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(t: u64, x: f64) -> RobotState {
        let mut s = RobotState {
            t,
            joints: [0.0; 6],
            tcp_pose: Default::default(),
            tcp_speed: [0.0; 6],
            gripper: Default::default(),
            status: Default::default(),
        };
        s.tcp_pose.translation.vector.x = x;
        s
    }

    #[test]
    fn counts_events_per_period_and_samples_the_tcp_once_per_period() {
        let mut trace = Trace::default();
        let events = [
            Event::new(10, 0, 0, true),
            Event::new(49_999, 0, 0, true),
            Event::new(120_000, 0, 0, false),
        ];
        let states: Vec<RobotState> = [0, 2000, 50_000, 52_000, 130_000]
            .iter()
            .map(|&t| state(t, t as f64 * 1e-6))
            .collect();
        trace.observe(&events, &states);
        let json = trace.to_json();
        assert_eq!(json["events"], json!([2, 0, 1]));
        assert_eq!(
            json["tcp"],
            json!([
                [0.0, 0.0, 0.0, 0.0],
                [50_000.0, 0.05, 0.0, 0.0],
                [130_000.0, 0.13, 0.0, 0.0]
            ])
        );
        assert_eq!(json["period_us"], 50_000);
    }
}
