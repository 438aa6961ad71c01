//! Shared helpers for the integration tests: a small mesh builder in element-node storage
//! and the all-pairs reference check.
#![allow(dead_code)]

use flem_contact::{to_edge_frame, ContactConfig, ContactParams, ContactSystem, Surface};
use std::collections::{BTreeMap, BTreeSet};

/// Element-node storage mesh: each quad owns its 4 nodes; `group` starts as one group per
/// node (everything separated) and `join` merges.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub elements: Vec<[u32; 4]>,
    pub material: Vec<u32>,
    pub x: Vec<[f64; 2]>,
    pub group: Vec<u32>,
    pub mass: Vec<f64>,
}

impl Mesh {
    /// Adds a quad with counter-clockwise `corners`; returns its element id.
    pub fn quad(&mut self, corners: [[f64; 2]; 4]) -> u32 {
        let e = self.elements.len() as u32;
        let n0 = self.x.len() as u32;
        self.elements.push([n0, n0 + 1, n0 + 2, n0 + 3]);
        self.material.push(0);
        for c in corners {
            self.group.push(self.x.len() as u32);
            self.x.push(c);
            self.mass.push(1.0);
        }
        e
    }

    /// Axis-aligned rectangle.
    pub fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) -> u32 {
        self.quad([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    }

    /// Joins element node `b` to `a`'s junction.
    pub fn join(&mut self, a: u32, b: u32) {
        self.group[b as usize] = self.group[a as usize];
    }

    /// Node `k` (0..4) of element `e`.
    pub fn node(&self, e: u32, k: usize) -> u32 {
        self.elements[e as usize][k]
    }

    pub fn n(&self) -> usize {
        self.x.len()
    }

    /// Moves every node of element `e` by `d`, writing the increment into `du`.
    pub fn translate(&mut self, e: u32, d: [f64; 2], du: &mut [[f64; 2]]) {
        for &a in &self.elements[e as usize] {
            self.x[a as usize][0] += d[0];
            self.x[a as usize][1] += d[1];
            du[a as usize] = d;
        }
    }

    pub fn system(&self, config: ContactConfig) -> ContactSystem {
        let mut sys = ContactSystem::new(config);
        sys.update_topology(&self.elements, &self.material, &self.group, &self.x)
            .unwrap();
        sys
    }
}

pub fn params(k_n: f64, k_s: f64, friction_deg: f64, cohesion: f64) -> ContactParams {
    ContactParams {
        normal_stiffness: k_n,
        shear_stiffness: k_s,
        friction: friction_deg.to_radians(),
        cohesion,
        damping_ratio: 0.0,
    }
}

/// The (node, edge) contacts that fresh pairs (no history) must give, by an all-pairs
/// check over candidate nodes and exposed edges: eq. (6) with the vertex tolerance and
/// `y' > 0`, the exclusion rules (no own element, no edge joined to the node at either
/// end), and one face per element (least penetration, ties to the lower edge index).
pub fn brute_force_touching(
    mesh: &Mesh,
    depth_limit: f64,
    vertex_tolerance: f64,
) -> BTreeSet<(u32, u32)> {
    let s = Surface::build(&mesh.elements, &mesh.material, &mesh.group).unwrap();
    // (node, element) -> (penetration, edge)
    let mut best: BTreeMap<(u32, u32), (f64, u32)> = BTreeMap::new();
    for (c, &p) in s.nodes().iter().enumerate() {
        for (ei, e) in s.edges().iter().enumerate() {
            let g = &mesh.group;
            if s.node_element(c as u32) == e.element
                || g[p as usize] == g[e.i as usize]
                || g[p as usize] == g[e.j as usize]
            {
                continue;
            }
            let lp = to_edge_frame(
                mesh.x[p as usize],
                mesh.x[e.i as usize],
                mesh.x[e.j as usize],
            );
            // A new contact also needs the node inside the edge's element.
            let corners = &mesh.elements[e.element as usize];
            let inside = (0..4).all(|k| {
                let (xi, xj) = (
                    mesh.x[corners[k] as usize],
                    mesh.x[corners[(k + 1) % 4] as usize],
                );
                let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
                let q = mesh.x[p as usize];
                let (dx, dy) = (q[0] - xi[0], q[1] - xi[1]);
                ex * dy - ey * dx >= -vertex_tolerance * (ex * ex + ey * ey)
            });
            if inside
                && lp.normal > 0.0
                && lp.touches_within(depth_limit, vertex_tolerance * lp.length)
            {
                let slot = best
                    .entry((p, e.element))
                    .or_insert((f64::INFINITY, u32::MAX));
                if lp.normal < slot.0 {
                    *slot = (lp.normal, ei as u32);
                }
            }
        }
    }
    best.into_iter().map(|((p, _), (_, e))| (p, e)).collect()
}

/// The (node, edge) pairs in contact after the last compute.
pub fn contact_set(sys: &ContactSystem) -> BTreeSet<(u32, u32)> {
    sys.contacts().iter().map(|r| (r.node, r.edge)).collect()
}

/// Sum of all force vectors and the sum of their norms.
pub fn force_balance(force: &[[f64; 2]]) -> ([f64; 2], f64) {
    let mut sum = [0.0; 2];
    let mut mag = 0.0;
    for f in force {
        sum[0] += f[0];
        sum[1] += f[1];
        mag += f[0].hypot(f[1]);
    }
    (sum, mag)
}
