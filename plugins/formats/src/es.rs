//! Event Stream (`.es`) 2.x reader: generic, DVS and ATIS streams.
//!
//! Spec: neuromorphic-paris/event_stream, "Version 2.0". Header: `Event Stream` (12 bytes),
//! major, minor, patch version bytes, a type byte (0 generic, 1 DVS, 2 ATIS, 3 display,
//! 4 color) and, for DVS and ATIS, width and height as `u16` LE. Events store the time
//! since the previous event (the first one: since 0):
//! - DVS: byte 0 = `t[6:0] << 1 | is_increase`, then x and y as `u16` LE; `0xFF` adds 127 µs
//!   (overflow), `0xFE` is a reset byte (ignored between events).
//! - ATIS: byte 0 = `t[5:0] << 2 | polarity << 1 | is_tc`, then x, y; `0b111111nn` adds
//!   63·nn µs (nn > 0), `0xFC` is a reset. Threshold crossings (`is_tc = 1`, exposure
//!   measurements) are not change events: they are dropped and counted.
//! - generic: byte 0 = t (0..=253); `0xFF` adds 254 µs, `0xFE` is a reset; then a size as
//!   7-bit groups (`s << 1 | more`, least significant group first) and that many data bytes.
//!   The payload is user-defined; flowgrasp reads the 5-byte payload x (`u16` LE), y (`u16`
//!   LE), polarity (`u8`, non-zero = ON) and refuses other sizes.
//!
//! The y axis of DVS and ATIS streams points up (row 0 at the bottom): faery, the reference
//! decoder by the format's authors, turns it into `height - 1 - y`, and so does flowgrasp
//! unless `flip_y: false`.

use crate::aedat4::{OnError, on_error, on_error_param};
use crate::format::{Format, Options};
use flowgrasp_engine::replay::EventReader;
use flowgrasp_engine::spec::ParamSpec;
use flowgrasp_engine::{Event, OpError, Resolution};
use std::fs::File;
use std::io::Read;
use std::path::Path;

pub const MAGIC: &[u8; 12] = b"Event Stream";

pub fn format() -> Format {
    Format {
        name: "es",
        source: "replay.es",
        doc: "Event Stream 2.x (.es): DVS, ATIS (change events; exposure events are dropped) or generic x,y,p payloads",
        extensions: &["es"],
        sniff: |head| head.starts_with(MAGIC),
        open: |path, options| Ok(Box::new(open(path, options)?) as Box<dyn EventReader>),
        create: None,
        params: || {
            vec![
                ParamSpec::bool(
                    "flip_y",
                    true,
                    "turn the bottom-up y of DVS/ATIS streams into top-down rows (as faery does)",
                ),
                on_error_param(),
            ]
        },
    }
}

pub fn open(path: &Path, options: &Options) -> Result<EsReader<File>, OpError> {
    let file = crate::format::open_file(path)?;
    let flip_y = options
        .get("flip_y")
        .and_then(|v| v.as_bool())
        .unwrap_or(true);
    EsReader::new(file, &path.display().to_string(), flip_y, on_error(options))
}

/// The stream type of an Event Stream file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EsType {
    Generic,
    Dvs,
    Atis,
}

/// Where the decoder is inside an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Idle,
    /// DVS/ATIS: reading byte `n` (1..=4) of x and y.
    Coordinates(u8),
    /// Generic: reading size byte number `n`.
    Size(u8),
    /// Generic: data bytes still to read.
    Data(u64),
}

pub struct EsReader<R: Read> {
    name: String,
    input: R,
    kind: EsType,
    resolution: Option<Resolution>,
    flip_y: bool,
    on_error: OnError,
    buf: Vec<u8>,
    /// Unparsed bytes are `buf[at..len]`; `base` is the file offset of `buf[0]`.
    at: usize,
    len: usize,
    base: u64,
    eof: bool,
    state: State,
    t: u64,
    /// The event being decoded: its time, first byte and the bytes read so far.
    event_t: u64,
    event_offset: u64,
    first: u8,
    fields: [u8; 5],
    size: u64,
    /// Events delivered before the last `read`, and the byte offset of each event of it.
    first_index: u64,
    offsets: Vec<u64>,
    delivered: u64,
    /// Threshold-crossing events (ATIS) dropped, and bad events skipped.
    exposures: u64,
    skipped: u64,
}

impl<R: Read> EsReader<R> {
    pub fn new(mut input: R, name: &str, flip_y: bool, on_error: OnError) -> Result<Self, OpError> {
        let fail = |what: String| OpError::new(format!("{name}: {what}"));
        let mut head = [0u8; 16];
        read_full(&mut input, &mut head)
            .map_err(|e| fail(format!("cannot read the header: {e}")))?;
        if &head[..12] != MAGIC {
            return Err(fail(format!(
                "byte offset 0: bad magic {:?}, expected \"Event Stream\" (not an Event Stream file)",
                String::from_utf8_lossy(&head[..12])
            )));
        }
        let (major, minor, patch) = (head[12], head[13], head[14]);
        if major != 2 {
            return Err(fail(format!(
                "byte offset 12: Event Stream version {major}.{minor}.{patch} is not supported (2.x)"
            )));
        }
        let kind = match head[15] {
            0 => EsType::Generic,
            1 => EsType::Dvs,
            2 => EsType::Atis,
            3 => {
                return Err(fail(
                    "byte offset 15: display (type 3) streams hold no change events".into(),
                ));
            }
            4 => {
                return Err(fail(
                    "byte offset 15: color (type 4) streams hold no change events".into(),
                ));
            }
            other => return Err(fail(format!("byte offset 15: unknown stream type {other}"))),
        };
        let (resolution, base) = if kind == EsType::Generic {
            (None, 16)
        } else {
            let mut size = [0u8; 4];
            read_full(&mut input, &mut size)
                .map_err(|e| fail(format!("cannot read the sensor size: {e}")))?;
            let width = u16::from_le_bytes([size[0], size[1]]);
            let height = u16::from_le_bytes([size[2], size[3]]);
            (Some(Resolution { width, height }), 20)
        };
        Ok(EsReader {
            name: name.to_owned(),
            input,
            kind,
            resolution,
            flip_y,
            on_error,
            buf: vec![0; 1 << 16],
            at: 0,
            len: 0,
            base,
            eof: false,
            state: State::Idle,
            t: 0,
            event_t: 0,
            event_offset: 0,
            first: 0,
            fields: [0; 5],
            size: 0,
            first_index: 0,
            offsets: Vec::new(),
            delivered: 0,
            exposures: 0,
            skipped: 0,
        })
    }

    pub fn kind(&self) -> EsType {
        self.kind
    }

    /// ATIS threshold-crossing (exposure) events dropped so far.
    pub fn exposures(&self) -> u64 {
        self.exposures
    }

    /// Bad events skipped so far (with `on_error: skip`).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    fn refill(&mut self) -> Result<bool, OpError> {
        self.base += self.len as u64;
        self.at = 0;
        self.len = 0;
        if self.eof {
            return Ok(false);
        }
        loop {
            match self.input.read(&mut self.buf) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(false);
                }
                Ok(n) => {
                    self.len = n;
                    return Ok(true);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(OpError::new(format!(
                        "{}: byte offset {}: read error: {e}",
                        self.name, self.base
                    )));
                }
            }
        }
    }

    /// A finished event: checked and appended, or an error, or (skip) counted.
    fn emit(&mut self, out: &mut Vec<Event>) -> Result<(), OpError> {
        let f = self.fields;
        let (x, y, polarity) = match self.kind {
            EsType::Dvs => (
                u16::from_le_bytes([f[0], f[1]]),
                u16::from_le_bytes([f[2], f[3]]),
                self.first & 1 == 1,
            ),
            EsType::Atis => {
                if self.first & 1 == 1 {
                    self.exposures += 1;
                    return Ok(());
                }
                (
                    u16::from_le_bytes([f[0], f[1]]),
                    u16::from_le_bytes([f[2], f[3]]),
                    self.first & 2 == 2,
                )
            }
            EsType::Generic => {
                if self.size != 5 {
                    return self.bad(&format!(
                        "generic event with a {}-byte payload; flowgrasp reads 5-byte payloads (x u16, y u16, polarity u8)",
                        self.size
                    ));
                }
                (
                    u16::from_le_bytes([f[0], f[1]]),
                    u16::from_le_bytes([f[2], f[3]]),
                    f[4] != 0,
                )
            }
        };
        let y = match self.resolution {
            Some(r) if !r.contains(x, y) => {
                return self.bad(&format!(
                    "event at ({x}, {y}) is outside the {}x{} sensor",
                    r.width, r.height
                ));
            }
            Some(r) if self.flip_y => r.height - 1 - y,
            _ => y,
        };
        out.push(Event {
            t: self.event_t,
            x,
            y,
            polarity,
        });
        self.offsets.push(self.event_offset);
        Ok(())
    }

    fn bad(&mut self, what: &str) -> Result<(), OpError> {
        match self.on_error {
            OnError::Skip => {
                self.skipped += 1;
                Ok(())
            }
            OnError::Fail => Err(OpError::new(format!(
                "{}: byte offset {}: {what}",
                self.name, self.event_offset
            ))),
        }
    }

    /// Consumes one byte in the current state.
    fn step(&mut self, byte: u8, offset: u64, out: &mut Vec<Event>) -> Result<(), OpError> {
        match self.state {
            State::Idle => match self.kind {
                EsType::Dvs => match byte {
                    0xff => self.t = self.t.saturating_add(127),
                    0xfe => {}
                    _ => self.start(byte, (byte >> 1) as u64, offset, State::Coordinates(1)),
                },
                EsType::Atis => match byte {
                    0xfc => {}
                    b if b & 0xfc == 0xfc => self.t = self.t.saturating_add(63 * (b & 3) as u64),
                    _ => self.start(byte, (byte >> 2) as u64, offset, State::Coordinates(1)),
                },
                EsType::Generic => match byte {
                    0xff => self.t = self.t.saturating_add(254),
                    0xfe => {}
                    _ => {
                        self.size = 0;
                        self.start(byte, byte as u64, offset, State::Size(0));
                    }
                },
            },
            State::Coordinates(n) => {
                self.fields[n as usize - 1] = byte;
                if n < 4 {
                    self.state = State::Coordinates(n + 1);
                } else {
                    self.state = State::Idle;
                    self.emit(out)?;
                }
            }
            State::Size(n) => {
                if n >= 9 {
                    self.state = State::Idle;
                    return self.bad("generic event size takes more than 9 bytes");
                }
                self.size |= ((byte >> 1) as u64) << (7 * n as u32);
                self.state = if byte & 1 == 1 {
                    State::Size(n + 1)
                } else if self.size == 0 {
                    self.state = State::Idle;
                    return self.emit(out);
                } else {
                    State::Data(self.size)
                };
            }
            State::Data(left) => {
                let index = (self.size - left) as usize;
                if index < 5 {
                    self.fields[index] = byte;
                }
                if left > 1 {
                    self.state = State::Data(left - 1);
                } else {
                    self.state = State::Idle;
                    self.emit(out)?;
                }
            }
        }
        Ok(())
    }

    fn start(&mut self, first: u8, dt: u64, offset: u64, next: State) {
        self.t = self.t.saturating_add(dt);
        self.event_t = self.t;
        self.event_offset = offset;
        self.first = first;
        self.state = next;
    }
}

fn read_full(input: &mut impl Read, buf: &mut [u8]) -> Result<(), String> {
    input.read_exact(buf).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => {
            "the file ends inside the header (truncated)".to_owned()
        }
        _ => e.to_string(),
    })
}

impl<R: Read> EventReader for EsReader<R> {
    fn skipped(&self) -> u64 {
        Self::skipped(self)
    }

    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        let target = out.len() + max.max(1);
        self.first_index = self.delivered;
        self.offsets.clear();
        let before = out.len();
        let result = loop {
            if out.len() >= target {
                break Ok(true);
            }
            if self.at == self.len {
                match self.refill() {
                    Ok(true) => {}
                    Ok(false) => {
                        if self.state != State::Idle {
                            let what = format!(
                                "the file ends inside the event that starts at byte offset {} (truncated)",
                                self.event_offset
                            );
                            self.state = State::Idle;
                            if self.on_error == OnError::Fail {
                                break Err(OpError::new(format!(
                                    "{}: byte offset {}: {what}",
                                    self.name, self.base
                                )));
                            }
                            self.skipped += 1;
                        }
                        break Ok(false);
                    }
                    Err(e) => break Err(e),
                }
            }
            let byte = self.buf[self.at];
            let offset = self.base + self.at as u64;
            self.at += 1;
            if let Err(e) = self.step(byte, offset, out) {
                break Err(e);
            }
        };
        self.delivered += (out.len() - before) as u64;
        result
    }

    fn locate(&self, index: u64) -> String {
        match index
            .checked_sub(self.first_index)
            .and_then(|i| self.offsets.get(i as usize))
        {
            Some(offset) => format!("{}: byte offset {offset}", self.name),
            None => format!("{}: event {index}", self.name),
        }
    }

    fn resolution(&self) -> Option<Resolution> {
        self.resolution
    }
}
