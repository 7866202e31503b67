//! The line to the hand: a serial device (RS-232, a USB adapter, a pseudo-terminal) or a
//! TCP connection to a serial-to-TCP bridge. One command at a time: send the line, read up
//! to the prompt, within a timeout.

use flowgrasp_bh8_protocol::{Command, PromptScanner, Reply, quote_bytes};
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

trait Line: Read + Write + Send {}
impl<T: Read + Write + Send> Line for T {}

/// How long one read waits before the deadline is looked at again.
const READ_SLICE: Duration = Duration::from_millis(50);

pub struct Link {
    io: Box<dyn Line>,
    scanner: PromptScanner,
    timeout: Duration,
}

fn seconds(d: Duration) -> String {
    format!("{} s", d.as_secs_f64())
}

impl Link {
    /// Opens a serial device at `baud` (8 data bits, no parity, 1 stop bit: the hand's).
    pub fn serial(path: &str, baud: u32, timeout: Duration) -> Result<Link, String> {
        let port = serialport::new(path, baud)
            .timeout(READ_SLICE)
            .open()
            .map_err(|e| format!("cannot open serial port {path} at {baud} baud: {e}"))?;
        // Bytes from before this session would be read as the first reply.
        port.clear(serialport::ClearBuffer::Input)
            .map_err(|e| format!("cannot clear serial port {path}: {e}"))?;
        Ok(Link::new(Box::new(port), timeout))
    }

    /// Connects to a serial-to-TCP bridge at `addr` (host:port).
    pub fn tcp(addr: &str, timeout: Duration) -> Result<Link, String> {
        let stream =
            TcpStream::connect(addr).map_err(|e| format!("cannot connect to {addr}: {e}"))?;
        stream
            .set_read_timeout(Some(READ_SLICE))
            .and_then(|_| stream.set_nodelay(true))
            .map_err(|e| format!("cannot set up the connection to {addr}: {e}"))?;
        Ok(Link::new(Box::new(stream), timeout))
    }

    fn new(io: Box<dyn Line>, timeout: Duration) -> Link {
        Link {
            io,
            scanner: PromptScanner::default(),
            timeout,
        }
    }

    /// Finds the prompt: sends a bare CR and drops everything up to the next prompt (the
    /// BHand API starts the same way).
    pub fn sync(&mut self) -> Result<(), String> {
        self.send(b"\r", "a bare CR")?;
        self.receive("a bare CR").map(|_| ())
    }

    /// Sends `command` and reads its reply (an `ERR n` reply is an error). Errors start
    /// with the command line in quotes.
    pub fn exchange(&mut self, command: &Command) -> Result<Reply, String> {
        let what = format!("'{command}'");
        self.send(&command.encode(), &what)?;
        let raw = self.receive(&what)?;
        Reply::parse(command, &raw).map_err(|e| format!("{what}: {e}"))
    }

    fn send(&mut self, bytes: &[u8], what: &str) -> Result<(), String> {
        self.io
            .write_all(bytes)
            .and_then(|_| self.io.flush())
            .map_err(|e| format!("{what}: cannot write to the hand: {e}"))
    }

    /// Reads up to the prompt, or fails at the timeout: no answer at all, or an answer
    /// without its prompt.
    fn receive(&mut self, what: &str) -> Result<Vec<u8>, String> {
        let deadline = Instant::now() + self.timeout;
        let mut buf = [0u8; 512];
        loop {
            if let Some(reply) = self.scanner.take_reply() {
                return Ok(reply);
            }
            if self.scanner.is_overlong() {
                return Err(self.no_prompt(what, "in its first 5000 bytes"));
            }
            if Instant::now() >= deadline {
                if self.scanner.pending().is_empty() {
                    return Err(format!(
                        "{what}: no answer from the hand within {} (is it powered, on this port, at this baud?)",
                        seconds(self.timeout)
                    ));
                }
                let within = format!("within {}", seconds(self.timeout));
                return Err(self.no_prompt(what, &within));
            }
            match self.io.read(&mut buf) {
                Ok(0) => {
                    return Err(format!("{what}: the hand closed the line"));
                }
                Ok(n) => self.scanner.push(&buf[..n]),
                Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => {}
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(format!("{what}: cannot read from the hand: {e}")),
            }
        }
    }

    fn no_prompt(&mut self, what: &str, when: &str) -> String {
        let got = quote_bytes(self.scanner.pending());
        self.scanner.clear();
        format!("{what}: the reply has no '=> ' prompt {when}: got {got}")
    }
}
