//! The RTDE connection of `ur.rtde`: protocol version 2, the controller's version, one
//! output recipe ([`OUTPUTS`]) at the asked frequency, start; then the data packages as
//! [`Sample`]s, read without blocking. Framing, messages and recipes are the protocol
//! crate's, the same code the served controller speaks.

use crate::sample::{OUTPUTS, Sample};
use flowgrasp_ur_protocol::rtde::{
    ClientRequest, ControllerReply, FrameDecoder, MessageLevel, NOT_FOUND, Recipe, WireType,
};
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

const VERSION: u16 = 2;

/// The controller's version as it answered it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ControllerVersion {
    pub major: u32,
    pub minor: u32,
    pub bugfix: u32,
    pub build: u32,
}

impl std::fmt::Display for ControllerVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}.{}.{}.{}",
            self.major, self.minor, self.bugfix, self.build
        )
    }
}

/// What one read of the stream brought.
#[derive(Debug, Default)]
pub struct Received {
    pub samples: Vec<Sample>,
    /// Error and exception text messages from the controller.
    pub errors: Vec<String>,
}

pub struct RtdeLink {
    stream: TcpStream,
    decoder: FrameDecoder,
    recipe: Recipe,
    pub address: String,
    pub version: ControllerVersion,
}

/// Connects to `host:port` within `timeout`.
pub fn connect_stream(host: &str, port: u16, timeout: Duration) -> Result<TcpStream, String> {
    let address = format!("{host}:{port}");
    let addrs: Vec<_> = address
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {address}: {e}"))?
        .collect();
    let mut last = format!("{address}: no address");
    for a in addrs {
        match TcpStream::connect_timeout(&a, timeout) {
            Ok(s) => {
                let _ = s.set_nodelay(true);
                return Ok(s);
            }
            Err(e) => last = format!("cannot connect to {address}: {e}"),
        }
    }
    Err(last)
}

impl RtdeLink {
    /// Connects and sets up the stream; the error says which step failed and why.
    pub fn connect(
        host: &str,
        port: u16,
        frequency: f64,
        timeout: Duration,
    ) -> Result<RtdeLink, String> {
        let stream = connect_stream(host, port, timeout)?;
        let address = format!("{host}:{port}");
        let mut link = RtdeLink {
            stream,
            decoder: FrameDecoder::default(),
            recipe: Recipe {
                id: 0,
                names: Vec::new(),
                types: Vec::new(),
            },
            address: address.clone(),
            version: ControllerVersion {
                major: 0,
                minor: 0,
                bugfix: 0,
                build: 0,
            },
        };
        let deadline = Instant::now() + timeout;
        let fail = |step: &str, e: String| format!("RTDE {address}: {step}: {e}");
        link.send(&ClientRequest::RequestProtocolVersion(VERSION), 1)
            .map_err(|e| fail("protocol version", e))?;
        match link
            .answer(deadline, 1)
            .map_err(|e| fail("protocol version", e))?
        {
            ControllerReply::ProtocolVersion { accepted: true } => {}
            other => {
                return Err(fail(
                    "protocol version",
                    format!("version {VERSION} refused ({other:?})"),
                ));
            }
        }
        link.send(&ClientRequest::GetControllerVersion, VERSION)
            .map_err(|e| fail("controller version", e))?;
        match link
            .answer(deadline, VERSION)
            .map_err(|e| fail("controller version", e))?
        {
            ControllerReply::ControllerVersion {
                major,
                minor,
                bugfix,
                build,
            } => {
                link.version = ControllerVersion {
                    major,
                    minor,
                    bugfix,
                    build,
                }
            }
            other => return Err(fail("controller version", format!("answered {other:?}"))),
        }
        let names: Vec<String> = OUTPUTS.iter().map(|n| n.to_string()).collect();
        link.send(
            &ClientRequest::SetupOutputs {
                frequency: Some(frequency),
                names: names.clone(),
            },
            VERSION,
        )
        .map_err(|e| fail("output setup", e))?;
        let (recipe_id, types) = match link
            .answer(deadline, VERSION)
            .map_err(|e| fail("output setup", e))?
        {
            ControllerReply::SetupOutputs {
                recipe_id: Some(id),
                types,
            } => (id, types),
            other => return Err(fail("output setup", format!("answered {other:?}"))),
        };
        let missing: Vec<&str> = names
            .iter()
            .zip(&types)
            .filter(|(_, t)| t.as_str() == NOT_FOUND)
            .map(|(n, _)| n.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(fail(
                "output setup",
                format!("the controller has no {}", missing.join(", ")),
            ));
        }
        if recipe_id == 0 || types.len() != names.len() {
            return Err(fail(
                "output setup",
                format!("refused at {frequency} Hz (types {types:?})"),
            ));
        }
        let types: Vec<WireType> = types
            .iter()
            .filter_map(|t| WireType::from_name(t))
            .collect();
        link.recipe = Recipe {
            id: recipe_id,
            names,
            types,
        };
        link.send(&ClientRequest::Start, VERSION)
            .map_err(|e| fail("start", e))?;
        match link
            .answer(deadline, VERSION)
            .map_err(|e| fail("start", e))?
        {
            ControllerReply::Start { accepted: true } => {}
            other => return Err(fail("start", format!("refused ({other:?})"))),
        }
        link.stream
            .set_nonblocking(true)
            .map_err(|e| fail("start", e.to_string()))?;
        Ok(link)
    }

    fn send(&mut self, request: &ClientRequest, version: u16) -> Result<(), String> {
        self.stream
            .write_all(&request.encode(version))
            .map_err(|e| e.to_string())
    }

    /// The next reply that is not a data package, reading until `deadline`; an error text
    /// message before it is the error.
    fn answer(&mut self, deadline: Instant, version: u16) -> Result<ControllerReply, String> {
        let mut buf = [0u8; 4096];
        loop {
            while let Some(p) = self.decoder.next_package().map_err(|e| e.to_string())? {
                match ControllerReply::decode(&p, version).map_err(|e| e.to_string())? {
                    ControllerReply::Data { .. } => {}
                    ControllerReply::Message { text, level, .. }
                        if matches!(level, MessageLevel::Error | MessageLevel::Exception) =>
                    {
                        return Err(format!("the controller says: {text}"));
                    }
                    ControllerReply::Message { .. } => {}
                    reply => return Ok(reply),
                }
            }
            let wait = deadline.saturating_duration_since(Instant::now());
            if wait.is_zero() {
                return Err("no answer in time".into());
            }
            self.stream
                .set_read_timeout(Some(wait))
                .map_err(|e| e.to_string())?;
            match self.stream.read(&mut buf) {
                Ok(0) => return Err("the controller closed the connection".into()),
                Ok(n) => self.decoder.push(&buf[..n]),
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Err("no answer in time".into());
                }
                Err(e) => return Err(e.to_string()),
            }
        }
    }

    /// Every package that has arrived, without waiting. `Err`: the connection is lost or
    /// out of step (the text says which).
    pub fn receive(&mut self) -> Result<Received, String> {
        let mut buf = [0u8; 16384];
        loop {
            match self.stream.read(&mut buf) {
                Ok(0) => {
                    return Err(format!(
                        "lost the RTDE connection to {}: closed by the controller",
                        self.address
                    ));
                }
                Ok(n) => self.decoder.push(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(format!("lost the RTDE connection to {}: {e}", self.address));
                }
            }
        }
        let mut out = Received::default();
        let bad = |e: String| format!("RTDE stream from {}: {e}", self.address);
        while let Some(p) = self
            .decoder
            .next_package()
            .map_err(|e| bad(e.to_string()))?
        {
            match ControllerReply::decode(&p, VERSION).map_err(|e| bad(e.to_string()))? {
                ControllerReply::Data {
                    recipe_id: Some(id),
                    body,
                } if id == self.recipe.id => {
                    let values = self.recipe.decode(&body).map_err(|e| bad(e.to_string()))?;
                    let sample = Sample::from_values(&values)
                        .ok_or_else(|| bad("a data package of other types".into()))?;
                    out.samples.push(sample);
                }
                ControllerReply::Message { text, level, .. }
                    if matches!(level, MessageLevel::Error | MessageLevel::Exception) =>
                {
                    out.errors.push(text);
                }
                _ => {}
            }
        }
        Ok(out)
    }
}
