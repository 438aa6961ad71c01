//! Broad phase: two parry2d bounding-volume trees (exposed edges, candidate nodes) traversed
//! against each other, with a Verlet skin.
//!
//! Boxes: an edge's box is the box of its end points grown by `depth_limit + margin / 2`
//! (plus the vertex tolerance), a node's box is the point grown by `margin / 2`. A node
//! that touches an edge (eq. 6) lies within `depth_limit` of the edge's end-point box, so
//! while no candidate node has moved more than `margin / 2` since the boxes were made, every
//! touching pair is still among the pairs whose boxes overlapped then: the pair list stays
//! valid and the trees need not be touched at all between refreshes (the LAMMPS neighbour
//! list rule). The box of an edge's end points moves at most as far as its end points, so the
//! argument holds for rotating edges too.

use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::math::Vector;
use parry2d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};
use rayon::prelude::*;

use flem_par::Par;

use crate::{larger, Surface};

/// Below this many candidate nodes the skin check runs sequentially (rayon's overhead
/// would dominate).
const PAR_MIN_NODES: usize = 8192;

/// The broad phase: trees over the exposed edges and the candidate nodes, and the node
/// positions at the last build.
#[derive(Clone, Default)]
pub struct BroadPhase {
    edge_tree: Bvh,
    node_tree: Bvh,
    workspace: BvhWorkspace,
    edge_boxes: Vec<Aabb>,
    node_boxes: Vec<Aabb>,
    /// Candidate node positions when the boxes were last made.
    x_ref: Vec<[f64; 2]>,
    node_grow: f64,
    edge_grow: f64,
    edge_grow_rel: f64,
}

impl BroadPhase {
    /// A broad phase with Verlet skin `margin`, contact depth limit `depth_limit` and
    /// relative vertex tolerance `vertex_tolerance` (see [`crate::ContactConfig`]).
    pub fn new(margin: f64, depth_limit: f64, vertex_tolerance: f64) -> Self {
        BroadPhase {
            node_grow: 0.5 * margin,
            edge_grow: depth_limit + 0.5 * margin,
            edge_grow_rel: vertex_tolerance,
            ..Self::default()
        }
    }

    fn make_boxes(&mut self, surface: &Surface, x: &[[f64; 2]]) {
        let (g, g_rel) = (self.edge_grow, self.edge_grow_rel);
        self.edge_boxes.clear();
        self.edge_boxes.extend(surface.edges().iter().map(|e| {
            let (a, b) = (x[e.i as usize], x[e.j as usize]);
            let grow = g + g_rel * (b[0] - a[0]).hypot(b[1] - a[1]);
            Aabb::new(
                Vector::new(a[0].min(b[0]) - grow, a[1].min(b[1]) - grow),
                Vector::new(a[0].max(b[0]) + grow, a[1].max(b[1]) + grow),
            )
        }));
        let gn = self.node_grow;
        self.x_ref.clear();
        self.x_ref
            .extend(surface.nodes().iter().map(|&n| x[n as usize]));
        self.node_boxes.clear();
        self.node_boxes.extend(self.x_ref.iter().map(|p| {
            Aabb::new(
                Vector::new(p[0] - gn, p[1] - gn),
                Vector::new(p[0] + gn, p[1] + gn),
            )
        }));
    }

    fn write_leaves(&mut self) {
        // Margin 0: write each leaf box as is (no change-detection fattening: the skin is
        // already in the boxes).
        for (k, b) in self.edge_boxes.iter().enumerate() {
            let _ = self
                .edge_tree
                .update_partially_if_present(*b, k as u32, 0.0);
        }
        for (k, b) in self.node_boxes.iter().enumerate() {
            let _ = self
                .node_tree
                .update_partially_if_present(*b, k as u32, 0.0);
        }
    }

    /// Builds both trees from scratch at positions `x` (after a topology change: the leaf
    /// sets change). Allocates.
    pub fn build(&mut self, surface: &Surface, x: &[[f64; 2]]) {
        self.make_boxes(surface, x);
        self.edge_tree = Bvh::from_leaves(BvhBuildStrategy::Binned, &self.edge_boxes);
        self.node_tree = Bvh::from_leaves(BvhBuildStrategy::Binned, &self.node_boxes);
    }

    /// Rebuilds both trees in place (same leaves, new boxes at `x`, new topology), reusing
    /// their memory.
    pub fn rebuild(&mut self, surface: &Surface, x: &[[f64; 2]]) {
        self.make_boxes(surface, x);
        self.write_leaves();
        self.edge_tree
            .rebuild(&mut self.workspace, BvhBuildStrategy::Binned);
        self.node_tree
            .rebuild(&mut self.workspace, BvhBuildStrategy::Binned);
    }

    /// Refits both trees to new boxes at `x`, keeping their topology.
    pub fn refit(&mut self, surface: &Surface, x: &[[f64; 2]]) {
        self.make_boxes(surface, x);
        self.write_leaves();
        self.edge_tree.refit(&mut self.workspace);
        self.node_tree.refit(&mut self.workspace);
    }

    /// Appends to `out` every (candidate node index, edge index) pair whose boxes overlap,
    /// packed as `(c << 32) | e`, in traversal order (unsorted). One simultaneous descent of
    /// the node tree against the edge tree, not a query per node.
    pub fn find_pairs(&self, out: &mut Vec<u64>) {
        if self.edge_boxes.is_empty() || self.node_boxes.is_empty() {
            return;
        }
        let (nb, eb) = (&self.node_boxes, &self.edge_boxes);
        for (c, e) in self
            .node_tree
            .leaf_pairs(&self.edge_tree, |a, b| a.intersects(b))
        {
            // `leaf_pairs` does not test the pairs it seeds from the two roots: test every
            // leaf pair once more on its own boxes.
            if overlap(&nb[c as usize], &eb[e as usize]) {
                out.push(((c as u64) << 32) | e as u64);
            }
        }
    }

    /// Largest squared displacement [m^2] of a candidate node since the boxes were made
    /// (the skin check: refresh when it exceeds `(margin / 2)^2`).
    pub fn max_drift_sq(&self, surface: &Surface, x: &[[f64; 2]], par: Par) -> f64 {
        let drift = |(r, &n): (&[f64; 2], &u32)| {
            let p = x[n as usize];
            let (dx, dy) = (p[0] - r[0], p[1] - r[1]);
            dx * dx + dy * dy
        };
        let it = self.x_ref.iter().zip(surface.nodes());
        if par == Par::Rayon && self.x_ref.len() >= PAR_MIN_NODES {
            // The maximum is exact and order-free, so this equals the sequential result.
            self.x_ref
                .par_iter()
                .zip(surface.nodes().par_iter())
                .with_min_len(4096)
                .map(drift)
                .reduce(|| 0.0, larger)
        } else {
            it.map(drift).fold(0.0, larger)
        }
    }

    /// Number of leaves in the (edge, node) trees.
    pub fn leaf_counts(&self) -> (usize, usize) {
        (
            self.edge_tree.leaf_count() as usize,
            self.node_tree.leaf_count() as usize,
        )
    }
}

fn overlap(a: &Aabb, b: &Aabb) -> bool {
    a.mins.x <= b.maxs.x && b.mins.x <= a.maxs.x && a.mins.y <= b.maxs.y && b.mins.y <= a.maxs.y
}
