//! A [`Source`] runs as a device with no inputs: the device adapter holds its capability,
//! paces its polls and spreads its records over the workers.

use crate::OpError;
use crate::operator::{Device, Source, SourceOutput, SourceStatus};
use crate::payload::Payload;

/// A source seen as a device that never gets input.
struct SourceDevice(Box<dyn Source>);

impl Device for SourceDevice {
    fn on_data(&mut self, input: usize, _time: u64, _data: Payload) -> Result<(), OpError> {
        Err(OpError::new(format!("a source has no input {input}")))
    }

    fn poll(
        &mut self,
        _inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError> {
        self.0.poll(out)
    }
}

/// The device adapter's view of a source core.
pub(crate) fn source_as_device(core: Box<dyn Source>) -> Box<dyn Device> {
    Box::new(SourceDevice(core))
}
