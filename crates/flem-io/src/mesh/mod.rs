//! Structured quadrilateral meshes with named sets.
//!
//! A [`Mesh`] is built from one or more [`Region`]s (rectangles, mapped four-sided
//! regions with straight or circular sides, ring sectors, each with uniform or graded
//! divisions; see [`generate()`]); regions that touch are joined by merging coincident points
//! ([`join`]). A mesh can also be read from a Gmsh `.msh` 4.1 file ([`read_gmsh`], module
//! [`gmsh`]), its physical groups becoming named sets. Every mesh carries named sets of
//! points, edges and elements: the automatic ones listed on [`Mesh`], plus user
//! selections ([`NodeSelector`], [`EdgeSelector`], [`ElementSelector`]).
//!
//! This module is independent of the solver's types: ids are plain `u32` indices.

mod arc;
mod check;
mod error;
mod generate;
pub mod gmsh;
mod grading;
mod merge;
mod on_line;
mod sets;
mod shape;

use std::collections::BTreeMap;

pub use check::check_elements;
pub use error::{ElementFault, MeshError, SetKind};
pub use generate::{generate, quad, rectangle, Region};
pub use gmsh::{parse_gmsh, read_gmsh, GmshError, GmshMesh, PhysicalGroup};
pub(crate) use grading::check_ratio;
pub use merge::{join, MERGE_TOLERANCE};
pub use on_line::{edges_on_segment, LineFault};
pub use sets::{EdgeSelector, ElementSelector, NodeSelector, BOX_TOLERANCE};
pub use shape::{Shape, RING_SECTOR_SIDE_NAMES};

/// Names of the sets that [`join`] computes for the whole mesh (and removes from its parts).
///
/// Node sets `all` and `boundary`, element set `all`, edge set `boundary`, and, when the
/// mesh has a single region, node and edge sets `left`, `right`, `bottom`, `top`.
pub const GLOBAL_SET_NAMES: [&str; 6] = ["all", "boundary", "left", "right", "bottom", "top"];

/// The four sides of a region, in the order of the local edges of its elements.
///
/// Side `k` runs from region corner `k` to corner `k + 1` (mod 4); for a rectangle these
/// are bottom, right, top, left.
pub const SIDE_NAMES: [&str; 4] = ["bottom", "right", "top", "left"];

/// A 2D mesh of four-node quadrilaterals with named sets.
///
/// Automatic sets (created by the generators and by [`join`]):
///
/// | name | node set | edge set | element set |
/// |------|----------|----------|-------------|
/// | `<region>` | | | elements of the region |
/// | `<region>.bottom` / `.right` / `.top` / `.left` | points on that side | element edges on that side | |
/// | `all` | every point | | every element |
/// | `boundary` | points on the global boundary | edges of exactly one element | |
/// | `bottom`, `right`, `top`, `left` (single region only) | as `<region>.*` | as `<region>.*` | |
///
/// The `<region>.*` edge sets keep edges that became interior when regions were joined
/// (so the interface between two regions can be selected); `boundary` does not.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Mesh points (junctions), metres.
    pub points: Vec<[f64; 2]>,
    /// Element corners as point ids, counter-clockwise.
    pub elements: Vec<[u32; 4]>,
    /// Per element: index into the scenario's materials.
    pub element_material: Vec<u32>,
    /// Per element: index into [`Mesh::regions`].
    pub element_region: Vec<u32>,
    /// Region names, indexed by [`Mesh::element_region`].
    pub regions: Vec<String>,
    /// Named point sets: sorted, unique point ids.
    pub node_sets: BTreeMap<String, Vec<u32>>,
    /// Named edge sets: `(element, local edge k)`, edge `k` running from corner `k` to
    /// corner `k + 1` (mod 4); sorted, unique.
    pub edge_sets: BTreeMap<String, Vec<(u32, u8)>>,
    /// Named element sets: sorted, unique element ids.
    pub element_sets: BTreeMap<String, Vec<u32>>,
}

impl Mesh {
    /// Number of points.
    pub fn num_points(&self) -> usize {
        self.points.len()
    }

    /// Number of elements.
    pub fn num_elements(&self) -> usize {
        self.elements.len()
    }

    /// Bounding box `[xmin, ymin, xmax, ymax]` of the points (all zeros when empty).
    pub fn bounding_box(&self) -> [f64; 4] {
        bounding_box(&self.points)
    }

    /// Length of the bounding box diagonal, metres.
    pub fn diagonal(&self) -> f64 {
        let b = self.bounding_box();
        (b[2] - b[0]).hypot(b[3] - b[1])
    }

    /// Corner coordinates of element `e`, counter-clockwise.
    pub fn element_corners(&self, e: u32) -> [[f64; 2]; 4] {
        self.elements[e as usize].map(|p| self.points[p as usize])
    }

    /// Signed area of element `e` (positive for counter-clockwise corners), m².
    pub fn element_area(&self, e: u32) -> f64 {
        polygon_area(&self.element_corners(e))
    }

    /// Centroid of element `e` (mean of its corners).
    pub fn element_centroid(&self, e: u32) -> [f64; 2] {
        let c = self.element_corners(e);
        [
            0.25 * (c[0][0] + c[1][0] + c[2][0] + c[3][0]),
            0.25 * (c[0][1] + c[1][1] + c[2][1] + c[3][1]),
        ]
    }

    /// End points `(from, to)` of local edge `k` of element `e` (counter-clockwise).
    pub fn edge_points(&self, e: u32, k: u8) -> (u32, u32) {
        let el = &self.elements[e as usize];
        (el[k as usize % 4], el[(k as usize + 1) % 4])
    }

    /// Length of the shortest element edge, metres (infinity when there are no elements).
    pub fn min_edge_length(&self) -> f64 {
        let mut min = f64::INFINITY;
        for c in self
            .elements
            .iter()
            .map(|el| el.map(|p| self.points[p as usize]))
        {
            for k in 0..4 {
                min = min.min(distance(c[k], c[(k + 1) % 4]));
            }
        }
        min
    }

    /// Total area of all elements, m².
    pub fn total_area(&self) -> f64 {
        (0..self.elements.len() as u32)
            .map(|e| self.element_area(e))
            .sum()
    }
}

/// Bounding box `[xmin, ymin, xmax, ymax]` of `points` (all zeros when empty).
pub(crate) fn bounding_box(points: &[[f64; 2]]) -> [f64; 4] {
    if points.is_empty() {
        return [0.0; 4];
    }
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    b
}

/// Shoelace signed area of a polygon (positive when counter-clockwise).
pub(crate) fn polygon_area(corners: &[[f64; 2]]) -> f64 {
    let n = corners.len();
    let mut twice = 0.0;
    for i in 0..n {
        let a = corners[i];
        let b = corners[(i + 1) % n];
        twice += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * twice
}

/// Euclidean distance.
pub(crate) fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod generate_tests;
#[cfg(test)]
mod tests;
