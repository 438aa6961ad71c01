//! Shared helpers for the integration tests: a small mesh builder in element-node storage
//! and the all-pairs reference check.
#![allow(dead_code)]

use flem_contact::{to_edge_frame, ContactConfig, ContactParams, ContactSystem, Surface};
use std::collections::BTreeSet;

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
/// check over candidate nodes and exposed edges, the rules of flem-contact's narrow phase
/// (its module doc, steps 1, 2 and 4) written out independently:
/// - exclusions: no own element, no edge joined to the node at either end;
/// - touch: `0 < y' <= depth_limit`, the node inside the edge's element (vertex
///   tolerance), and either over the edge (eq. 6 with the vertex tolerance) or in the gap
///   of a reflex vertex: beyond one end by more than the tolerance, within `depth_limit` of
///   that end vertex, and beyond the other end of a consecutive (non-excluded) edge at
///   that vertex with `y' > 0` there too;
/// - conflicts: touching pairs taken by least penetration (ties: lower edge index), each
///   kept unless its edge is of the same element as, or consecutive to (end of one = start
///   of the other: one junction, or coincident within the tolerance), a kept one.
pub fn brute_force_touching(
    mesh: &Mesh,
    depth_limit: f64,
    vertex_tolerance: f64,
) -> BTreeSet<(u32, u32)> {
    let s = Surface::build(&mesh.elements, &mesh.material, &mesh.group).unwrap();
    let g = &mesh.group;
    let x = &mesh.x;
    let same_vertex = |a: u32, b: u32, tol: f64| {
        let (pa, pb) = (x[a as usize], x[b as usize]);
        g[a as usize] == g[b as usize]
            || ((pa[0] - pb[0]).abs() <= tol && (pa[1] - pb[1]).abs() <= tol)
    };
    let len = |e: &flem_contact::Edge| {
        let (a, b) = (x[e.i as usize], x[e.j as usize]);
        ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
    };
    let mut touching: Vec<(u32, f64, u32)> = Vec::new(); // (node, penetration, edge)
    for (c, &p) in s.nodes().iter().enumerate() {
        let q = x[p as usize];
        let excluded = |e: &flem_contact::Edge| {
            s.node_element(c as u32) == e.element
                || g[p as usize] == g[e.i as usize]
                || g[p as usize] == g[e.j as usize]
        };
        // Crossed, and beyond the `j` end (+1) or before the `i` end (-1) by more than the
        // tolerance, within `depth_limit` of that vertex; 0 if none of that.
        let outside = |e: &flem_contact::Edge| -> i32 {
            let lp = to_edge_frame(q, x[e.i as usize], x[e.j as usize]);
            let t = vertex_tolerance * lp.length;
            if !(lp.normal > 0.0 && lp.normal <= depth_limit) {
                return 0;
            }
            let o = if lp.along > lp.length + t {
                lp.along - lp.length
            } else if lp.along < -t {
                lp.along
            } else {
                return 0;
            };
            if o * o + lp.normal * lp.normal <= depth_limit * depth_limit {
                if o > 0.0 {
                    1
                } else {
                    -1
                }
            } else {
                0
            }
        };
        for (ei, e) in s.edges().iter().enumerate() {
            if excluded(e) {
                continue;
            }
            let lp = to_edge_frame(q, x[e.i as usize], x[e.j as usize]);
            // A new contact also needs the node inside the edge's element.
            let corners = &mesh.elements[e.element as usize];
            let inside = (0..4).all(|k| {
                let (xi, xj) = (x[corners[k] as usize], x[corners[(k + 1) % 4] as usize]);
                let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
                let (dx, dy) = (q[0] - xi[0], q[1] - xi[1]);
                ex * dy - ey * dx >= -vertex_tolerance * (ex * ex + ey * ey)
            });
            if !inside {
                continue;
            }
            let over =
                lp.normal > 0.0 && lp.touches_within(depth_limit, vertex_tolerance * lp.length);
            let gap = match outside(e) {
                0 => false,
                side => s.edges().iter().any(|f| {
                    let vt = vertex_tolerance * lp.length.max(len(f));
                    !excluded(f)
                        && outside(f) == -side
                        && if side > 0 {
                            same_vertex(e.j, f.i, vt)
                        } else {
                            same_vertex(e.i, f.j, vt)
                        }
                }),
            };
            if over || gap {
                touching.push((p, lp.normal, ei as u32));
            }
        }
    }
    // Greedy per node: by penetration, then edge index.
    touching.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
    let edges = s.edges();
    let mut out = BTreeSet::new();
    let mut kept: Vec<(u32, u32)> = Vec::new();
    for &(p, _, e) in &touching {
        let ee = &edges[e as usize];
        let clash = kept.iter().any(|&(kp, ke)| {
            let ek = &edges[ke as usize];
            let vt = vertex_tolerance * len(ee).max(len(ek));
            kp == p
                && (ek.element == ee.element
                    || same_vertex(ek.j, ee.i, vt)
                    || same_vertex(ek.i, ee.j, vt))
        });
        if !clash {
            kept.push((p, e));
            out.insert((p, e));
        }
    }
    out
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
