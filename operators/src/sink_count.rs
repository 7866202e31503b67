//! `sink.count`: counts what arrives and prints the totals at the end.

use flowgrasp_engine::operator::{Operator, Output};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, PortSpec};
use flowgrasp_engine::{OpError, Payload, PortKind};

/// Totals of one stream.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Totals {
    pub records: u64,
    pub items: u64,
    /// ON events, for event streams.
    pub on: u64,
    pub first_time: Option<u64>,
    pub last_time: Option<u64>,
    pub kind: Option<PortKind>,
}

impl Totals {
    pub fn add(&mut self, time: u64, payload: &Payload) {
        self.records += 1;
        self.items += payload.len() as u64;
        if let Payload::Events(events) = payload {
            self.on += events.iter().filter(|e| e.polarity).count() as u64;
        }
        self.first_time = Some(self.first_time.map_or(time, |t| t.min(time)));
        self.last_time = Some(self.last_time.map_or(time, |t| t.max(time)));
        self.kind.get_or_insert(payload.kind());
    }

    /// `NODE: N events (M on) in B records, times T0..T1 µs`.
    pub fn line(&self, node: &str) -> String {
        let kind = self.kind.map_or("items", |k| k.name());
        let on = if self.kind == Some(PortKind::Events) {
            format!(" ({} on)", self.on)
        } else {
            String::new()
        };
        let span = match (self.first_time, self.last_time) {
            (Some(a), Some(b)) => format!(", times {a}..{b} µs"),
            _ => String::new(),
        };
        format!(
            "{node}: {} {kind}{on} in {} records{span}",
            self.items, self.records
        )
    }
}

struct CountSink {
    node: String,
    totals: Totals,
}

impl Operator for CountSink {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        _: &mut Output,
    ) -> Result<(), OpError> {
        self.totals.add(time, &data);
        Ok(())
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _: &mut Output) -> Result<(), OpError> {
        if frontier.is_none() {
            println!("{}", self.totals.line(&self.node));
        }
        Ok(())
    }
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "sink.count",
        "count records and items of any stream; print the totals at the end",
        |ctx| {
            Ok(Box::new(CountSink {
                node: ctx.node.clone(),
                totals: Totals::default(),
            }) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new("in", PortKind::Any, "the stream to count"))
    .exchange(Exchange::Single)
}
