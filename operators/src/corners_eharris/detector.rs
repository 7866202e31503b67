//! The e-Harris corner detector (Vasco, Glover, Bartolozzi, IROS 2016) as re-implemented in
//! uzh-rpg/rpg_corner_events (`HarrisDetector`), with the values of `ALGORITHMS.md`: per
//! polarity, each pixel keeps a queue of the latest 25 distinct pixel locations of its 9 x 9
//! patch; the binary patch (1 where a location is in the queue) is scored with a 5 x 5 Sobel
//! kernel (Pascal coefficients) and a 5 x 5 Gaussian window (sigma 1):
//! `score = det(M) - k trace(M)^2`, a corner when `score > threshold`; the queue must be full
//! and the pixel at least 4 pixels (half the window) away from the border.
//!
//! Why no queues here: moving a location to the front of every queue whose patch contains it
//! keeps each queue ordered by the arrival of each location's latest event. So the queue of a
//! pixel is exactly the 25 locations of its patch with the most recent latest events, which a
//! per-polarity surface of arrival numbers gives directly. One event then touches one pixel
//! instead of 81 queues, with the same corners (the unit tests check it against the queues).
//!
//! Finding the 25th most recent arrival of a patch fast: arrivals only grow, so the cut of a
//! pixel's patch never decreases. Each pixel remembers its last cut; only the arrivals at or
//! above it are candidates (usually a few more than 25), and the new cut is found among them
//! by dropping the oldest candidates.

/// Half the patch size (the patch is 9 x 9).
pub const PATCH_RADIUS: usize = 4;
const PATCH: usize = 2 * PATCH_RADIUS + 1;
/// Side of the Sobel kernel and of the Gaussian window.
const KERNEL: usize = 5;
/// Side of the grid of gradients inside the patch (valid convolution).
const GRAD: usize = PATCH - KERNEL + 1;

/// Pascal smoothing row and derivative row of the 5 x 5 Sobel kernel.
const SMOOTH: [i32; KERNEL] = [1, 4, 6, 4, 1];
const DERIV: [i32; KERNEL] = [1, 2, 0, -2, -1];

/// Parameters of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EHarrisConfig {
    pub width: u16,
    pub height: u16,
    /// Distinct locations per queue (25 in rpg_corner_events).
    pub queue_len: usize,
    /// Harris k (0.04).
    pub k: f64,
    /// Corner when the score exceeds it (8.0).
    pub threshold: f64,
}

impl Default for EHarrisConfig {
    fn default() -> Self {
        EHarrisConfig {
            width: 346,
            height: 260,
            queue_len: 25,
            k: 0.04,
            threshold: 8.0,
        }
    }
}

/// The detector's state: per polarity, the arrival number of the latest event at each pixel.
pub struct EHarris {
    config: EHarrisConfig,
    /// `arrival[p][y * width + x]`, 0 = never fired; arrival numbers start at 1.
    arrival: [Vec<u64>; 2],
    /// The last cut (n-th most recent arrival) of each pixel's patch, 0 = none yet.
    cuts: [Vec<u64>; 2],
    counter: [u64; 2],
    window: [f64; GRAD * GRAD],
    /// For every 9-bit row of a patch, the horizontal derivative and smoothing responses of
    /// its 5 segments of 5 columns (padded to 8 lanes).
    deriv_lut: Vec<[i32; 8]>,
    smooth_lut: Vec<[i32; 8]>,
}

impl EHarris {
    /// A detector; `queue_len` is clamped to 1..=81 (a patch has 81 locations).
    pub fn new(mut config: EHarrisConfig) -> Self {
        config.queue_len = config.queue_len.clamp(1, PATCH * PATCH);
        let pixels = config.width as usize * config.height as usize;
        EHarris {
            config,
            arrival: [vec![0; pixels], vec![0; pixels]],
            cuts: [vec![0; pixels], vec![0; pixels]],
            counter: [0; 2],
            window: gaussian_window(1.0),
            deriv_lut: patch_row_lut(&DERIV),
            smooth_lut: patch_row_lut(&SMOOTH),
        }
    }

    pub fn config(&self) -> &EHarrisConfig {
        &self.config
    }

    /// Adds an event and returns its Harris score when the queue is full and the pixel is off
    /// the border, `None` otherwise. Events outside the sensor are ignored (`None`).
    pub fn score(&mut self, x: u16, y: u16, polarity: bool) -> Option<f64> {
        let (w, h) = (self.config.width as usize, self.config.height as usize);
        let (x, y) = (x as usize, y as usize);
        if x >= w || y >= h {
            return None;
        }
        let p = polarity as usize;
        self.counter[p] += 1;
        self.arrival[p][y * w + x] = self.counter[p];
        if x < PATCH_RADIUS || x + PATCH_RADIUS >= w || y < PATCH_RADIUS || y + PATCH_RADIUS >= h {
            return None;
        }
        let rows = self.binary_patch(p, x, y)?;
        Some(self.harris(&rows))
    }

    /// Adds an event and says whether it is a corner.
    pub fn is_corner(&mut self, x: u16, y: u16, polarity: bool) -> bool {
        self.score(x, y, polarity)
            .is_some_and(|s| s > self.config.threshold)
    }

    /// The binary patch around (x, y) as 9 row masks (bit i = column i), or `None` when fewer
    /// than `queue_len` locations of the patch have fired (the queue is not full).
    fn binary_patch(&mut self, p: usize, x: usize, y: usize) -> Option<[u16; PATCH]> {
        let w = self.config.width as usize;
        let n = self.config.queue_len;
        let surface = &self.arrival[p];
        let mut values = [0u64; PATCH * PATCH];
        for r in 0..PATCH {
            let start = (y + r - PATCH_RADIUS) * w + x - PATCH_RADIUS;
            values[r * PATCH..(r + 1) * PATCH].copy_from_slice(&surface[start..start + PATCH]);
        }
        // Candidates: arrivals at or above the last cut (never-fired locations are 0 and only
        // count while no cut exists yet, as the `max(1)` excludes them).
        let floor = self.cuts[p][y * w + x].max(1);
        let now = self.counter[p];
        // Ages (events of this polarity since the arrival) of the candidates in the narrowest
        // lanes that hold the span: twice the lanes per vector for each halving.
        let span = now - floor;
        let cut_age = if span <= u16::MAX as u64 {
            nth_newest::<u16>(&values, now, floor, n)
        } else if span <= u32::MAX as u64 {
            nth_newest::<u32>(&values, now, floor, n)
        } else {
            nth_newest::<u64>(&values, now, floor, n)
        }?;
        let cut = now - cut_age;
        self.cuts[p][y * w + x] = cut;
        let mut rows = [0u16; PATCH];
        for (r, mask) in rows.iter_mut().enumerate() {
            for c in 0..PATCH {
                *mask |= ((values[r * PATCH + c] >= cut) as u16) << c;
            }
        }
        Some(rows)
    }

    /// Harris score of a binary patch: the separable Sobel kernel, horizontal passes from
    /// look-up tables of whole rows, vertical passes on 8-lane arrays the compiler vectorises.
    fn harris(&self, rows: &[u16; PATCH]) -> f64 {
        let mut hd = [[0i32; 8]; PATCH];
        let mut hs = [[0i32; 8]; PATCH];
        for r in 0..PATCH {
            hd[r] = self.deriv_lut[rows[r] as usize & 0x1ff];
            hs[r] = self.smooth_lut[rows[r] as usize & 0x1ff];
        }
        let (mut a, mut b, mut c) = ([0f64; 8], [0f64; 8], [0f64; 8]);
        for gy in 0..GRAD {
            let mut ix = [0i32; 8];
            let mut iy = [0i32; 8];
            for i in 0..KERNEL {
                for lane in 0..8 {
                    ix[lane] += SMOOTH[i] * hd[gy + i][lane];
                    iy[lane] += DERIV[i] * hs[gy + i][lane];
                }
            }
            let mut weight = [0f64; 8];
            weight[..GRAD].copy_from_slice(&self.window[gy * GRAD..(gy + 1) * GRAD]);
            for lane in 0..8 {
                let (fx, fy) = (ix[lane] as f64, iy[lane] as f64);
                a[lane] += weight[lane] * fx * fx;
                b[lane] += weight[lane] * fy * fy;
                c[lane] += weight[lane] * fx * fy;
            }
        }
        let (a, b, c): (f64, f64, f64) = (a.iter().sum(), b.iter().sum(), c.iter().sum());
        a * b - c * c - self.config.k * (a + b) * (a + b)
    }
}

/// An unsigned lane type for ages: `u16`, `u32` or `u64`.
trait Age: Copy + PartialOrd {
    const MAX: Self;
    /// `v` truncated to the lane (callers pass values that fit).
    fn truncate(v: u64) -> Self;
    /// How many of `ages` (whole chunks of 8) lie below `probe`, summed in the lane type so
    /// that the compiler keeps the lanes narrow.
    fn count_below(ages: &[Self], probe: Self) -> u64;
}

macro_rules! age_lane {
    ($($t:ty),*) => {$(
        impl Age for $t {
            const MAX: Self = <$t>::MAX;
            fn truncate(v: u64) -> Self {
                v as $t
            }
            fn count_below(ages: &[Self], probe: Self) -> u64 {
                let mut counts = [0 as $t; 8];
                for chunk in ages.chunks_exact(8) {
                    for (count, &age) in counts.iter_mut().zip(chunk) {
                        *count += (age < probe) as $t;
                    }
                }
                counts.iter().map(|&c| c as u64).sum()
            }
        }
    )*};
}
age_lane!(u16, u32, u64);

/// The age `now - arrival` of the `n`-th most recent arrival at or above `floor` among
/// `values`, `None` when fewer than `n` arrivals are. `now - floor` must fit `T`.
///
/// Arrivals are distinct, so the answer is found bit by bit from the top: a bit is set when
/// fewer than `n` ages lie below the prefix with that bit clear. These branch-free counting
/// passes beat a quickselect on the 30 to 80 candidates of a patch, whose comparisons the
/// branch predictor cannot guess.
fn nth_newest<T: Age>(
    values: &[u64; PATCH * PATCH],
    now: u64,
    floor: u64,
    n: usize,
) -> Option<u64> {
    let mut ages = [T::MAX; PATCH * PATCH + 7];
    let mut m = 0usize;
    for &v in values {
        ages[m] = T::truncate(now.wrapping_sub(v));
        m += (v >= floor) as usize;
    }
    if m < n {
        return None;
    }
    // Whole chunks of 8 lanes, the padding above every probe.
    let lanes = m.next_multiple_of(8);
    ages[m..lanes].fill(T::MAX);
    let ages = &ages[..lanes];
    let mut prefix = 0u64;
    for bit in (0..u64::BITS - (now - floor).leading_zeros()).rev() {
        let probe = T::truncate(prefix | (1 << bit));
        prefix |= ((T::count_below(ages, probe) < n as u64) as u64) << bit;
    }
    Some(prefix)
}

/// For every 9-bit patch row (bit j = column j), the dot products of `kernel` with its five
/// 5-column segments, in lanes 0..5.
fn patch_row_lut(kernel: &[i32; KERNEL]) -> Vec<[i32; 8]> {
    let segment = row_lut(kernel);
    (0..512usize)
        .map(|bits| {
            let mut lanes = [0i32; 8];
            for (c, lane) in lanes.iter_mut().enumerate().take(GRAD) {
                *lane = segment[(bits >> c) & 0x1f];
            }
            lanes
        })
        .collect()
}

/// For every 5-bit row segment (bit j = column j), the dot product with `kernel`.
fn row_lut(kernel: &[i32; KERNEL]) -> [i32; 32] {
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
fn gaussian_window(sigma: f64) -> [f64; GRAD * GRAD] {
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
    use std::collections::VecDeque;

    /// rpg_corner_events' data structure, written plainly: a queue per pixel and polarity,
    /// updated for every pixel of the 9 x 9 window around each event, and a direct 2-D
    /// correlation with the 5 x 5 Sobel kernels.
    struct QueueReference {
        w: usize,
        h: usize,
        n: usize,
        queues: Vec<VecDeque<(usize, usize)>>,
    }

    impl QueueReference {
        fn new(w: usize, h: usize, n: usize) -> Self {
            QueueReference {
                w,
                h,
                n,
                queues: vec![VecDeque::new(); 2 * w * h],
            }
        }

        fn score(&mut self, x: usize, y: usize, p: usize) -> Option<f64> {
            let r = PATCH_RADIUS as isize;
            for dy in -r..=r {
                for dx in -r..=r {
                    let (qx, qy) = (x as isize + dx, y as isize + dy);
                    if qx < 0 || qy < 0 || qx >= self.w as isize || qy >= self.h as isize {
                        continue;
                    }
                    let q =
                        &mut self.queues[p * self.w * self.h + qy as usize * self.w + qx as usize];
                    q.retain(|&loc| loc != (x, y));
                    q.push_front((x, y));
                    q.truncate(self.n);
                }
            }
            let q = &self.queues[p * self.w * self.h + y * self.w + x];
            if q.len() < self.n || x < 4 || y < 4 || x + 4 >= self.w || y + 4 >= self.h {
                return None;
            }
            let mut patch = [[0.0f64; PATCH]; PATCH];
            for &(lx, ly) in q {
                patch[ly + 4 - y][lx + 4 - x] = 1.0;
            }
            let window = gaussian_window(1.0);
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            for gy in 0..GRAD {
                for gx in 0..GRAD {
                    let (mut ix, mut iy) = (0.0, 0.0);
                    for i in 0..KERNEL {
                        for j in 0..KERNEL {
                            let v = patch[gy + i][gx + j];
                            ix += (SMOOTH[i] * DERIV[j]) as f64 * v;
                            iy += (DERIV[i] * SMOOTH[j]) as f64 * v;
                        }
                    }
                    let wgt = window[gy * GRAD + gx];
                    a += wgt * ix * ix;
                    b += wgt * iy * iy;
                    c += wgt * ix * iy;
                }
            }
            Some(a * b - c * c - 0.04 * (a + b) * (a + b))
        }
    }

    /// A small deterministic generator (xorshift) so the tests need no crate.
    fn xorshift(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    #[test]
    fn surface_formulation_equals_the_queues_of_rpg_corner_events() {
        let (w, h) = (24u16, 20u16);
        let mut detector = EHarris::new(EHarrisConfig {
            width: w,
            height: h,
            ..Default::default()
        });
        let mut reference = QueueReference::new(w as usize, h as usize, 25);
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut scored = 0;
        for _ in 0..20_000 {
            let r = xorshift(&mut state);
            // Mostly a square's edges, some noise, both polarities.
            let (x, y) = if r % 4 == 0 {
                (
                    (r >> 8) as usize % w as usize,
                    (r >> 20) as usize % h as usize,
                )
            } else {
                let s = (r >> 8) as usize % 10;
                match (r >> 4) % 4 {
                    0 => (6 + s, 6),
                    1 => (6 + s, 15),
                    2 => (6, 6 + s),
                    _ => (15, 6 + s),
                }
            };
            let p = (r >> 40) & 1 == 1;
            let ours = detector.score(x as u16, y as u16, p);
            let theirs = reference.score(x, y, p as usize);
            match (ours, theirs) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() < 1e-6 * (1.0 + b.abs()), "score {a} vs {b}");
                    scored += 1;
                }
                (None, None) => {}
                other => panic!("queue state differs at ({x}, {y}): {other:?}"),
            }
        }
        assert!(scored > 1000, "too few scored events: {scored}");
    }

    /// The binary patch of an L-shaped corner scores far above the threshold; a straight
    /// edge and a uniform patch score below it.
    #[test]
    fn corner_edge_and_flat_patches() {
        let d = EHarris::new(EHarrisConfig::default());
        let d = &d;
        let mut corner = [0u16; PATCH];
        for r in 4..PATCH {
            corner[r] = 0b1_1111_0000; // a filled quadrant
        }
        let mut edge = [0u16; PATCH];
        for r in 0..PATCH {
            edge[r] = 0b1_1111_0000;
        }
        let flat = [0x1ffu16; PATCH];
        assert!(d.harris(&corner) > 8.0, "corner {}", d.harris(&corner));
        assert!(d.harris(&edge) <= 8.0, "edge {}", d.harris(&edge));
        assert!(d.harris(&flat) <= 8.0);
    }

    #[test]
    fn border_and_unfilled_queues_give_no_score() {
        let mut d = EHarris::new(EHarrisConfig {
            width: 20,
            height: 20,
            ..Default::default()
        });
        assert_eq!(d.score(2, 10, true), None);
        assert_eq!(d.score(10, 10, true), None); // one location only
        assert_eq!(d.score(25, 10, true), None); // outside the sensor
        assert!(!d.is_corner(10, 10, false));
    }
}
