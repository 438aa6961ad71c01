//! The crate's error type: one enum, each variant naming the offending entity.

/// What can go wrong when configuring or feeding the contact system.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContactError {
    /// A scalar parameter is out of its admissible range.
    #[error("contact parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// The material-pair table does not have `n_materials^2` entries.
    #[error("contact parameter table has {len} entries, expected {expected} ({n_materials} materials squared)")]
    TableSize {
        /// Entries given.
        len: usize,
        /// Entries expected.
        expected: usize,
        /// Number of materials.
        n_materials: usize,
    },
    /// More materials than an edge's record holds (16 bits).
    #[error(
        "the contact parameter table has {n_materials} materials; at most {max} are supported: \
         number the materials that meet in contact from 0"
    )]
    TooManyMaterials {
        /// Number of materials.
        n_materials: usize,
        /// The most supported.
        max: usize,
    },
    /// An element refers to an element node outside `0..n_nodes`.
    #[error(
        "element {element} refers to element node {node}, but only {n_nodes} element nodes exist"
    )]
    NodeOutOfRange {
        /// Element.
        element: u32,
        /// The bad node id.
        node: u32,
        /// Number of element nodes (length of `group`).
        n_nodes: usize,
    },
    /// An element node appears twice in the connectivity (element-node storage gives each
    /// element its own corner nodes).
    #[error("element node {node} appears in element {first} and again in element {second}")]
    SharedNode {
        /// The node.
        node: u32,
        /// First element that lists it.
        first: u32,
        /// Second element that lists it.
        second: u32,
    },
    /// An element's material index is outside the parameter table.
    #[error("element {element} has material {material}, but the contact table has {n_materials} materials")]
    MaterialOutOfRange {
        /// Element.
        element: u32,
        /// Its material.
        material: u32,
        /// Materials in the table.
        n_materials: usize,
    },
    /// A slice passed in has the wrong length.
    #[error("`{what}` has {len} entries, expected {expected}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The expected length.
        expected: usize,
    },
    /// `compute` was called before any `update_topology`.
    #[error("contact system used before `update_topology`")]
    NoTopology,
    /// A node has more broad-phase candidate pairs than the narrow phase takes.
    #[error(
        "element node {node} has {pairs} candidate contact pairs at a refresh of the pair \
         list, more than the {max} the narrow phase takes: lower the contact `margin` (the \
         broad phase's skin), or look for crushed elements around that node"
    )]
    TooManyCandidates {
        /// The element node.
        node: u32,
        /// Its candidate pairs.
        pairs: usize,
        /// The most a node may have.
        max: usize,
    },
}
