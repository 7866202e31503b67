//! AVX2 versions of `plane.rs`'s kernels, bit for bit the same: eight rays' positions,
//! bounds and bilinear weights at once, with the same f32 operations in the same order (no
//! fused multiply-adds), then the scalar scatter of the lanes inside the image, in ray
//! order; and the running maximum over eight pixels at once.
//!
//! Why by hand: the compiler keeps the portable loop scalar, and its saturating `as`
//! conversions cost a dozen instructions a ray.

use super::plane::{Affine, RAY_LANES, Slabs};
use std::arch::x86_64::*;

/// `Kernels::vote` on AVX2; rays beyond the last multiple of `RAY_LANES` are ignored (the
/// DSI pads its packets).
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn vote(slabs: &mut Slabs, x0: &[f32], y0: &[f32], maps: &[Affine]) {
    let (width, height) = (slabs.width, slabs.height);
    let zero = _mm256_setzero_ps();
    let one = _mm256_set1_ps(1.0);
    let wm = _mm256_set1_ps((width - 1) as f32);
    let hm = _mm256_set1_ps((height - 1) as f32);
    let stride = _mm256_set1_epi32(width as i32);
    for (xs, ys) in x0.chunks_exact(RAY_LANES).zip(y0.chunks_exact(RAY_LANES)) {
        // SAFETY: each chunk is 8 f32.
        let (x, y) = unsafe { (_mm256_loadu_ps(xs.as_ptr()), _mm256_loadu_ps(ys.as_ptr())) };
        for (p, map) in maps.iter().enumerate() {
            let a = _mm256_set1_ps(map.a);
            let xi = _mm256_add_ps(_mm256_mul_ps(x, a), _mm256_set1_ps(map.bx));
            let yi = _mm256_add_ps(_mm256_mul_ps(y, a), _mm256_set1_ps(map.by));
            // Ordered comparisons: false for NaN, as the portable test.
            let inside = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(xi, zero),
                    _mm256_cmp_ps::<_CMP_GE_OQ>(yi, zero),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_LT_OQ>(xi, wm),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(yi, hm),
                ),
            );
            let mut lanes = _mm256_movemask_ps(inside) as u32;
            if lanes == 0 {
                continue;
            }
            let (xf, yf) = (_mm256_cvttps_epi32(xi), _mm256_cvttps_epi32(yi));
            let dx = _mm256_sub_ps(xi, _mm256_cvtepi32_ps(xf));
            let dy = _mm256_sub_ps(yi, _mm256_cvtepi32_ps(yf));
            let (ex, ey) = (_mm256_sub_ps(one, dx), _mm256_sub_ps(one, dy));
            let base = _mm256_add_epi32(_mm256_mullo_epi32(yf, stride), xf);
            // SAFETY: 32 bytes of plain numbers each way.
            let (weights, base): ([[f32; RAY_LANES]; 4], [u32; RAY_LANES]) = unsafe {
                std::mem::transmute((
                    [
                        _mm256_mul_ps(ex, ey),
                        _mm256_mul_ps(dx, ey),
                        _mm256_mul_ps(ex, dy),
                        _mm256_mul_ps(dx, dy),
                    ],
                    base,
                ))
            };
            while lanes != 0 {
                let l = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let w = [weights[0][l], weights[1][l], weights[2][l], weights[3][l]];
                slabs.scatter(p, base[l] as usize, w);
            }
        }
    }
}

/// `Kernels::take_maximum` on AVX2.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn take_maximum(slab: &mut [f32], best: &mut [f32], index: &mut [u16], plane: u16) {
    let n = slab.len().min(best.len()).min(index.len());
    let whole = n - n % 8;
    let planes = _mm_set1_epi16(plane as i16);
    for i in (0..whole).step_by(8) {
        // SAFETY: i + 8 <= n, within all three slices.
        unsafe {
            let v = _mm256_loadu_ps(slab.as_ptr().add(i));
            let b = _mm256_loadu_ps(best.as_ptr().add(i));
            let beats = _mm256_cmp_ps::<_CMP_GT_OQ>(v, b);
            _mm256_storeu_ps(best.as_mut_ptr().add(i), _mm256_blendv_ps(b, v, beats));
            // The 32-bit masks narrowed to 16 bits, in lane order.
            let mask = _mm256_castps_si256(beats);
            let mask = _mm_packs_epi32(
                _mm256_castsi256_si128(mask),
                _mm256_extracti128_si256::<1>(mask),
            );
            let at = index.as_mut_ptr().add(i) as *mut __m128i;
            _mm_storeu_si128(at, _mm_blendv_epi8(_mm_loadu_si128(at), planes, mask));
            _mm256_storeu_ps(slab.as_mut_ptr().add(i), _mm256_setzero_ps());
        }
    }
    super::plane::take_maximum(
        &mut slab[whole..n],
        &mut best[whole..n],
        &mut index[whole..n],
        plane,
    );
}
