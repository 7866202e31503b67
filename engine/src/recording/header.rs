//! The file header: magic, format version, and a JSON description of the stream.

use crate::OpError;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};

/// The first eight bytes. The CR-LF pair and the 0x1A byte reveal text-mode transfers, as
/// in PNG's signature.
pub const MAGIC: [u8; 8] = *b"FGREC\r\n\x1a";

pub const FORMAT_VERSION: u16 = 1;

/// Headers larger than this are refused (a corrupt length must not allocate unbounded memory).
const MAX_HEADER_BYTES: usize = 1 << 16;

/// What the recording holds. Stored as JSON so later versions can add keys.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// Port kind name of the recorded stream (`events`, `poses`, ...).
    pub kind: String,
    /// Sensor geometry, when known.
    pub width: Option<u16>,
    pub height: Option<u16>,
    pub flowgrasp_version: String,
    /// Hash of the graph that produced the stream (0 when not produced by a graph), hex.
    pub graph_hash: String,
}

impl Header {
    pub fn new(kind: &str, resolution: Option<crate::Resolution>, graph_hash: u64) -> Self {
        Header {
            kind: kind.to_owned(),
            width: resolution.map(|r| r.width),
            height: resolution.map(|r| r.height),
            flowgrasp_version: env!("CARGO_PKG_VERSION").to_owned(),
            graph_hash: format!("{graph_hash:016x}"),
        }
    }

    /// Writes magic, version, length, JSON and the CRC-32 of version..JSON. Returns the bytes
    /// written.
    pub(crate) fn write_to(&self, out: &mut impl Write) -> std::io::Result<u64> {
        let json = serde_json::to_vec(self).map_err(std::io::Error::other)?;
        let mut body = Vec::with_capacity(6 + json.len());
        body.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        body.extend_from_slice(&(json.len() as u32).to_le_bytes());
        body.extend_from_slice(&json);
        out.write_all(&MAGIC)?;
        out.write_all(&body)?;
        out.write_all(&crc32fast::hash(&body).to_le_bytes())?;
        Ok((MAGIC.len() + body.len() + 4) as u64)
    }

    /// Reads and checks the header. Returns it with its length in bytes.
    pub(crate) fn read_from(input: &mut impl Read, name: &str) -> Result<(Header, u64), OpError> {
        let mut magic = [0u8; 8];
        read_exact(input, &mut magic, name, 0, "magic")?;
        if magic != MAGIC {
            return Err(OpError::new(format!(
                "{name}: byte offset 0: not a flowgrasp recording (bad magic {:02x?})",
                &magic
            )));
        }
        let mut fixed = [0u8; 6];
        read_exact(input, &mut fixed, name, 8, "header")?;
        let version = u16::from_le_bytes([fixed[0], fixed[1]]);
        if version != FORMAT_VERSION {
            return Err(OpError::new(format!(
                "{name}: byte offset 8: recording format version {version}, this flowgrasp reads version {FORMAT_VERSION}"
            )));
        }
        let len = u32::from_le_bytes([fixed[2], fixed[3], fixed[4], fixed[5]]) as usize;
        if len > MAX_HEADER_BYTES {
            return Err(OpError::new(format!(
                "{name}: byte offset 10: header length {len} exceeds {MAX_HEADER_BYTES} bytes: corrupt header"
            )));
        }
        let mut json = vec![0u8; len];
        read_exact(input, &mut json, name, 14, "header")?;
        let mut crc = [0u8; 4];
        read_exact(input, &mut crc, name, 14 + len as u64, "header checksum")?;
        let mut hasher = crc32fast::Hasher::new();
        hasher.update(&fixed);
        hasher.update(&json);
        if hasher.finalize() != u32::from_le_bytes(crc) {
            return Err(OpError::new(format!(
                "{name}: byte offset 8: header checksum mismatch: corrupt header"
            )));
        }
        let header: Header = serde_json::from_slice(&json)
            .map_err(|e| OpError::new(format!("{name}: byte offset 14: header JSON: {e}")))?;
        Ok((header, 18 + len as u64))
    }
}

fn read_exact(
    input: &mut impl Read,
    buf: &mut [u8],
    name: &str,
    offset: u64,
    what: &str,
) -> Result<(), OpError> {
    input.read_exact(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            OpError::new(format!(
                "{name}: byte offset {offset}: file ends inside the {what}"
            ))
        } else {
            OpError::new(format!("{name}: byte offset {offset}: {e}"))
        }
    })
}
