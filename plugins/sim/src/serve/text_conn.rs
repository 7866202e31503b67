//! The text services: the dashboard (a reply line per command line) and the script ports
//! (URScript snippets: a line at top level, or a whole `def name():` ... `end` program).

use super::controller::ToWorld;
use flowgrasp_ur_protocol::dashboard::{self, Command};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::sync::mpsc::{Sender, channel};
use std::time::Duration;

/// Longest dashboard line; a longer one is answered as not understood.
const MAX_LINE: usize = 4096;
/// How long a connection waits for the controller's answer (it answers within a tick).
const ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

pub fn dashboard(stream: TcpStream, to_world: Sender<ToWorld>) {
    let Ok(mut out) = stream.try_clone() else {
        return;
    };
    if writeln!(out, "{}", dashboard::GREETING).is_err() {
        return;
    }
    let mut reader = BufReader::new(stream);
    let mut raw = Vec::new();
    loop {
        raw.clear();
        match Read::by_ref(&mut reader)
            .take(MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut raw)
        {
            Ok(0) | Err(_) => return,
            Ok(_) => {}
        }
        let line = String::from_utf8_lossy(&raw).into_owned();
        let command = if raw.len() > MAX_LINE {
            // Skip the rest of the overlong line.
            let mut rest = Vec::new();
            let _ = reader.read_until(b'\n', &mut rest);
            Command::Unknown(format!("{}...", &line.chars().take(40).collect::<String>()))
        } else {
            Command::parse(&line)
        };
        let quit = command == Command::Quit;
        let (tx, rx) = channel();
        if to_world
            .send(ToWorld::Dashboard { command, reply: tx })
            .is_err()
        {
            return;
        }
        let Ok(answer) = rx.recv_timeout(ANSWER_TIMEOUT) else {
            return;
        };
        if writeln!(out, "{answer}").is_err() || quit {
            return;
        }
    }
}

/// Cuts the received text into snippets: a top-level line, or a program from `def` at the
/// line start to `end` at the line start (nested blocks are indented).
#[derive(Default)]
struct Snippets {
    program: Option<String>,
}

impl Snippets {
    fn line(&mut self, line: &str) -> Option<String> {
        if let Some(program) = &mut self.program {
            program.push_str(line);
            program.push('\n');
            return (line.trim_end() == "end")
                .then(|| self.program.take())
                .flatten();
        }
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            return None;
        }
        if line.starts_with("def ") {
            self.program = Some(format!("{line}\n"));
            return None;
        }
        Some(format!("{line}\n"))
    }
}

pub fn script(stream: TcpStream, service: String, to_world: Sender<ToWorld>) {
    let Ok(mut out) = stream.try_clone() else {
        return;
    };
    let reader = BufReader::new(stream);
    let mut snippets = Snippets::default();
    let submit = |source: String, out: &mut TcpStream| -> bool {
        let (tx, rx) = channel();
        let message = ToWorld::Script {
            source,
            service: service.clone(),
            reply: tx,
        };
        if to_world.send(message).is_err() {
            return false;
        }
        match rx.recv_timeout(ANSWER_TIMEOUT) {
            // A refused script: the reason as a text line (the real controller reports it
            // in the primary interface's binary messages, not served here).
            Ok(Some(error)) => writeln!(out, "error: {error}").is_ok(),
            Ok(None) => true,
            Err(_) => false,
        }
    };
    for line in reader.split(b'\n') {
        let Ok(line) = line else {
            break;
        };
        let line = String::from_utf8_lossy(&line);
        let line = line.trim_end_matches('\r');
        if let Some(source) = snippets.line(line)
            && !submit(source, &mut out)
        {
            return;
        }
    }
    // A program cut off by the end of the connection is still answered (as incomplete).
    if let Some(rest) = snippets.program.take() {
        submit(rest, &mut out);
    }
}

#[cfg(test)]
mod tests {
    use super::Snippets;

    #[test]
    fn lines_and_whole_programs_are_snippets() {
        let mut s = Snippets::default();
        assert_eq!(
            s.line("movel(p[0,0,0,0,0,0])").as_deref(),
            Some("movel(p[0,0,0,0,0,0])\n")
        );
        assert_eq!(s.line("  # comment"), None);
        assert_eq!(s.line("def f():"), None);
        assert_eq!(s.line("  while True:"), None);
        assert_eq!(s.line("  end"), None);
        assert_eq!(
            s.line("end").as_deref(),
            Some("def f():\n  while True:\n  end\nend\n")
        );
    }
}
