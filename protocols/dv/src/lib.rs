//! iniVation DV's AEDAT 4 wire format, with no graph and no simulator: the AEDAT 4 file
//! reader and writer of flowgrasp-formats, the DV network nodes (`camera.dv`, `sink.dv`) and
//! the served cell's camera (`flowgrasp sim serve`) all speak through this crate.
//!
//! - [`header`]: the file's version line and the IOHeader flatbuffer with its stream list.
//! - [`packet`]: packets (8-byte header, LZ4 or Zstd compressed `EventPacket` flatbuffers).
//! - [`net`]: the DV network stream of dv-processing's `NetworkWriter` / `NetworkReader`,
//!   read from a socket packet by packet; [`server`] serves one to several clients.
//!
//! Sources: iniVation's "AEDAT 4.0" format documentation, the DV flatbuffer schemas
//! (`IOHeader`, `EventPacket`), dv-processing 2.0's `io/network_writer.hpp`,
//! `io/network_reader.hpp`, `io/reader.hpp` and `io/writer.hpp`.

mod events;
mod flatbuf;
pub mod header;
mod lz4block;
mod lz4frame;
pub mod net;
pub mod packet;
pub mod server;

pub use header::{Compression, Header, Stream};
