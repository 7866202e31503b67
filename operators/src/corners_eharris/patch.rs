//! The kernels of one e-Harris evaluation on a pixel's 9 x 9 patch of arrival numbers: the
//! age of the n-th newest arrival (the queue's cut), the binary patch, and the Gaussian-
//! weighted gradient moments of the 5 x 5 Sobel responses.
//!
//! Layout shared by the kernels: the patch's centre is the event's own pixel, which has just
//! fired, so it is always the newest location (age 0) and always in the queue. Only the
//! other 80 cells are stored, in 80 lanes (whole SSE2 vectors: 20 of u32, 10 of u16, 5 of
//! bytes): lane i holds cell i (row-major), except lane 40, the centre's, which holds cell
//! 80 (the bottom-right corner).
//!
//! On x86_64 the kernels run on SSE2, AVX or AVX2 (`x86.rs`, `select.rs`); the portable versions here are the
//! reference the unit tests hold them to, bit for bit, and run elsewhere and for spans of
//! arrivals wider than 16 bits.

/// Half the patch size (the patch is 9 x 9).
pub const PATCH_RADIUS: usize = 4;
pub const PATCH: usize = 2 * PATCH_RADIUS + 1;
/// Stored cells: all but the centre.
pub const LANES: usize = PATCH * PATCH - 1;
/// The centre's lane, which holds the last cell instead.
pub const CENTRE: usize = LANES / 2;
/// Side of the Sobel kernel and of the Gaussian window.
pub const KERNEL: usize = 5;
/// Side of the grid of gradients inside the patch (valid convolution).
pub const GRAD: usize = PATCH - KERNEL + 1;

/// Pascal smoothing row and derivative row of the 5 x 5 Sobel kernel.
pub const SMOOTH: [i16; KERNEL] = [1, 4, 6, 4, 1];
pub const DERIV: [i16; KERNEL] = [1, 2, 0, -2, -1];

/// Arrival numbers of a patch in the lane layout.
pub type Lanes = [u32; LANES];

#[cfg(target_arch = "x86_64")]
use super::{select, x86};

/// Look-up tables and weights of the Harris score, built once per detector.
pub struct Sobel {
    /// For every 9-bit patch row (bit j = column j), the dot products of the derivative and
    /// smoothing rows with its five 5-column segments, in lanes 0..5 (8 lanes, 3 zero).
    pub deriv: Box<[[i16; 8]; 512]>,
    pub smooth: Box<[[i16; 8]; 512]>,
    /// The 5 x 5 Gaussian window (sigma 1, sum 1), rows padded to 6 lanes with zeros.
    pub window: [[f64; 6]; GRAD],
}

impl Sobel {
    pub fn new() -> Self {
        let window = gaussian_window(1.0);
        Sobel {
            deriv: patch_row_lut(&DERIV),
            smooth: patch_row_lut(&SMOOTH),
            window: std::array::from_fn(|gy| {
                std::array::from_fn(|gx| {
                    if gx < GRAD {
                        window[gy * GRAD + gx]
                    } else {
                        0.0
                    }
                })
            }),
        }
    }
}

impl Default for Sobel {
    fn default() -> Self {
        Self::new()
    }
}

/// The lanes of the patch around (x, y) of a row-major `surface` of row length `w`; the
/// patch must lie inside the surface.
pub fn gather(surface: &[u32], w: usize, x: usize, y: usize) -> Lanes {
    let mut lanes = [0u32; LANES];
    let top_left = (y - PATCH_RADIUS) * w + x - PATCH_RADIUS;
    let block = &surface[top_left..top_left + (PATCH - 1) * w + PATCH];
    // Fixed-size rows: the copies compile to a few vector moves instead of memcpy calls.
    let row = |r: usize| -> [u32; PATCH] {
        block[r * w..r * w + PATCH]
            .try_into()
            .expect("a row of the patch")
    };
    for r in 0..PATCH - 1 {
        lanes[r * PATCH..(r + 1) * PATCH].copy_from_slice(&row(r));
    }
    let last = row(PATCH - 1);
    lanes[(PATCH - 1) * PATCH..].copy_from_slice(&last[..PATCH - 1]);
    lanes[CENTRE] = last[PATCH - 1];
    lanes
}

/// Which implementation of the kernels runs; all give the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernels {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Sse2,
    #[cfg(target_arch = "x86_64")]
    Avx,
    /// AVX's kernels, and the selection on 256-bit vectors.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Kernels {
    /// The fastest the CPU runs.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        return if std::arch::is_x86_feature_detected!("avx2") {
            Kernels::Avx2
        } else if std::arch::is_x86_feature_detected!("avx") {
            Kernels::Avx
        } else {
            Kernels::Sse2
        };
        #[cfg(not(target_arch = "x86_64"))]
        Kernels::Portable
    }

    /// Every implementation the CPU runs (for the tests).
    pub fn available() -> Vec<Self> {
        let mut all = vec![Kernels::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            all.push(Kernels::Sse2);
            if std::arch::is_x86_feature_detected!("avx") {
                all.push(Kernels::Avx);
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                all.push(Kernels::Avx2);
            }
        }
        all
    }

    /// The age `now - arrival` of the `n`-th newest (n >= 1) arrival among the centre (age
    /// 0) and the lanes at or above `floor`, `None` when fewer than `n` are. Arrivals are
    /// distinct and below 2^31, `1 <= floor <= now`.
    pub fn nth_newest(self, lanes: &Lanes, now: u32, floor: u32, n: usize) -> Option<u32> {
        // The SIMD versions take ages of 16 bits. A wider span (a pixel's first evaluation,
        // or one that fired long ago) first tries the newest 65536 arrivals alone: when they
        // hold n, the answer is among them.
        let narrow = now - floor <= u16::MAX as u32;
        let near = if narrow { floor } else { now - u16::MAX as u32 };
        let simd = match self {
            Kernels::Portable => None,
            // SAFETY (all): `best` and `available` only return what the CPU runs; SSE2 is
            // part of every x86_64 CPU.
            #[cfg(target_arch = "x86_64")]
            Kernels::Sse2 => unsafe { select::sse2(lanes, now, near, n) },
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx => unsafe { select::avx(lanes, now, near, n) },
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx2 => unsafe { select::avx2(lanes, now, near, n) },
        };
        match simd {
            Some(age) => Some(age),
            None if narrow && self != Kernels::Portable => None,
            None => portable::nth_newest(lanes, now, floor, n),
        }
    }

    /// The binary patch as 9 row masks (bit c = column c): the cells at or above `cut`, and
    /// the centre.
    pub fn rows(self, lanes: &Lanes, cut: u32) -> [u16; PATCH] {
        match self {
            Kernels::Portable => portable::rows(lanes, cut),
            // SAFETY (all): as in `nth_newest`.
            #[cfg(target_arch = "x86_64")]
            Kernels::Sse2 => unsafe { x86::sse2::rows(lanes, cut) },
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx | Kernels::Avx2 => unsafe { x86::avx::rows(lanes, cut) },
        }
    }

    /// Sums of w Ix^2, w Iy^2 and w Ix Iy over the gradient grid of a binary patch.
    pub fn moments(self, rows: &[u16; PATCH], sobel: &Sobel) -> [f64; 3] {
        match self {
            Kernels::Portable => portable::moments(rows, sobel),
            // SAFETY (all): as in `nth_newest`.
            #[cfg(target_arch = "x86_64")]
            Kernels::Sse2 => unsafe { x86::moments_sse2(rows, sobel) },
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx | Kernels::Avx2 => unsafe { x86::moments_avx(rows, sobel) },
        }
    }
}

/// The kernels written plainly; the SSE2 versions must give the same bits.
pub mod portable {
    use super::*;

    pub fn nth_newest(lanes: &Lanes, now: u32, floor: u32, n: usize) -> Option<u32> {
        let ages = lanes.map(|v| if v >= floor { now - v } else { u32::MAX });
        // The centre (age 0) is the newest and always counts.
        let candidates = 1 + ages.iter().filter(|&&a| a != u32::MAX).count();
        if candidates < n {
            return None;
        }
        // Ages are distinct: the answer is the largest prefix with fewer than n ages below
        // it, found bit by bit from the top. Probes are at least 1, so the centre counts.
        let mut prefix = 0u32;
        for bit in (0..u32::BITS - (now - floor).leading_zeros()).rev() {
            let probe = prefix | (1 << bit);
            let below = 1 + ages.iter().filter(|&&a| a < probe).count();
            prefix |= ((below < n) as u32) << bit;
        }
        Some(prefix)
    }

    pub fn rows(lanes: &Lanes, cut: u32) -> [u16; PATCH] {
        let mut rows = [0u16; PATCH];
        for cell in 0..PATCH * PATCH {
            let inside = match cell {
                CENTRE => true,
                LANES => lanes[CENTRE] >= cut,
                _ => lanes[cell] >= cut,
            };
            rows[cell / PATCH] |= (inside as u16) << (cell % PATCH);
        }
        rows
    }

    pub fn moments(rows: &[u16; PATCH], sobel: &Sobel) -> [f64; 3] {
        let hd = rows.map(|r| sobel.deriv[r as usize & 0x1ff]);
        let hs = rows.map(|r| sobel.smooth[r as usize & 0x1ff]);
        let (mut a, mut b, mut c) = ([0f64; GRAD], [0f64; GRAD], [0f64; GRAD]);
        for gy in 0..GRAD {
            for lane in 0..GRAD {
                let (mut ix, mut iy) = (0i32, 0i32);
                for i in 0..KERNEL {
                    ix += SMOOTH[i] as i32 * hd[gy + i][lane] as i32;
                    iy += DERIV[i] as i32 * hs[gy + i][lane] as i32;
                }
                let (fx, fy) = (ix as f64, iy as f64);
                let w = sobel.window[gy][lane];
                a[lane] += w * fx * fx;
                b[lane] += w * fy * fy;
                c[lane] += w * fx * fy;
            }
        }
        let sum = |v: [f64; GRAD]| v[0] + v[1] + v[2] + v[3] + v[4];
        [sum(a), sum(b), sum(c)]
    }
}

/// For every 9-bit patch row (bit j = column j), the dot products of `kernel` with its five
/// 5-column segments, in lanes 0..5.
fn patch_row_lut(kernel: &[i16; KERNEL]) -> Box<[[i16; 8]; 512]> {
    let segment = row_lut(kernel);
    Box::new(std::array::from_fn(|bits| {
        let mut lanes = [0i16; 8];
        for (c, lane) in lanes.iter_mut().enumerate().take(GRAD) {
            *lane = segment[(bits >> c) & 0x1f];
        }
        lanes
    }))
}

/// For every 5-bit row segment (bit j = column j), the dot product with `kernel`.
fn row_lut(kernel: &[i16; KERNEL]) -> [i16; 32] {
    let mut lut = [0; 32];
    for (bits, value) in lut.iter_mut().enumerate() {
        *value = (0..KERNEL)
            .filter(|j| bits >> j & 1 == 1)
            .map(|j| kernel[j])
            .sum();
    }
    lut
}

/// The 5 x 5 Gaussian window, normalised to sum 1.
pub fn gaussian_window(sigma: f64) -> [f64; GRAD * GRAD] {
    let mut window = [0.0; GRAD * GRAD];
    let centre = (GRAD / 2) as f64;
    for y in 0..GRAD {
        for x in 0..GRAD {
            let (dx, dy) = (x as f64 - centre, y as f64 - centre);
            window[y * GRAD + x] = (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
        }
    }
    let sum: f64 = window.iter().sum();
    window.iter_mut().for_each(|v| *v /= sum);
    window
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Rng;

    /// Random patches: distinct arrivals below `now` (some never fired), a floor among them.
    fn random_patch(rng: &mut Rng, span: u32) -> (Lanes, u32, u32) {
        let now = span + 1 + (rng.next_u64() % 1000) as u32;
        let mut lanes = [0u32; LANES];
        let mut used = std::collections::HashSet::new();
        for lane in lanes.iter_mut() {
            if rng.next_u64() % 8 == 0 {
                continue; // never fired
            }
            loop {
                let v = now - 1 - (rng.next_u64() % span as u64) as u32;
                if v > 0 && used.insert(v) {
                    *lane = v;
                    break;
                }
            }
        }
        let floor = (now - (rng.next_u64() % span as u64) as u32).max(1);
        (lanes, now, floor)
    }

    #[test]
    fn fast_kernels_equal_the_portable_ones() {
        let mut rng = Rng::new(0x2545f4914f6cdd1d);
        let sobel = Sobel::new();
        let kernels = Kernels::available();
        #[cfg(target_arch = "x86_64")]
        assert!(kernels.contains(&Kernels::Sse2));
        let (mut found, mut missing) = (0, 0);
        for round in 0..4000 {
            // Spans from a few arrivals to the widest the 16-bit path takes, and wider.
            let span = [90, 300, 5_000, 65_535, 70_000][round % 5];
            let (lanes, now, floor) = random_patch(&mut rng, span);
            let n = 1 + (rng.next_u64() % 81) as usize;
            let expected = portable::nth_newest(&lanes, now, floor, n);
            for k in &kernels {
                assert_eq!(
                    k.nth_newest(&lanes, now, floor, n),
                    expected,
                    "{k:?}, round {round}"
                );
            }
            let Some(age) = expected else {
                missing += 1;
                continue;
            };
            found += 1;
            let rows = portable::rows(&lanes, now - age);
            // The binary patch has exactly n cells.
            let cells: u32 = rows.iter().map(|r| r.count_ones()).sum();
            assert_eq!(cells as usize, n, "round {round}");
            let moments = portable::moments(&rows, &sobel).map(f64::to_bits);
            for k in &kernels {
                assert_eq!(k.rows(&lanes, now - age), rows, "{k:?}, round {round}");
                assert_eq!(k.moments(&rows, &sobel).map(f64::to_bits), moments, "{k:?}");
            }
        }
        assert!(
            found > 1000 && missing > 100,
            "{found} found, {missing} missing"
        );
    }

    #[test]
    fn nth_newest_counts_the_centre_and_skips_the_stale() {
        let k = Kernels::best();
        let mut lanes = [0u32; LANES];
        // Arrivals 1..=80 in lane order; now = 100, so lane i has age 99 - i.
        for (i, v) in lanes.iter_mut().enumerate() {
            *v = i as u32 + 1;
        }
        assert_eq!(k.nth_newest(&lanes, 100, 1, 1), Some(0)); // the centre itself
        assert_eq!(k.nth_newest(&lanes, 100, 1, 2), Some(20)); // lane 79, arrival 80
        assert_eq!(k.nth_newest(&lanes, 100, 1, 25), Some(43));
        assert_eq!(k.nth_newest(&lanes, 100, 1, 81), Some(99));
        // Below the floor of 60, only 21 lanes and the centre remain.
        assert_eq!(k.nth_newest(&lanes, 100, 60, 22), Some(40));
        assert_eq!(k.nth_newest(&lanes, 100, 60, 23), None);
        // Spans wider than 16 bits: the answer beyond the newest 65536 arrivals...
        assert_eq!(k.nth_newest(&lanes, 100_000, 1, 2), Some(99_920));
        // ...and within them.
        lanes[0] = 99_990;
        assert_eq!(k.nth_newest(&lanes, 100_000, 1, 2), Some(10));
        assert_eq!(k.nth_newest(&lanes, 100_000, 1, 3), Some(99_920));
    }

    #[test]
    fn rows_put_the_last_cell_back_and_the_centre_in() {
        let mut lanes = [0u32; LANES];
        lanes[CENTRE] = 9; // cell 80, the bottom-right corner
        lanes[0] = 9; // the top-left corner
        let rows = Kernels::best().rows(&lanes, 5);
        let mut expected = [0u16; PATCH];
        expected[0] = 1;
        expected[4] = 1 << 4;
        expected[8] = 1 << 8;
        assert_eq!(rows, expected);
    }
}
