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
        let stream =
            connect_stream(host, port, timeout).map_err(|e| format!("script port: {e}"))?;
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
        self.stream
            .write_all(line.as_bytes())
            .map_err(|e| format!("lost the script connection to {}: {e}", self.address))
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
            // Binary bytes before it have no line end of their own.
            if let Some(at) = text.find("error:") {
                refusals.push(text[at..].trim_end().to_owned());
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    /// A controller that streams binary state, then refuses a script, then closes: the
    /// refusal is read past the binary bytes, and the close is a lost connection.
    #[test]
    fn refusals_are_read_past_binary_state_and_a_close_is_lost() {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
        let port = listener.local_addr().expect("addr").port();
        let server = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().expect("accept");
            let mut line = [0u8; 13];
            s.read_exact(&mut line).expect("the script line");
            assert_eq!(&line, b"stopl(2)\nend\n");
            s.write_all(&[0, 0, 0, 7, 16, 1, 2]).expect("binary state");
            s.write_all(b"error: secondary: script refused: line 2:1: unexpected 'end'\n")
                .expect("refusal");
        });
        let mut link =
            ScriptLink::connect("127.0.0.1", port, Duration::from_secs(2)).expect("connect");
        link.send("stopl(2)\nend\n").expect("send");
        server.join().expect("server");
        let mut refusals = Vec::new();
        let lost = loop {
            match link.refusals() {
                Ok(r) => refusals.extend(r),
                Err(e) => break e,
            }
        };
        assert_eq!(
            refusals,
            ["error: secondary: script refused: line 2:1: unexpected 'end'"]
        );
        assert_eq!(
            lost,
            format!("lost the script connection to 127.0.0.1:{port}: closed by the controller")
        );
    }
}
