//! `filter.roi`: keeps the events inside a rectangle of the sensor (a crop).

use crate::per_batch::PerBatch;
use flowgrasp_engine::operator::Operator;
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{Event, PortKind};
use serde::Deserialize;

/// The rectangle `[x, x + width) x [y, y + height)`; with `translate`, kept events are
/// shifted so the rectangle's corner becomes (0, 0).
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct RoiFilter {
    pub x: u16,
    pub y: u16,
    pub width: u16,
    pub height: u16,
    pub translate: bool,
}

impl RoiFilter {
    pub fn apply(&self, events: &mut Vec<Event>) {
        let (x0, y0) = (self.x as u32, self.y as u32);
        let (x1, y1) = (x0 + self.width as u32, y0 + self.height as u32);
        events.retain(|e| (x0..x1).contains(&(e.x as u32)) && (y0..y1).contains(&(e.y as u32)));
        if self.translate {
            for e in events.iter_mut() {
                e.x -= self.x;
                e.y -= self.y;
            }
        }
    }
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "filter.roi",
        "keep the events inside a rectangle of the sensor (crop)",
        |ctx| {
            let roi = ctx.params::<RoiFilter>()?;
            Ok(
                Box::new(PerBatch(move |events: &mut Vec<Event>| roi.apply(events)))
                    as Box<dyn Operator>,
            )
        },
    )
    .input(PortSpec::new("events", PortKind::Events, "events"))
    .output(PortSpec::new(
        "events",
        PortKind::Events,
        "the events inside the rectangle",
    ))
    .param(ParamSpec::int("x", 0, "left edge of the rectangle, pixels").range(0.0, 65535.0))
    .param(ParamSpec::int("y", 0, "top edge of the rectangle, pixels").range(0.0, 65535.0))
    .param(ParamSpec::int("width", 65535, "width of the rectangle, pixels").range(0.0, 65535.0))
    .param(ParamSpec::int("height", 65535, "height of the rectangle, pixels").range(0.0, 65535.0))
    .param(ParamSpec::bool(
        "translate",
        false,
        "shift kept events so the rectangle starts at (0, 0)",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_events_inside_and_translates() {
        let roi = RoiFilter {
            x: 10,
            y: 20,
            width: 5,
            height: 5,
            translate: true,
        };
        let mut events = vec![
            Event::new(1, 10, 20, true),
            Event::new(2, 14, 24, false),
            Event::new(3, 15, 22, true),
            Event::new(4, 9, 22, true),
        ];
        roi.apply(&mut events);
        assert_eq!(
            events,
            vec![Event::new(1, 0, 0, true), Event::new(2, 4, 4, false)]
        );
    }
}
