//! # flem-contact: edge-to-node contact for FLEM-DEM (METHOD.md section 4)
//!
//! Works on plain slices (positions, displacement increments, masses and junction ids per
//! element node; quadrilateral connectivity) and knows nothing of flem-core's types, as
//! parry knows nothing of rapier: flem-core adapts its sets to it.
//!
//! Units SI, per unit thickness (plane strain): forces in N/m, stiffnesses in N/m per m
//! (Pa). Elements are counter-clockwise, so an edge's element lies on its left (`y' > 0`);
//! a node with `y' > 0` has penetrated. Contact forces push the node back out (towards
//! `-y'`) and the edge the other way; they are *added* to the caller's force array.
//!
//! Stages, each in its module:
//! - [`Surface`] (`surface`): exposed edges (initial boundary, and element edges whose
//!   junctions are no longer joined at both ends) and candidate nodes; rebuilt after each
//!   separation event.
//! - [`BroadPhase`] (`broad`): parry2d `Bvh` trees over edge and node boxes traversed against
//!   each other; Verlet skin, so the pair list is rebuilt only when something moved more than
//!   half the margin.
//! - narrow phase (`narrow`): local frame (eq. 5), touch test (eq. 6), incremental force
//!   law (eqs. 7-15) with no tension, Coulomb limit, optional normal dashpot, reflex-vertex
//!   gap, one of two consecutive edges (vertex rule), one face per element
//!   and history handover between consecutive edges: the law (`narrow::law`, one
//!   function per equation), the fast kernel built from it (`narrow::kernel`) and a plain
//!   reference the kernel is tested against.
//! - schedule (`schedule`): the pair list in chunks, coloured so that chunks of one
//!   colour write disjoint force entries, and the order they run in.
//! - [`HistoryEntry`] (`history`): the contact history keyed by (node, element, local edge).
//! - [`ContactParams`], [`ContactConfig`] (`params`): law parameters per material pair.
//! - [`ContactSystem`] (`system`): owns all of it; `update_topology` and `compute` are the
//!   two calls the time step makes.
//!
//! Results are bitwise identical for any number of threads: pairs are processed per node
//! (each writes only its own pairs), and each force entry receives its terms in an order
//! fixed by the pair list: the list's blocks of chunks are coloured at each refresh so
//! that blocks of one colour (run in parallel) write disjoint entries, and the colours
//! run one after another; a list that colours badly is summed sequentially in sorted
//! pair order instead.

mod broad;
mod coincident;
mod error;
mod history;
mod narrow;
mod params;
mod schedule;
mod surface;
mod system;

pub use broad::BroadPhase;
pub use error::ContactError;
pub use flem_par::Par;
pub use history::HistoryEntry;
pub use narrow::{to_edge_frame, LocalPoint};
pub use params::{ContactConfig, ContactParams, NO_JOINT};
pub use surface::{Edge, Surface};
pub use system::{ContactRecord, ContactStats, ContactSystem};

/// The larger of a running maximum `m` (never NaN: it starts at zero) and a value `d`,
/// a NaN `d` passed over as `f64::max` passes it, in one comparison: `f64::max` also
/// orders a NaN `m`, two more instructions, in loops that run every step (the skin
/// check over the candidate nodes, the largest penetration over the contacts).
#[inline(always)]
pub(crate) fn larger(m: f64, d: f64) -> f64 {
    if d > m {
        d
    } else {
        m
    }
}
