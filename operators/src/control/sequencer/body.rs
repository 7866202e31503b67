//! The target's body and its neighbours in its outline: the outline's points gathered
//! into grid cells, the cells joined into connected pieces; the body is the piece around
//! the track, a neighbour a piece that lies across a gap from it.
//!
//! The track admits the clusters whose centroid lies within its reach, a circle. A box's
//! corners lie farther from its centre than the middles of its sides, so a reach that takes
//! in the corners also takes in a neighbour's edge facing a side. Over a whole dither circle
//! the target's outline is a ring around the track and a neighbour's edge a separate piece
//! across the gap: only such pieces are left out, never the body's complement (a first
//! outline can hold a broken ring), and they do not feed back into the track (the target's
//! own far side, once taken for a neighbour, would never come back). Each outline is split
//! afresh, and the split serves its own rectangle and the grasp position (`position`) only.
//! The cases that showed each rule: docs/tuning.md.

use super::cells::{Cell, cell_of, components};
use std::collections::{BTreeMap, BTreeSet};

/// Side of the grid cells the outline's points are gathered in, pixels: at 0.5 m, 1 cm.
const CELL_PX: f64 = 6.0;
/// A cell with fewer points is not part of any edge: the noise left in low light (about one
/// event per 100 px^2 over a dither circle) must not bridge the gap.
const MIN_CELL_POINTS: usize = 2;
/// A piece this many cells from the body or farther (Chebyshev) is a neighbour: 24 px,
/// 4 cm at 0.5 m, against the scenes' 6 cm gaps; a ring broken by a weak edge leaves
/// pieces nearer than that.
const GAP_CELLS: i32 = 4;

/// The cells (offsets from the track) of the body and of the neighbours in one outline.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    pub body: BTreeSet<Cell>,
    pub neighbours: BTreeSet<Cell>,
}

/// The grid cell of an offset from the track.
pub fn cell(offset: [f64; 2]) -> Cell {
    cell_of(offset, CELL_PX)
}

/// The outline `points` (offsets from the track) split into the body, the largest piece
/// whose bounds hold the track, and the pieces at least `GAP_CELLS` from it; None if no
/// piece holds the track.
pub fn split(points: &[[f64; 2]]) -> Option<Split> {
    let mut counts: BTreeMap<Cell, usize> = BTreeMap::new();
    for p in points {
        *counts.entry(cell(*p)).or_default() += 1;
    }
    let cells: BTreeMap<Cell, (Cell, usize)> = counts
        .into_iter()
        .filter(|(_, n)| *n >= MIN_CELL_POINTS)
        .map(|(c, n)| (c, (c, n)))
        .collect();
    let pieces = components(cells);
    let origin = cell([0.0, 0.0]);
    let holds_origin = |piece: &Vec<(Cell, usize)>| {
        let (xs, ys) = (
            piece.iter().map(|(c, _)| c.0),
            piece.iter().map(|(c, _)| c.1),
        );
        let (x0, x1) = (xs.clone().min(), xs.max());
        let (y0, y1) = (ys.clone().min(), ys.max());
        x0.zip(x1)
            .is_some_and(|(a, b)| a <= origin.0 && origin.0 <= b)
            && y0
                .zip(y1)
                .is_some_and(|(a, b)| a <= origin.1 && origin.1 <= b)
    };
    let points_of = |piece: &Vec<(Cell, usize)>| piece.iter().map(|(_, n)| n).sum::<usize>();
    // The largest piece holding the track; ties: the first (pieces come in cell order).
    let body_index = pieces
        .iter()
        .enumerate()
        .filter(|(_, p)| holds_origin(p))
        .fold(None, |best: Option<(usize, usize)>, (i, p)| {
            let n = points_of(p);
            match best {
                Some((_, m)) if m >= n => best,
                _ => Some((i, n)),
            }
        })
        .map(|(i, _)| i)?;
    let body: BTreeSet<Cell> = pieces[body_index].iter().map(|(c, _)| *c).collect();
    let near_body = |c: &Cell| {
        (-GAP_CELLS + 1..GAP_CELLS)
            .any(|dx| (-GAP_CELLS + 1..GAP_CELLS).any(|dy| body.contains(&(c.0 + dx, c.1 + dy))))
    };
    let neighbours = pieces
        .iter()
        .enumerate()
        .filter(|(i, piece)| *i != body_index && !piece.iter().any(|(c, _)| near_body(c)))
        .flat_map(|(_, piece)| piece.iter().map(|(c, _)| *c))
        .collect();
    Some(Split { body, neighbours })
}

/// The cells left out of the target after `split`: the neighbours' cells and those around
/// them, but none of the body's.
pub fn excluded(split: &Split) -> BTreeSet<Cell> {
    split
        .neighbours
        .iter()
        .flat_map(|c| (-1..=1).flat_map(move |dx| (-1..=1).map(move |dy| (c.0 + dx, c.1 + dy))))
        .filter(|c| !split.body.contains(c))
        .collect()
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

    const CORNERS: [[f64; 2]; 4] = [[-50.0, -30.0], [50.0, -30.0], [50.0, 30.0], [-50.0, 30.0]];

    /// The outline of a 100 x 60 px box centred on the track, 4 points per pixel of edge.
    fn ring() -> Vec<[f64; 2]> {
        let c = CORNERS;
        (0..4)
            .flat_map(|k| segment(c[k], c[(k + 1) % 4], if k % 2 == 0 { 400 } else { 240 }))
            .collect()
    }

    fn cells_of(points: &[[f64; 2]]) -> BTreeSet<Cell> {
        points.iter().map(|p| cell(*p)).collect()
    }

    #[test]
    fn a_neighbours_edge_across_the_gap_is_a_neighbour_and_scattered_noise_nothing() {
        let mut points = ring();
        // The neighbour's near edge 40 px below the box, a tenth of the points.
        let edge = segment([-45.0, 70.0], [40.0, 70.0], 120);
        points.extend(&edge);
        // Noise: single points 13 px apart across and 7.5 px apart down the gap.
        for i in 0..12 {
            for j in 0..5 {
                points.push([
                    -70.0 + 13.0 * i as f64,
                    37.0 + 7.5 * j as f64 + (i % 3) as f64,
                ]);
            }
        }
        let s = split(&points).expect("split");
        assert_eq!(s.body, cells_of(&ring()));
        assert_eq!(s.neighbours, cells_of(&edge));
        let out = excluded(&s);
        // The edge's row of cells and one on each side of it.
        assert_eq!(
            out.len(),
            3 * (cell([40.0, 0.0]).0 - cell([-45.0, 0.0]).0 + 3) as usize
        );
        assert!(out.contains(&cell([0.0, 64.0])) && !out.contains(&cell([0.0, 59.0])));
    }

    #[test]
    fn a_piece_near_the_body_is_not_a_neighbour() {
        // A mark 12 px beside the box's right side (a shadow, texture, or a stretch of the
        // side where the track lagged), separate from the ring but nearer than the gap.
        let mut points = ring();
        points.extend(segment([62.0, -10.0], [62.0, 10.0], 80));
        let s = split(&points).expect("split");
        assert_eq!(s.body, cells_of(&ring()));
        assert!(s.neighbours.is_empty(), "{:?}", s.neighbours);
        assert!(excluded(&s).is_empty());
    }

    #[test]
    fn without_a_piece_around_the_track_there_is_no_split() {
        let c = CORNERS;
        let parallel = [segment(c[0], c[1], 400), segment(c[2], c[3], 400)].concat();
        assert_eq!(split(&parallel), None);
        assert_eq!(split(&[]), None);
    }
}
