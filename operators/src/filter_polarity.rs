//! `filter.polarity`: keeps the events of one polarity.

use crate::per_batch::PerBatch;
use flowgrasp_engine::operator::Operator;
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{Event, PortKind};

/// Keeps ON (`true`) or OFF (`false`) events.
pub struct PolarityFilter {
    pub keep: bool,
}

impl PolarityFilter {
    pub fn apply(&self, events: &mut Vec<Event>) {
        events.retain(|e| e.polarity == self.keep);
    }
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "filter.polarity",
        "keep only ON or only OFF events",
        |ctx| {
            #[derive(serde::Deserialize)]
            struct Params {
                keep: String,
            }
            let filter = PolarityFilter {
                keep: ctx.params::<Params>()?.keep == "on",
            };
            Ok(Box::new(PerBatch(move |events: &mut Vec<Event>| {
                filter.apply(events)
            })) as Box<dyn Operator>)
        },
    )
    .input(PortSpec::new("events", PortKind::Events, "events"))
    .output(PortSpec::new(
        "events",
        PortKind::Events,
        "the events of the kept polarity",
    ))
    .param(ParamSpec::choice(
        "keep",
        &["on", "off"],
        "on",
        "which polarity to keep",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_only_the_chosen_polarity_in_order() {
        let mut events = vec![
            Event::new(1, 0, 0, true),
            Event::new(2, 1, 0, false),
            Event::new(3, 2, 0, true),
        ];
        PolarityFilter { keep: true }.apply(&mut events);
        assert_eq!(
            events,
            vec![Event::new(1, 0, 0, true), Event::new(3, 2, 0, true)]
        );
    }
}
