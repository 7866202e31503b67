//! The robust centroid of the target's corners (the SAVE layer of the paper). The stable
//! corners inside the target's cluster mask over a sliding time span are grouped into corner
//! sites (connected cells of a small grid holding at least a few corners, like the peaks of a
//! heat map); the centroid is the mean of the site centres, each site counted once. So a
//! corner that fires more often does not pull the centroid (as it would a mean of events, or
//! a coordinate-wise median, which jumps between corners), and stray corners that never
//! build a site are ignored.

use flowgrasp_engine::Event;
use flowgrasp_engine::payload::Cluster;
use std::collections::{HashMap, VecDeque};

/// A mask of the target cluster: its pixels, dilated by a margin, as a bitmap.
pub struct TargetMask {
    pub id: u32,
    width: usize,
    height: usize,
    bits: Vec<bool>,
}

impl TargetMask {
    /// The mask of `cluster` on a `width` x `height` sensor; `None` for a cluster without
    /// events.
    pub fn from_cluster(cluster: &Cluster, width: u16, height: u16, margin: u16) -> Option<Self> {
        if cluster.events.is_empty() {
            return None;
        }
        let (w, h) = (width as usize, height as usize);
        let mut seeds = vec![false; w * h];
        for e in &cluster.events {
            if (e.x as usize) < w && (e.y as usize) < h {
                seeds[e.y as usize * w + e.x as usize] = true;
            }
        }
        // Dilate by `margin` with a separable max (rows, then columns).
        let m = margin as usize;
        let mut rows = vec![false; w * h];
        for y in 0..h {
            let mut last: Option<usize> = None;
            for x in 0..w {
                if seeds[y * w + x] {
                    last = Some(x);
                }
                if last.is_some_and(|l| x - l <= m) {
                    rows[y * w + x] = true;
                }
            }
            let mut next: Option<usize> = None;
            for x in (0..w).rev() {
                if seeds[y * w + x] {
                    next = Some(x);
                }
                if next.is_some_and(|n| n - x <= m) {
                    rows[y * w + x] = true;
                }
            }
        }
        let mut bits = vec![false; w * h];
        for x in 0..w {
            let mut last: Option<usize> = None;
            for y in 0..h {
                if rows[y * w + x] {
                    last = Some(y);
                }
                if last.is_some_and(|l| y - l <= m) {
                    bits[y * w + x] = true;
                }
            }
            let mut next: Option<usize> = None;
            for y in (0..h).rev() {
                if rows[y * w + x] {
                    next = Some(y);
                }
                if next.is_some_and(|n| n - y <= m) {
                    bits[y * w + x] = true;
                }
            }
        }
        Some(TargetMask {
            id: cluster.id,
            width: w,
            height: h,
            bits,
        })
    }

    pub fn contains(&self, x: u16, y: u16) -> bool {
        let (x, y) = (x as usize, y as usize);
        x < self.width && y < self.height && self.bits[y * self.width + x]
    }
}

/// The corners of the target over the last `span_us`, and their median.
pub struct RobustCentroid {
    span_us: u64,
    corners: VecDeque<Event>,
}

/// Side of a site cell, pixels, and the corners a cell needs to count.
const SITE_CELL: u16 = 4;
const SITE_MIN_CORNERS: usize = 3;

impl RobustCentroid {
    pub fn new(span_us: u64) -> Self {
        RobustCentroid {
            span_us: span_us.max(1),
            corners: VecDeque::new(),
        }
    }

    pub fn add(&mut self, corner: Event) {
        self.corners.push_back(corner);
    }

    /// Forgets corners older than `now - span`.
    pub fn expire(&mut self, now: u64) {
        let oldest = now.saturating_sub(self.span_us);
        while self.corners.front().is_some_and(|e| e.t < oldest) {
            self.corners.pop_front();
        }
    }

    pub fn clear(&mut self) {
        self.corners.clear();
    }

    pub fn len(&self) -> usize {
        self.corners.len()
    }

    pub fn is_empty(&self) -> bool {
        self.corners.is_empty()
    }

    /// The mean of the corner sites' centres, `None` when no site has formed.
    pub fn centroid(&self) -> Option<[f64; 2]> {
        let mut cells: HashMap<(i32, i32), (usize, f64, f64)> = HashMap::new();
        for e in &self.corners {
            let key = ((e.x / SITE_CELL) as i32, (e.y / SITE_CELL) as i32);
            let cell = cells.entry(key).or_insert((0, 0.0, 0.0));
            cell.0 += 1;
            cell.1 += e.x as f64;
            cell.2 += e.y as f64;
        }
        cells.retain(|_, c| c.0 >= SITE_MIN_CORNERS);
        // Connected components of the kept cells (8-neighbourhood), in a fixed order.
        let mut keys: Vec<(i32, i32)> = cells.keys().copied().collect();
        keys.sort_unstable();
        let mut seen: HashMap<(i32, i32), bool> = keys.iter().map(|&k| (k, false)).collect();
        let (mut sum_x, mut sum_y, mut sites) = (0.0, 0.0, 0usize);
        for &start in &keys {
            if seen[&start] {
                continue;
            }
            let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
            let mut stack = vec![start];
            seen.insert(start, true);
            while let Some((cx, cy)) = stack.pop() {
                let c = cells[&(cx, cy)];
                n += c.0;
                sx += c.1;
                sy += c.2;
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let k = (cx + dx, cy + dy);
                        if let Some(s) = seen.get_mut(&k) {
                            if !*s {
                                *s = true;
                                stack.push(k);
                            }
                        }
                    }
                }
            }
            sum_x += sx / n as f64;
            sum_y += sy / n as f64;
            sites += 1;
        }
        (sites > 0).then(|| [sum_x / sites as f64, sum_y / sites as f64])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cluster(id: u32, events: Vec<Event>) -> Cluster {
        Cluster {
            id,
            centroid: [0.0, 0.0],
            size: events.len(),
            orientation_deg: None,
            events,
        }
    }

    #[test]
    fn mask_is_dilated_cluster() {
        let c = cluster(3, vec![Event::new(0, 10, 10, true)]);
        let mask = TargetMask::from_cluster(&c, 40, 30, 2).unwrap();
        assert!(mask.contains(12, 8));
        assert!(!mask.contains(13, 10));
        assert!(!mask.contains(100, 100));
        assert!(TargetMask::from_cluster(&cluster(1, vec![]), 40, 30, 2).is_none());
    }

    #[test]
    fn sites_count_once_and_strays_are_ignored() {
        let mut rc = RobustCentroid::new(1000);
        // Four corner sites of a square, one firing far more often, and a stray corner.
        for (x, y, n) in [
            (10, 10, 30),
            (30, 10, 3),
            (10, 30, 4),
            (30, 30, 5),
            (200, 200, 1),
        ] {
            for _ in 0..n {
                rc.add(Event::new(0, x, y, true));
            }
        }
        assert_eq!(rc.centroid(), Some([20.0, 20.0]));
        rc.expire(5000);
        assert!(rc.centroid().is_none());
    }
}
