//! The packages of each direction as typed messages, for protocol versions 1 and 2:
//! [`ClientRequest`] (client to controller) and [`ControllerReply`] (controller to client).

use super::frame::{Package, PackageType, encode_package};
use std::fmt;

/// Severity of a text message ('M'), as in the RTDE guide.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MessageLevel {
    Exception = 0,
    Error = 1,
    Warning = 2,
    Info = 3,
}

impl MessageLevel {
    fn from_byte(b: u8) -> Self {
        match b {
            0 => MessageLevel::Exception,
            1 => MessageLevel::Error,
            2 => MessageLevel::Warning,
            _ => MessageLevel::Info,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ClientRequest {
    RequestProtocolVersion(u16),
    GetControllerVersion,
    /// Version 1 has no frequency.
    SetupOutputs {
        frequency: Option<f64>,
        names: Vec<String>,
    },
    SetupInputs {
        names: Vec<String>,
    },
    Start,
    Pause,
    /// Version 1 has no recipe id.
    Data {
        recipe_id: Option<u8>,
        body: Vec<u8>,
    },
    Message {
        text: String,
        source: String,
        level: MessageLevel,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum ControllerReply {
    ProtocolVersion {
        accepted: bool,
    },
    ControllerVersion {
        major: u32,
        minor: u32,
        bugfix: u32,
        build: u32,
    },
    /// Types (wire type names, `NOT_FOUND`) in request order; version 1 has no id.
    SetupOutputs {
        recipe_id: Option<u8>,
        types: Vec<String>,
    },
    /// Types, `NOT_FOUND` or `IN_USE`, in request order.
    SetupInputs {
        recipe_id: Option<u8>,
        types: Vec<String>,
    },
    Start {
        accepted: bool,
    },
    Pause {
        accepted: bool,
    },
    Data {
        recipe_id: Option<u8>,
        body: Vec<u8>,
    },
    Message {
        text: String,
        source: String,
        level: MessageLevel,
    },
}

/// A package that is not a valid message of its direction.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RequestError {
    UnknownType(u8),
    Malformed { kind: char, reason: String },
}

impl fmt::Display for RequestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RequestError::UnknownType(b) => write!(f, "unknown package type 0x{b:02x}"),
            RequestError::Malformed { kind, reason } => write!(f, "package '{kind}': {reason}"),
        }
    }
}

impl std::error::Error for RequestError {}

fn malformed(kind: PackageType, reason: impl Into<String>) -> RequestError {
    RequestError::Malformed {
        kind: kind.byte() as char,
        reason: reason.into(),
    }
}

/// Comma-separated names; real clients send a trailing comma, so empty names are dropped.
fn names(bytes: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(bytes)
        .split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(str::to_owned)
        .collect()
}

fn exact<const N: usize>(kind: PackageType, payload: &[u8]) -> Result<[u8; N], RequestError> {
    payload.try_into().map_err(|_| {
        malformed(
            kind,
            format!("expected {N} payload bytes, got {}", payload.len()),
        )
    })
}

fn text_message(
    kind: PackageType,
    p: &[u8],
) -> Result<(String, String, MessageLevel), RequestError> {
    let short = || malformed(kind, "truncated text message");
    let n = *p.first().ok_or_else(short)? as usize;
    let text = p.get(1..1 + n).ok_or_else(short)?;
    let m = *p.get(1 + n).ok_or_else(short)? as usize;
    let source = p.get(2 + n..2 + n + m).ok_or_else(short)?;
    let level = *p.get(2 + n + m).ok_or_else(short)?;
    Ok((
        String::from_utf8_lossy(text).into_owned(),
        String::from_utf8_lossy(source).into_owned(),
        MessageLevel::from_byte(level),
    ))
}

fn encode_text(text: &str, source: &str, level: MessageLevel) -> Vec<u8> {
    // Lengths are one byte: longer texts are cut at a character boundary.
    let cut = |s: &str| {
        let mut end = s.len().min(255);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s[..end].as_bytes().to_vec()
    };
    let (t, s) = (cut(text), cut(source));
    let mut p = vec![t.len() as u8];
    p.extend_from_slice(&t);
    p.push(s.len() as u8);
    p.extend_from_slice(&s);
    p.push(level as u8);
    p
}

fn with_id(id: Option<u8>, rest: &[u8]) -> Vec<u8> {
    let mut p: Vec<u8> = id.into_iter().collect();
    p.extend_from_slice(rest);
    p
}

/// Splits off the recipe id of a version 2 package.
fn split_id(
    kind: PackageType,
    p: &[u8],
    version: u16,
) -> Result<(Option<u8>, &[u8]), RequestError> {
    if version >= 2 {
        let (id, rest) = p
            .split_first()
            .ok_or_else(|| malformed(kind, "no recipe id"))?;
        Ok((Some(*id), rest))
    } else {
        Ok((None, p))
    }
}

fn package(kind: PackageType, payload: Vec<u8>) -> Vec<u8> {
    // Every message here fits a u16 size except an oversized data body, which callers
    // build from recipes of at most a few kB; the empty package marks that impossible case.
    encode_package(kind, &payload).unwrap_or_default()
}

impl ClientRequest {
    pub fn decode(p: &Package, version: u16) -> Result<Self, RequestError> {
        let kind = p.kind().ok_or(RequestError::UnknownType(p.type_byte))?;
        let b = &p.payload;
        Ok(match kind {
            PackageType::RequestProtocolVersion => {
                ClientRequest::RequestProtocolVersion(u16::from_be_bytes(exact::<2>(kind, b)?))
            }
            PackageType::GetUrControlVersion => {
                exact::<0>(kind, b)?;
                ClientRequest::GetControllerVersion
            }
            PackageType::SetupOutputs if version >= 2 => {
                let f = b.get(..8).ok_or_else(|| malformed(kind, "no frequency"))?;
                let mut bytes = [0u8; 8];
                bytes.copy_from_slice(f);
                ClientRequest::SetupOutputs {
                    frequency: Some(f64::from_be_bytes(bytes)),
                    names: names(&b[8..]),
                }
            }
            PackageType::SetupOutputs => ClientRequest::SetupOutputs {
                frequency: None,
                names: names(b),
            },
            PackageType::SetupInputs => ClientRequest::SetupInputs { names: names(b) },
            PackageType::Start => {
                exact::<0>(kind, b)?;
                ClientRequest::Start
            }
            PackageType::Pause => {
                exact::<0>(kind, b)?;
                ClientRequest::Pause
            }
            PackageType::DataPackage => {
                let (recipe_id, body) = split_id(kind, b, version)?;
                ClientRequest::Data {
                    recipe_id,
                    body: body.to_vec(),
                }
            }
            PackageType::TextMessage => {
                let (text, source, level) = text_message(kind, b)?;
                ClientRequest::Message {
                    text,
                    source,
                    level,
                }
            }
        })
    }

    pub fn encode(&self, version: u16) -> Vec<u8> {
        match self {
            ClientRequest::RequestProtocolVersion(v) => package(
                PackageType::RequestProtocolVersion,
                v.to_be_bytes().to_vec(),
            ),
            ClientRequest::GetControllerVersion => {
                package(PackageType::GetUrControlVersion, vec![])
            }
            ClientRequest::SetupOutputs { frequency, names } => {
                let mut p = Vec::new();
                if version >= 2 {
                    p.extend_from_slice(&frequency.unwrap_or(125.0).to_be_bytes());
                }
                p.extend_from_slice(names.join(",").as_bytes());
                package(PackageType::SetupOutputs, p)
            }
            ClientRequest::SetupInputs { names } => {
                package(PackageType::SetupInputs, names.join(",").into_bytes())
            }
            ClientRequest::Start => package(PackageType::Start, vec![]),
            ClientRequest::Pause => package(PackageType::Pause, vec![]),
            ClientRequest::Data { recipe_id, body } => {
                package(PackageType::DataPackage, with_id(*recipe_id, body))
            }
            ClientRequest::Message {
                text,
                source,
                level,
            } => package(PackageType::TextMessage, encode_text(text, source, *level)),
        }
    }
}

impl ControllerReply {
    pub fn encode(&self, version: u16) -> Vec<u8> {
        let id = |id: &Option<u8>| if version >= 2 { *id } else { None };
        match self {
            ControllerReply::ProtocolVersion { accepted } => package(
                PackageType::RequestProtocolVersion,
                vec![u8::from(*accepted)],
            ),
            ControllerReply::ControllerVersion {
                major,
                minor,
                bugfix,
                build,
            } => {
                let p = [major, minor, bugfix, build]
                    .iter()
                    .flat_map(|v| v.to_be_bytes())
                    .collect();
                package(PackageType::GetUrControlVersion, p)
            }
            ControllerReply::SetupOutputs { recipe_id, types } => package(
                PackageType::SetupOutputs,
                with_id(id(recipe_id), types.join(",").as_bytes()),
            ),
            ControllerReply::SetupInputs { recipe_id, types } => package(
                PackageType::SetupInputs,
                with_id(id(recipe_id), types.join(",").as_bytes()),
            ),
            ControllerReply::Start { accepted } => {
                package(PackageType::Start, vec![u8::from(*accepted)])
            }
            ControllerReply::Pause { accepted } => {
                package(PackageType::Pause, vec![u8::from(*accepted)])
            }
            ControllerReply::Data { recipe_id, body } => {
                package(PackageType::DataPackage, with_id(id(recipe_id), body))
            }
            ControllerReply::Message {
                text,
                source,
                level,
            } => package(PackageType::TextMessage, encode_text(text, source, *level)),
        }
    }

    pub fn decode(p: &Package, version: u16) -> Result<Self, RequestError> {
        let kind = p.kind().ok_or(RequestError::UnknownType(p.type_byte))?;
        let b = &p.payload;
        let accepted = |b: &[u8]| exact::<1>(kind, b).map(|[v]| v != 0);
        let types = |b: &[u8]| {
            String::from_utf8_lossy(b)
                .split(',')
                .map(str::to_owned)
                .collect()
        };
        Ok(match kind {
            PackageType::RequestProtocolVersion => ControllerReply::ProtocolVersion {
                accepted: accepted(b)?,
            },
            PackageType::GetUrControlVersion => {
                let v = exact::<16>(kind, b)?;
                let at = |i: usize| u32::from_be_bytes([v[i], v[i + 1], v[i + 2], v[i + 3]]);
                ControllerReply::ControllerVersion {
                    major: at(0),
                    minor: at(4),
                    bugfix: at(8),
                    build: at(12),
                }
            }
            PackageType::SetupOutputs => {
                let (recipe_id, rest) = split_id(kind, b, version)?;
                ControllerReply::SetupOutputs {
                    recipe_id,
                    types: types(rest),
                }
            }
            PackageType::SetupInputs => {
                let (recipe_id, rest) = split_id(kind, b, version)?;
                ControllerReply::SetupInputs {
                    recipe_id,
                    types: types(rest),
                }
            }
            PackageType::Start => ControllerReply::Start {
                accepted: accepted(b)?,
            },
            PackageType::Pause => ControllerReply::Pause {
                accepted: accepted(b)?,
            },
            PackageType::DataPackage => {
                let (recipe_id, body) = split_id(kind, b, version)?;
                ControllerReply::Data {
                    recipe_id,
                    body: body.to_vec(),
                }
            }
            PackageType::TextMessage => {
                let (text, source, level) = text_message(kind, b)?;
                ControllerReply::Message {
                    text,
                    source,
                    level,
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rtde::FrameDecoder;

    fn framed(bytes: &[u8]) -> Package {
        let mut d = FrameDecoder::default();
        d.push(bytes);
        d.next_package().expect("framed").expect("whole")
    }

    #[test]
    fn setup_outputs_v2_carries_the_frequency_and_drops_empty_names() {
        let mut bytes = vec![0x00, 0x00, b'O'];
        bytes.extend_from_slice(&500.0f64.to_be_bytes());
        bytes.extend_from_slice(b"timestamp,actual_q,");
        let size = bytes.len() as u16;
        bytes[..2].copy_from_slice(&size.to_be_bytes());
        let request = ClientRequest::decode(&framed(&bytes), 2).expect("valid");
        assert_eq!(
            request,
            ClientRequest::SetupOutputs {
                frequency: Some(500.0),
                names: vec!["timestamp".into(), "actual_q".into()],
            }
        );
        // Version 1: no frequency, the whole payload is names.
        let v1 = ClientRequest::decode(
            &framed(&[0, 11, b'O', b'a', b'c', b't', b'u', b'a', b'l', b'_', b'q']),
            1,
        );
        assert_eq!(
            v1,
            Ok(ClientRequest::SetupOutputs {
                frequency: None,
                names: vec!["actual_q".into()]
            })
        );
    }

    #[test]
    fn replies_have_the_controllers_bytes() {
        let reply = ControllerReply::SetupOutputs {
            recipe_id: Some(1),
            types: vec!["DOUBLE".into(), "NOT_FOUND".into()],
        };
        assert_eq!(reply.encode(2), b"\x00\x14O\x01DOUBLE,NOT_FOUND".to_vec());
        assert_eq!(reply.encode(1), b"\x00\x13ODOUBLE,NOT_FOUND".to_vec());
        let version = ControllerReply::ControllerVersion {
            major: 5,
            minor: 4,
            bugfix: 3,
            build: 0,
        };
        assert_eq!(
            version.encode(2),
            [0, 19, b'v', 0, 0, 0, 5, 0, 0, 0, 4, 0, 0, 0, 3, 0, 0, 0, 0]
        );
        assert_eq!(
            ControllerReply::ProtocolVersion { accepted: true }.encode(2),
            [0, 4, b'V', 1]
        );
        let msg = ControllerReply::Message {
            text: "bad".into(),
            source: "RTDE".into(),
            level: MessageLevel::Error,
        };
        let bytes = msg.encode(2);
        assert_eq!(bytes, b"\x00\x0dM\x03bad\x04RTDE\x01".to_vec());
        assert_eq!(ControllerReply::decode(&framed(&bytes), 2), Ok(msg));
    }

    #[test]
    fn requests_round_trip_and_bad_ones_say_why() {
        for request in [
            ClientRequest::RequestProtocolVersion(2),
            ClientRequest::GetControllerVersion,
            ClientRequest::SetupInputs {
                names: vec!["input_int_register_0".into()],
            },
            ClientRequest::Start,
            ClientRequest::Data {
                recipe_id: Some(3),
                body: vec![0, 0, 0, 1],
            },
        ] {
            assert_eq!(
                ClientRequest::decode(&framed(&request.encode(2)), 2),
                Ok(request)
            );
        }
        assert_eq!(
            ClientRequest::decode(&framed(&[0, 4, b'V', 2]), 2)
                .unwrap_err()
                .to_string(),
            "package 'V': expected 2 payload bytes, got 1"
        );
        assert_eq!(
            ClientRequest::decode(&framed(&[0, 3, b'x']), 2),
            Err(RequestError::UnknownType(b'x'))
        );
        assert_eq!(
            ClientRequest::decode(&framed(&[0, 3, b'U']), 2)
                .unwrap_err()
                .to_string(),
            "package 'U': no recipe id"
        );
    }
}
