//! Exposed edges and candidate nodes (the contact surface), rebuilt after each separation
//! event.

use crate::ContactError;

/// Marker for "no entry" in the index maps.
pub(crate) const NONE: u32 = u32::MAX;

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
    /// Local edge index in the element (0..4): edge `k` runs from corner `k` to `k + 1`.
    pub local: u8,
}

/// The contact surface: the exposed element edges and the element nodes on them.
///
/// An element edge `(a, b)` is *covered* (not exposed) when an edge `(a', b')` of another
/// element runs the other way between the same two junctions:
/// `group[a] == group[b']` and `group[b] == group[a']`. Every other edge is exposed: the
/// boundary of the initial mesh, and the sides of a crack once one of its ends has
/// separated. Candidate nodes are the element nodes on exposed edges. Edges are in
/// (element, local) order, nodes in ascending id, so everything downstream is
/// deterministic.
#[derive(Debug, Clone, Default)]
pub struct Surface {
    edges: Vec<Edge>,
    edge_material: Vec<u32>,
    /// The four element nodes (counter-clockwise) of each exposed edge's element.
    edge_element_nodes: Vec<[u32; 4]>,
    nodes: Vec<u32>,
    node_element: Vec<u32>,
    node_material: Vec<u32>,
    /// The (at most two) exposed edges at each candidate node, `NONE` where absent.
    node_edges: Vec<[u32; 2]>,
    /// Candidate index of each element node, `NONE` for nodes off the surface.
    candidate_of: Vec<u32>,
}

impl Surface {
    /// An empty surface.
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds the surface of quadrilaterals `elements` (element-node ids, counter-clockwise)
    /// with junction ids `group` (one per element node; its length is the number of element
    /// nodes) and `element_material` (one per element).
    pub fn build(
        elements: &[[u32; 4]],
        element_material: &[u32],
        group: &[u32],
    ) -> Result<Self, ContactError> {
        if element_material.len() != elements.len() {
            return Err(ContactError::LengthMismatch {
                what: "element_material",
                len: element_material.len(),
                expected: elements.len(),
            });
        }
        let n_nodes = group.len();
        let mut owner = vec![NONE; n_nodes];
        for (e, el) in elements.iter().enumerate() {
            for &a in el {
                if a as usize >= n_nodes {
                    return Err(ContactError::NodeOutOfRange {
                        element: e as u32,
                        node: a,
                        n_nodes,
                    });
                }
                if owner[a as usize] != NONE {
                    return Err(ContactError::SharedNode {
                        node: a,
                        first: owner[a as usize],
                        second: e as u32,
                    });
                }
                owner[a as usize] = e as u32;
            }
        }

        // Every element edge keyed by its junction pair; an edge is covered when the
        // reversed key exists on another element. Sorting keeps this O(n log n) with no
        // hashing (and no hash-order dependence).
        let mut keys: Vec<(u32, u32, u32)> = Vec::with_capacity(4 * elements.len());
        for (e, el) in elements.iter().enumerate() {
            for k in 0..4 {
                let (a, b) = (el[k], el[(k + 1) % 4]);
                keys.push((group[a as usize], group[b as usize], e as u32));
            }
        }
        keys.sort_unstable();
        let covered = |ga: u32, gb: u32, e: u32| -> bool {
            // Entries with key (gb, ga, *) are contiguous.
            let start = keys.partition_point(|&(x, y, _)| (x, y) < (gb, ga));
            keys[start..]
                .iter()
                .take_while(|&&(x, y, _)| (x, y) == (gb, ga))
                .any(|&(_, _, other)| other != e)
        };

        let mut s = Surface {
            candidate_of: vec![NONE; n_nodes],
            ..Self::default()
        };
        for (e, el) in elements.iter().enumerate() {
            for k in 0..4 {
                let (a, b) = (el[k], el[(k + 1) % 4]);
                if !covered(group[a as usize], group[b as usize], e as u32) {
                    s.edges.push(Edge {
                        i: a,
                        j: b,
                        element: e as u32,
                        local: k as u8,
                    });
                    s.edge_material.push(element_material[e]);
                    s.edge_element_nodes.push(*el);
                    s.candidate_of[a as usize] = 0;
                    s.candidate_of[b as usize] = 0;
                }
            }
        }
        for n in 0..n_nodes {
            if s.candidate_of[n] != NONE {
                s.candidate_of[n] = s.nodes.len() as u32;
                s.nodes.push(n as u32);
                let e = owner[n];
                s.node_element.push(e);
                s.node_material.push(element_material[e as usize]);
            }
        }
        s.node_edges = vec![[NONE; 2]; s.nodes.len()];
        for (idx, edge) in s.edges.iter().enumerate() {
            for n in [edge.i, edge.j] {
                let slot = &mut s.node_edges[s.candidate_of[n as usize] as usize];
                // A quad corner has exactly two element edges, so two slots suffice.
                if slot[0] == NONE {
                    slot[0] = idx as u32;
                } else {
                    slot[1] = idx as u32;
                }
            }
        }
        Ok(s)
    }

    /// Exposed edges, in (element, local) order.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// The element nodes (counter-clockwise) of the element owning exposed edge `e`.
    pub fn edge_element_nodes(&self, e: u32) -> &[u32; 4] {
        &self.edge_element_nodes[e as usize]
    }

    /// Candidate nodes (element nodes on exposed edges), ascending.
    pub fn nodes(&self) -> &[u32] {
        &self.nodes
    }

    /// Number of element nodes the surface was built for.
    pub fn n_element_nodes(&self) -> usize {
        self.candidate_of.len()
    }

    /// Candidate index of element node `node`, if it lies on the surface.
    pub fn candidate_index(&self, node: u32) -> Option<u32> {
        self.candidate_of
            .get(node as usize)
            .copied()
            .filter(|&c| c != NONE)
    }

    /// Element owning candidate `c`.
    pub fn node_element(&self, c: u32) -> u32 {
        self.node_element[c as usize]
    }

    /// Material of the element owning candidate `c`.
    pub fn node_material(&self, c: u32) -> u32 {
        self.node_material[c as usize]
    }

    /// Material of the element owning edge `e`.
    pub fn edge_material(&self, e: u32) -> u32 {
        self.edge_material[e as usize]
    }

    /// Material of the element owning each exposed edge, in edge order.
    pub(crate) fn edge_materials(&self) -> &[u32] {
        &self.edge_material
    }

    /// The (at most two) exposed edges at candidate `c`, `NONE` where absent.
    pub(crate) fn node_edge_ids(&self, c: u32) -> [u32; 2] {
        self.node_edges[c as usize]
    }

    /// Tributary length [m] of candidate `c` at positions `x`: half the summed length of
    /// its exposed edges. This is the `l` of the cohesion term `c_j * l` in the Coulomb
    /// limit: the share of the joint length that the node stands for.
    pub fn tributary_length(&self, c: u32, x: &[[f64; 2]]) -> f64 {
        let mut l = 0.0;
        for e in self.node_edges[c as usize] {
            if e != NONE {
                let edge = &self.edges[e as usize];
                let (a, b) = (x[edge.i as usize], x[edge.j as usize]);
                // `sqrt` of the sum of squares, not `hypot` (several times slower, and its
                // overflow safety is moot for mesh coordinates).
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                l += 0.5 * (dx * dx + dy * dy).sqrt();
            }
        }
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2x2 patch of unit quads in element-node storage: element `e` owns 4e..4e+3,
    /// counter-clockwise from its lower-left corner; returns (elements, mesh point of each
    /// element node) with mesh points numbered on the 3x3 grid.
    fn patch() -> (Vec<[u32; 4]>, Vec<u32>) {
        let mut elements = Vec::new();
        let mut point = Vec::new();
        for ey in 0..2u32 {
            for ex in 0..2u32 {
                let e = elements.len() as u32;
                elements.push([4 * e, 4 * e + 1, 4 * e + 2, 4 * e + 3]);
                for (dx, dy) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                    point.push((ey + dy) * 3 + ex + dx);
                }
            }
        }
        (elements, point)
    }

    #[test]
    fn joined_patch_exposes_only_its_boundary() {
        let (elements, group) = patch();
        let s = Surface::build(&elements, &[0; 4], &group).unwrap();
        assert_eq!(s.edges().len(), 8);
        // Every element node except the four at the centre lies on the boundary.
        assert_eq!(s.nodes().len(), 12);
        for e in s.edges() {
            // Boundary edges have both ends on the outer ring (not the centre point 4).
            assert_ne!(group[e.i as usize], 4);
            assert_ne!(group[e.j as usize], 4);
        }
    }

    #[test]
    fn separating_the_centre_exposes_the_interior_edges() {
        let (elements, point) = patch();
        let mut group = point.clone();
        // Full separation of the centre point: its four element nodes get own groups.
        let mut next = 100;
        for g in group.iter_mut() {
            if *g == 4 {
                *g = next;
                next += 1;
            }
        }
        let s = Surface::build(&elements, &[0; 4], &group).unwrap();
        // 8 boundary edges + the 8 element edges touching the centre (4 interior mesh
        // edges, each seen from both sides).
        assert_eq!(s.edges().len(), 16);
        assert_eq!(s.nodes().len(), 16);
        let touching_centre = s
            .edges()
            .iter()
            .filter(|e| group[e.i as usize] >= 100 || group[e.j as usize] >= 100)
            .count();
        assert_eq!(touching_centre, 8);
        // Tributary length of a centre node: two exposed unit edges.
        let c = s.candidate_index(2).unwrap(); // element 0's upper-right corner
        let x: Vec<[f64; 2]> = point
            .iter()
            .map(|&p| [(p % 3) as f64, (p / 3) as f64])
            .collect();
        assert_eq!(s.tributary_length(c, &x), 1.0);
    }

    #[test]
    fn connectivity_errors_name_the_entity() {
        let (mut elements, group) = patch();
        elements[3][2] = 1;
        assert_eq!(
            Surface::build(&elements, &[0; 4], &group).unwrap_err(),
            ContactError::SharedNode {
                node: 1,
                first: 0,
                second: 3
            }
        );
        elements[3][2] = 99;
        assert!(matches!(
            Surface::build(&elements, &[0; 4], &group),
            Err(ContactError::NodeOutOfRange {
                element: 3,
                node: 99,
                ..
            })
        ));
    }
}
