//! The natural logarithm of a row of intensities, in a form the compiler vectorises (the
//! library `ln` is a call per pixel: a tenth of a render). ln x = e ln 2 + ln m with
//! x = m 2^e, m in [sqrt(1/2), sqrt(2)), and ln m = 2 atanh(t), t = (m - 1) / (m + 1),
//! |t| < 0.172, from its series to t^9 (truncation below 1e-9, under the f32 rounding).

const LN_2: f32 = std::f32::consts::LN_2;
/// The bits of sqrt(1/2) as f32: mantissas are taken relative to it.
const SQRT_HALF_BITS: i32 = 0x3f35_04f3;

/// ln x for a positive, normal, finite `x` (the renderer's intensities plus 1e-3).
#[inline(always)]
pub(super) fn ln(x: f32) -> f32 {
    let bits = x.to_bits() as i32;
    let e = (bits - SQRT_HALF_BITS) >> 23;
    let m = f32::from_bits((bits - (e << 23)) as u32);
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let series = 2.0 + t2 * (2.0 / 3.0 + t2 * (2.0 / 5.0 + t2 * (2.0 / 7.0 + t2 * (2.0 / 9.0))));
    e as f32 * LN_2 + t * series
}

/// `log[i] = ln(intensity[i] + eps)` over a row.
pub(super) fn ln_row(intensity: &[f32], eps: f32, log: &mut [f32]) {
    for (l, &i) in log.iter_mut().zip(intensity) {
        *l = ln(i + eps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_library_logarithm_over_the_intensity_range() {
        // Intensities run from 0 (plus 1e-3) to a little above 1; step through them finely.
        let mut worst = 0.0f32;
        let mut x = 1e-3f32;
        while x < 4.0 {
            let err = (ln(x) - x.ln()).abs();
            worst = worst.max(err / x.ln().abs().max(1.0));
            x *= 1.0 + 1.0 / 4096.0;
        }
        // A few f32 ulps: far below the contrast threshold's spread (0.03).
        assert!(worst < 5e-7, "worst error {worst}");
        assert_eq!(ln(1.0), 0.0);
        let mut out = [0.0; 3];
        ln_row(&[0.0, 0.5, 1.0], 1e-3, &mut out);
        assert!((out[0] - 1e-3f32.ln()).abs() < 1e-6);
        assert!((out[2] - 1.001f32.ln()).abs() < 1e-6);
    }
}
