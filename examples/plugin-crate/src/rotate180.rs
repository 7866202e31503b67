//! `transform.rotate180`: turns events by half a turn on the sensor, (x, y) -> (w-1-x,
//! h-1-y), for a camera mounted upside down. Stateless, so every worker turns its own
//! batches (`Exchange::Pipeline`, the default).

use flowgrasp::engine::operator::{Operator, Output};
use flowgrasp::engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp::engine::{Event, OpError, Payload, PortKind};
use serde::Deserialize;

/// The parameters; the engine fills in the declared defaults before deserialising.
#[derive(Deserialize)]
struct Params {
    width: u16,
    height: u16,
}

/// The core: plain Rust, no timely.
struct Rotate180 {
    params: Params,
}

impl Rotate180 {
    /// The turned event, or an error naming an event outside the declared sensor.
    fn turn(&self, e: &Event) -> Result<Event, OpError> {
        let Params { width, height } = self.params;
        if e.x >= width || e.y >= height {
            return Err(OpError::new(format!(
                "event at ({}, {}), t = {} us, is outside the {width}x{height} sensor",
                e.x, e.y, e.t
            )));
        }
        Ok(Event::new(e.t, width - 1 - e.x, height - 1 - e.y, e.polarity))
    }
}

impl Operator for Rotate180 {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::Events(events) = data else {
            return Err(OpError::unexpected_input("transform.rotate180", input, data.kind()));
        };
        let turned = events.iter().map(|e| self.turn(e)).collect::<Result<_, _>>()?;
        out.emit(0, time, Payload::Events(turned));
        Ok(())
    }
}

/// The descriptor: what `describe` prints and what `check` tests graphs against.
pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "transform.rotate180",
        "turn events by half a turn on the sensor (a camera mounted upside down)",
        |ctx| Ok(Box::new(Rotate180 { params: ctx.params()? }) as Box<dyn Operator>),
    )
    .input(PortSpec::new("events", PortKind::Events, "events"))
    .output(PortSpec::new("events", PortKind::Events, "the turned events"))
    .param(ParamSpec::int("width", 346, "sensor width, pixels").range(1.0, 65535.0))
    .param(ParamSpec::int("height", 260, "sensor height, pixels").range(1.0, 65535.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn core(width: u16, height: u16) -> Rotate180 {
        Rotate180 {
            params: Params { width, height },
        }
    }

    #[test]
    fn corners_swap_and_time_and_polarity_stay() {
        let mut core = core(346, 260);
        let mut out = Output::default();
        let events = vec![Event::new(5, 0, 0, true), Event::new(7, 345, 259, false)];
        core.on_data(0, 5, Payload::Events(events), &mut out).unwrap();
        assert_eq!(
            out.take(),
            vec![(
                0,
                5,
                Payload::Events(vec![Event::new(5, 345, 259, true), Event::new(7, 0, 0, false)])
            )]
        );
    }

    #[test]
    fn an_event_outside_the_sensor_is_an_error_naming_it() {
        let mut core = core(10, 10);
        let mut out = Output::default();
        let err = core
            .on_data(0, 3, Payload::Events(vec![Event::new(3, 10, 2, true)]), &mut out)
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "event at (10, 2), t = 3 us, is outside the 10x10 sensor"
        );
    }
}
