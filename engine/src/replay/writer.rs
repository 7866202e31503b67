//! The interface of an event file writer.

use crate::OpError;
use crate::event::Event;

/// A streaming event encoder.
pub trait EventWriter {
    /// Appends events (in time order) to the output.
    fn write(&mut self, events: &[Event]) -> Result<(), OpError>;

    /// Writes what is buffered and closes the output (trailers, index). Called once.
    fn finish(&mut self) -> Result<(), OpError>;
}
