//! # flem-contact: edge-to-node contact for FLEM-DEM (METHOD.md section 4)
//!
//! Works on plain slices (positions, displacement increments, edge and node lists) and
//! knows nothing of flem-core's types, as parry knows nothing of rapier: flem-core adapts
//! its sets to it.
//!
//! Status: this crate has its public shape and the local-frame geometry of the narrow
//! phase (eqs. 5-6). The broad phase (a parry2d `Bvh` over exposed edges with a Verlet
//! skin), the incremental force law (eqs. 7-15) and the contact history arrive with the
//! contact issue; until then the engine's contact stage is a no-op.

/// An element edge from element node `i` to element node `j` (counter-clockwise in its
/// element, so the element lies on the left, `y' > 0`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    /// Start node (element node id).
    pub i: u32,
    /// End node.
    pub j: u32,
    /// Owning element.
    pub element: u32,
    /// Local edge index in the element (0..4).
    pub local: u8,
}

/// Contact law parameters (per unit thickness).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness `k_n` [N/m per m].
    pub normal_stiffness: f64,
    /// Shear stiffness `k_s` [N/m per m].
    pub shear_stiffness: f64,
    /// Joint friction angle [rad].
    pub friction: f64,
    /// Joint cohesion [Pa].
    pub cohesion: f64,
}

/// A node expressed in the local frame of an edge (eq. 5): origin at `i`, `x'` along the
/// edge towards `j`, `y'` to its left (into the element that owns the edge).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalPoint {
    /// Coordinate along the edge [m].
    pub along: f64,
    /// Coordinate normal to the edge, positive into the owning element [m].
    pub normal: f64,
    /// Edge length `x'_j` [m].
    pub length: f64,
}

impl LocalPoint {
    /// Eq. (6): the node lies over the edge (`0 <= x' <= L`) and has crossed it
    /// (`0 <= y' <= depth_limit`).
    pub fn touches(&self, depth_limit: f64) -> bool {
        self.along >= 0.0
            && self.along <= self.length
            && self.normal >= 0.0
            && self.normal <= depth_limit
    }

    /// Weight of node `j` at the contact point, `x'_p / x'_j` (eqs. 7, 11-12); node `i`
    /// takes `1 -` this.
    pub fn weight_j(&self) -> f64 {
        self.along / self.length
    }
}

/// Eq. (5): node `p` in the local frame of edge `xi -> xj`.
pub fn to_edge_frame(p: [f64; 2], xi: [f64; 2], xj: [f64; 2]) -> LocalPoint {
    let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
    let length = (ex * ex + ey * ey).sqrt();
    let (c, s) = (ex / length, ey / length);
    let (dx, dy) = (p[0] - xi[0], p[1] - xi[1]);
    LocalPoint {
        along: c * dx + s * dy,
        normal: -s * dx + c * dy,
        length,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_frame_of_a_tilted_edge() {
        // Edge at 90 degrees (pointing +y): its left (inside) is -x.
        let q = to_edge_frame([-0.1, 0.5], [1.0, 0.0], [1.0, 2.0]);
        assert!((q.length - 2.0).abs() < 1e-15);
        assert!((q.along - 0.5).abs() < 1e-15);
        assert!((q.normal - 1.1).abs() < 1e-15);
        assert!(q.touches(2.0) && !q.touches(1.0));
        assert!((q.weight_j() - 0.25).abs() < 1e-15);
        // Beyond the end of the edge: no contact.
        assert!(!to_edge_frame([0.5, 2.5], [1.0, 0.0], [1.0, 2.0]).touches(10.0));
    }
}
