//! The interface of an event file writer.

use crate::OpError;
use crate::event::Event;

/// A streaming event encoder.
pub trait EventWriter {
    /// Appends events (in time order) to the output.
    fn write(&mut self, events: &[Event]) -> Result<(), OpError>;

    /// Writes what is buffered and the trailers (index), then the output replaces its target
    /// (see `output`: until then it is `NAME.partial`). Called once, at a successful end;
    /// a writer dropped without it leaves the target as it was.
    fn finish(&mut self) -> Result<(), OpError>;
}
