//! Package framing: the 3-byte header and a decoder that cuts a byte stream into packages
//! (a TCP read may hold part of a package or several).

use std::fmt;

pub const HEADER_SIZE: usize = 3;

/// The package types of the RTDE guide (the ASCII letter is the type byte).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PackageType {
    RequestProtocolVersion,
    GetUrControlVersion,
    TextMessage,
    DataPackage,
    SetupOutputs,
    SetupInputs,
    Start,
    Pause,
}

impl PackageType {
    pub fn byte(self) -> u8 {
        match self {
            PackageType::RequestProtocolVersion => b'V',
            PackageType::GetUrControlVersion => b'v',
            PackageType::TextMessage => b'M',
            PackageType::DataPackage => b'U',
            PackageType::SetupOutputs => b'O',
            PackageType::SetupInputs => b'I',
            PackageType::Start => b'S',
            PackageType::Pause => b'P',
        }
    }

    pub fn from_byte(b: u8) -> Option<Self> {
        Some(match b {
            b'V' => PackageType::RequestProtocolVersion,
            b'v' => PackageType::GetUrControlVersion,
            b'M' => PackageType::TextMessage,
            b'U' => PackageType::DataPackage,
            b'O' => PackageType::SetupOutputs,
            b'I' => PackageType::SetupInputs,
            b'S' => PackageType::Start,
            b'P' => PackageType::Pause,
            _ => return None,
        })
    }
}

/// One framed package: its type byte (known or not) and its payload.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Package {
    pub type_byte: u8,
    pub payload: Vec<u8>,
}

impl Package {
    pub fn kind(&self) -> Option<PackageType> {
        PackageType::from_byte(self.type_byte)
    }
}

/// The header announced a size the framing cannot follow: the stream is out of step.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameError {
    /// Offset of the bad header in the stream.
    pub offset: u64,
    pub size: u16,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "package at byte {}: size {} is smaller than the {HEADER_SIZE}-byte header",
            self.offset, self.size
        )
    }
}

impl std::error::Error for FrameError {}

/// Header and payload as bytes; `None` if the payload does not fit a `u16` size.
pub fn encode_package(kind: PackageType, payload: &[u8]) -> Option<Vec<u8>> {
    let size = u16::try_from(payload.len() + HEADER_SIZE).ok()?;
    let mut out = Vec::with_capacity(size as usize);
    out.extend_from_slice(&size.to_be_bytes());
    out.push(kind.byte());
    out.extend_from_slice(payload);
    Some(out)
}

/// Accumulates received bytes and yields whole packages.
#[derive(Debug, Default)]
pub struct FrameDecoder {
    buffer: Vec<u8>,
    /// Stream offset of `buffer[0]`.
    offset: u64,
}

impl FrameDecoder {
    pub fn push(&mut self, bytes: &[u8]) {
        self.buffer.extend_from_slice(bytes);
    }

    /// The next whole package, `Ok(None)` when more bytes are needed.
    pub fn next_package(&mut self) -> Result<Option<Package>, FrameError> {
        if self.buffer.len() < HEADER_SIZE {
            return Ok(None);
        }
        let size = u16::from_be_bytes([self.buffer[0], self.buffer[1]]);
        if (size as usize) < HEADER_SIZE {
            return Err(FrameError {
                offset: self.offset,
                size,
            });
        }
        if self.buffer.len() < size as usize {
            return Ok(None);
        }
        let package = Package {
            type_byte: self.buffer[2],
            payload: self.buffer[HEADER_SIZE..size as usize].to_vec(),
        };
        self.buffer.drain(..size as usize);
        self.offset += size as u64;
        Ok(Some(package))
    }

    /// Bytes of an unfinished package (what a dropped connection left behind), with the
    /// size its header announced when the header is complete.
    pub fn pending(&self) -> (usize, Option<u16>) {
        let size =
            (self.buffer.len() >= 2).then(|| u16::from_be_bytes([self.buffer[0], self.buffer[1]]));
        (self.buffer.len(), size)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_the_header_big_endian_with_its_own_size() {
        let bytes = encode_package(PackageType::RequestProtocolVersion, &[0, 2]).expect("fits");
        assert_eq!(bytes, [0x00, 0x05, b'V', 0x00, 0x02]);
        let start = encode_package(PackageType::Start, &[]).expect("fits");
        assert_eq!(start, [0x00, 0x03, b'S']);
        assert!(encode_package(PackageType::TextMessage, &[0; 65533]).is_none());
    }

    #[test]
    fn decodes_split_and_joined_packages() {
        let mut d = FrameDecoder::default();
        d.push(&[0x00, 0x05, b'V', 0x00]);
        assert_eq!(d.next_package(), Ok(None));
        assert_eq!(d.pending(), (4, Some(5)));
        d.push(&[0x02, 0x00, 0x03, b'S', 0x00, 0x04, b'?', 0x07]);
        let v = d.next_package().expect("framed").expect("whole");
        assert_eq!(
            (v.kind(), v.payload),
            (Some(PackageType::RequestProtocolVersion), vec![0, 2])
        );
        let s = d.next_package().expect("framed").expect("whole");
        assert_eq!((s.kind(), s.payload.len()), (Some(PackageType::Start), 0));
        // An unknown type is still framed: the caller answers it.
        let q = d.next_package().expect("framed").expect("whole");
        assert_eq!((q.type_byte, q.kind(), q.payload), (b'?', None, vec![7]));
        assert_eq!(d.pending(), (0, None));
    }

    #[test]
    fn a_size_below_the_header_is_an_error_with_its_offset() {
        let mut d = FrameDecoder::default();
        d.push(&[0x00, 0x03, b'S', 0x00, 0x02, b'S']);
        assert!(d.next_package().expect("framed").is_some());
        let e = d.next_package().unwrap_err();
        assert_eq!(e, FrameError { offset: 3, size: 2 });
        assert_eq!(
            e.to_string(),
            "package at byte 3: size 2 is smaller than the 3-byte header"
        );
    }
}
