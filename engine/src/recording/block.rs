//! Block bodies: events in columns, other payloads as JSON.
//!
//! Body layout (little endian): `u8 encoding, u64 time, u32 count, data`. `time` is the
//! record's timely timestamp. Events data: `u64 base`, then `count` x u32 (t - base),
//! `count` x u16 x, `count` x u16 y, ceil(count/8) polarity bytes (bit i%8 of byte i/8).
//! Columns keep the codec a few tight loops.

use crate::event::Event;
use crate::payload::Payload;

pub(crate) const ENCODING_EVENTS: u8 = 1;
pub(crate) const ENCODING_JSON: u8 = 2;
pub(crate) const BODY_PREFIX: usize = 13;

/// Appends the body of an events block. Every `events[i].t - base` must fit in u32.
pub(crate) fn encode_events(time: u64, base: u64, events: &[Event], body: &mut Vec<u8>) {
    let n = events.len();
    let data_len = n * 8 + n.div_ceil(8);
    body.reserve(BODY_PREFIX + 8 + data_len);
    body.push(ENCODING_EVENTS);
    body.extend_from_slice(&time.to_le_bytes());
    body.extend_from_slice(&(n as u32).to_le_bytes());
    body.extend_from_slice(&base.to_le_bytes());
    let start = body.len();
    // One pass over the events writes all columns straight into the reserved capacity:
    // no zero-fill first, and each event is read once (the writer's hot loop).
    let data = &mut body.spare_capacity_mut()[..data_len];
    let (dts, rest) = data.split_at_mut(n * 4);
    let (xs, rest) = rest.split_at_mut(n * 2);
    let (ys, bits) = rest.split_at_mut(n * 2);
    for (k, chunk) in events.chunks(8).enumerate() {
        let mut byte = 0u8;
        for (j, e) in chunk.iter().enumerate() {
            let i = k * 8 + j;
            put(
                &mut dts[i * 4..i * 4 + 4],
                &((e.t - base) as u32).to_le_bytes(),
            );
            put(&mut xs[i * 2..i * 2 + 2], &e.x.to_le_bytes());
            put(&mut ys[i * 2..i * 2 + 2], &e.y.to_le_bytes());
            byte |= (e.polarity as u8) << j;
        }
        bits[k].write(byte);
    }
    // SAFETY: the loop above wrote every byte of `data` (4 + 2 + 2 bytes per event and one
    // polarity byte per started group of 8), which is `body`'s capacity from `start` on.
    unsafe { body.set_len(start + data_len) };
}

#[inline(always)]
fn put(out: &mut [std::mem::MaybeUninit<u8>], bytes: &[u8]) {
    for (o, b) in out.iter_mut().zip(bytes) {
        o.write(*b);
    }
}

/// Appends the body of a JSON block.
pub(crate) fn encode_json(time: u64, payload: &Payload, body: &mut Vec<u8>) -> Result<(), String> {
    body.push(ENCODING_JSON);
    body.extend_from_slice(&time.to_le_bytes());
    body.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    serde_json::to_writer(&mut *body, payload).map_err(|e| e.to_string())
}

/// Refuses event offsets that go back, or a base so late that `base + offset` wraps past
/// u64::MAX: either would hand events out of time order to operators that need it.
fn check_offsets(base: u64, dts: &[u8]) -> Result<(), String> {
    let mut previous = 0u32;
    for (i, dt) in dts.chunks_exact(4).enumerate() {
        let dt = u32::from_le_bytes([dt[0], dt[1], dt[2], dt[3]]);
        if dt < previous {
            return Err(format!(
                "event {i}: time goes back ({dt} µs after the base, event {} was {previous} µs after)",
                i - 1
            ));
        }
        previous = dt;
    }
    match base.checked_add(previous as u64) {
        Some(_) => Ok(()),
        None => Err(format!(
            "base {base} µs + {previous} µs wraps past the largest timestamp"
        )),
    }
}

/// The time of an encoded body (0 for a body too short to hold one).
pub(crate) fn time(body: &[u8]) -> u64 {
    body.get(1..9)
        .and_then(|b| b.try_into().ok())
        .map_or(0, u64::from_le_bytes)
}

/// A decoded block.
pub(crate) enum Decoded {
    Events { time: u64 },
    Json { time: u64, payload: Payload },
}

/// Decodes a body; events are appended to `events`. Errors say what is wrong.
pub(crate) fn decode(body: &[u8], events: &mut Vec<Event>) -> Result<Decoded, String> {
    if body.len() < BODY_PREFIX {
        return Err(format!(
            "block body of {} bytes is shorter than its {BODY_PREFIX}-byte prefix",
            body.len()
        ));
    }
    let time = u64::from_le_bytes(body[1..9].try_into().map_err(|_| "time field")?);
    let count = u32::from_le_bytes(body[9..13].try_into().map_err(|_| "count field")?) as usize;
    let data = &body[BODY_PREFIX..];
    match body[0] {
        ENCODING_EVENTS => {
            let expected = 8 + count * 8 + count.div_ceil(8);
            if data.len() != expected {
                return Err(format!(
                    "events block of {count} events needs {expected} data bytes, has {}",
                    data.len()
                ));
            }
            let (base, rest) = data.split_at(8);
            let base = u64::from_le_bytes(base.try_into().map_err(|_| "base field")?);
            let (dts, rest) = rest.split_at(count * 4);
            let (xs, rest) = rest.split_at(count * 2);
            let (ys, bits) = rest.split_at(count * 2);
            check_offsets(base, dts)?;
            let old = events.len();
            events.resize(old + count, Event::default());
            let out = &mut events[old..];
            for (e, dt) in out.iter_mut().zip(dts.chunks_exact(4)) {
                e.t = base + u32::from_le_bytes([dt[0], dt[1], dt[2], dt[3]]) as u64;
            }
            for (e, x) in out.iter_mut().zip(xs.chunks_exact(2)) {
                e.x = u16::from_le_bytes([x[0], x[1]]);
            }
            for (e, y) in out.iter_mut().zip(ys.chunks_exact(2)) {
                e.y = u16::from_le_bytes([y[0], y[1]]);
            }
            for (chunk, byte) in out.chunks_mut(8).zip(bits) {
                for (i, e) in chunk.iter_mut().enumerate() {
                    e.polarity = (byte >> i) & 1 == 1;
                }
            }
            Ok(Decoded::Events { time })
        }
        ENCODING_JSON => {
            let payload: Payload =
                serde_json::from_slice(data).map_err(|e| format!("JSON block: {e}"))?;
            Ok(Decoded::Json { time, payload })
        }
        other => Err(format!("unknown block encoding {other}")),
    }
}
