//! The target's body in its outline: the connected part of the outline around the track.
//!
//! The track admits the clusters whose centroid lies within its reach, a circle. A box's
//! corners lie farther from its centre than the middles of its sides, so a reach that takes
//! in the corners also takes in a neighbour's edge facing a side: in low light (`sizes`,
//! seeds 6 and 9) the medium box's near edge, 40 px beyond the large box's side across a
//! gap of bare table, was a tenth of the large box's outline. It made the outline's
//! rectangle 120 x 91 px instead of 100 x 80 and turned it by 90 degrees, and moved the
//! box centre: both grasps were 4.5 cm and 90 degrees off. Over a whole dither circle every
//! edge of the target has fired and its outline is one connected ring around the track; a
//! neighbour's edge is a separate piece, across the gap. In normal light the body holds
//! 99.6 % of the outline (seed 6; shapes seed 4), in that low-light run 87 %.

use super::cells::{cell_of, components};
use std::collections::BTreeMap;

/// Side of the grid cells the outline's points are gathered in, pixels: at 0.5 m, 1 cm. The
/// 6 cm gap between objects spans 6 cells or more.
const CELL_PX: f64 = 6.0;
/// A cell with fewer points is not part of any edge: the noise left in low light (about one
/// event per 100 px^2 over a dither circle) must not bridge the gap.
const MIN_CELL_POINTS: usize = 2;
/// How far beyond the body the target's events may lie, pixels: the track lags the target
/// by a few pixels while the camera moves.
pub const BODY_MARGIN_PX: f64 = 10.0;

/// An image box [x0, y0, x1, y1], as offsets from the track.
pub type Bounds = [f64; 4];

/// The bounds of the largest connected piece of `points` (offsets from the track) whose
/// bounds contain the track; None if no piece does (the ring broke open: two parallel
/// sides alone would each be taken for the target's whole).
pub fn body_bounds(points: &[[f64; 2]]) -> Option<Bounds> {
    let mut cells: BTreeMap<_, Vec<[f64; 2]>> = BTreeMap::new();
    for p in points {
        cells.entry(cell_of(*p, CELL_PX)).or_default().push(*p);
    }
    cells.retain(|_, v| v.len() >= MIN_CELL_POINTS);
    let mut best: Option<(usize, Bounds)> = None;
    for piece in components(cells) {
        let count = piece.iter().map(Vec::len).sum();
        let bounds = bounds_of(piece.iter().flatten());
        let larger = best.is_none_or(|(n, _)| count > n);
        if contains(&bounds, [0.0, 0.0], 0.0) && larger {
            best = Some((count, bounds));
        }
    }
    best.map(|(_, bounds)| bounds)
}

fn bounds_of<'a>(points: impl Iterator<Item = &'a [f64; 2]>) -> Bounds {
    points.fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

/// The smallest bounds holding both.
pub fn union(a: Bounds, b: Bounds) -> Bounds {
    [
        a[0].min(b[0]),
        a[1].min(b[1]),
        a[2].max(b[2]),
        a[3].max(b[3]),
    ]
}

/// Whether `p` lies within `margin` of `b`.
pub fn contains(b: &Bounds, p: [f64; 2], margin: f64) -> bool {
    p[0] >= b[0] - margin && p[0] <= b[2] + margin && p[1] >= b[1] - margin && p[1] <= b[3] + margin
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points on the segment from `a` to `b`.
    fn segment(a: [f64; 2], b: [f64; 2], n: usize) -> Vec<[f64; 2]> {
        (0..=n)
            .map(|i| {
                let f = i as f64 / n as f64;
                [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
            })
            .collect()
    }

    /// The outline of a 100 x 60 px box centred on the track, 4 points per pixel of edge.
    fn ring() -> Vec<[f64; 2]> {
        let c = [[-50.0, -30.0], [50.0, -30.0], [50.0, 30.0], [-50.0, 30.0]];
        (0..4)
            .flat_map(|k| segment(c[k], c[(k + 1) % 4], if k % 2 == 0 { 400 } else { 240 }))
            .collect()
    }

    #[test]
    fn a_neighbours_edge_across_the_gap_and_scattered_noise_are_left_out() {
        let mut points = ring();
        // The neighbour's near edge 40 px below the box, a tenth of the points.
        points.extend(segment([-45.0, 70.0], [40.0, 70.0], 120));
        // Noise: single points 13 px apart across and 7.5 px apart down the gap.
        for i in 0..12 {
            for j in 0..5 {
                points.push([
                    -70.0 + 13.0 * i as f64,
                    37.0 + 7.5 * j as f64 + (i % 3) as f64,
                ]);
            }
        }
        assert_eq!(body_bounds(&points), Some([-50.0, -30.0, 50.0, 30.0]));
    }

    #[test]
    fn a_broken_ring_gives_no_body_and_a_u_shape_gives_the_whole_box() {
        let c = [[-50.0, -30.0], [50.0, -30.0], [50.0, 30.0], [-50.0, 30.0]];
        let parallel: Vec<[f64; 2]> = [segment(c[0], c[1], 400), segment(c[2], c[3], 400)].concat();
        assert_eq!(body_bounds(&parallel), None);
        // Open at y = 29 (the sides end inside a cell of the grid).
        let u: Vec<[f64; 2]> = [
            segment([-50.0, 29.0], c[0], 240),
            segment(c[0], c[1], 400),
            segment(c[1], [50.0, 29.0], 240),
        ]
        .concat();
        assert_eq!(body_bounds(&u), Some([-50.0, -30.0, 50.0, 29.0]));
        assert_eq!(body_bounds(&[]), None);
    }

    #[test]
    fn union_and_margin() {
        let b = union([-5.0, -4.0, 3.0, 2.0], [-2.0, -6.0, 7.0, 1.0]);
        assert_eq!(b, [-5.0, -6.0, 7.0, 2.0]);
        assert!(contains(&b, [16.9, 2.0], 10.0));
        assert!(!contains(&b, [17.1, 2.0], 10.0));
        assert!(!contains(&b, [0.0, -16.5], 10.0));
    }
}
