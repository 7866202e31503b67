//! Multi-object Event-based Mean Shift (MEMS, the paper's section "Segmentation"): mean shift
//! over (x, y, t) with a Gaussian kernel of one bandwidth, t scaled to pixels, with the
//! paper's two speed-ups: strategy 1 moves each point by `(1 + alpha)` times the mean-shift
//! vector (`x' = mean + alpha m`), strategy 2 keeps every `beta`-th event.
//!
//! `alpha` is the paper's (its equation for x'), but its best value belongs to the data, not
//! the method: near a mode whose events spread with variance s^2 along an axis, each step
//! scales the error by 1 - (1 + alpha) h^2 / (s^2 + h^2) (h the bandwidth), so the fewest
//! iterations come near alpha = s^2 / h^2 of the widest axes, and divergence from
//! 1 + 2 s^2 / h^2 of the narrowest (time here, so just above 1). The simulated three-object
//! scene needs fewest iterations at 0.55-0.6 where the paper's recordings had 0.35; the
//! `mems_sweep` example prints the sweep and these ratios.
//!
//! Seeds and kernel sums use a grid of cells (side = `cell_size`): seeds start at the
//! centroids of the cells holding at least `min_seed_count` events (scikit-learn's bin
//! seeding), and each kernel sum runs over the cells within `kernel_radius` bandwidths,
//! weighted by their counts. Modes closer than `merge_distance` bandwidths are merged,
//! densest first (as scikit-learn does), every event takes the mode of its cell's seed (or
//! the nearest mode within the kernel radius), and modes with fewer than
//! `min_cluster_size` events, or a density below `min_density_ratio` times the densest
//! mode's, are noise (label 0).

use super::grid::Grid;
use flowgrasp_engine::Event;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemsConfig {
    /// Gaussian kernel sigma, pixels.
    pub bandwidth: f64,
    /// Pixels per millisecond of event time.
    pub time_scale: f64,
    /// Strategy 1 speed-up term (0 = plain mean shift).
    pub alpha: f64,
    /// Strategy 2 downsampling: every beta-th event (1 = all).
    pub beta: usize,
    /// Converged when the shift is below this, pixels.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Modes closer than this many bandwidths merge.
    pub merge_distance: f64,
    /// Kernel truncation, in bandwidths.
    pub kernel_radius: f64,
    /// Grid cell side, pixels.
    pub cell_size: f64,
    /// A cell seeds a trajectory when it holds at least this many (downsampled) events.
    pub min_seed_count: u32,
    /// Clusters with fewer events are noise.
    pub min_cluster_size: usize,
    /// Modes whose kernel density is below this fraction of the densest mode's are noise.
    pub min_density_ratio: f64,
}

impl Default for MemsConfig {
    fn default() -> Self {
        MemsConfig {
            bandwidth: 32.0,
            time_scale: 1.0,
            alpha: 0.35,
            beta: 2,
            tolerance: 0.1,
            max_iterations: 100,
            merge_distance: 1.5,
            kernel_radius: 2.0,
            cell_size: 32.0,
            min_seed_count: 2,
            min_cluster_size: 50,
            min_density_ratio: 0.1,
        }
    }
}

/// One mode (cluster) of a window.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// Position in (x, y, scaled t).
    pub position: [f64; 3],
    /// Mean pixel position of its events (x, y).
    pub centroid: [f64; 2],
    /// Its events, in input order.
    pub events: Vec<Event>,
}

/// What one window gave.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Segmentation {
    /// Modes, densest first.
    pub modes: Vec<Mode>,
    /// For each input event, 1 + index into `modes`, or 0 for noise.
    pub labels: Vec<u32>,
    /// Seeds (trajectories) run and mean-shift iterations done, for the experiments.
    pub seeds: usize,
    pub iterations: usize,
}

/// Segments one window of events (any order).
pub fn segment(events: &[Event], config: &MemsConfig) -> Segmentation {
    if events.is_empty() {
        return Segmentation::default();
    }
    let sigma = config.bandwidth.max(1e-3);
    let t0 = events.iter().map(|e| e.t).min().unwrap_or(0);
    let scale = config.time_scale.max(0.0) * 1e-3;
    let point = |e: &Event| {
        [
            e.x as f64 + 0.5,
            e.y as f64 + 0.5,
            (e.t - t0) as f64 * scale,
        ]
    };
    let beta = config.beta.max(1);
    let sample: Vec<[f64; 3]> = events.iter().step_by(beta).map(point).collect();
    let grid = Grid::build(&sample, config.cell_size.max(sigma * 0.25));
    let reach = (config.kernel_radius.max(0.5) * sigma / grid.cell_size).ceil() as usize;
    let radius2 = (config.kernel_radius.max(0.5) * sigma).powi(2);
    let inv_two_sigma2 = 1.0 / (2.0 * sigma * sigma);
    let step = 1.0 + config.alpha;

    // Trajectories from the seed cells.
    let mut seeds: Vec<(usize, [f64; 3], f64)> = Vec::new(); // (cell, mode, density)
    let mut iterations = 0;
    for &cell_index in &grid.occupied {
        let cell = grid.cell(cell_index);
        if cell.count < config.min_seed_count.max(1) {
            continue;
        }
        let mut x = cell.centroid();
        let mut density = 0.0;
        for _ in 0..config.max_iterations.max(1) {
            iterations += 1;
            let (mut wsum, mut acc) = (0.0, [0.0; 3]);
            grid.for_each_near(&x, reach, |c| {
                let m = c.centroid();
                let d2 = (m[0] - x[0]).powi(2) + (m[1] - x[1]).powi(2) + (m[2] - x[2]).powi(2);
                if d2 <= radius2 {
                    let w = c.count as f64 * (-d2 * inv_two_sigma2).exp();
                    wsum += w;
                    acc[0] += w * m[0];
                    acc[1] += w * m[1];
                    acc[2] += w * m[2];
                }
            });
            density = wsum;
            if wsum <= 0.0 {
                break;
            }
            let shift = [
                acc[0] / wsum - x[0],
                acc[1] / wsum - x[1],
                acc[2] / wsum - x[2],
            ];
            for k in 0..3 {
                x[k] += step * shift[k];
            }
            if (shift[0] * shift[0] + shift[1] * shift[1] + shift[2] * shift[2]).sqrt()
                < config.tolerance
            {
                break;
            }
        }
        seeds.push((cell_index, x, density));
    }

    // Merge modes, densest first.
    let mut order: Vec<usize> = (0..seeds.len()).collect();
    order.sort_by(|&a, &b| seeds[b].2.total_cmp(&seeds[a].2).then(a.cmp(&b)));
    let merge2 = (config.merge_distance * sigma).powi(2);
    let mut centres: Vec<[f64; 3]> = Vec::new();
    let mut densities: Vec<f64> = Vec::new();
    for &i in &order {
        let p = seeds[i].1;
        if !centres.iter().any(|c| dist2(c, &p) < merge2) {
            centres.push(p);
            densities.push(seeds[i].2);
        }
    }
    // Sparse modes (noise) still take their events, so that those do not join a real mode.
    let densest = densities.first().copied().unwrap_or(0.0);
    let sparse: Vec<bool> = densities
        .iter()
        .map(|&d| d < config.min_density_ratio * densest)
        .collect();
    // Each seed cell joins its nearest centre.
    const NONE: u32 = u32::MAX;
    let mut cell_label = vec![NONE; grid.len()];
    for (cell, p, _) in &seeds {
        if let Some(k) = nearest(&centres, p) {
            cell_label[*cell] = k as u32;
        }
    }
    // Label every event (also those that strategy 2 skipped).
    let mut labels = Vec::with_capacity(events.len());
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); centres.len()];
    for (i, e) in events.iter().enumerate() {
        let p = point(e);
        let seeded = cell_label[grid.index_of(&p)];
        let label = if seeded != NONE {
            Some(seeded as usize)
        } else {
            nearest(&centres, &p).filter(|&k| dist2(&centres[k], &p) <= radius2)
        };
        match label {
            Some(k) => {
                members[k].push(i);
                labels.push(k as u32 + 1);
            }
            None => labels.push(0),
        }
    }
    // Drop small clusters; renumber the rest in density order.
    let mut modes = Vec::new();
    let mut renumber = vec![0u32; centres.len()];
    for (k, idx) in members.iter().enumerate() {
        if sparse[k] || idx.len() < config.min_cluster_size.max(1) {
            continue;
        }
        let (mut sx, mut sy) = (0.0, 0.0);
        for &i in idx {
            sx += events[i].x as f64;
            sy += events[i].y as f64;
        }
        let n = idx.len() as f64;
        modes.push(Mode {
            position: centres[k],
            centroid: [sx / n, sy / n],
            events: idx.iter().map(|&i| events[i]).collect(),
        });
        renumber[k] = modes.len() as u32;
    }
    for l in labels.iter_mut() {
        if *l > 0 {
            *l = renumber[*l as usize - 1];
        }
    }
    Segmentation {
        modes,
        labels,
        seeds: seeds.len(),
        iterations,
    }
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

fn nearest(centres: &[[f64; 3]], p: &[f64; 3]) -> Option<usize> {
    centres
        .iter()
        .enumerate()
        .min_by(|a, b| dist2(a.1, p).total_cmp(&dist2(b.1, p)))
        .map(|(k, _)| k)
}
