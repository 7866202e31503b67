//! `patch::nth_newest` on x86_64 vectors, written once over the `Vector` operations and
//! compiled three times: 128-bit lanes for SSE2 (every x86_64 CPU) and for AVX (its
//! three-operand forms save SSE2's register copies), 256-bit lanes for AVX2 (half the
//! vectors). The unit tests of `patch.rs` hold each to the portable version, bit for bit.
//!
//! The search: ages become u16 lanes (0xffff for lanes below the floor, which no probe
//! counts). The answer's high byte is searched on the ages' high bytes, then its low byte on
//! the ages relative to the high byte clamped to 0..=255 (lower ages count below every probe,
//! higher ones never): byte lanes for all passes, two bits a pass with the three probes of a
//! pass counted together, which halves the chain of dependent passes. Lane order does not
//! matter for counting, so the 256-bit packs' interleaving of 128-bit halves is left as is.

use super::patch::LANES;
use std::arch::x86_64::*;

/// The lane operations the search needs, at one vector width. Callers must run on a CPU
/// with the width's instructions (SSE2 for `__m128i`, AVX2 for `__m256i`); the impls carry
/// those as target features so that the intrinsics inline into them and they into the
/// entry points.
trait Vector: Copy {
    /// u32 lanes per vector.
    const U32: usize;
    /// `U32` arrivals from the start of `lanes`.
    unsafe fn load(lanes: &[u32]) -> Self;
    unsafe fn splat32(v: i32) -> Self;
    unsafe fn splat16(v: i16) -> Self;
    unsafe fn splat8(v: i8) -> Self;
    /// Signed i32 `a > b` as masks.
    unsafe fn gt32(a: Self, b: Self) -> Self;
    unsafe fn sub32(a: Self, b: Self) -> Self;
    unsafe fn add32(a: Self, b: Self) -> Self;
    /// `b` where `mask`, else `a`.
    unsafe fn select(mask: Self, a: Self, b: Self) -> Self;
    /// i32 to i16 with signed saturation, u16 to u8 with unsigned saturation.
    unsafe fn pack32(a: Self, b: Self) -> Self;
    unsafe fn pack16(a: Self, b: Self) -> Self;
    unsafe fn xor(a: Self, b: Self) -> Self;
    unsafe fn high_bytes16(a: Self) -> Self;
    /// Unsigned saturating u16 `a - b` and `a + b`, wrapping `a - b`.
    unsafe fn subs16(a: Self, b: Self) -> Self;
    unsafe fn adds16(a: Self, b: Self) -> Self;
    unsafe fn sub16(a: Self, b: Self) -> Self;
    /// Signed i8 `a > b` as masks, wrapping i8 `a - b`.
    unsafe fn gt8(a: Self, b: Self) -> Self;
    unsafe fn sub8(a: Self, b: Self) -> Self;
    unsafe fn sum32(v: Self) -> i32;
    /// Wrapping i8 `a + b`.
    unsafe fn add8(a: Self, b: Self) -> Self;
    /// `base` plus `step` once for each of the byte sums of `c1`, `c2`, `c3` (each below
    /// 2^16) that is below `n` (`n` < 2^15), in wrapping byte arithmetic.
    unsafe fn advance(base: Self, step: Self, c1: Self, c2: Self, c3: Self, n: i32) -> Self;
    /// Byte lane 0.
    unsafe fn byte0(v: Self) -> u8;
}

/// The impl of one width: each operation is one intrinsic, named for SSE2 (`_mm_`) or AVX2
/// (`_mm256_`) by the macro's arguments.
macro_rules! vector {
    ($t:ty, $feature:literal, $lanes:expr, $load:ident, $set32:ident, $set16:ident, $set8:ident, $gt32:ident,
     $sub32:ident, $add32:ident, $and:ident, $andnot:ident, $or:ident, $packs:ident,
     $packus:ident, $xor:ident, $srli:ident, $subs:ident, $adds:ident, $sub16:ident,
     $gt8:ident, $sub8:ident, $add8:ident, $slli64:ident, $fold:expr, $sad:expr,
     $low:expr, $splat_lane16:expr) => {
        impl Vector for $t {
            const U32: usize = $lanes;
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn load(lanes: &[u32]) -> Self {
                assert!(lanes.len() >= $lanes);
                // SAFETY: the slice holds the vector's bytes (checked above); unaligned load.
                unsafe { $load(lanes.as_ptr().cast()) }
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn splat32(v: i32) -> Self {
                $set32(v)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn splat16(v: i16) -> Self {
                $set16(v)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn splat8(v: i8) -> Self {
                $set8(v)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn gt32(a: Self, b: Self) -> Self {
                $gt32(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn sub32(a: Self, b: Self) -> Self {
                $sub32(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn add32(a: Self, b: Self) -> Self {
                $add32(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn select(mask: Self, a: Self, b: Self) -> Self {
                $or($andnot(mask, a), $and(mask, b))
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn pack32(a: Self, b: Self) -> Self {
                $packs(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn pack16(a: Self, b: Self) -> Self {
                $packus(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn xor(a: Self, b: Self) -> Self {
                $xor(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn high_bytes16(a: Self) -> Self {
                $srli::<8>(a)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn subs16(a: Self, b: Self) -> Self {
                $subs(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn adds16(a: Self, b: Self) -> Self {
                $adds(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn sub16(a: Self, b: Self) -> Self {
                $sub16(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn gt8(a: Self, b: Self) -> Self {
                $gt8(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn sub8(a: Self, b: Self) -> Self {
                $sub8(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn sum32(v: Self) -> i32 {
                fold_i32($fold(v))
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn add8(a: Self, b: Self) -> Self {
                $add8(a, b)
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn advance(
                base: Self,
                step: Self,
                c1: Self,
                c2: Self,
                c3: Self,
                n: i32,
            ) -> Self {
                // The three sums side by side in 16-bit fields of the u64 lanes, one fold
                // for all three, one compare; the masks stay in vectors (a detour through
                // a general register would lengthen the chain of dependent passes).
                let fields = $or(
                    $or($sad(c1), $slli64::<16>($sad(c2))),
                    $slli64::<32>($sad(c3)),
                );
                let folded = fold_u64($fold(fields));
                let below = _mm_cmpgt_epi16(_mm_set1_epi16(n as i16), folded);
                let steps = |mask: __m128i| $and($splat_lane16(mask), step);
                $add8(
                    $add8(base, steps(below)),
                    $add8(
                        steps(_mm_srli_si128::<2>(below)),
                        steps(_mm_srli_si128::<4>(below)),
                    ),
                )
            }
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn byte0(v: Self) -> u8 {
                _mm_cvtsi128_si32($low(v)) as u8
            }
        }
    };
}

/// Sum of four i32 lanes.
#[inline]
#[target_feature(enable = "sse2")]
fn fold_i32(s: __m128i) -> i32 {
    let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
    let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
    _mm_cvtsi128_si32(s)
}

/// The sum of two u64 lanes (no carries cross 32 bits) in the low lane.
#[inline]
#[target_feature(enable = "sse2")]
fn fold_u64(s: __m128i) -> __m128i {
    _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s))
}

vector!(
    __m128i,
    "sse2",
    4,
    _mm_loadu_si128,
    _mm_set1_epi32,
    _mm_set1_epi16,
    _mm_set1_epi8,
    _mm_cmpgt_epi32,
    _mm_sub_epi32,
    _mm_add_epi32,
    _mm_and_si128,
    _mm_andnot_si128,
    _mm_or_si128,
    _mm_packs_epi32,
    _mm_packus_epi16,
    _mm_xor_si128,
    _mm_srli_epi16,
    _mm_subs_epu16,
    _mm_adds_epu16,
    _mm_sub_epi16,
    _mm_cmpgt_epi8,
    _mm_sub_epi8,
    _mm_add_epi8,
    _mm_slli_epi64,
    |v: __m128i| v,
    |v: __m128i| _mm_sad_epu8(v, _mm_setzero_si128()),
    |v: __m128i| v,
    |m: __m128i| _mm_shuffle_epi32::<0>(_mm_shufflelo_epi16::<0>(m))
);
vector!(
    __m256i,
    "avx2",
    8,
    _mm256_loadu_si256,
    _mm256_set1_epi32,
    _mm256_set1_epi16,
    _mm256_set1_epi8,
    _mm256_cmpgt_epi32,
    _mm256_sub_epi32,
    _mm256_add_epi32,
    _mm256_and_si256,
    _mm256_andnot_si256,
    _mm256_or_si256,
    _mm256_packs_epi32,
    _mm256_packus_epi16,
    _mm256_xor_si256,
    _mm256_srli_epi16,
    _mm256_subs_epu16,
    _mm256_adds_epu16,
    _mm256_sub_epi16,
    _mm256_cmpgt_epi8,
    _mm256_sub_epi8,
    _mm256_add_epi8,
    _mm256_slli_epi64,
    |v: __m256i| _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v)),
    |v: __m256i| _mm256_sad_epu8(v, _mm256_setzero_si256()),
    |v: __m256i| _mm256_castsi256_si128(v),
    |m: __m128i| _mm256_broadcastw_epi16(m)
);

/// Vectors of u32, u16 and byte lanes for the 80 lanes at the narrowest width (128 bits).
const MAX_U32: usize = LANES / 4;
const MAX_U16: usize = LANES / 8;
const MAX_BYTES: usize = LANES / 16;

/// Pairs of u16 vectors mapped by `f` to 0..=255, packed to bytes and biased by 128 so that
/// signed byte compares order them; a missing last partner is padding that no probe counts.
#[inline(always)]
unsafe fn biased_bytes<V: Vector>(
    ages: &[V; MAX_U16],
    count: usize,
    f: impl Fn(V) -> V,
) -> [V; MAX_BYTES] {
    unsafe {
        let bias = V::splat8(i8::MIN);
        let padding = f(V::splat16(-1));
        let mut bytes = [padding; MAX_BYTES];
        for (j, out) in bytes.iter_mut().enumerate().take(count.div_ceil(2)) {
            let hi = if 2 * j + 1 < count {
                f(ages[2 * j + 1])
            } else {
                padding
            };
            *out = V::xor(V::pack16(f(ages[2 * j]), hi), bias);
        }
        bytes
    }
}

/// The largest `q` of `bits` (<= 8) bits with fewer than `n` of the bytes below it.
#[inline(always)]
unsafe fn search_bytes<V: Vector>(bytes: &[V; MAX_BYTES], count: usize, n: i32, bits: u32) -> u32 {
    unsafe {
        // The prefix found so far, biased (^ 0x80), in every byte lane.
        let mut base = V::splat8(i8::MIN);
        let mut shift = bits.next_multiple_of(2);
        while shift > 0 {
            shift -= 2;
            // Probes prefix | k << shift, k = 1, 2, 3, biased: prefix's bits below `shift`
            // are 0 and the bias is + 0x80 mod 256, so they are the biased prefix plus k
            // steps in wrapping byte arithmetic.
            let step = V::splat8((1u32 << shift) as u8 as i8);
            let p1 = V::add8(base, step);
            let p2 = V::add8(p1, step);
            let p3 = V::add8(p2, step);
            let zero = V::splat8(0);
            let (mut c1, mut c2, mut c3) = (zero, zero, zero);
            for &b in &bytes[..count] {
                c1 = V::sub8(c1, V::gt8(p1, b));
                c2 = V::sub8(c2, V::gt8(p2, b));
                c3 = V::sub8(c3, V::gt8(p3, b));
            }
            base = V::advance(base, step, c1, c2, c3, n);
        }
        (V::byte0(base) ^ 0x80) as u32
    }
}

/// `patch::nth_newest` for `now - floor <= 65535`.
#[inline(always)]
unsafe fn nth_newest<V: Vector>(
    lanes: &[u32; LANES],
    now: u32,
    floor: u32,
    n: usize,
) -> Option<u32> {
    debug_assert!(now - floor <= u16::MAX as u32);
    let u16_vecs = LANES / V::U32 / 2;
    let byte_vecs = u16_vecs.div_ceil(2);
    unsafe {
        // Arrivals are below 2^31, so signed compares order them; ages biased by -32768
        // fit i16 lanes for the signed saturating pack.
        let floor_v = V::splat32(floor as i32);
        let biased_now = V::splat32(now as i32 - 32768);
        let stale_age = V::splat32(i16::MAX as i32);
        let unbias = V::splat16(i16::MIN);
        let mut ages = [unbias; MAX_U16];
        let mut stale_count = V::splat32(0);
        for (j, age) in ages.iter_mut().enumerate().take(u16_vecs) {
            let half = |k: usize| {
                let x = V::load(&lanes[(2 * j + k) * V::U32..]);
                let stale = V::gt32(floor_v, x);
                (V::select(stale, V::sub32(biased_now, x), stale_age), stale)
            };
            let ((lo, stale_lo), (hi, stale_hi)) = (half(0), half(1));
            *age = V::xor(V::pack32(lo, hi), unbias);
            // Stale lanes are -1: this sums minus their count.
            stale_count = V::add32(stale_count, V::add32(stale_lo, stale_hi));
        }
        // The centre counts as a candidate and below every probe (age 0, probes >= 1).
        let candidates = 1 + LANES as i32 + V::sum32(stale_count);
        if (candidates as usize) < n {
            return None;
        }
        let others = n as i32 - 1;
        let bits = u32::BITS - (now - floor).leading_zeros();
        let high_bits = bits.saturating_sub(8);
        let high = if high_bits > 0 {
            let bytes = biased_bytes(&ages, u16_vecs, |a| V::high_bytes16(a));
            search_bytes(&bytes, byte_vecs, others, high_bits)
        } else {
            0
        };
        let base = V::splat16((high << 8) as u16 as i16);
        let top = V::splat16(0xff00u16 as i16);
        // min(max(a - base, 0), 255) with unsigned saturation.
        let bytes = biased_bytes(&ages, u16_vecs, |a| {
            V::sub16(V::adds16(V::subs16(a, base), top), top)
        });
        let low = search_bytes(&bytes, byte_vecs, others, bits.min(8));
        Some(high << 8 | low)
    }
}

#[target_feature(enable = "sse2")]
pub fn sse2(lanes: &[u32; LANES], now: u32, floor: u32, n: usize) -> Option<u32> {
    // SAFETY: this function only runs where SSE2 is.
    unsafe { nth_newest::<__m128i>(lanes, now, floor, n) }
}

#[target_feature(enable = "avx")]
pub fn avx(lanes: &[u32; LANES], now: u32, floor: u32, n: usize) -> Option<u32> {
    // SAFETY: this function only runs where AVX (and so SSE2) is.
    unsafe { nth_newest::<__m128i>(lanes, now, floor, n) }
}

#[target_feature(enable = "avx2")]
pub fn avx2(lanes: &[u32; LANES], now: u32, floor: u32, n: usize) -> Option<u32> {
    // SAFETY: this function only runs where AVX2 is.
    unsafe { nth_newest::<__m256i>(lanes, now, floor, n) }
}

const _: () = assert!(MAX_U32 * 4 == LANES && MAX_U16 * 8 == LANES);
