//! Prophesee EVT 3.0: 16-bit little-endian words, a 4-bit type in bits 15..12.
//!
//! Word types (Prophesee "EVT 3.0 Format" documentation; OpenEB `evt3_event_types.h`):
//! `0x0` EVT_ADDR_Y (y in bits 10..0), `0x1` address Y of non-CD (EM) pixels, `0x2` EVT_ADDR_X
//! (polarity bit 11, x bits 10..0: one event), `0x3` VECT_BASE_X (polarity, base x), `0x4`
//! VECT_12 (12-bit mask of events at base x + i, then base x += 12), `0x5` VECT_8 (8-bit
//! mask, base x += 8), `0x6` EVT_TIME_LOW (time bits 11..0), `0x7` CONTINUED_4, `0x8`
//! EVT_TIME_HIGH (time bits 23..12), `0xA` EXT_TRIGGER, `0xD` IMU, `0xE` OTHERS, `0xF`
//! CONTINUED_12. `0x9`, `0xB`, `0xC` are not defined: an error.
//!
//! Time: t = (time_high << 12) | time_low, 24 bits, extended to 64 bits by counting wraps of
//! TIME_HIGH. As in OpenEB, a TIME_HIGH at least half the 12-bit range below the previous one
//! is a wrap and a smaller backwards step is not; a TIME_LOW smaller than the previous one under
//! the same TIME_HIGH is taken as is (never a wrap). A TIME_HIGH that changes the high part
//! resets the low part to 0. Words before the first TIME_HIGH carry no time and are skipped.

use crate::format::{Format, Options};
use crate::prophesee_header::{self, Encoding};
use crate::word_stream::{Fault, OnError, WordDecoder};
use flowgrasp_engine::replay::{Anomaly, EventReader};
use flowgrasp_engine::{Event, OpError, Resolution};
use std::path::Path;

/// Coordinates are 11 bits: with no declared geometry every coordinate is accepted.
const MAX_COORD: u16 = 2048;

pub fn format() -> Format {
    Format {
        name: "evt3",
        source: "replay.evt3",
        doc: "Prophesee EVT 3.0 RAW file (`%` header lines, then 16-bit words)",
        extensions: &["raw"],
        sniff: |head| prophesee_header::sniff(head, Encoding::Evt3),
        open,
        create: Some(|path, resolution| {
            Ok(Box::new(crate::evt3_writer::Evt3Writer::create(
                path, resolution,
            )?))
        }),
        params: || vec![OnError::param()],
    }
}

fn open(path: &Path, options: &Options) -> Result<Box<dyn EventReader>, OpError> {
    let name = path.display().to_string();
    let file = crate::format::open_file(path)?;
    open_reader(
        std::io::BufReader::with_capacity(1 << 16, file),
        &name,
        options,
    )
}

/// A reader of a RAW stream from any input (`name` is used in errors).
pub fn open_reader<R: std::io::Read + 'static>(
    file: R,
    name: &str,
    options: &Options,
) -> Result<Box<dyn EventReader>, OpError> {
    prophesee_header::open_raw(file, name, options, Encoding::Evt3, Evt3Decoder::new)
}

/// The EVT 3.0 decoder state machine; one stream may be fed in pieces of any even length.
#[derive(Clone, Debug)]
pub struct Evt3Decoder {
    width: u16,
    height: u16,
    /// Seen a TIME_HIGH: words before it have no time.
    started: bool,
    /// Time bits 23..0 plus 2^24 per wrap.
    high: u64,
    low: u64,
    y: u16,
    /// Whether the current row address is of CD pixels (not EM).
    cd: bool,
    base_x: u16,
    base_polarity: bool,
}

impl Evt3Decoder {
    /// A decoder that refuses events outside `resolution` (when given).
    pub fn new(resolution: Option<Resolution>) -> Self {
        let (width, height) = resolution.map_or((MAX_COORD, MAX_COORD), |r| (r.width, r.height));
        Evt3Decoder {
            width,
            height,
            started: false,
            high: 0,
            low: 0,
            y: 0,
            cd: true,
            base_x: 0,
            base_polarity: false,
        }
    }

    /// The time of the events that follow, in µs.
    pub fn time(&self) -> u64 {
        self.high | self.low
    }

    fn time_high(&mut self, value: u64) {
        let previous = (self.high >> 12) & 0xFFF;
        let mut high = (self.high & !0xFF_FFFF) | (value << 12);
        if self.started && previous >= value + 2048 {
            high += 1 << 24;
        }
        if high != self.high {
            self.low = 0;
        }
        self.high = high;
        self.started = true;
    }

    #[cold]
    fn outside(&self, x: u32) -> String {
        format!(
            "event at x={x}, y={} outside the declared {}x{} geometry",
            self.y, self.width, self.height
        )
    }
}

impl WordDecoder for Evt3Decoder {
    const WORD: usize = 2;

    #[inline]
    fn decode(&mut self, bytes: &[u8], out: &mut Vec<Event>, limit: usize) -> Result<usize, Fault> {
        let words = bytes.len() / 2;
        // Capacity for a VECT_12 word's events without reallocating inside the loop.
        out.reserve((limit.saturating_sub(out.len())).min(words * 12) + 12);
        let mut used = 0;
        for pair in bytes.chunks_exact(2) {
            if out.len() >= limit {
                break;
            }
            let word = u16::from_le_bytes([pair[0], pair[1]]);
            let content = word & 0xFFF;
            match word >> 12 {
                0x0 => {
                    self.y = content & 0x7FF;
                    self.cd = true;
                }
                0x1 => self.cd = false,
                0x2 => {
                    if self.started && self.cd {
                        let x = content & 0x7FF;
                        if x >= self.width || self.y >= self.height {
                            return Err(Fault {
                                at: used,
                                what: self.outside(x as u32),
                                kind: Anomaly::OutsideGeometry,
                            });
                        }
                        out.push(Event {
                            t: self.high | self.low,
                            x,
                            y: self.y,
                            polarity: content & 0x800 != 0,
                        });
                    }
                }
                0x3 => {
                    self.base_x = content & 0x7FF;
                    self.base_polarity = content & 0x800 != 0;
                }
                kind @ (0x4 | 0x5) => {
                    let (mask, step) = if kind == 0x4 {
                        (content as u32, 12)
                    } else {
                        (content as u32 & 0xFF, 8)
                    };
                    if self.started && self.cd && mask != 0 {
                        let top = self.base_x as u32 + 31 - mask.leading_zeros();
                        if top >= self.width as u32 || self.y >= self.height {
                            return Err(Fault {
                                at: used,
                                what: self.outside(top),
                                kind: Anomaly::OutsideGeometry,
                            });
                        }
                        let t = self.high | self.low;
                        let (y, polarity) = (self.y, self.base_polarity);
                        let mut bits = mask;
                        while bits != 0 {
                            let x = self.base_x + bits.trailing_zeros() as u16;
                            bits &= bits - 1;
                            out.push(Event { t, x, y, polarity });
                        }
                    }
                    self.base_x = self.base_x.wrapping_add(step);
                }
                0x6 => self.low = content as u64,
                0x8 => self.time_high(content as u64),
                0x7 | 0xA | 0xD | 0xE | 0xF => {} // continued data, triggers, IMU, system words
                kind => {
                    return Err(Fault {
                        at: used,
                        what: format!("unknown EVT 3.0 word type {kind:#x} (word {word:#06x})"),
                        kind: Anomaly::UnknownWordType,
                    });
                }
            }
            used += 2;
        }
        Ok(used)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(ws: &[u16]) -> Vec<u8> {
        ws.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    fn decode(ws: &[u16]) -> Result<Vec<Event>, (Vec<Event>, Fault)> {
        let mut d = Evt3Decoder::new(Some(Resolution {
            width: 640,
            height: 480,
        }));
        let mut out = Vec::new();
        match d.decode(&words(ws), &mut out, usize::MAX) {
            Ok(_) => Ok(out),
            Err(f) => Err((out, f)),
        }
    }

    #[test]
    fn single_and_vector_events() {
        let events = decode(&[0x8001, 0x6005, 0x0010, 0x2803, 0x3100, 0x4005, 0x5081]).unwrap();
        let t = 4096 + 5;
        assert_eq!(
            events,
            vec![
                Event::new(t, 3, 16, true),
                Event::new(t, 0x100, 16, false),
                Event::new(t, 0x102, 16, false),
                Event::new(t, 0x100 + 12, 16, false),
                Event::new(t, 0x100 + 12 + 7, 16, false),
            ]
        );
    }

    #[test]
    fn backwards_time_low_within_one_time_high_is_not_a_wrap() {
        let events = decode(&[0x8002, 0x6100, 0x0001, 0x2001, 0x60F0, 0x2002]).unwrap();
        assert_eq!(events[0].t, 2 * 4096 + 0x100);
        assert_eq!(events[1].t, 2 * 4096 + 0xF0);
    }

    #[test]
    fn time_high_wraps_after_24_bits_but_not_on_small_steps_back() {
        let events = decode(&[
            0x8FFE, 0x6001, 0x2001, 0x8FFD, 0x2002, 0x8003, 0x6002, 0x2003,
        ])
        .unwrap();
        assert_eq!(events[0].t, 0xFFE001);
        assert_eq!(
            events[1].t, 0xFFD000,
            "a small step back of TIME_HIGH is not a wrap"
        );
        assert_eq!(events[2].t, (1 << 24) + 0x3002);
    }

    #[test]
    fn events_before_the_first_time_high_are_skipped() {
        let events = decode(&[0x0001, 0x2001, 0x8000, 0x2002]).unwrap();
        assert_eq!(events, vec![Event::new(0, 2, 1, false)]);
    }

    #[test]
    fn outside_geometry_and_unknown_types_are_faults_after_earlier_events() {
        let (events, fault) = decode(&[0x8000, 0x0001, 0x2001, 0x2280]).unwrap_err();
        assert_eq!(events.len(), 1);
        assert_eq!(fault.at, 6);
        assert_eq!(
            fault.what,
            "event at x=640, y=1 outside the declared 640x480 geometry"
        );
        let (events, fault) = decode(&[0x8000, 0x0001, 0x2001, 0x9000]).unwrap_err();
        assert_eq!((events.len(), fault.at), (1, 6));
        assert!(
            fault.what.starts_with("unknown EVT 3.0 word type 0x9"),
            "{}",
            fault.what
        );
        let (_, fault) = decode(&[0x8000, 0x0001, 0x327C, 0x4010]).unwrap_err();
        assert_eq!(
            fault.what,
            "event at x=640, y=1 outside the declared 640x480 geometry"
        );
    }
}
