//! The image outline of a convex object: the convex hull of its projected corners (a convex
//! polyhedron in front of the camera projects onto exactly that polygon), and the columns it
//! covers in one pixel row. The renderer traces an object only inside these columns, which is
//! about half of its bounding box for a box turned on the table.

/// A convex polygon in pixel coordinates, counter-clockwise in (u, v).
#[derive(Clone, Debug, Default)]
pub(super) struct Outline {
    hull: Vec<[f64; 2]>,
}

impl Outline {
    /// The convex hull of `points` (Andrew's monotone chain).
    pub fn of(points: &[[f64; 2]]) -> Self {
        let mut p = points.to_vec();
        p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        p.dedup();
        if p.len() < 3 {
            return Outline { hull: p };
        }
        let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        };
        let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
        for pass in 0..2 {
            let floor = hull.len();
            let points: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
                Box::new(p.iter())
            } else {
                Box::new(p.iter().rev())
            };
            for &q in points {
                while hull.len() >= floor + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
                {
                    hull.pop();
                }
                hull.push(q);
            }
            // The last point of each chain starts the other one.
            hull.pop();
        }
        Outline { hull }
    }

    /// The columns [u0, u1] of the pixels of row `v` that the outline may touch: the outline
    /// cut by the band of the row's pixels (v - 0.5 to v + 0.5), one pixel of margin each
    /// side. `None` when it does not reach the row.
    pub fn columns(&self, v: i32) -> Option<(i32, i32)> {
        let (y0, y1) = (v as f64 - 0.5, v as f64 + 0.5);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let n = self.hull.len();
        for (k, &a) in self.hull.iter().enumerate() {
            if (y0..=y1).contains(&a[1]) {
                (lo, hi) = (lo.min(a[0]), hi.max(a[0]));
            }
            let b = self.hull[(k + 1) % n];
            for y in [y0, y1] {
                if (a[1] - y) * (b[1] - y) < 0.0 {
                    let x = a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                    (lo, hi) = (lo.min(x), hi.max(x));
                }
            }
        }
        (lo <= hi).then(|| (lo.floor() as i32 - 1, hi.ceil() as i32 + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_drops_inner_points_and_rows_cut_the_polygon() {
        // A diamond around (10, 10) with radius 4, an inner point and a repeated corner.
        let points = [
            [10.0, 6.0],
            [14.0, 10.0],
            [10.0, 14.0],
            [6.0, 10.0],
            [10.0, 10.0],
            [14.0, 10.0],
        ];
        let o = Outline::of(&points);
        assert_eq!(o.hull.len(), 4);
        // Row 10 (band 9.5 to 10.5) reaches the left and right corners: 6 to 14.
        assert_eq!(o.columns(10), Some((5, 15)));
        // Row 7 (band 6.5 to 7.5): the diamond spans 8.5 to 11.5 at its widest there.
        assert_eq!(o.columns(7), Some((7, 13)));
        // Row 6 touches the top corner only; row 4 and row 16 miss it.
        assert_eq!(o.columns(6), Some((8, 12)));
        assert_eq!(o.columns(4), None);
        assert_eq!(o.columns(16), None);
    }
}
