//! flowgrasp's own recording format (`.fgr`): a versioned header and length-prefixed,
//! CRC-checked blocks, one per timely record. The layout is specified in
//! `docs/recording-format.md`; this module is its only implementation.

mod block;
mod header;
mod reader;
mod writer;

pub use header::{FORMAT_VERSION, Header, MAGIC};
pub use reader::{RecordingEnd, RecordingReader};
pub use writer::{FlushPolicy, RecordingWriter};

/// Bodies larger than this are refused: a corrupt length field must not allocate unbounded
/// memory.
pub const MAX_BLOCK_BYTES: usize = 64 << 20;

/// Largest number of events per block; larger batches are split.
pub const MAX_BLOCK_EVENTS: usize = 1 << 20;
