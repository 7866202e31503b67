//! x86_64 versions of the patch kernels (`patch.rs` has the layout and the portable
//! reference, which the unit tests hold these to bit for bit), compiled twice from one
//! source: for SSE2, part of every x86_64 CPU, and for AVX, whose three-operand encoding of
//! the same 128-bit operations saves the register copies of SSE2's two-operand forms (about
//! a fifth of the instructions). `Kernels::best` picks AVX when the CPU has it.
//!
//! Why by hand: the compiler's vectoriser kept these loops scalar or spilled them, and the
//! selection was 54 % of the detector's time.

macro_rules! kernels {
    ($name:ident, $feature:literal) => {
        pub mod $name {
            use super::super::patch::{LANES, PATCH, Sobel};
            use std::arch::x86_64::*;

            /// Lanes per vector at each width.
            const U32_VECS: usize = LANES / 4;
            const U16_VECS: usize = LANES / 8;
            const BYTE_VECS: usize = LANES / 16;

            fn u32_vectors(lanes: &[u32; LANES]) -> [__m128i; U32_VECS] {
                // SAFETY: both types are 320 bytes of plain integers; any bits are valid for either.
                unsafe { std::mem::transmute(*lanes) }
            }

            fn i16x8(lanes: &[i16; 8]) -> __m128i {
                // SAFETY: both types are 16 bytes of plain integers.
                unsafe { std::mem::transmute(*lanes) }
            }

            fn f64x2(lanes: [f64; 2]) -> __m128d {
                // SAFETY: both types are 16 bytes of plain floats.
                unsafe { std::mem::transmute(lanes) }
            }

            fn f64_lanes(v: __m128d) -> [f64; 2] {
                // SAFETY: as above.
                unsafe { std::mem::transmute(v) }
            }

            /// Sum of the 8 i16 lanes.
            #[target_feature(enable = $feature)]
            fn i16_sum(v: __m128i) -> i32 {
                let s = _mm_madd_epi16(v, _mm_set1_epi16(1));
                let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
                let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
                _mm_cvtsi128_si32(s)
            }

            /// Sum of the 16 unsigned byte lanes.
            #[target_feature(enable = $feature)]
            fn byte_sum(v: __m128i) -> i32 {
                let s = _mm_sad_epu8(v, _mm_setzero_si128());
                _mm_cvtsi128_si32(s) + _mm_cvtsi128_si32(_mm_shuffle_epi32::<0b10>(s))
            }

            /// Pairs of u16 vectors mapped by `f` to 0..=255, packed to bytes and biased by 128 so
            /// that signed byte compares order them.
            #[target_feature(enable = $feature)]
            fn biased_bytes(
                ages: &[__m128i; U16_VECS],
                f: impl Fn(__m128i) -> __m128i,
            ) -> [__m128i; BYTE_VECS] {
                let bias = _mm_set1_epi8(i8::MIN);
                let mut bytes = [_mm_setzero_si128(); BYTE_VECS];
                for (j, out) in bytes.iter_mut().enumerate() {
                    *out =
                        _mm_xor_si128(_mm_packus_epi16(f(ages[2 * j]), f(ages[2 * j + 1])), bias);
                }
                bytes
            }

            /// The largest `q` of `bits` (<= 8) bits with fewer than `n` of the bytes below it, two bits
            /// a pass: the three probes of a pass are counted together, which halves the chain of
            /// dependent passes.
            #[target_feature(enable = $feature)]
            fn search_bytes(bytes: &[__m128i; BYTE_VECS], n: i32, bits: u32) -> u32 {
                let mut prefix = 0u32;
                let mut shift = bits.next_multiple_of(2);
                while shift > 0 {
                    shift -= 2;
                    let probe =
                        |k: u32| _mm_set1_epi8(((prefix | (k << shift)) as u8 ^ 0x80) as i8);
                    let (p1, p2, p3) = (probe(1), probe(2), probe(3));
                    let zero = _mm_setzero_si128();
                    let (mut c1, mut c2, mut c3) = (zero, zero, zero);
                    for &b in bytes {
                        c1 = _mm_sub_epi8(c1, _mm_cmplt_epi8(b, p1));
                        c2 = _mm_sub_epi8(c2, _mm_cmplt_epi8(b, p2));
                        c3 = _mm_sub_epi8(c3, _mm_cmplt_epi8(b, p3));
                    }
                    let digit = (byte_sum(c1) < n) as u32
                        + (byte_sum(c2) < n) as u32
                        + (byte_sum(c3) < n) as u32;
                    prefix |= digit << shift;
                }
                prefix
            }

            /// `patch::nth_newest` for `now - floor <= 65535`.
            ///
            /// Ages become u16 lanes (0xffff for lanes below the floor, which no probe counts). The
            /// answer's high byte is searched on the ages' high bytes, then its low byte on the ages
            /// relative to the high byte clamped to 0..=255 (lower ages count below every probe, higher
            /// ones never): byte lanes, 16 a vector, for all passes.
            #[target_feature(enable = $feature)]
            pub fn nth_newest(lanes: &[u32; LANES], now: u32, floor: u32, n: usize) -> Option<u32> {
                debug_assert!(now - floor <= u16::MAX as u32);
                let v = u32_vectors(lanes);
                // Arrivals are below 2^31, so signed compares order them.
                let floor_v = _mm_set1_epi32(floor as i32);
                let biased_now = _mm_set1_epi32(now as i32 - 32768);
                let stale_age = _mm_set1_epi32(i16::MAX as i32);
                let unbias = _mm_set1_epi16(i16::MIN);
                let mut ages = [_mm_setzero_si128(); U16_VECS];
                let mut stale_count = _mm_setzero_si128();
                for j in 0..U16_VECS {
                    // Ages biased by -32768 fit i16 lanes for the signed saturating pack.
                    let half = |x: __m128i| {
                        let stale = _mm_cmpgt_epi32(floor_v, x);
                        let age = _mm_sub_epi32(biased_now, x);
                        let age = _mm_or_si128(
                            _mm_andnot_si128(stale, age),
                            _mm_and_si128(stale, stale_age),
                        );
                        (age, stale)
                    };
                    let (lo, stale_lo) = half(v[2 * j]);
                    let (hi, stale_hi) = half(v[2 * j + 1]);
                    ages[j] = _mm_xor_si128(_mm_packs_epi32(lo, hi), unbias);
                    // Stale lanes are -1: this sums minus their count.
                    stale_count = _mm_add_epi16(stale_count, _mm_packs_epi32(stale_lo, stale_hi));
                }
                // The centre counts as a candidate and below every probe (age 0, probes >= 1).
                let candidates = 1 + LANES as i32 + i16_sum(stale_count);
                if (candidates as usize) < n {
                    return None;
                }
                let others = n as i32 - 1;
                let bits = u32::BITS - (now - floor).leading_zeros();
                let high_bits = bits.saturating_sub(8);
                let high = if high_bits > 0 {
                    let bytes = biased_bytes(&ages, |a| _mm_srli_epi16::<8>(a));
                    search_bytes(&bytes, others, high_bits)
                } else {
                    0
                };
                let base = _mm_set1_epi16((high << 8) as u16 as i16);
                let top = _mm_set1_epi16(0xff00u16 as i16);
                // min(max(a - base, 0), 255) with unsigned saturation.
                let bytes = biased_bytes(&ages, |a| {
                    _mm_sub_epi16(_mm_adds_epu16(_mm_subs_epu16(a, base), top), top)
                });
                let low = search_bytes(&bytes, others, bits.min(8));
                Some(high << 8 | low)
            }

            /// `patch::rows`: compare masks packed to bytes, one movemask per 16 lanes.
            #[target_feature(enable = $feature)]
            pub fn rows(lanes: &[u32; LANES], cut: u32) -> [u16; PATCH] {
                let v = u32_vectors(lanes);
                let below_cut = _mm_set1_epi32(cut as i32 - 1);
                let mut bits = 0u128;
                for j in 0..BYTE_VECS {
                    let inside = |k: usize| _mm_cmpgt_epi32(v[4 * j + k], below_cut);
                    let bytes = _mm_packs_epi16(
                        _mm_packs_epi32(inside(0), inside(1)),
                        _mm_packs_epi32(inside(2), inside(3)),
                    );
                    bits |= (_mm_movemask_epi8(bytes) as u32 as u128) << (16 * j);
                }
                // The centre's lane holds the last cell; the centre itself is always in.
                let centre = LANES / 2;
                bits |= (bits >> centre & 1) << LANES;
                bits |= 1 << centre;
                std::array::from_fn(|r| (bits >> (PATCH * r)) as u16 & 0x1ff)
            }

            /// The lanes 0-1, 2-3 and 4-5 of eight i16 lanes as f64 pairs.
            #[target_feature(enable = $feature)]
            fn f64_pairs(v: __m128i) -> [__m128d; 3] {
                let lo = _mm_srai_epi32::<16>(_mm_unpacklo_epi16(v, v));
                let hi = _mm_srai_epi32::<16>(_mm_unpackhi_epi16(v, v));
                [
                    _mm_cvtepi32_pd(lo),
                    _mm_cvtepi32_pd(_mm_shuffle_epi32::<0b11_10_11_10>(lo)),
                    _mm_cvtepi32_pd(hi),
                ]
            }

            /// `patch::moments`: the Sobel responses in i16 lanes (exact: |Ix|, |Iy| <= 48), then the
            /// same f64 operations as the portable loop, lane by lane, so the sums are bit-identical.
            #[target_feature(enable = $feature)]
            pub fn moments(rows: &[u16; PATCH], sobel: &Sobel) -> [f64; 3] {
                let mut d = [_mm_setzero_si128(); PATCH];
                let mut s = [_mm_setzero_si128(); PATCH];
                for r in 0..PATCH {
                    let bits = rows[r] as usize & 0x1ff;
                    d[r] = i16x8(&sobel.deriv[bits]);
                    s[r] = i16x8(&sobel.smooth[bits]);
                }
                let zero = _mm_setzero_pd();
                let (mut a, mut b, mut c) = ([zero; 3], [zero; 3], [zero; 3]);
                for (gy, w) in sobel.window.iter().enumerate() {
                    // [1 4 6 4 1] down the columns of the horizontal derivatives, [1 2 0 -2 -1] down
                    // those of the horizontal smoothings.
                    let ends = _mm_add_epi16(d[gy], d[gy + 4]);
                    let inner = _mm_slli_epi16::<2>(_mm_add_epi16(d[gy + 1], d[gy + 3]));
                    let middle = _mm_mullo_epi16(d[gy + 2], _mm_set1_epi16(6));
                    let ix = _mm_add_epi16(_mm_add_epi16(ends, inner), middle);
                    let outer = _mm_sub_epi16(s[gy], s[gy + 4]);
                    let near = _mm_slli_epi16::<1>(_mm_sub_epi16(s[gy + 1], s[gy + 3]));
                    let iy = _mm_add_epi16(outer, near);
                    let (fx, fy) = (f64_pairs(ix), f64_pairs(iy));
                    for j in 0..3 {
                        let wj = f64x2([w[2 * j], w[2 * j + 1]]);
                        a[j] = _mm_add_pd(a[j], _mm_mul_pd(_mm_mul_pd(wj, fx[j]), fx[j]));
                        b[j] = _mm_add_pd(b[j], _mm_mul_pd(_mm_mul_pd(wj, fy[j]), fy[j]));
                        c[j] = _mm_add_pd(c[j], _mm_mul_pd(_mm_mul_pd(wj, fx[j]), fy[j]));
                    }
                }
                // Lanes 0..5 in order, as the portable sum (lane 5 is padding).
                let sum = |v: [__m128d; 3]| {
                    let [l0, l1] = f64_lanes(v[0]);
                    let [l2, l3] = f64_lanes(v[1]);
                    let [l4, _] = f64_lanes(v[2]);
                    l0 + l1 + l2 + l3 + l4
                };
                [sum(a), sum(b), sum(c)]
            }
        }
    };
}

kernels!(sse2, "sse2");
kernels!(avx, "avx");

/// `nth_newest` on 256-bit vectors (AVX2): the same search as the 128-bit kernels on half
/// as many vectors. Lane order does not matter for counting, so the packs' interleaving of
/// 128-bit halves is left as it is.
pub mod avx2 {
    use super::super::patch::LANES;
    use std::arch::x86_64::*;

    const U32_VECS: usize = LANES / 8;
    const U16_VECS: usize = LANES / 16;
    /// 80 bytes in three vectors; the last 16 bytes are padding that no probe counts.
    const BYTE_VECS: usize = LANES.div_ceil(32);

    fn u32_vectors(lanes: &[u32; LANES]) -> [__m256i; U32_VECS] {
        // SAFETY: both types are 320 bytes of plain integers; any bits are valid for either.
        unsafe { std::mem::transmute(*lanes) }
    }

    #[target_feature(enable = "avx2")]
    fn i32_sum(v: __m256i) -> i32 {
        let s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
        _mm_cvtsi128_si32(s)
    }

    #[target_feature(enable = "avx2")]
    fn byte_sum(v: __m256i) -> i32 {
        let s = _mm256_sad_epu8(v, _mm256_setzero_si256());
        let s = _mm_add_epi64(_mm256_castsi256_si128(s), _mm256_extracti128_si256::<1>(s));
        _mm_cvtsi128_si32(s) + _mm_cvtsi128_si32(_mm_shuffle_epi32::<0b10>(s))
    }

    #[target_feature(enable = "avx2")]
    fn biased_bytes(
        ages: &[__m256i; U16_VECS],
        f: impl Fn(__m256i) -> __m256i,
    ) -> [__m256i; BYTE_VECS] {
        let bias = _mm256_set1_epi8(i8::MIN);
        let padding = f(_mm256_set1_epi16(-1));
        std::array::from_fn(|j| {
            let hi = ages.get(2 * j + 1).map_or(padding, |&a| f(a));
            _mm256_xor_si256(_mm256_packus_epi16(f(ages[2 * j]), hi), bias)
        })
    }

    #[target_feature(enable = "avx2")]
    fn search_bytes(bytes: &[__m256i; BYTE_VECS], n: i32, bits: u32) -> u32 {
        let mut prefix = 0u32;
        let mut shift = bits.next_multiple_of(2);
        while shift > 0 {
            shift -= 2;
            let probe = |k: u32| _mm256_set1_epi8(((prefix | (k << shift)) as u8 ^ 0x80) as i8);
            let (p1, p2, p3) = (probe(1), probe(2), probe(3));
            let zero = _mm256_setzero_si256();
            let (mut c1, mut c2, mut c3) = (zero, zero, zero);
            for &b in bytes {
                c1 = _mm256_sub_epi8(c1, _mm256_cmpgt_epi8(p1, b));
                c2 = _mm256_sub_epi8(c2, _mm256_cmpgt_epi8(p2, b));
                c3 = _mm256_sub_epi8(c3, _mm256_cmpgt_epi8(p3, b));
            }
            let digit =
                (byte_sum(c1) < n) as u32 + (byte_sum(c2) < n) as u32 + (byte_sum(c3) < n) as u32;
            prefix |= digit << shift;
        }
        prefix
    }

    /// As the 128-bit `nth_newest`.
    #[target_feature(enable = "avx2")]
    pub fn nth_newest(lanes: &[u32; LANES], now: u32, floor: u32, n: usize) -> Option<u32> {
        debug_assert!(now - floor <= u16::MAX as u32);
        let v = u32_vectors(lanes);
        let floor_v = _mm256_set1_epi32(floor as i32);
        let biased_now = _mm256_set1_epi32(now as i32 - 32768);
        let stale_age = _mm256_set1_epi32(i16::MAX as i32);
        let unbias = _mm256_set1_epi16(i16::MIN);
        let mut ages = [_mm256_setzero_si256(); U16_VECS];
        let mut stale_count = _mm256_setzero_si256();
        for j in 0..U16_VECS {
            let half = |x: __m256i| {
                let stale = _mm256_cmpgt_epi32(floor_v, x);
                let age = _mm256_blendv_epi8(_mm256_sub_epi32(biased_now, x), stale_age, stale);
                (age, stale)
            };
            let (lo, stale_lo) = half(v[2 * j]);
            let (hi, stale_hi) = half(v[2 * j + 1]);
            ages[j] = _mm256_xor_si256(_mm256_packs_epi32(lo, hi), unbias);
            stale_count = _mm256_add_epi32(stale_count, _mm256_add_epi32(stale_lo, stale_hi));
        }
        let candidates = 1 + LANES as i32 + i32_sum(stale_count);
        if (candidates as usize) < n {
            return None;
        }
        let others = n as i32 - 1;
        let bits = u32::BITS - (now - floor).leading_zeros();
        let high_bits = bits.saturating_sub(8);
        let high = if high_bits > 0 {
            let bytes = biased_bytes(&ages, |a| _mm256_srli_epi16::<8>(a));
            search_bytes(&bytes, others, high_bits)
        } else {
            0
        };
        let base = _mm256_set1_epi16((high << 8) as u16 as i16);
        let top = _mm256_set1_epi16(0xff00u16 as i16);
        let bytes = biased_bytes(&ages, |a| {
            _mm256_sub_epi16(_mm256_adds_epu16(_mm256_subs_epu16(a, base), top), top)
        });
        let low = search_bytes(&bytes, others, bits.min(8));
        Some(high << 8 | low)
    }
}
