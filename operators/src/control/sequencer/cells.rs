//! The 8-connected components of occupied grid cells: the corner heat map's hot spots
//! (`target`) and the outline's body (`body`).

use std::collections::BTreeMap;

/// A grid cell's (column, row).
pub type Cell = (i32, i32);

/// The cell of side `side` that holds `p`.
pub fn cell_of(p: [f64; 2], side: f64) -> Cell {
    ((p[0] / side).floor() as i32, (p[1] / side).floor() as i32)
}

/// The 8-connected components of `cells`, each with its cells' values; the components in
/// the order of their smallest cell, so that the result does not depend on anything else.
pub fn components<V>(mut cells: BTreeMap<Cell, V>) -> Vec<Vec<V>> {
    let mut out = Vec::new();
    while let Some((start, value)) = cells.pop_first() {
        let mut component = vec![value];
        let mut stack = vec![start];
        while let Some((x, y)) = stack.pop() {
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let next = (x + dx, y + dy);
                    if let Some(value) = cells.remove(&next) {
                        component.push(value);
                        stack.push(next);
                    }
                }
            }
        }
        out.push(component);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_neighbours_join_and_a_gap_of_one_cell_separates() {
        let cells: BTreeMap<Cell, char> = [
            ((0, 0), 'a'),
            ((1, 1), 'b'),
            ((2, 1), 'c'),
            ((4, 1), 'd'),
            ((-3, 0), 'e'),
        ]
        .into_iter()
        .collect();
        assert_eq!(
            components(cells),
            vec![vec!['e'], vec!['a', 'b', 'c'], vec!['d']]
        );
        assert_eq!(cell_of([-0.5, 5.9], 6.0), (-1, 0));
    }
}
