//! Narrow phase, METHOD.md eqs. (5)-(15): the local frame of an edge, the touch test, and
//! the incremental force law with its history, run node by node over the candidate pairs.
//!
//! Per node `p` (its candidate pairs are contiguous in the sorted pair list) and step:
//!
//! 1. *Touch*: `p` in the frame of each candidate edge (eq. 5); it touches when
//!    `-tol L <= x' <= L + tol L` and `0 <= y' <= depth_limit` (eq. 6, with the vertex
//!    tolerance `tol`). A *new* contact needs `y' > 0` (a node exactly on the line carries
//!    no force; a contact in progress persists down to `y' = 0`) and `p` inside the edge's
//!    element (`inside_element`). *Reflex vertex*: where two consecutive edges meet
//!    at a vertex that is reflex on the inside (a dent, e.g. a struck face point pushed in
//!    by an impact), the strips over the two edges leave a wedge between their normals at
//!    the vertex that neither covers: a node that has crossed both lines and lies in it
//!    (beyond the end of one edge and before the start of the next, by more than the
//!    tolerance, within `depth_limit` of the vertex) also touches each of the two (that
//!    it is inside the element of, or already in contact with), the contact point clamped
//!    to the vertex. Without this a node driven straight into a dented vertex is missed
//!    while its penetration grows, then caught deep, at `f_n = k_n y'`: energy from
//!    nowhere.
//! 2. *Consecutive edges*: a node near the vertex shared by two consecutive edges (end `j`
//!    of one is joined to, or coincides with, start `i` of the next; coincides: both were
//!    doubled when the surface was made, see `coincident`) may be over both: at
//!    the vertex itself, in the overlap of the two strips on the inside of a convex vertex,
//!    or in the gap of a reflex one. It is pushed through one of them only (resolved with
//!    step 4, same priority). This is what stops a node from being pushed twice as it
//!    crosses a vertex, or as it sits at a face point of a struck face that bulges.
//! 3. *Handover*: a pair that was in contact and now lies beyond one end of its edge
//!    (`x' < -tol L` or `x' > L + tol L`) and does not touch it (no reflex gap) hands its
//!    history `(f_n, f_s)` to the new pair on the consecutive edge at that end, if `p`
//!    touches it. History is carried as local scalars (normal stays normal, shear stays
//!    shear), so a node sliding along collinear edges keeps exactly its force, and around a
//!    convex corner the force follows the surface.
//! 4. *One face per element*: a node inside an element near a corner lies within the depth
//!    limit of two of its edges; it is pushed out through one only. Steps 2 and 4 together:
//!    the touching pairs are taken in priority order (history, own or handed over, first;
//!    then least penetration `y'`; then edge order) and each is kept unless its edge is of
//!    the same element as, or consecutive to, the edge of a pair kept already. Different
//!    elements that are not consecutive each keep their own contact (a node in a concave
//!    corner between two bodies is pushed by both). History outranks depth only by a
//!    quarter of the depth limit: a pair with history is ranked by `y' - depth_limit/4`.
//!    History first keeps a node sliding along a face on it as it nears a corner where a
//!    flush (separated) neighbour covers the element's other face, which is then nearer;
//!    the allowance ends it for a node driven deep *along* one face after it entered
//!    through the other at a corner (the paper's node `c`, pushed into the lower
//!    element's side just below its top corner, went 1 cm deep through that side with
//!    plain history first): it is then pushed out through the nearer face.
//! 5. *Law*: `du_c = du_p - ((1 - w) du_i + w du_j)` with `w = x'/L` (eqs. 7-8), turned to
//!    the frame; `f_n += k_n du_n`, `f_s += k_s du_s` (eq. 9). A pair seen for the first
//!    time (no history, none handed over) starts from `f_n = k_n y'`, `f_s = 0`: for a node
//!    that entered during this step that is exactly what the incremental law gives from the
//!    moment of entry, and it keeps the law sound for pairs that appear already penetrated
//!    (after a separation, a restart, or a refresh after a large step).
//! 6. *No tension*: `f_n < 0` breaks the contact: no force, history dropped.
//! 7. *Coulomb*: `|f_s| <= f_n tan(phi) + c l` with `l` the node's tributary length; the
//!    clipped value is what the history keeps (sliding).
//! 8. *Damping*: a normal dashpot `2 zeta sqrt(k_n m_eff) du_n / dt`, `m_eff` the reduced
//!    mass of `p` and the edge mass interpolated at the contact point, added to the spring
//!    force but not to the history; the applied normal force `f_n + f_d` is clipped at zero
//!    (a fast-opening contact pushes nothing but is not broken while the spring is
//!    compressed).
//!
//! The force on the edge at the contact point is `F = f_s t + f_N n` (`t` along `x'`, `n`
//! along `y'`, eq. 10); `j` takes `w F`, `i` takes `F - w F` (eqs. 11-12) and `p` takes
//! `-F` (eqs. 13-15): `p` is pushed back out of the element (towards `-y'`) and the pair's
//! forces sum to zero to round-off.
//!
//! Three parts:
//! - [`law`]: each equation and rule above as a safe scalar function (the reference a
//!   reviewer checks against METHOD.md);
//! - `kernel`: the fast narrow phase built from them, behind one entry point
//!   (`kernel::narrow_chunk`, with `kernel::scatter` for the waves), holding every
//!   `unsafe` site of the crate under one note of its invariants;
//! - `reference` (tests only): a plain narrow phase built from the law alone, which the
//!   kernel is tested against on shaken separated grids.
//!
//! The edge table ([`edge_table`]) is the step's record of each exposed edge that both
//! read.

pub(crate) mod edge_table;
pub(crate) mod kernel;
pub(crate) mod law;
#[cfg(test)]
pub(crate) mod reference;

use crate::params::Law;
use crate::{ContactRecord, Edge, Surface};
use edge_table::EdgeGeom;

pub use law::{to_edge_frame, LocalPoint};

/// Pair flag: touching this step (after the vertex rule) and not broken: carries force.
pub(crate) const TOUCH: u16 = 1;
/// Pair flag: has history (was in contact at the end of the last processed step).
pub(crate) const ACTIVE: u16 = 2;
/// Pair flag: shear force at the Coulomb limit this step.
pub(crate) const SLIDING: u16 = 4;
/// Pair flag: pulled apart this step (the normal spring force went negative).
pub(crate) const BROKEN: u16 = 8;
/// Pair flag: received its history from the consecutive edge this step.
pub(crate) const HANDED: u16 = 16;
/// Pair flag: gave its history to the consecutive edge this step.
pub(crate) const DONATED: u16 = 32;
/// Pair flag (transient, within one step): `p` has crossed the edge's line but lies
/// beyond one of its ends by more than the vertex tolerance, within `depth_limit` of that
/// end vertex (`law::Touch::Beyond`).
pub(crate) const OUT: u16 = 64;
/// Pair flag (transient, with `OUT`): the end `p` lies beyond is `j` (without it, `i`).
pub(crate) const OUT_J: u16 = 128;

/// One candidate (node, edge) pair with its contact history: 24 bytes a pair, the node
/// kept once per run of its pairs (the pair list is the largest stream the narrow phase
/// reads).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Pair {
    /// Index into the surface's exposed edges.
    pub edge: u32,
    /// Normal spring force [N/m] (history; >= 0).
    pub f_n: f64,
    /// Shear force [N/m] along `x'` (history; positive when `p` has moved towards `j`
    /// relative to the edge, and then the force on `p` points towards `i`).
    pub f_s: f64,
    /// `TOUCH | ACTIVE | ...`.
    pub flags: u16,
}

impl Pair {
    /// The history the law continues from, its own or handed over (`None` for a pair
    /// seen for the first time).
    #[inline(always)]
    pub fn history(&self) -> Option<(f64, f64)> {
        (self.flags & (ACTIVE | HANDED) != 0).then_some((self.f_n, self.f_s))
    }
}

/// The element node whose pairs a run holds, and its index among the surface's candidate
/// nodes (both known when the pair list is made).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NodeOfRun {
    pub node: u32,
    pub cand: u32,
}

/// Everything the narrow phase of a step reads.
pub(crate) struct StepInput<'a> {
    pub x: &'a [[f64; 2]],
    pub du: &'a [[f64; 2]],
    pub mass: &'a [f64],
    pub group: &'a [u32],
    /// Per element node: doubled (see `coincident`).
    pub doubled: &'a [bool],
    /// `1 / dt` (the dashpot), zero where the step's `dt` is not positive.
    pub inv_dt: f64,
    pub surface: &'a Surface,
    pub geom: &'a [EdgeGeom],
    /// Row by node material, column by edge column (material or joint, see
    /// `ContactConfig::column_params`).
    pub laws: &'a [Law],
    pub n_columns: usize,
    pub depth_limit: f64,
    pub vertex_tolerance: f64,
    /// Some law has cohesion (the force law then needs the nodes' tributary lengths).
    pub any_cohesion: bool,
}

impl StepInput<'_> {
    /// The law between a node of material `node_material` and the edge `g` (its joint's
    /// where it lies on a joint).
    #[inline(always)]
    pub fn law(&self, node_material: u32, g: &EdgeGeom) -> &Law {
        &self.laws[node_material as usize * self.n_columns + g.column as usize]
    }

    /// Whether element nodes `a` and `b` are the same surface vertex ([`law::one_vertex`]).
    #[inline]
    pub fn same_vertex(&self, a: u32, b: u32, tol: f64) -> bool {
        let (a, b) = (a as usize, b as usize);
        law::one_vertex(
            (self.group[a], self.doubled[a]),
            (self.group[b], self.doubled[b]),
            || (self.x[a], self.x[b], tol),
        )
    }
}

/// One contact of a step as the force sums take it: kept (56 bytes) only by the waves,
/// for their scatter.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Contact {
    /// Element node `p`.
    pub node: u32,
    /// The edge's nodes `i`, `j` (so that the scatter reads no edge record).
    pub ends: [u32; 2],
    /// Weight of `j` at the contact point, `x'/L` clamped to `[0, 1]`.
    pub w: f64,
    /// The edge's unit direction `(c, s)`.
    pub dir: [f64; 2],
    /// Applied normal force (spring and dashpot, >= 0) [N/m].
    pub normal_force: f64,
    /// Shear force along the edge [N/m].
    pub shear_force: f64,
}

/// What a contact's record needs beyond its pair, its node and the step's edge table,
/// kept by the narrow phase of a step whose records are wanted: 24 bytes a contact (the
/// contacts are the pairs left `ACTIVE`, in pair order).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContactNote {
    /// Weight of `j` at the contact point, `x'/L` clamped to `[0, 1]`.
    pub w: f64,
    /// Penetration `y'` [m].
    pub penetration: f64,
    /// Applied normal force (spring and dashpot, >= 0) [N/m].
    pub normal_force: f64,
}

/// The record of the contact of pair `pr` of node `node` (a pair left `ACTIVE` by the
/// step) with its note, from `edges` and the step's edge table `geom`.
pub(crate) fn record_of_pair(
    node: u32,
    pr: &Pair,
    note: &ContactNote,
    edges: &[Edge],
    geom: &[EdgeGeom],
) -> ContactRecord {
    let (e, g) = (&edges[pr.edge as usize], &geom[pr.edge as usize]);
    let [c, s] = g.dir;
    ContactRecord {
        node,
        edge: pr.edge,
        element: e.element,
        local: e.local,
        point: g.at(note.w * g.length),
        normal: [-s, c],
        penetration: note.penetration,
        normal_force: note.normal_force,
        shear_force: pr.f_s,
        sliding: pr.flags & SLIDING != 0,
    }
}

/// What the narrow phase of one chunk of pairs produces: its contacts in pair order (for
/// the waves' scatter), their notes (for the records) and counters.
#[derive(Debug, Clone, Default)]
pub(crate) struct ChunkOut {
    pub contacts: Vec<Contact>,
    pub notes: Vec<ContactNote>,
    pub counts: Counts,
}

impl ChunkOut {
    /// Empties it for the next step (keeping the memory).
    pub fn clear(&mut self) {
        self.contacts.clear();
        self.notes.clear();
        self.counts = Counts::default();
    }
}

/// The counters of one chunk's narrow phase (a local of the chunk's loop while it runs,
/// so that they stay in registers: beside the output's vectors, whose growth takes their
/// address, they were stored and read back at every contact).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Counts {
    /// Contacts made (kept in `contacts` or not).
    pub n_contacts: usize,
    pub broken: usize,
    pub handovers: usize,
    /// Contacts at the Coulomb limit.
    pub sliding: usize,
    /// Largest penetration among the contacts [m] (0 without any).
    pub max_penetration: f64,
}

/// One node of a chunk of the pair list: its pairs end before `end` (they start where the
/// previous node's end).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NodeRun {
    pub node: NodeOfRun,
    pub end: u32,
}

/// The runs of a chunk whose nodes are `nodes`: each node with the range of its pairs.
pub(crate) fn runs(
    nodes: &[NodeRun],
) -> impl Iterator<Item = (NodeOfRun, std::ops::Range<usize>)> + '_ {
    let mut start = 0;
    nodes.iter().map(move |r| {
        let run = start..r.end as usize;
        start = run.end;
        (r.node, run)
    })
}
