//! A dense 3-D grid of cells over (x, y, scaled t) holding, per cell, the number of points
//! and their sum. Mean-shift evaluates its kernel against the cells' centroids weighted by
//! their counts, so one kernel evaluation costs a bounded number of cell reads whatever the
//! number of events in the window.

/// Cells larger than this many in total make the grid coarsen its cells (bounded memory for
/// pathological inputs such as a very long window with a large time scale).
const MAX_CELLS: usize = 1 << 22;

#[derive(Clone, Copy, Debug, Default)]
pub struct Cell {
    pub count: u32,
    pub sum: [f64; 3],
}

impl Cell {
    pub fn centroid(&self) -> [f64; 3] {
        let n = self.count.max(1) as f64;
        [self.sum[0] / n, self.sum[1] / n, self.sum[2] / n]
    }
}

pub struct Grid {
    pub cell_size: f64,
    origin: [f64; 3],
    dims: [usize; 3],
    cells: Vec<Cell>,
    /// Indices of the non-empty cells, in first-touch order.
    pub occupied: Vec<usize>,
}

impl Grid {
    /// A grid of cubic cells of side `cell_size` (coarsened if needed) covering `points`.
    pub fn build(points: &[[f64; 3]], cell_size: f64) -> Grid {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if points.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let mut cell_size = cell_size.max(1e-6);
        let dims = loop {
            let d = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / cell_size).floor() as usize + 1);
            if d[0].saturating_mul(d[1]).saturating_mul(d[2]) <= MAX_CELLS {
                break d;
            }
            cell_size *= 2.0;
        };
        let mut grid = Grid {
            cell_size,
            origin: lo,
            dims,
            cells: vec![Cell::default(); dims[0] * dims[1] * dims[2]],
            occupied: Vec::new(),
        };
        for p in points {
            let i = grid.index_of(p);
            let cell = &mut grid.cells[i];
            if cell.count == 0 {
                grid.occupied.push(i);
            }
            cell.count += 1;
            for k in 0..3 {
                cell.sum[k] += p[k];
            }
        }
        grid
    }

    /// Cell coordinates of a point, clamped to the grid.
    pub fn coords(&self, p: &[f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let c = ((p[k] - self.origin[k]) / self.cell_size).floor();
            if c.is_nan() || c < 0.0 {
                0
            } else {
                (c as usize).min(self.dims[k] - 1)
            }
        })
    }

    pub fn index_of(&self, p: &[f64; 3]) -> usize {
        let c = self.coords(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Number of cells (empty ones included).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    pub fn cell(&self, index: usize) -> &Cell {
        &self.cells[index]
    }

    /// Calls `visit` for every non-empty cell within `reach` cells of `p`'s cell.
    #[inline]
    pub fn for_each_near(&self, p: &[f64; 3], reach: usize, mut visit: impl FnMut(&Cell)) {
        let c = self.coords(p);
        let lo = c.map(|v| v.saturating_sub(reach));
        let hi = [0, 1, 2].map(|k| (c[k] + reach).min(self.dims[k] - 1));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                for cell in &self.cells[row + lo[0]..=row + hi[0]] {
                    if cell.count > 0 {
                        visit(cell);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_neighbours() {
        let pts = [
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [25.0, 0.0, 0.0],
            [100.0, 100.0, 5.0],
        ];
        let g = Grid::build(&pts, 10.0);
        assert_eq!(g.occupied.len(), 3);
        assert_eq!(g.cell(g.index_of(&pts[0])).count, 2);
        let mut seen = 0;
        g.for_each_near(&pts[0], 1, |c| seen += c.count);
        assert_eq!(seen, 2);
        let mut seen = 0;
        g.for_each_near(&pts[0], 2, |c| seen += c.count);
        assert_eq!(seen, 3);
    }

    #[test]
    fn empty_and_huge_extents_stay_bounded() {
        let g = Grid::build(&[], 5.0);
        assert!(g.occupied.is_empty());
        let g = Grid::build(&[[0.0, 0.0, 0.0], [1e7, 1e7, 1e7]], 1.0);
        assert_eq!(g.occupied.len(), 2);
        assert!(g.cells.len() <= MAX_CELLS);
    }
}
