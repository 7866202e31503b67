//! The interface of an event file reader: a streaming decoder of event chunks.

use super::anomalies::Anomalies;
use crate::OpError;
use crate::event::{Event, Resolution};

/// A streaming event decoder. Readers never load a whole file.
pub trait EventReader {
    /// Appends up to about `max` further events to `out`. Returns `Ok(false)` at the end of
    /// the input. On error, `out` holds every event decoded before the fault, so that nothing
    /// already read is lost; the error names the file and the line or byte offset.
    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError>;

    /// Where the event with the given zero-based index (in decode order) came from, e.g.
    /// `"data.txt:1234"` or `"rec.raw: byte offset 5678"`, for error messages.
    fn locate(&self, index: u64) -> String;

    /// How many corrupt packets, messages or words were skipped so far (`on_error: skip`).
    fn skipped(&self) -> u64 {
        0
    }

    /// What the reader saw wrong and dropped so far (`on_error: skip`), by kind. The
    /// anomalies of the events it delivers are counted by their consumer (`EventChecks`).
    fn anomalies(&self) -> Anomalies {
        Anomalies::default()
    }

    /// The sensor geometry declared by the file, if any.
    fn resolution(&self) -> Option<Resolution> {
        None
    }

    /// Counts of the format's own that `flowgrasp info` lists under these names (e.g. the
    /// messages of a bag that name no topic), read after the whole stream.
    fn info_fields(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
}
