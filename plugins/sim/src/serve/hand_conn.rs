//! One serial line to the served hand: a TCP connection (a serial-to-TCP bridge) or the
//! pseudo-terminal. Bytes are collected up to each CR (LF is ignored: terminals send CR
//! LF); the line is echoed at once, the rest of the reply follows when the hand is done.

use super::controller::ToWorld;
use std::io::{Read, Write};
use std::sync::mpsc::{Sender, channel};
use std::time::Duration;

/// Longest command line; a longer one is answered as a syntax error.
const MAX_LINE: usize = 256;
/// How long a line waits for the hand: the slowest command (spread and fingers across
/// their whole range) takes about 4 s.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(30);

/// Serves command lines from `input`, answering on `output`, until either end closes.
pub fn session(mut input: impl Read, mut output: impl Write, to_world: Sender<ToWorld>) {
    let mut line = Vec::new();
    let mut buf = [0u8; 256];
    loop {
        let n = match input.read(&mut buf) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        for &b in &buf[..n] {
            match b {
                b'\r' => {
                    let text = if line.len() > MAX_LINE {
                        // Answered as an unknown command, named by its start.
                        format!("{}...", String::from_utf8_lossy(&line[..16]))
                    } else {
                        String::from_utf8_lossy(&line).into_owned()
                    };
                    line.clear();
                    if !answer(&text, &mut output, &to_world) {
                        return;
                    }
                }
                b'\n' => {}
                // An overlong line keeps one byte past the limit, to be refused whole.
                _ if line.len() <= MAX_LINE => line.push(b),
                _ => {}
            }
        }
    }
}

/// Echoes `line`, has the hand run it and writes the rest of the reply.
fn answer(line: &str, output: &mut impl Write, to_world: &Sender<ToWorld>) -> bool {
    let echo = format!("{}\r", line.trim());
    if output
        .write_all(echo.as_bytes())
        .and_then(|_| output.flush())
        .is_err()
    {
        return false;
    }
    let (tx, rx) = channel();
    let message = ToWorld::Hand {
        line: line.to_owned(),
        reply: tx,
    };
    if to_world.send(message).is_err() {
        return false;
    }
    let Ok(reply) = rx.recv_timeout(ANSWER_TIMEOUT) else {
        return false;
    };
    // The reply starts with the echo, already sent.
    let rest = reply.get(echo.len()..).unwrap_or_default();
    output.write_all(rest).and_then(|_| output.flush()).is_ok()
}
