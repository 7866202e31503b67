//! Prophesee EVT 2.0: 32-bit little-endian words, a 4-bit type in bits 31..28.
//!
//! Word types (Prophesee "EVT 2.0 Format" documentation; OpenEB `evt2_event_types.h`):
//! `0x0` CD_OFF and `0x1` CD_ON (time bits 5..0 in bits 27..22, x in 21..11, y in 10..0),
//! `0x8` EVT_TIME_HIGH (time bits 33..6 in bits 27..0), `0xA` EXT_TRIGGER, `0xE` OTHERS,
//! `0xF` CONTINUED. Other types are an error.
//!
//! Time: t = (time_high << 6) | time_low, 34 bits, extended by counting wraps of TIME_HIGH: as
//! in OpenEB, a TIME_HIGH at least half the range below the previous one is a wrap. Words
//! before the first TIME_HIGH carry no time and are skipped. Files may declare no geometry
//! (then coordinates are not checked and `info` reports none).

use crate::format::{Format, Options};
use crate::prophesee_header::{self, Encoding};
use crate::word_stream::{Fault, OnError, WordDecoder};
use flowgrasp_engine::replay::{Anomaly, EventReader};
use flowgrasp_engine::{Event, OpError, Resolution};
use std::path::Path;

pub fn format() -> Format {
    Format {
        name: "evt2",
        source: "replay.evt2",
        doc: "Prophesee EVT 2.0 RAW file (`%` header lines, then 32-bit words)",
        extensions: &[],
        sniff: |head| prophesee_header::sniff(head, Encoding::Evt2),
        open,
        create: None,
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
    prophesee_header::open_raw(file, name, options, Encoding::Evt2, Evt2Decoder::new)
}

/// The EVT 2.0 decoder state.
#[derive(Clone, Debug)]
pub struct Evt2Decoder {
    width: u16,
    height: u16,
    started: bool,
    /// (t >> 6) including wraps of the 28-bit TIME_HIGH field.
    high: u64,
}

impl Evt2Decoder {
    pub fn new(resolution: Option<Resolution>) -> Self {
        let (width, height) = resolution.map_or((u16::MAX, u16::MAX), |r| (r.width, r.height));
        Evt2Decoder {
            width,
            height,
            started: false,
            high: 0,
        }
    }
}

impl WordDecoder for Evt2Decoder {
    const WORD: usize = 4;

    #[inline]
    fn decode(&mut self, bytes: &[u8], out: &mut Vec<Event>, limit: usize) -> Result<usize, Fault> {
        let words = bytes.len() / 4;
        out.reserve(limit.saturating_sub(out.len()).min(words));
        let mut i = 0;
        while i < words && out.len() < limit {
            let word = u32::from_le_bytes([
                bytes[4 * i],
                bytes[4 * i + 1],
                bytes[4 * i + 2],
                bytes[4 * i + 3],
            ]);
            match word >> 28 {
                kind @ (0x0 | 0x1) => {
                    if self.started {
                        let x = ((word >> 11) & 0x7FF) as u16;
                        let y = (word & 0x7FF) as u16;
                        if x >= self.width || y >= self.height {
                            return Err(Fault {
                                at: 4 * i,
                                what: format!(
                                    "event at x={x}, y={y} outside the declared {}x{} geometry",
                                    self.width, self.height
                                ),
                                kind: Anomaly::OutsideGeometry,
                            });
                        }
                        let t = (self.high << 6) | ((word >> 22) & 0x3F) as u64;
                        out.push(Event {
                            t,
                            x,
                            y,
                            polarity: kind == 1,
                        });
                    }
                }
                0x8 => {
                    let value = (word & 0x0FFF_FFFF) as u64;
                    let previous = self.high & 0x0FFF_FFFF;
                    let mut high = (self.high & !0x0FFF_FFFF) | value;
                    if self.started && previous >= value + (1 << 27) {
                        high += 1 << 28;
                    }
                    self.high = high;
                    self.started = true;
                }
                0xA | 0xE | 0xF => {}
                kind => {
                    return Err(Fault {
                        at: 4 * i,
                        what: format!("unknown EVT 2.0 word type {kind:#x} (word {word:#010x})"),
                        kind: Anomaly::UnknownWordType,
                    });
                }
            }
            i += 1;
        }
        Ok(4 * i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cd(on: bool, t_low: u32, x: u32, y: u32) -> u32 {
        ((on as u32) << 28) | (t_low << 22) | (x << 11) | y
    }

    fn decode(
        ws: &[u32],
        resolution: Option<Resolution>,
    ) -> Result<Vec<Event>, (Vec<Event>, Fault)> {
        let bytes: Vec<u8> = ws.iter().flat_map(|w| w.to_le_bytes()).collect();
        let mut d = Evt2Decoder::new(resolution);
        let mut out = Vec::new();
        d.decode(&bytes, &mut out, usize::MAX)
            .map(|_| out.clone())
            .map_err(|f| (out, f))
    }

    #[test]
    fn time_high_and_low_make_the_time() {
        let events = decode(
            &[
                cd(true, 1, 1, 1),
                0x8000_0002,
                cd(true, 3, 5, 6),
                cd(false, 63, 2047, 2047),
            ],
            None,
        )
        .unwrap();
        assert_eq!(
            events,
            vec![
                Event::new(2 * 64 + 3, 5, 6, true),
                Event::new(2 * 64 + 63, 2047, 2047, false)
            ]
        );
    }

    #[test]
    fn the_28_bit_time_high_wraps() {
        let events = decode(
            &[
                0x8FFF_FFFF,
                cd(true, 0, 1, 1),
                0x8000_0001,
                cd(true, 0, 1, 1),
            ],
            None,
        )
        .unwrap();
        assert_eq!(events[0].t, 0x0FFF_FFFF << 6);
        assert_eq!(events[1].t, (1u64 << 34) + 64);
    }

    #[test]
    fn outside_geometry_and_unknown_type() {
        let r = Some(Resolution {
            width: 640,
            height: 480,
        });
        let (events, fault) =
            decode(&[0x8000_0000, cd(true, 0, 1, 1), cd(true, 0, 1, 480)], r).unwrap_err();
        assert_eq!((events.len(), fault.at), (1, 8));
        assert_eq!(
            fault.what,
            "event at x=1, y=480 outside the declared 640x480 geometry"
        );
        let (_, fault) = decode(&[0x8000_0000, 0x5000_0000], r).unwrap_err();
        assert_eq!(
            fault.what,
            "unknown EVT 2.0 word type 0x5 (word 0x50000000)"
        );
    }
}
