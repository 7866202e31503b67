//! Replay of recorded event streams with exact timestamps.

mod anomalies;
mod options;
mod pacer;
mod reader;
mod reorder;
mod source;
mod writer;

pub use anomalies::{Anomalies, Anomaly, EventChecks};
pub use options::ReplayOptions;
pub use pacer::Pacer;
pub use reader::EventReader;
pub use reorder::Monotonic;
pub use source::ReplaySource;
pub use writer::EventWriter;
