//! Plain-text events: the RPG/UZH Event Camera Dataset format (`t x y p`, t in seconds as a
//! decimal) and CSV (`t,x,y,p` with a header line, t in integer microseconds).
//!
//! Seconds are converted to microseconds with integer arithmetic, rounding to the nearest
//! microsecond (half up), so `0.003811000` is exactly 3811 µs with no floating-point error.

use crate::format::{Format, Options, no_params};
use flowgrasp_engine::output::{AtomicOutput, Commit};
use flowgrasp_engine::replay::{EventReader, EventWriter};
use flowgrasp_engine::{Event, OpError};
use std::io::{BufWriter, Read, Write};
use std::path::Path;

/// Longest event line accepted, in bytes without its line end. An event line is under 40
/// bytes; the limit bounds the memory and the scan of input that is not event text (a
/// binary file or `/dev/zero` has no line end at all). Documented in docs/event-files.md.
pub const MAX_LINE: usize = 4096;

pub fn text_format() -> Format {
    Format {
        name: "text",
        source: "replay.text",
        doc: "RPG/UZH event text (t x y p per line, t in seconds) or integer-µs CSV with a header",
        extensions: &["txt"],
        sniff: |_| false,
        open: open_text,
        create: Some(|path, _| Ok(Box::new(TextWriter::create(path, Style::Seconds)?))),
        params: no_params,
    }
}

pub fn csv_format() -> Format {
    Format {
        name: "csv",
        source: "replay.csv",
        doc: "CSV events: a header line, then t,x,y,p with t in integer µs and p in {0,1}",
        extensions: &["csv"],
        sniff: |_| false,
        open: open_text,
        create: Some(|path, _| Ok(Box::new(TextWriter::create(path, Style::Csv)?))),
        params: no_params,
    }
}

fn open_text(path: &Path, _: &Options) -> Result<Box<dyn EventReader>, OpError> {
    let file = crate::format::open_file(path)?;
    Ok(Box::new(TextReader::new(file, &path.display().to_string())))
}

/// How a line's time is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Style {
    /// `t x y p`, t in seconds with a decimal point.
    Seconds,
    /// `t,x,y,p`, t in integer microseconds.
    Csv,
}

/// Streaming reader of text events; reads 1 MiB at a time and holds at most one block plus
/// one line of [`MAX_LINE`] bytes.
pub struct TextReader<R: Read> {
    input: R,
    name: String,
    buf: Vec<u8>,
    /// Start of unparsed bytes in `buf`.
    start: usize,
    eof: bool,
    /// 1-based number of the next line to parse.
    line: u64,
    events: u64,
    /// (event index, lines skipped before it): where blank, comment or header lines were,
    /// so `locate` can map an event index back to its line.
    skips: Vec<(u64, u64)>,
    skipped: u64,
    style: Option<Style>,
}

impl<R: Read> TextReader<R> {
    pub fn new(input: R, name: &str) -> Self {
        TextReader {
            input,
            name: name.to_owned(),
            buf: Vec::with_capacity(1 << 20),
            start: 0,
            eof: false,
            line: 1,
            events: 0,
            skips: Vec::new(),
            skipped: 0,
            style: None,
        }
    }

    /// Refills the buffer, keeping the unparsed tail (a partial line, at most [`MAX_LINE`]
    /// bytes, so the tail moved and scanned again per refill stays small). Returns false at
    /// end of input.
    fn refill(&mut self) -> Result<bool, OpError> {
        if self.eof {
            return Ok(false);
        }
        if self.buf.len() - self.start > MAX_LINE {
            return Err(self.too_long());
        }
        self.buf.drain(..self.start);
        self.start = 0;
        let len = self.buf.len();
        self.buf.resize(len + (1 << 20), 0);
        let n = loop {
            match self.input.read(&mut self.buf[len..]) {
                Ok(n) => break n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(OpError::new(format!(
                        "{}:{}: read error: {e}",
                        self.name, self.line
                    )));
                }
            }
        };
        self.buf.truncate(len + n);
        if n == 0 {
            self.eof = true;
            if self.buf.last().is_some_and(|b| *b != b'\n') && !self.buf.is_empty() {
                self.buf.push(b'\n'); // a last line without newline
            }
        }
        Ok(true)
    }

    #[cold]
    fn too_long(&self) -> OpError {
        OpError::new(format!(
            "{}:{}: line longer than {MAX_LINE} bytes: not event text",
            self.name, self.line
        ))
    }

    fn skip_line(&mut self) {
        self.skipped += 1;
        self.skips.push((self.events, self.skipped));
    }

    /// Parses one line (without its newline) into `out`, or skips it.
    fn parse_line(&mut self, line: &[u8], out: &mut Vec<Event>) -> Result<(), OpError> {
        let line = trim(line);
        if line.is_empty() || line[0] == b'#' || line[0] == b'%' {
            self.skip_line();
            return Ok(());
        }
        let style = match self.style {
            Some(style) => style,
            None => {
                let style = if line.contains(&b',') {
                    Style::Csv
                } else {
                    Style::Seconds
                };
                self.style = Some(style);
                if line.iter().any(|b| b.is_ascii_alphabetic()) {
                    self.skip_line(); // header line such as `t,x,y,p`
                    return Ok(());
                }
                style
            }
        };
        match parse_event(line, style) {
            Some(event) => {
                out.push(event);
                self.events += 1;
                Ok(())
            }
            None => Err(OpError::new(format!(
                "{}:{}: malformed event line \"{}\": expected {}",
                self.name,
                self.line,
                String::from_utf8_lossy(&line[..line.len().min(80)]),
                match style {
                    Style::Seconds =>
                        "'t x y p' with t in seconds, x and y pixel numbers, p 0 or 1",
                    Style::Csv => "'t,x,y,p' with t in integer µs, x and y pixel numbers, p 0 or 1",
                }
            ))),
        }
    }
}

impl<R: Read> EventReader for TextReader<R> {
    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        let target = out.len() + max;
        loop {
            while out.len() < target {
                let Some(nl) = self.buf[self.start..].iter().position(|b| *b == b'\n') else {
                    break;
                };
                if nl > MAX_LINE {
                    return Err(self.too_long());
                }
                let end = self.start + nl;
                let line = std::mem::take(&mut self.buf);
                let result = self.parse_line(&line[self.start..end], out);
                self.buf = line;
                result?;
                self.start = end + 1;
                self.line += 1;
            }
            if out.len() >= target {
                return Ok(true);
            }
            if !self.refill()? {
                return Ok(false);
            }
        }
    }

    fn locate(&self, index: u64) -> String {
        let skipped = match self.skips.partition_point(|(at, _)| *at <= index) {
            0 => 0,
            i => self.skips[i - 1].1,
        };
        format!("{}:{}", self.name, index + 1 + skipped)
    }
}

fn trim(line: &[u8]) -> &[u8] {
    let start = line
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(line.len());
    let end = line
        .iter()
        .rposition(|b| !b.is_ascii_whitespace())
        .map_or(start, |i| i + 1);
    &line[start..end]
}

/// Parses one trimmed line in a single pass over its bytes (the hot loop of text replay).
fn parse_event(line: &[u8], style: Style) -> Option<Event> {
    let mut cursor = Cursor { bytes: line, at: 0 };
    let t = match style {
        Style::Seconds => cursor.seconds_as_us()?,
        Style::Csv => cursor.uint()?,
    };
    cursor.separator(style)?;
    let x = u16::try_from(cursor.uint()?).ok()?;
    cursor.separator(style)?;
    let y = u16::try_from(cursor.uint()?).ok()?;
    cursor.separator(style)?;
    let polarity = match &line[cursor.at..] {
        b"1" | b"+1" => true,
        b"0" | b"-1" => false,
        _ => return None,
    };
    Some(Event { t, x, y, polarity })
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.at).copied()
    }

    /// Whitespace between fields, or a comma with optional spaces around it for CSV.
    fn separator(&mut self, style: Style) -> Option<()> {
        let start = self.at;
        while self.peek().is_some_and(|b| b == b' ' || b == b'\t') {
            self.at += 1;
        }
        if style == Style::Csv {
            (self.peek() == Some(b',')).then_some(())?;
            self.at += 1;
            while self.peek().is_some_and(|b| b == b' ' || b == b'\t') {
                self.at += 1;
            }
            return Some(());
        }
        (self.at > start).then_some(())
    }

    /// Up to 19 decimal digits (at least one). Longer numbers are malformed; they are not
    /// accumulated, since 20 digits can overflow a u64.
    fn uint(&mut self) -> Option<u64> {
        let start = self.at;
        let mut value = 0u64;
        while let Some(d) = self.peek().filter(u8::is_ascii_digit) {
            if self.at - start == 19 {
                return None;
            }
            value = value * 10 + (d - b'0') as u64;
            self.at += 1;
        }
        (self.at > start).then_some(value)
    }

    /// `SSS.ffffff[f...]` to microseconds, rounding the seventh fractional digit half up.
    fn seconds_as_us(&mut self) -> Option<u64> {
        let start = self.at;
        let seconds = if self.peek().is_some_and(|b| b.is_ascii_digit()) {
            self.uint()?
        } else {
            0
        };
        let mut micros = 0u64;
        let mut round_up = false;
        if self.peek() == Some(b'.') {
            self.at += 1;
            let mut digits = 0;
            while let Some(d) = self.peek().filter(u8::is_ascii_digit) {
                match digits {
                    0..6 => micros = micros * 10 + (d - b'0') as u64,
                    6 => round_up = d >= b'5',
                    _ => {}
                }
                digits += 1;
                self.at += 1;
            }
            for _ in digits..6 {
                micros *= 10;
            }
        }
        if self.at == start || (self.at == start + 1 && self.bytes[start] == b'.') {
            return None;
        }
        seconds
            .checked_mul(1_000_000)?
            .checked_add(micros + round_up as u64)
    }
}

/// Writes text or CSV events.
pub struct TextWriter {
    out: BufWriter<AtomicOutput>,
    name: String,
    style: Style,
    line: Vec<u8>,
}

impl TextWriter {
    fn create(path: &Path, style: Style) -> Result<Self, OpError> {
        let mut writer = TextWriter {
            out: BufWriter::with_capacity(1 << 20, AtomicOutput::create(path)?),
            name: path.display().to_string(),
            style,
            line: Vec::with_capacity(64),
        };
        if style == Style::Csv {
            writer.put(b"t,x,y,p\n")?;
        }
        Ok(writer)
    }

    fn put(&mut self, bytes: &[u8]) -> Result<(), OpError> {
        self.out
            .write_all(bytes)
            .map_err(|e| OpError::new(format!("{}: write: {e}", self.name)))
    }
}

impl EventWriter for TextWriter {
    fn write(&mut self, events: &[Event]) -> Result<(), OpError> {
        let mut line = std::mem::take(&mut self.line);
        for e in events {
            line.clear();
            let p = e.polarity as u8;
            // Writing into a Vec cannot fail.
            let _ = match self.style {
                Style::Csv => writeln!(line, "{},{},{},{}", e.t, e.x, e.y, p),
                Style::Seconds => writeln!(
                    line,
                    "{}.{:06} {} {} {}",
                    e.t / 1_000_000,
                    e.t % 1_000_000,
                    e.x,
                    e.y,
                    p
                ),
            };
            self.put(&line)?;
        }
        self.line = line;
        Ok(())
    }

    fn finish(&mut self) -> Result<(), OpError> {
        self.out.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &str) -> Result<Vec<Event>, (Vec<Event>, OpError)> {
        let mut reader = TextReader::new(text.as_bytes(), "mem.txt");
        let mut out = Vec::new();
        loop {
            match reader.read(&mut out, 3) {
                Ok(true) => {}
                Ok(false) => return Ok(out),
                Err(e) => return Err((out, e)),
            }
        }
    }

    #[test]
    fn rpg_seconds_become_exact_microseconds() {
        let events =
            read_all("0.003811000 96 133 0\n0.003820 127 171 1\n1.0000005 1 2 1\n12 3 4 0")
                .unwrap();
        assert_eq!(
            events,
            vec![
                Event::new(3811, 96, 133, false),
                Event::new(3820, 127, 171, true),
                Event::new(1_000_001, 1, 2, true),
                Event::new(12_000_000, 3, 4, false),
            ]
        );
    }

    #[test]
    fn csv_with_header_in_microseconds() {
        let events = read_all("t,x,y,p\n10,1,2,1\n11,3,4,0\n").unwrap();
        assert_eq!(
            events,
            vec![Event::new(10, 1, 2, true), Event::new(11, 3, 4, false)]
        );
    }

    #[test]
    fn malformed_line_names_line_and_content_and_keeps_earlier_events() {
        let (events, err) =
            read_all("t,x,y,p\n10,1,2,1\n11,3,4,0\n12,abc,4,0\n13,1,1,1\n").unwrap_err();
        assert_eq!(events.len(), 2);
        assert_eq!(
            err.message(),
            "mem.txt:4: malformed event line \"12,abc,4,0\": expected 't,x,y,p' with t in integer µs, x and y pixel numbers, p 0 or 1"
        );
    }

    #[test]
    fn locate_counts_skipped_lines() {
        let mut reader = TextReader::new("# comment\n1 1 1 1\n\n2 2 2 0\n".as_bytes(), "f.txt");
        let mut out = Vec::new();
        while reader.read(&mut out, 10).unwrap() {}
        assert_eq!(out.len(), 2);
        assert_eq!(reader.locate(0), "f.txt:2");
        assert_eq!(reader.locate(1), "f.txt:4");
    }

    /// Found by the `text` fuzz target: 20 digits overflowed the accumulator (a panic where
    /// overflow is checked: debug and fuzz builds).
    #[test]
    fn numbers_of_twenty_digits_or_more_are_malformed() {
        for line in [
            "0.1 99999999999999999999 1 1",
            "99999999999999999999.5 1 1 1",
            "0.1 1 1234567890123456789012345678901234567890 1",
        ] {
            let (_, err) = read_all(&format!("{line}\n")).unwrap_err();
            assert_eq!(
                err.message(),
                format!(
                    "mem.txt:1: malformed event line \"{line}\": expected 't x y p' with t in seconds, x and y pixel numbers, p 0 or 1"
                )
            );
        }
        let (_, err) = read_all("t,x,y,p\n12345678901234567890,1,1,1\n").unwrap_err();
        assert!(
            err.message().starts_with("mem.txt:2: malformed event line"),
            "{err}"
        );
        // 19 digits still fit.
        let events = read_all("t,x,y,p\n9999999999999999999,1,1,1\n").unwrap();
        assert_eq!(
            events,
            vec![Event::new(9_999_999_999_999_999_999, 1, 1, true)]
        );
    }

    #[test]
    fn coordinates_beyond_u16_are_malformed() {
        let (_, err) = read_all("0.1 70000 1 1\n").unwrap_err();
        assert!(
            err.message()
                .starts_with("mem.txt:1: malformed event line \"0.1 70000 1 1\""),
            "{err}"
        );
    }

    #[test]
    fn a_line_over_the_limit_is_refused_with_its_number_after_the_events_before_it() {
        // A 4096-byte event line (padded with spaces) is accepted, one byte more is not.
        let longest = format!("{:<width$}", "3 3 3 1", width = MAX_LINE);
        let too_long = format!("{:<width$}", "4 4 4 1", width = MAX_LINE + 1);
        let text = format!("1 1 1 1\n# comment\n{longest}\n{too_long}\n5 5 5 1\n");
        let (events, err) = read_all(&text).unwrap_err();
        assert_eq!(
            events,
            vec![
                Event::new(1_000_000, 1, 1, true),
                Event::new(3_000_000, 3, 3, true)
            ]
        );
        assert_eq!(
            err.message(),
            "mem.txt:4: line longer than 4096 bytes: not event text"
        );
        // The same when the long line is the last, without a line end.
        let (events, err) = read_all(&format!("1 1 1 1\n{too_long}")).unwrap_err();
        assert_eq!(events.len(), 1);
        assert_eq!(
            err.message(),
            "mem.txt:2: line longer than 4096 bytes: not event text"
        );
    }

    /// Counts the bytes taken from an endless input.
    struct Counted<R> {
        inner: R,
        taken: u64,
    }

    impl<R: Read> Read for Counted<R> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.inner.read(buf)?;
            self.taken += n as u64;
            Ok(n)
        }
    }

    #[test]
    fn endless_input_without_line_end_stops_after_one_block() {
        let mut input = Counted {
            inner: std::io::repeat(0),
            taken: 0,
        };
        let mut reader = TextReader::new(&mut input, "zero");
        let err = reader.read(&mut Vec::new(), 100).unwrap_err();
        assert_eq!(
            err.message(),
            "zero:1: line longer than 4096 bytes: not event text"
        );
        drop(reader);
        assert!(input.taken <= 1 << 20, "read {} bytes", input.taken);
    }
}
