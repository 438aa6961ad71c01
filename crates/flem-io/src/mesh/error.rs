//! Errors of mesh generation, joining and set selection.

use std::fmt;

/// The three kinds of named sets a [`Mesh`](super::Mesh) holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SetKind {
    /// A set of mesh points.
    Node,
    /// A set of element edges `(element, local edge)`.
    Edge,
    /// A set of elements.
    Element,
}

impl fmt::Display for SetKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SetKind::Node => "node",
            SetKind::Edge => "edge",
            SetKind::Element => "element",
        })
    }
}

/// Why an element was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementFault {
    /// Zero (or numerically zero) area, or two corners on top of each other.
    Degenerate,
    /// Negative signed area: corners are clockwise.
    Inverted,
    /// Positive area but one interior angle is 180 degrees or more.
    NonConvex,
}

impl fmt::Display for ElementFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ElementFault::Degenerate => "degenerate (zero area)",
            ElementFault::Inverted => "inverted (corners clockwise, negative area)",
            ElementFault::NonConvex => "not convex",
        })
    }
}

/// Everything that can go wrong while building a [`Mesh`](super::Mesh).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A region description is unusable (bad name, zero divisions, zero size, ...).
    #[error("region `{region}`: {message}")]
    InvalidRegion {
        /// Region name.
        region: String,
        /// What is wrong.
        message: String,
    },
    /// An element has zero or negative area, or is not convex.
    #[error(
        "element {element} of region `{region}` is {fault}: corners {}",
        fmt_points(corners)
    )]
    InvalidElement {
        /// Element id (in the mesh being built).
        element: u32,
        /// Name of the region it belongs to.
        region: String,
        /// Its corner coordinates, in element order.
        corners: [[f64; 2]; 4],
        /// The defect.
        fault: ElementFault,
    },
    /// Two regions do not conform: a point of one lies inside a boundary edge of the other.
    #[error(
        "regions `{point_region}` and `{edge_region}` do not conform: the point ({}, {}) of \
         `{point_region}` lies inside a boundary edge of `{edge_region}` (a hanging node); \
         give both regions matching divisions along their shared side",
        point[0], point[1]
    )]
    HangingNode {
        /// The offending point.
        point: [f64; 2],
        /// Region that owns the point.
        point_region: String,
        /// Region whose boundary edge contains the point.
        edge_region: String,
    },
    /// A set of this kind and name already exists.
    #[error("{kind} set `{name}` already exists")]
    DuplicateSet {
        /// Set kind.
        kind: SetKind,
        /// Set name.
        name: String,
    },
    /// A set refers to a set that does not exist.
    #[error("unknown {kind} set `{name}`")]
    UnknownSet {
        /// Set kind.
        kind: SetKind,
        /// The missing name.
        name: String,
    },
    /// A selection selected nothing.
    #[error(
        "{kind} set `{name}` is empty: {reason}; the mesh spans x = {} .. {}, y = {} .. {}",
        bbox[0], bbox[2], bbox[1], bbox[3]
    )]
    EmptySet {
        /// Set kind.
        kind: SetKind,
        /// Set name.
        name: String,
        /// Which selection came out empty, and a guess why.
        reason: String,
        /// Mesh bounding box `[xmin, ymin, xmax, ymax]`.
        bbox: [f64; 4],
    },
    /// A `point` selection is too far from every mesh point.
    #[error(
        "node set `{name}`: no mesh point near ({}, {}); the nearest is ({}, {}) at distance \
         {distance}, more than the tolerance {tolerance} (half the smallest element edge); \
         the mesh spans x = {} .. {}, y = {} .. {}",
        point[0], point[1], nearest[0], nearest[1], bbox[0], bbox[2], bbox[1], bbox[3]
    )]
    PointTooFar {
        /// Set name.
        name: String,
        /// The requested point.
        point: [f64; 2],
        /// The nearest mesh point.
        nearest: [f64; 2],
        /// Distance to it.
        distance: f64,
        /// The allowed distance.
        tolerance: f64,
        /// Mesh bounding box `[xmin, ymin, xmax, ymax]`.
        bbox: [f64; 4],
    },
    /// A selection box with `min > max` or non-finite values.
    #[error(
        "{kind} set `{name}`: invalid box [{}, {}, {}, {}] (expected [xmin, ymin, xmax, ymax] \
         with xmin <= xmax and ymin <= ymax)",
        bbox[0], bbox[1], bbox[2], bbox[3]
    )]
    InvalidBox {
        /// Set kind.
        kind: SetKind,
        /// Set name.
        name: String,
        /// The box as given.
        bbox: [f64; 4],
    },
}

fn fmt_points(points: &[[f64; 2]]) -> String {
    let parts: Vec<String> = points
        .iter()
        .map(|p| format!("({}, {})", p[0], p[1]))
        .collect();
    parts.join(", ")
}
