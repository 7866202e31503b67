//! An operator core for stateless per-batch event transforms (filters, crops): it applies a
//! function to each event batch in place and emits the batch at its input time.

use flowgrasp_engine::operator::{Operator, Output};
use flowgrasp_engine::{Event, OpError, Payload};

pub struct PerBatch<F>(pub F);

impl<F: FnMut(&mut Vec<Event>) + 'static> Operator for PerBatch<F> {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        if let Payload::Events(mut events) = data {
            (self.0)(&mut events);
            out.emit(0, time, Payload::Events(events));
        }
        Ok(())
    }
}
