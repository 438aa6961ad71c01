//! The step's table of exposed edges: one record per edge with what the touch test, the
//! conflict choice and the law read of it, so that no pair needs a square root or a
//! division, and a node's pairs read one cache line per edge.

use crate::Edge;

/// One exposed edge at the current positions: its start point `x_i`, the unit direction
/// `(x_j - x_i) / L`, the length `L` and `1 / L` (made by [`edge_geometry`] at each step),
/// and what the conflict rule and the force law ask of the edge: its element, the
/// junctions of its ends and whether they are doubled, its material (made by
/// [`edge_statics`] with the surface). 64 bytes, one cache line.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct EdgeGeom {
    /// `x_i` [m].
    pub xi: [f64; 2],
    /// The unit direction `(c, s)` from `i` to `j`, `(x_j - x_i) / L` (as `(x_j - x_i)`
    /// times `1 / L`).
    pub dir: [f64; 2],
    /// `L` [m].
    pub length: f64,
    /// `1 / L` [1/m].
    pub inv_length: f64,
    /// Owning element.
    pub element: u32,
    /// Junction (group) of `i`.
    pub group_i: u32,
    /// Junction (group) of `j`.
    pub group_j: u32,
    /// Law column: the material of the owning element, or `n_materials + j` where the
    /// edge lies on joint `j` (a `u16`, so that the record stays one line:
    /// `ContactConfig` refuses more columns).
    pub column: u16,
    /// Bit 0 (`i`) and bit 1 (`j`): the end is doubled, it coincided with a node of
    /// another junction when the surface was made (see `coincident`); only such ends'
    /// positions are compared by `law::meet_at`.
    pub doubled: u16,
}

impl EdgeGeom {
    /// `x_j`, as `x_i + L (c, s)` (within a few roundings of `x_j`: it is compared with a
    /// tolerance only, relative to `L`).
    #[inline]
    pub fn xj(&self) -> [f64; 2] {
        self.at(self.length)
    }

    /// The point at `x'` along the edge, `x_i + x' (c, s)`.
    #[inline(always)]
    pub fn at(&self, along: f64) -> [f64; 2] {
        [
            self.xi[0] + along * self.dir[0],
            self.xi[1] + along * self.dir[1],
        ]
    }

    /// The junction of end `j` (`at_j`) or `i`, and whether it is doubled.
    #[inline(always)]
    pub fn end(&self, at_j: bool) -> (u32, bool) {
        if at_j {
            (self.group_j, self.doubled & 2 != 0)
        } else {
            (self.group_i, self.doubled & 1 != 0)
        }
    }

    /// The position of end `j` (`at_j`) or `i`.
    #[inline(always)]
    pub fn end_point(&self, at_j: bool) -> [f64; 2] {
        if at_j {
            self.xj()
        } else {
            self.xi
        }
    }
}

/// Fills the parts of `geom` (one entry per exposed edge) that stay from one topology to
/// the next: each edge's element, law column (`column`, per edge, each at most
/// `u16::MAX`: `ContactConfig` checks), end junctions (`group`, per element node)
/// and doubled bits (`doubled`, per element node, see `coincident`).
pub(crate) fn edge_statics(
    edges: &[Edge],
    column: &[u32],
    group: &[u32],
    doubled: &[bool],
    geom: &mut [EdgeGeom],
) {
    for ((g, e), &m) in geom.iter_mut().zip(edges).zip(column) {
        let (i, j) = (e.i as usize, e.j as usize);
        g.element = e.element;
        g.group_i = group[i];
        g.group_j = group[j];
        g.column = m as u16;
        g.doubled = doubled[i] as u16 | (doubled[j] as u16) << 1;
    }
}

/// Fills the moving parts of `geom` (one entry per exposed edge, its other parts made by
/// [`edge_statics`]) from the positions `x` (per element node). Only the geometry: the
/// force law reads its edge's ends' displacement increments and masses from the per-node
/// arrays.
pub(crate) fn edge_geometry(edges: &[Edge], x: &[[f64; 2]], geom: &mut [EdgeGeom]) {
    for (g, e) in geom.iter_mut().zip(edges) {
        let (i, j) = (e.i as usize, e.j as usize);
        let (xi, xj) = (x[i], x[j]);
        let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
        // `sqrt` of the sum of squares, as `Surface::tributary_length` forms it.
        let len = (ex * ex + ey * ey).sqrt();
        let inv = 1.0 / len;
        g.xi = xi;
        g.dir = [ex * inv, ey * inv];
        g.length = len;
        g.inv_length = inv;
    }
}
