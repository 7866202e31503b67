//! The heat-map corner filter of the authors' earlier event-based visual servoing
//! (Muthusamy et al., "Neuromorphic Eye-in-Hand Visual Servoing", IEEE Access 2021): corner
//! events are accumulated per cell of a coarse grid with exponential decay, and a corner is
//! kept as stable only where the heat has built up, which removes the corners that e-Harris
//! fires sporadically along edges and on noise.

/// Heat per cell with exponential decay.
pub struct HeatMap {
    cell: u16,
    cols: usize,
    rows: usize,
    tau_us: f64,
    threshold: f64,
    heat: Vec<f32>,
    updated: Vec<u64>,
}

impl HeatMap {
    /// `cell` pixels per cell side (at least 1), decay time constant `tau_us`, and the heat a
    /// cell needs for its corners to count as stable.
    pub fn new(width: u16, height: u16, cell: u16, tau_us: f64, threshold: f64) -> Self {
        let cell = cell.max(1);
        let cols = (width as usize).div_ceil(cell as usize).max(1);
        let rows = (height as usize).div_ceil(cell as usize).max(1);
        HeatMap {
            cell,
            cols,
            rows,
            tau_us: tau_us.max(1.0),
            threshold,
            heat: vec![0.0; cols * rows],
            updated: vec![0; cols * rows],
        }
    }

    /// Adds one corner event and says whether its cell is now hot enough (stable corner).
    pub fn add(&mut self, t: u64, x: u16, y: u16) -> bool {
        let (cx, cy) = ((x / self.cell) as usize, (y / self.cell) as usize);
        if cx >= self.cols || cy >= self.rows {
            return false;
        }
        let i = cy * self.cols + cx;
        let elapsed = t.saturating_sub(self.updated[i]) as f64;
        let decayed = self.heat[i] as f64 * (-elapsed / self.tau_us).exp();
        let heat = decayed + 1.0;
        self.heat[i] = heat as f32;
        self.updated[i] = t.max(self.updated[i]);
        heat >= self.threshold
    }

    /// The heat of the cell holding (x, y) at time t (for rendering and tests).
    pub fn heat_at(&self, t: u64, x: u16, y: u16) -> f64 {
        let (cx, cy) = ((x / self.cell) as usize, (y / self.cell) as usize);
        if cx >= self.cols || cy >= self.rows {
            return 0.0;
        }
        let i = cy * self.cols + cx;
        self.heat[i] as f64 * (-(t.saturating_sub(self.updated[i]) as f64) / self.tau_us).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_corners_become_stable_sporadic_ones_do_not() {
        let mut map = HeatMap::new(100, 100, 4, 10_000.0, 2.5);
        assert!(!map.add(0, 10, 10));
        assert!(!map.add(100, 11, 10));
        assert!(map.add(200, 10, 11)); // third corner in the same cell
        // A lone corner far away, and one repeated only after long decay.
        assert!(!map.add(300, 50, 50));
        assert!(!map.add(1_000_000, 50, 50));
        assert!(map.heat_at(200, 10, 10) > 2.9);
        assert!(map.heat_at(10_000_000, 10, 10) < 1e-6);
    }
}
