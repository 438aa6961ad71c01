//! Which surface nodes coincide with a node of another junction when the surface is made:
//! the two sides of a junction that has just separated, and bodies meshed with
//! coincident nodes on their interface.
//!
//! Two element nodes are one surface vertex when they are one junction, or (separated
//! parts) lie at one position to within the vertex tolerance (the conflict choice and the
//! handover ask it of the ends of consecutive edges, see `narrow`). Nodes of different
//! junctions come to coincide only where they were made so: a junction splits where
//! separation reaches it, its element nodes then at one position, and a surface is made
//! (`update_topology`) at every separation. So the position is compared only between
//! nodes that both coincided with a node of another junction when the surface was made
//! (a node sliding over another's vertex to within 1e-9 of an edge length is not taken
//! for one vertex with it). In a fully separated mesh, where no two junctions coincide,
//! the conflict choice so compares no positions.

use crate::surface::Surface;

/// Per element node (`x.len()` entries): whether the node is a candidate node of `surface`
/// that lies within `window` (in each coordinate) of a candidate node of another junction
/// (`group`).
///
/// Each node is entered in the cells of side `cell` (at least `window`) that its box of
/// half-width `window` overlaps, one as a rule and at most four; two nodes within `window`
/// share the cell of either's position. One sort of the entries, and the nodes of each
/// cell compared among themselves (a cell holds the element nodes of one vertex): no
/// node is compared with the nodes of another vertex, and a column of nodes on one
/// vertical line is not compared pair by pair.
pub(crate) fn coincident_nodes(
    surface: &Surface,
    group: &[u32],
    x: &[[f64; 2]],
    window: f64,
) -> Vec<bool> {
    let mut doubled = vec![false; x.len()];
    let nodes = surface.nodes();
    // A cell no smaller than a millionth of the model's extent (a zero tolerance compares
    // exact positions, and would make cells of no size).
    let extent = nodes.iter().fold(0.0f64, |m, &n| {
        let p = x[n as usize];
        m.max(p[0].abs()).max(p[1].abs())
    });
    let cell = window.max(1e-6 * extent).max(f64::MIN_POSITIVE);
    let span = |v: f64| {
        let (lo, hi) = ((v - window) / cell, (v + window) / cell);
        (lo.floor() as i64)..=(hi.floor() as i64)
    };
    let mut entries: Vec<((i64, i64), u32)> = Vec::with_capacity(nodes.len());
    for &n in nodes {
        let p = x[n as usize];
        for cx in span(p[0]) {
            for cy in span(p[1]) {
                entries.push(((cx, cy), n));
            }
        }
    }
    entries.sort_unstable();
    for same_cell in entries.chunk_by(|a, b| a.0 == b.0) {
        for (k, &(_, n)) in same_cell.iter().enumerate() {
            let (pn, gn) = (x[n as usize], group[n as usize]);
            for &(_, m) in &same_cell[k + 1..] {
                let pm = x[m as usize];
                if group[m as usize] != gn
                    && (pn[0] - pm[0]).abs() <= window
                    && (pn[1] - pm[1]).abs() <= window
                {
                    doubled[n as usize] = true;
                    doubled[m as usize] = true;
                }
            }
        }
    }
    doubled
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit quads side by side, nodes 0-3 and 4-7, the right one shifted by `gap`.
    fn pair_of_quads(gap: f64, joined: bool) -> (Surface, Vec<u32>, Vec<[f64; 2]>) {
        let elements = [[0, 1, 2, 3], [4, 5, 6, 7]];
        let x = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [1.0 + gap, 0.0],
            [2.0 + gap, 0.0],
            [2.0 + gap, 1.0],
            [1.0 + gap, 1.0],
        ];
        let mut group: Vec<u32> = (0..8).collect();
        if joined {
            // The left quad's right corners joined to the right quad's left corners.
            group[4] = 1;
            group[7] = 2;
        }
        let surface = Surface::build(&elements, &[0, 0], &group).unwrap();
        (surface, group, x)
    }

    #[test]
    fn separated_corners_are_doubled_and_the_others_not() {
        let (s, group, x) = pair_of_quads(0.0, false);
        let d = coincident_nodes(&s, &group, &x, 1e-9);
        assert_eq!(d, [false, true, true, false, true, false, false, true]);
    }

    #[test]
    fn corners_apart_by_more_than_the_window_are_not() {
        let (s, group, x) = pair_of_quads(1e-6, false);
        assert!(coincident_nodes(&s, &group, &x, 1e-9).iter().all(|&d| !d));
        assert_eq!(
            coincident_nodes(&s, &group, &x, 2e-6),
            [false, true, true, false, true, false, false, true]
        );
    }

    #[test]
    fn one_junction_is_not_doubled_and_a_zero_window_compares_exactly() {
        // Joined, the right quad's left corners are the left quad's junctions (and the
        // edge between them is covered): nothing of another junction coincides.
        let (s, group, x) = pair_of_quads(0.0, true);
        assert!(coincident_nodes(&s, &group, &x, 1e-9).iter().all(|&d| !d));
        let (s, group, x) = pair_of_quads(0.0, false);
        assert_eq!(
            coincident_nodes(&s, &group, &x, 0.0),
            [false, true, true, false, true, false, false, true]
        );
    }
}
