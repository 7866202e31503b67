//! The script connection of `ur.rtde`: URScript lines out; back, without blocking, the
//! refusals the served controller writes on the same connection (`error: ...` lines). A
//! real controller streams binary state packages on these ports instead: they are read and
//! dropped (a refusal there shows as the protective stop that RTDE reports).

use crate::rtde_link::connect_stream;
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// Bytes kept of an unfinished line (binary state packages have no line ends).
const LINE_LIMIT: usize = 4096;

pub struct ScriptLink {
    stream: TcpStream,
    pending: Vec<u8>,
    pub address: String,
}

impl ScriptLink {
    pub fn connect(host: &str, port: u16, timeout: Duration) -> Result<ScriptLink, String> {
        let stream = connect_stream(host, port, timeout)
            .map_err(|e| format!("script port: {e}"))?;
        stream
            .set_write_timeout(Some(timeout))
            .map_err(|e| e.to_string())?;
        Ok(ScriptLink {
            stream,
            pending: Vec::new(),
            address: format!("{host}:{port}"),
        })
    }

    pub fn send(&mut self, line: &str) -> Result<(), String> {
        self.stream.write_all(line.as_bytes()).map_err(|e| {
            format!("lost the script connection to {}: {e}", self.address)
        })
    }

    /// The `error:` lines that have arrived. `Err`: the connection is lost.
    pub fn refusals(&mut self) -> Result<Vec<String>, String> {
        let lost = |e: String| format!("lost the script connection to {}: {e}", self.address);
        self.stream
            .set_nonblocking(true)
            .map_err(|e| lost(e.to_string()))?;
        let mut buf = [0u8; 4096];
        let result = loop {
            match self.stream.read(&mut buf) {
                Ok(0) => break Err(lost("closed by the controller".into())),
                Ok(n) => self.pending.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => break Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => break Err(lost(e.to_string())),
            }
        };
        self.stream
            .set_nonblocking(false)
            .map_err(|e| lost(e.to_string()))?;
        let mut refusals = Vec::new();
        while let Some(end) = self.pending.iter().position(|b| *b == b'\n') {
            let line: Vec<u8> = self.pending.drain(..=end).collect();
            let text = String::from_utf8_lossy(&line);
            let text = text.trim_end();
            if text.starts_with("error:") {
                refusals.push(text.to_owned());
            }
        }
        if self.pending.len() > LINE_LIMIT {
            self.pending.clear();
        }
        // Refusals first: a controller that refuses and then closes said why.
        if !refusals.is_empty() {
            return Ok(refusals);
        }
        result.map(|()| refusals)
    }
}
