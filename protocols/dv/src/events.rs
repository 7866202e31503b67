//! dv `Event` structs to flowgrasp events, checked in the same pass.
//!
//! A dv `struct Event { t: int64; x: int16; y: int16; on: bool }` takes 16 bytes (3 bytes of
//! padding). The check wanted per event: time >= 0 and the coordinates inside the sensor. As
//! unsigned numbers, negative times have the top bit set and negative coordinates are above
//! i16::MAX, hence outside any sensor up to 32768 pixels wide (the limit used without one).
//!
//! This conversion is the decoder's hot loop after LZ4 (issue 3: it cost a fifth of the
//! decode). On x86-64, where flowgrasp's `Event` happens to have the dv layout, each event is
//! one 16-byte SSE2 load, one byte-wise minimum (fixes `on` to 0/1), one 16-byte store, and
//! one subtraction or-ed into an accumulator for all checks; field by field it takes four
//! stores and a dozen scalar operations.

use crate::packet::EVENT_SIZE;
use flowgrasp_engine::Event;
use std::mem::{offset_of, size_of};

/// Whether flowgrasp's `Event` (a Rust-layout struct) is laid out as the dv struct: checked
/// by the compiler, so a different layout takes the portable path instead of writing wrong
/// fields.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const DV_LAYOUT: bool = size_of::<Event>() == EVENT_SIZE
    && offset_of!(Event, t) == 0
    && offset_of!(Event, x) == 8
    && offset_of!(Event, y) == 10
    && offset_of!(Event, polarity) == 12;

/// Appends the events of `structs` to `out`. Returns whether all passed the checks against
/// a `w` x `h` sensor; if not, `out` still has all of them and the caller locates the first
/// bad one (a corrupt packet is rare, the check per event is not).
pub fn append_checked(structs: &[[u8; EVENT_SIZE]], w: u32, h: u32, out: &mut Vec<Event>) -> bool {
    #[cfg(target_arch = "x86_64")]
    if DV_LAYOUT && (1..=1 << 16).contains(&w) && (1..=1 << 16).contains(&h) {
        // SAFETY: SSE2 is part of the x86-64 baseline, so every x86-64 CPU has it.
        return unsafe { sse2::append_checked(structs, w, h, out) };
    }
    portable(structs, w, h, out)
}

/// Whether an event passes the checks.
pub fn valid(e: &Event, w: u32, h: u32) -> bool {
    e.t <= i64::MAX as u64 && (e.x as u32) < w && (e.y as u32) < h
}

/// The reference conversion, field by field.
fn portable(structs: &[[u8; EVENT_SIZE]], w: u32, h: u32, out: &mut Vec<Event>) -> bool {
    let start = out.len();
    out.extend(structs.iter().map(|c| {
        let [t0, t1, t2, t3, t4, t5, t6, t7, x0, x1, y0, y1, on, ..] = *c;
        Event {
            t: u64::from_le_bytes([t0, t1, t2, t3, t4, t5, t6, t7]),
            x: u16::from_le_bytes([x0, x1]),
            y: u16::from_le_bytes([y0, y1]),
            polarity: on != 0,
        }
    }));
    out[start..].iter().all(|e| valid(e, w, h))
}

#[cfg(target_arch = "x86_64")]
mod sse2 {
    use super::{DV_LAYOUT, EVENT_SIZE, Event};
    use std::arch::x86_64::*;

    /// `append_checked` for `DV_LAYOUT` and 1 <= w, h <= 65536.
    #[target_feature(enable = "sse2")]
    pub fn append_checked(
        structs: &[[u8; EVENT_SIZE]],
        w: u32,
        h: u32,
        out: &mut Vec<Event>,
    ) -> bool {
        assert!(DV_LAYOUT && w >= 1 && h >= 1);
        let n = structs.len();
        out.reserve(n);
        let start = out.len();
        let slots = &mut out.spare_capacity_mut()[..n];
        // An unsigned byte minimum with 0xff keeps bytes 0-11 (t, x, y), with 1 turns byte
        // 12 into `on != 0`, with 0 zeroes the padding.
        let cap = _mm_set_epi32(1, -1, -1, -1);
        // Saturating u16 subtraction is non-zero where a lane exceeds its limit: lane 3 (the
        // top bits of t) above 0x7fff for a negative time, lanes 4 and 5 above w - 1 and
        // h - 1 for a coordinate outside; the other lanes subtract 0xffff and stay zero.
        let (wl, hl) = ((w - 1) as u16 as i16, (h - 1) as u16 as i16);
        let limit = _mm_set_epi16(-1, -1, hl, wl, i16::MAX, -1, -1, -1);
        let mut over = _mm_setzero_si128();
        for (slot, s) in slots.iter_mut().zip(structs) {
            // SAFETY: `s` is 16 readable bytes (unaligned load).
            let v = unsafe { _mm_loadu_si128(s.as_ptr().cast()) };
            // SAFETY: the slot is 16 writable bytes, and with `DV_LAYOUT` they now hold a
            // valid `Event`: any t, x, y; polarity 0 or 1; zero padding.
            unsafe { _mm_storeu_si128(slot.as_mut_ptr().cast(), _mm_min_epu8(v, cap)) };
            over = _mm_or_si128(over, _mm_subs_epu16(v, limit));
        }
        // SAFETY: the loop initialised the `n` slots after `start`.
        unsafe { out.set_len(start + n) };
        _mm_movemask_epi8(_mm_cmpeq_epi8(over, _mm_setzero_si128())) == 0xffff
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn dv(t: i64, x: i16, y: i16, on: u8, pad: [u8; 3]) -> [u8; EVENT_SIZE] {
        let mut s = [0u8; EVENT_SIZE];
        s[..8].copy_from_slice(&t.to_le_bytes());
        s[8..10].copy_from_slice(&x.to_le_bytes());
        s[10..12].copy_from_slice(&y.to_le_bytes());
        s[12] = on;
        s[13..].copy_from_slice(&pad);
        s
    }

    #[test]
    fn fields_polarity_bytes_and_checks() {
        let structs = [
            dv(5, 3, 4, 1, [0; 3]),
            dv(i64::MAX, 345, 259, 0xff, [9, 9, 9]),
            dv(0, 0, 0, 0, [1, 2, 3]),
        ];
        let mut out = vec![Event::new(1, 1, 1, true)];
        assert!(append_checked(&structs, 346, 260, &mut out));
        assert_eq!(
            out,
            [
                Event::new(1, 1, 1, true),
                Event::new(5, 3, 4, true),
                Event::new(i64::MAX as u64, 345, 259, true),
                Event::new(0, 0, 0, false),
            ]
        );
        for (bad, w, h) in [
            (dv(-1, 3, 4, 1, [0; 3]), 346, 260),
            (dv(1, 346, 4, 1, [0; 3]), 346, 260),
            (dv(1, 3, 260, 1, [0; 3]), 346, 260),
            (dv(1, -1, 4, 1, [0; 3]), 32768, 32768),
            (dv(1, 3, i16::MIN, 1, [0; 3]), 32768, 32768),
        ] {
            let mut out = Vec::new();
            assert!(!append_checked(&[structs[0], bad], w, h, &mut out));
            assert_eq!(out.len(), 2);
        }
    }

    /// The speed depends on it: were `Event` laid out otherwise, the portable path would be
    /// taken silently. (Checked when the tests compile.)
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn flowgrasp_events_have_the_dv_layout_so_the_sse2_path_is_taken() {
        const { assert!(DV_LAYOUT) };
    }

    proptest! {
        /// The fast path gives exactly the reference's events and verdict, for any bytes.
        #[test]
        fn same_as_the_reference(
            structs in proptest::collection::vec(any::<[u8; EVENT_SIZE]>(), 0..40),
            good in proptest::collection::vec((0i64..1 << 50, 0i16..64, 0i16..48, any::<u8>()), 0..40),
            w in prop_oneof![Just(0u32), 1u32..70, Just(32768), Just(65535), Just(65536)],
            h in prop_oneof![Just(0u32), 1u32..50, Just(32768), Just(65536)],
        ) {
            // Mostly valid events, so that both verdicts occur.
            let mut all: Vec<_> = good.iter().map(|&(t, x, y, on)| dv(t, x, y, on, [7; 3])).collect();
            all.extend_from_slice(&structs[..structs.len() % 3]);
            let (mut fast, mut reference) = (vec![Event::default()], vec![Event::default()]);
            let verdict = append_checked(&all, w, h, &mut fast);
            prop_assert_eq!(verdict, portable(&all, w, h, &mut reference));
            prop_assert_eq!(fast, reference);
        }
    }
}
