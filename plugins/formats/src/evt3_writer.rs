//! EVT 3.0 encoder and file writer (word types: see [`crate::evt3`]).
//!
//! The writer starts at time 0 and emits a TIME_HIGH for every 4096 µs step up to each event,
//! as a sensor does, so any decoder recovers absolute times and every 24-bit wrap. Gaps
//! longer than [`DENSE_STEPS`] TIME_HIGH periods are crossed in steps of 2047 periods, which
//! decoders that take a drop of at least half the range as a wrap (OpenEB) follow exactly.
//! Runs of events with the same time, row and polarity within 12 columns become one
//! VECT_BASE_X + VECT_12 pair.

use flowgrasp_engine::output::{AtomicOutput, Commit};
use flowgrasp_engine::replay::EventWriter;
use flowgrasp_engine::{Event, OpError, Resolution};
use std::io::{BufWriter, Write};
use std::path::Path;

/// Longest gap (in TIME_HIGH periods of 4096 µs, about 4.5 minutes) written densely.
const DENSE_STEPS: u64 = 1 << 16;

/// Encodes events (in time order) to EVT 3.0 words.
#[derive(Clone, Debug, Default)]
pub struct Evt3Encoder {
    /// Absolute TIME_HIGH period (t >> 12) written last, if any.
    high: Option<u64>,
    low: Option<u16>,
    y: Option<u16>,
    /// The decoder's VECT_BASE_X after the last vector word: (x, polarity).
    base: Option<(u16, bool)>,
    last_t: u64,
    index: u64,
}

impl Evt3Encoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends the words of `events` to `out` (little-endian bytes).
    pub fn encode(&mut self, events: &[Event], out: &mut Vec<u8>) -> Result<(), String> {
        let mut i = 0;
        while i < events.len() {
            let e = events[i];
            if e.x >= 2048 || e.y >= 2048 {
                return Err(format!(
                    "event {}: x={} y={} does not fit the 11-bit EVT 3.0 coordinates",
                    self.index, e.x, e.y
                ));
            }
            if e.t < self.last_t {
                return Err(format!(
                    "event {}: t={} µs goes back from {} µs; EVT 3.0 is written in time order",
                    self.index, e.t, self.last_t
                ));
            }
            self.set_time(e.t, out);
            if self.y != Some(e.y) {
                push(out, e.y & 0x7FF);
                self.y = Some(e.y);
            }
            // The run of events at the same time, row and polarity within 12 columns of e.x.
            let mut mask = 1u16;
            let mut j = i + 1;
            let mut last_x = e.x;
            while let Some(n) = events.get(j) {
                if n.t != e.t
                    || n.y != e.y
                    || n.polarity != e.polarity
                    || n.x <= last_x
                    || n.x >= e.x + 12
                {
                    break;
                }
                mask |= 1 << (n.x - e.x);
                last_x = n.x;
                j += 1;
            }
            let pol = (e.polarity as u16) << 11;
            if j - i == 1 {
                push(out, 0x2000 | pol | e.x);
            } else {
                if self.base != Some((e.x, e.polarity)) {
                    push(out, 0x3000 | pol | e.x);
                }
                push(out, 0x4000 | mask);
                self.base = Some((e.x + 12, e.polarity));
            }
            self.index += (j - i) as u64;
            i = j;
        }
        Ok(())
    }

    fn set_time(&mut self, t: u64, out: &mut Vec<u8>) {
        let target = t >> 12;
        let mut high = match self.high {
            Some(h) => h,
            None => {
                push(out, 0x8000);
                self.low = None;
                0
            }
        };
        let dense = target - high <= DENSE_STEPS;
        while high < target {
            high += if dense { 1 } else { (target - high).min(2047) };
            push(out, 0x8000 | (high & 0xFFF) as u16);
            self.low = None;
        }
        self.high = Some(high);
        let low = (t & 0xFFF) as u16;
        if self.low != Some(low) {
            push(out, 0x6000 | low);
            self.low = Some(low);
        }
        self.last_t = t;
    }
}

#[inline]
fn push(out: &mut Vec<u8>, word: u16) {
    out.extend_from_slice(&word.to_le_bytes());
}

/// Writes an EVT 3.0 RAW file with an OpenEB-style header.
pub struct Evt3Writer {
    out: BufWriter<AtomicOutput>,
    name: String,
    resolution: Option<Resolution>,
    encoder: Evt3Encoder,
    buf: Vec<u8>,
}

impl Evt3Writer {
    pub fn create(path: &Path, resolution: Option<Resolution>) -> Result<Self, OpError> {
        let name = path.display().to_string();
        let mut writer = Evt3Writer {
            out: BufWriter::with_capacity(1 << 20, AtomicOutput::create(path)?),
            name,
            resolution,
            encoder: Evt3Encoder::new(),
            buf: Vec::new(),
        };
        let mut header = String::from("% evt 3.0\n");
        if let Some(r) = resolution {
            header += &format!(
                "% format EVT3;height={};width={}\n% geometry {}x{}\n",
                r.height, r.width, r.width, r.height
            );
        }
        header += "% generator flowgrasp\n% end\n";
        writer.put(header.as_bytes().to_vec())?;
        Ok(writer)
    }

    fn put(&mut self, bytes: Vec<u8>) -> Result<(), OpError> {
        let result = self
            .out
            .write_all(&bytes)
            .map_err(|e| OpError::new(format!("{}: write: {e}", self.name)));
        self.buf = bytes;
        result
    }
}

impl EventWriter for Evt3Writer {
    fn write(&mut self, events: &[Event]) -> Result<(), OpError> {
        if let Some(r) = self.resolution
            && let Some(e) = events.iter().find(|e| !r.contains(e.x, e.y))
        {
            return Err(OpError::new(format!(
                "{}: event at t={} x={} y={} is outside the {}x{} geometry",
                self.name, e.t, e.x, e.y, r.width, r.height
            )));
        }
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        self.encoder
            .encode(events, &mut buf)
            .map_err(|e| OpError::new(format!("{}: {e}", self.name)))?;
        self.put(buf)
    }

    fn finish(&mut self) -> Result<(), OpError> {
        self.out.commit()
    }
}
