//! Replies. The hand echoes the command line and its CR, prints the command's output or an
//! `ERR n` line, then `\n\r=> `, the prompt for the next command. A reply is complete once
//! the prompt has arrived; nothing follows it until the next command.

use crate::command::Command;
use std::fmt;

/// The prompt that ends every reply.
pub const PROMPT: &str = "=> ";
/// The hand's line end (BHand's real-time path looks for `\n\rERR` and `\n\r=> `).
pub const NEWLINE: &str = "\n\r";
/// Longest reply a client keeps waiting for (the BHand API's buffer is 5000 characters).
pub const MAX_REPLY: usize = 5000;

/// The error codes the served (simulated) hand answers with. The BH8 firmware's own table
/// is in Barrett's BH8-series manual; a client treats any `ERR n` as a fault and shows its
/// text, so these are the served hand's, not a copy of the firmware's.
pub mod codes {
    /// A line that is not a command of the subset.
    pub const SYNTAX: u32 = 16;
    /// A position or step outside the motor's range.
    pub const OUT_OF_RANGE: u32 = 32;
    /// A finger stopped on an object before its target; it stays there.
    pub const STALLED: u32 = 64;
    /// A command the simulated hand does not serve (one finger alone: its fingers move
    /// together).
    pub const NOT_SERVED: u32 = 128;
    /// Refused in the hand's current state (spreading with closed fingers, a busy hand).
    pub const REFUSED: u32 = 256;
}

/// An `ERR n` reply and the text after the number.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HandError {
    pub code: u32,
    pub text: String,
}

impl fmt::Display for HandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ERR {}", self.code)?;
        if !self.text.is_empty() {
            write!(f, " {}", self.text)?;
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReplyError {
    /// The hand answered with an error.
    Hand(HandError),
    /// The reply does not have the protocol's form.
    Malformed(String),
}

impl fmt::Display for ReplyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReplyError::Hand(e) => write!(f, "hand error {e}"),
            ReplyError::Malformed(why) => write!(f, "malformed reply: {why}"),
        }
    }
}

/// What a command printed before the prompt (empty for most commands).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reply {
    pub output: String,
}

/// Quotes received bytes for an error message: printable, escapes shown, cut at 60 chars.
fn quoted(text: &str) -> String {
    let escaped: String = text.escape_debug().collect();
    match escaped.char_indices().nth(60) {
        Some((cut, _)) => format!("\"{}...\"", &escaped[..cut]),
        None => format!("\"{escaped}\""),
    }
}

impl Reply {
    /// Reads the complete reply `raw` (ending in the prompt) to the command `sent`.
    pub fn parse(sent: &Command, raw: &[u8]) -> Result<Reply, ReplyError> {
        let text = std::str::from_utf8(raw).map_err(|_| {
            ReplyError::Malformed(format!(
                "not text: {}",
                quoted(&String::from_utf8_lossy(raw))
            ))
        })?;
        let body = text.strip_suffix(PROMPT).ok_or_else(|| {
            ReplyError::Malformed(format!("no '=> ' prompt at the end of {}", quoted(text)))
        })?;
        let line = sent.to_string();
        // Leading white space is the end of an earlier line (the BHand API drops it too).
        let echoed = body.trim_start_matches([' ', '\r', '\n']);
        let rest = echoed.strip_prefix(line.as_str()).ok_or_else(|| {
            ReplyError::Malformed(format!("no echo of '{line}' in {}", quoted(text)))
        })?;
        let output = rest.trim_matches([' ', '\r', '\n']);
        if let Some(error) = output.strip_prefix("ERR") {
            let error = error.trim_start();
            let digits = error
                .find(|c: char| !c.is_ascii_digit())
                .unwrap_or(error.len());
            let code = error[..digits].parse::<u32>().map_err(|_| {
                ReplyError::Malformed(format!("an ERR without its number: {}", quoted(output)))
            })?;
            return Err(ReplyError::Hand(HandError {
                code,
                text: error[digits..].trim().to_owned(),
            }));
        }
        Ok(Reply {
            output: output.to_owned(),
        })
    }

    /// The output as `expected` whitespace-separated integers (an `FGET` of one property).
    pub fn integers(&self, expected: usize) -> Result<Vec<i32>, ReplyError> {
        let values: Option<Vec<i32>> = self
            .output
            .split_whitespace()
            .map(|w| w.parse().ok())
            .collect();
        match values {
            Some(v) if v.len() == expected => Ok(v),
            _ => Err(ReplyError::Malformed(format!(
                "expected {expected} integer{}, got {}",
                if expected == 1 { "" } else { "s" },
                quoted(&self.output)
            ))),
        }
    }

    /// A reply that should print nothing (motion commands, FSET).
    pub fn nothing(&self) -> Result<(), ReplyError> {
        if self.output.is_empty() {
            Ok(())
        } else {
            Err(ReplyError::Malformed(format!(
                "unexpected output {}",
                quoted(&self.output)
            )))
        }
    }
}

/// The served hand's reply to `line`: the echo, the output or the error, the prompt.
pub fn format_reply(line: &str, result: Result<&str, &HandError>) -> Vec<u8> {
    let mut reply = format!("{line}\r");
    let text = match result {
        Ok(output) => output.to_owned(),
        Err(e) => e.to_string(),
    };
    if !text.is_empty() {
        reply.push_str(NEWLINE);
        reply.push_str(&text);
    }
    reply.push_str(NEWLINE);
    reply.push_str(PROMPT);
    reply.into_bytes()
}

/// Collects received bytes and cuts them into replies at the prompt.
#[derive(Debug, Default)]
pub struct PromptScanner {
    buf: Vec<u8>,
}

impl PromptScanner {
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The first complete reply (through its prompt), if one has arrived.
    pub fn take_reply(&mut self) -> Option<Vec<u8>> {
        let end = self
            .buf
            .windows(PROMPT.len())
            .position(|w| w == PROMPT.as_bytes())?
            + PROMPT.len();
        let rest = self.buf.split_off(end);
        Some(std::mem::replace(&mut self.buf, rest))
    }

    /// What has arrived of an incomplete reply.
    pub fn pending(&self) -> &[u8] {
        &self.buf
    }

    pub fn clear(&mut self) {
        self.buf.clear();
    }

    pub fn is_overlong(&self) -> bool {
        self.buf.len() > MAX_REPLY
    }
}

/// Quotes bytes that arrived without their prompt, for an error message.
pub fn quote_bytes(bytes: &[u8]) -> String {
    quoted(&String::from_utf8_lossy(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Motors, Verb};

    fn get_p(motors: Motors) -> Command {
        Command::new(motors, Verb::Get(vec!["P".into()]))
    }

    #[test]
    fn a_served_reply_reads_back() {
        let cmd = get_p(Motors::ALL);
        let raw = format_reply("FGET P", Ok("8750 8750 8750 0"));
        assert_eq!(raw, b"FGET P\r\n\r8750 8750 8750 0\n\r=> ".to_vec());
        let reply = Reply::parse(&cmd, &raw).expect("valid");
        assert_eq!(reply.integers(4), Ok(vec![8750, 8750, 8750, 0]));
        let close = Command::new(Motors::FINGERS, Verb::Close);
        let raw = format_reply("GC", Ok(""));
        assert_eq!(raw, b"GC\r\n\r=> ".to_vec());
        assert_eq!(Reply::parse(&close, &raw).and_then(|r| r.nothing()), Ok(()));
    }

    #[test]
    fn errors_and_bad_replies_are_told_apart() {
        let close = Command::new(Motors::FINGERS, Verb::Close);
        let e = HandError {
            code: codes::STALLED,
            text: "finger 3 stalled at 9120 counts".into(),
        };
        let raw = format_reply("GC", Err(&e));
        assert_eq!(Reply::parse(&close, &raw), Err(ReplyError::Hand(e)));
        assert_eq!(
            Reply::parse(&close, b"GC\r\n\rERR 4\n\r=> ").map_err(|e| e.to_string()),
            Err("hand error ERR 4".into())
        );
        assert_eq!(
            Reply::parse(&close, b"HI\r\n\r=> ").map_err(|e| e.to_string()),
            Err("malformed reply: no echo of 'GC' in \"HI\\r\\n\\r=> \"".into())
        );
        assert_eq!(
            Reply::parse(&close, b"GC\r\n\rERR x\n\r=> ").map_err(|e| e.to_string()),
            Err("malformed reply: an ERR without its number: \"ERR x\"".into())
        );
        let cmd = get_p(Motors::one(1).expect("motor 1"));
        let reply = Reply::parse(&cmd, b"1FGET P\r\n\rabc\n\r=> ").expect("framed");
        assert_eq!(
            reply.integers(1).map_err(|e| e.to_string()),
            Err("malformed reply: expected 1 integer, got \"abc\"".into())
        );
        assert_eq!(
            Reply::parse(&close, b"GC\r\n\rsurprise\n\r=> ")
                .and_then(|r| r.nothing())
                .map_err(|e| e.to_string()),
            Err("malformed reply: unexpected output \"surprise\"".into())
        );
    }

    #[test]
    fn the_scanner_cuts_at_each_prompt() {
        let mut s = PromptScanner::default();
        s.push(b"GC\r\n\r=");
        assert_eq!(s.take_reply(), None);
        assert_eq!(s.pending(), b"GC\r\n\r=");
        s.push(b"> 1FGET P\r\n\r5\n\r=> ");
        assert_eq!(s.take_reply(), Some(b"GC\r\n\r=> ".to_vec()));
        assert_eq!(s.take_reply(), Some(b"1FGET P\r\n\r5\n\r=> ".to_vec()));
        assert_eq!(s.take_reply(), None);
        assert!(s.pending().is_empty());
    }
}
