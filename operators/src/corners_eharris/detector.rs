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
//! above it are candidates, and their ages then usually fit 16 bits (`patch.rs` has the
//! kernels).

use super::patch::{self, Kernels, PATCH, PATCH_RADIUS, Sobel};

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

/// Arrival numbers stay below 2^31 so that signed SIMD compares order them.
const ARRIVAL_LIMIT: u32 = i32::MAX as u32;

/// The detector's state: per polarity, the arrival number of the latest event at each pixel.
pub struct EHarris {
    config: EHarrisConfig,
    /// `arrival[p][y * width + x]`, 0 = never fired; arrival numbers start at 1.
    arrival: [Vec<u32>; 2],
    /// The last cut (n-th most recent arrival) of each pixel's patch, 0 = none yet.
    cuts: [Vec<u32>; 2],
    counter: [u32; 2],
    /// The counter value at which arrivals are renumbered (`ARRIVAL_LIMIT`; tests lower it).
    limit: u32,
    sobel: Sobel,
    kernels: Kernels,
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
            limit: ARRIVAL_LIMIT,
            sobel: Sobel::new(),
            kernels: Kernels::best(),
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
        if self.counter[p] >= self.limit {
            self.renumber(p);
        }
        self.counter[p] += 1;
        self.arrival[p][y * w + x] = self.counter[p];
        if x < PATCH_RADIUS || x + PATCH_RADIUS >= w || y < PATCH_RADIUS || y + PATCH_RADIUS >= h {
            return None;
        }
        let rows = self.binary_patch(p, x, y)?;
        Some(self.harris(&rows))
    }

    /// Harris score of a binary patch.
    fn harris(&self, rows: &[u16; PATCH]) -> f64 {
        let [a, b, c] = self.kernels.moments(rows, &self.sobel);
        a * b - c * c - self.config.k * (a + b) * (a + b)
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
        let lanes = patch::gather(&self.arrival[p], w, x, y);
        // Candidates: arrivals at or above the last cut (never-fired locations are 0 and only
        // count while no cut exists yet, as the `max(1)` excludes them).
        let floor = self.cuts[p][y * w + x].max(1);
        let now = self.counter[p];
        let cut = now
            - self
                .kernels
                .nth_newest(&lanes, now, floor, self.config.queue_len)?;
        self.cuts[p][y * w + x] = cut;
        Some(self.kernels.rows(&lanes, cut))
    }

    /// Replaces the arrival numbers of polarity `p` by their ranks (1 = oldest), and each
    /// cut by the rank of the oldest arrival at or above it: every comparison the detector
    /// makes keeps its outcome, so the corners are the same as with unbounded numbers.
    /// Runs once per 2^31 events of a polarity.
    fn renumber(&mut self, p: usize) {
        let mut fired: Vec<u32> = self.arrival[p].iter().copied().filter(|&v| v > 0).collect();
        fired.sort_unstable();
        let rank = |v: u32| fired.partition_point(|&f| f < v) as u32 + 1;
        for v in self.arrival[p].iter_mut().filter(|v| **v > 0) {
            *v = rank(*v);
        }
        for c in self.cuts[p].iter_mut().filter(|c| **c > 0) {
            *c = rank(*c);
        }
        self.counter[p] = fired.len() as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::super::patch::{DERIV, GRAD, KERNEL, SMOOTH, gaussian_window};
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
                    assert_eq!(a > 8.0, b > 8.0, "corner decision at ({x}, {y})");
                    scored += 1;
                }
                (None, None) => {}
                other => panic!("queue state differs at ({x}, {y}): {other:?}"),
            }
        }
        assert!(scored > 1000, "too few scored events: {scored}");
    }

    /// Renumbering arrivals (here every 3000 events of a polarity instead of every 2^31)
    /// changes no score: the same bits as a detector that never renumbers.
    #[test]
    fn renumbering_arrivals_keeps_every_score() {
        let config = EHarrisConfig {
            width: 30,
            height: 24,
            ..Default::default()
        };
        let mut plain = EHarris::new(config);
        let mut renumbered = EHarris::new(config);
        renumbered.limit = 3000;
        let mut state = 0x853c49e6748fea9bu64;
        let (mut scored, mut corners) = (0, 0);
        for _ in 0..40_000 {
            let r = xorshift(&mut state);
            // A small square's outline and uniform noise, both polarities.
            let s = (r >> 8) as u16 % 12;
            let (x, y) = match (r >> 4) % 5 {
                0 => (8 + s, 7),
                1 => (8 + s, 18),
                2 => (8, 7 + s),
                3 => (19, 7 + s),
                _ => ((r >> 20) as u16 % 30, (r >> 32) as u16 % 24),
            };
            let p = (r >> 40) & 1 == 1;
            let a = plain.score(x, y, p);
            let b = renumbered.score(x, y, p);
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "at ({x}, {y})");
            scored += a.is_some() as usize;
            corners += a.is_some_and(|s| s > 8.0) as usize;
        }
        // Both polarities were renumbered several times: the counters restart near the
        // number of fired pixels (at most 720).
        assert!(renumbered.counter.iter().all(|&c| c < 3000));
        assert!(plain.counter.iter().all(|&c| c > 15_000));
        assert!(
            scored > 10_000 && corners > 100,
            "{scored} scored, {corners} corners"
        );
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
