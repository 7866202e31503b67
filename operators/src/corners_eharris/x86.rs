//! x86_64 versions of the binary-patch and moment kernels (`patch.rs` has the layout and
//! the portable reference, which the unit tests hold these to bit for bit; `select.rs` has
//! the cut search). The integer kernels are compiled twice from one source: for SSE2, part
//! of every x86_64 CPU, and for AVX, whose three-operand encoding of the same 128-bit
//! operations saves the register copies of SSE2's two-operand forms. The f64 sums of the
//! moments are written for each width: two lanes a vector on SSE2, four on AVX.
//! `Kernels::best` picks AVX when the CPU has it.
//!
//! Why by hand: the compiler's vectoriser kept these loops scalar or spilled them.

macro_rules! kernels {
    ($name:ident, $feature:literal) => {
        pub mod $name {
            use super::super::patch::{GRAD, LANES, PATCH, Sobel};
            use std::arch::x86_64::*;

            /// Lanes per vector at each width.
            const U32_VECS: usize = LANES / 4;
            const BYTE_VECS: usize = LANES / 16;

            fn u32_vectors(lanes: &[u32; LANES]) -> [__m128i; U32_VECS] {
                // SAFETY: both types are 320 bytes of plain integers; any bits are valid for either.
                unsafe { std::mem::transmute(*lanes) }
            }

            fn i16x8(lanes: &[i16; 8]) -> __m128i {
                // SAFETY: both types are 16 bytes of plain integers.
                unsafe { std::mem::transmute(*lanes) }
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

            /// The Sobel responses Ix, Iy of each row of the gradient grid of a binary patch,
            /// in i16 lanes 0..5 (exact: |Ix|, |Iy| <= 48).
            #[target_feature(enable = $feature)]
            pub fn responses(rows: &[u16; PATCH], sobel: &Sobel) -> [[__m128i; 2]; GRAD] {
                let mut d = [_mm_setzero_si128(); PATCH];
                let mut s = [_mm_setzero_si128(); PATCH];
                for r in 0..PATCH {
                    let bits = rows[r] as usize & 0x1ff;
                    d[r] = i16x8(&sobel.deriv[bits]);
                    s[r] = i16x8(&sobel.smooth[bits]);
                }
                std::array::from_fn(|gy| {
                    // [1 4 6 4 1] down the columns of the horizontal derivatives, [1 2 0 -2 -1] down
                    // those of the horizontal smoothings.
                    let ends = _mm_add_epi16(d[gy], d[gy + 4]);
                    let inner = _mm_slli_epi16::<2>(_mm_add_epi16(d[gy + 1], d[gy + 3]));
                    let middle = _mm_mullo_epi16(d[gy + 2], _mm_set1_epi16(6));
                    let ix = _mm_add_epi16(_mm_add_epi16(ends, inner), middle);
                    let outer = _mm_sub_epi16(s[gy], s[gy + 4]);
                    let near = _mm_slli_epi16::<1>(_mm_sub_epi16(s[gy + 1], s[gy + 3]));
                    [ix, _mm_add_epi16(outer, near)]
                })
            }
        }
    };
}

kernels!(sse2, "sse2");
kernels!(avx, "avx");

use super::patch::{PATCH, Sobel};
use std::arch::x86_64::*;

fn f64x2(lanes: [f64; 2]) -> __m128d {
    // SAFETY: both types are 16 bytes of plain floats.
    unsafe { std::mem::transmute(lanes) }
}

fn f64_lanes(v: __m128d) -> [f64; 2] {
    // SAFETY: as above.
    unsafe { std::mem::transmute(v) }
}

/// The lanes 0-1, 2-3 and 4-5 of eight i16 lanes as f64 pairs.
#[target_feature(enable = "sse2")]
fn f64_pairs(v: __m128i) -> [__m128d; 3] {
    let lo = _mm_srai_epi32::<16>(_mm_unpacklo_epi16(v, v));
    let hi = _mm_srai_epi32::<16>(_mm_unpackhi_epi16(v, v));
    [
        _mm_cvtepi32_pd(lo),
        _mm_cvtepi32_pd(_mm_shuffle_epi32::<0b11_10_11_10>(lo)),
        _mm_cvtepi32_pd(hi),
    ]
}

/// `patch::moments` on SSE2: the Sobel responses, then the same f64 operations as the
/// portable loop, lane by lane, two lanes a vector, so the sums are bit-identical.
#[target_feature(enable = "sse2")]
pub fn moments_sse2(rows: &[u16; PATCH], sobel: &Sobel) -> [f64; 3] {
    let zero = _mm_setzero_pd();
    let (mut a, mut b, mut c) = ([zero; 3], [zero; 3], [zero; 3]);
    for (w, [ix, iy]) in sobel.window.iter().zip(sse2::responses(rows, sobel)) {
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

/// `patch::moments` on AVX: as `moments_sse2`, lanes 0-3 in one 256-bit vector and lane 4
/// (with padding lane 5) in a 128-bit one, which halves the f64 operations.
#[target_feature(enable = "avx")]
pub fn moments_avx(rows: &[u16; PATCH], sobel: &Sobel) -> [f64; 3] {
    let (zero4, zero2) = (_mm256_setzero_pd(), _mm_setzero_pd());
    let (mut a, mut b, mut c) = ((zero4, zero2), (zero4, zero2), (zero4, zero2));
    // i16 lanes 0-3 and 4-5 as f64.
    let wide = |v: __m128i| {
        (
            _mm256_cvtepi32_pd(_mm_cvtepi16_epi32(v)),
            _mm_cvtepi32_pd(_mm_cvtepi16_epi32(_mm_srli_si128::<8>(v))),
        )
    };
    for (w, [ix, iy]) in sobel.window.iter().zip(avx::responses(rows, sobel)) {
        // SAFETY: `w` holds 6 f64: lanes 0-3 and 4-5.
        let (w4, w2) = unsafe { (_mm256_loadu_pd(w.as_ptr()), _mm_loadu_pd(w[4..].as_ptr())) };
        let ((x4, x2), (y4, y2)) = (wide(ix), wide(iy));
        a = (
            _mm256_add_pd(a.0, _mm256_mul_pd(_mm256_mul_pd(w4, x4), x4)),
            _mm_add_pd(a.1, _mm_mul_pd(_mm_mul_pd(w2, x2), x2)),
        );
        b = (
            _mm256_add_pd(b.0, _mm256_mul_pd(_mm256_mul_pd(w4, y4), y4)),
            _mm_add_pd(b.1, _mm_mul_pd(_mm_mul_pd(w2, y2), y2)),
        );
        c = (
            _mm256_add_pd(c.0, _mm256_mul_pd(_mm256_mul_pd(w4, x4), y4)),
            _mm_add_pd(c.1, _mm_mul_pd(_mm_mul_pd(w2, x2), y2)),
        );
    }
    // Lanes 0..5 in order, as the portable sum.
    let sum = |(v4, v2): (__m256d, __m128d)| {
        // SAFETY: 32 bytes of plain floats.
        let [l0, l1, l2, l3]: [f64; 4] = unsafe { std::mem::transmute(v4) };
        l0 + l1 + l2 + l3 + f64_lanes(v2)[0]
    };
    [sum(a), sum(b), sum(c)]
}
