//! Replay of recorded event streams with exact timestamps.

mod reader;

pub use reader::EventReader;
