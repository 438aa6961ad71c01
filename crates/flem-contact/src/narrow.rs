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

use std::marker::PhantomData;

use crate::params::Law;
use crate::{ContactRecord, Edge, Surface};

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
        self.touches_within(depth_limit, 0.0)
    }

    /// Eq. (6) with the range along the edge widened by `along_tol` [m] at both ends
    /// (`-tol <= x' <= L + tol`): the test the narrow phase applies, with
    /// `along_tol = vertex_tolerance * L`.
    pub fn touches_within(&self, depth_limit: f64, along_tol: f64) -> bool {
        self.along >= -along_tol
            && self.along <= self.length + along_tol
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

/// One candidate (node, edge) pair with its contact history: 24 bytes a pair, the
/// node kept once per run of its pairs (the pair list is the largest stream the narrow
/// phase reads, and the hot touch test reads the edge's geometry from the per-step
/// [`EdgeGeom`] table).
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

/// One exposed edge at the current positions, made once per step (in parallel for large
/// surfaces): its geometry, start point `x_i`, the unit direction `(x_j - x_i) / L`, the
/// length `L` and `1 / L`, so that no pair needs a square root or a division, and the
/// touch test forms the node's frame coordinates `x'`, `y'` directly (from the edge
/// vector it formed `x' L` and `y' L`, and compared their squares with `L^2` and the depth
/// limit's square: 5% more instructions in the narrow phase, by cachegrind on the bench's
/// grid); and what the conflict rule and the force law ask of the
/// edge (its element, the junctions of its ends and whether they are doubled, its
/// material). 64 bytes, one cache
/// line: the touch test, the conflict table and the reflex-vertex test of a pair read
/// this record only (the conflict table used to gather the edge, its ends' groups and
/// positions from four other arrays, for each of the about four touching pairs of a
/// node), and the law this one, the edge's ends and their entries of the per-node arrays
/// (see [`edge_geometry`]).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct EdgeGeom {
    /// `x_i` [m].
    pub xi: [f64; 2],
    /// The unit direction `(c, s)` from `i` to `j`, `(x_j - x_i) / L` (as `(x_j - x_i)`
    /// times `1 / L`).
    pub dir: [f64; 2],
    /// `L` [m].
    pub length: f64,
    /// `1 / L` [1/m].
    pub inv_length: f64,
    /// Owning element.
    pub element: u32,
    /// Junction (group) of `i`.
    pub group_i: u32,
    /// Junction (group) of `j`.
    pub group_j: u32,
    /// Material of the owning element (a `u16`, so that the doubled bits fit the line:
    /// `ContactConfig::new` refuses more materials).
    pub material: u16,
    /// Bit 0 (`i`) and bit 1 (`j`): the end is doubled, it coincided with a node of
    /// another junction when the surface was made (see `coincident`); only such ends'
    /// positions are compared by [`meet_at`].
    pub doubled: u16,
}

impl EdgeGeom {
    /// `x_j`, as `x_i + L (c, s)` (within a few roundings of `x_j`: it is compared with a
    /// tolerance only, relative to `L`).
    #[inline]
    pub fn xj(&self) -> [f64; 2] {
        self.at(self.length)
    }

    /// The point at `x'` along the edge, `x_i + x' (c, s)`.
    #[inline(always)]
    pub fn at(&self, along: f64) -> [f64; 2] {
        [
            self.xi[0] + along * self.dir[0],
            self.xi[1] + along * self.dir[1],
        ]
    }

    /// The junction of end `j` (`at_j`) or `i`, and whether it is doubled.
    #[inline(always)]
    fn end(&self, at_j: bool) -> (u32, bool) {
        if at_j {
            (self.group_j, self.doubled & 2 != 0)
        } else {
            (self.group_i, self.doubled & 1 != 0)
        }
    }

    /// The position of end `j` (`at_j`) or `i`.
    #[inline(always)]
    fn end_point(&self, at_j: bool) -> [f64; 2] {
        if at_j {
            self.xj()
        } else {
            self.xi
        }
    }
}

/// Fills the parts of `geom` (one entry per exposed edge) that stay from one topology to
/// the next: each edge's element, material (`material`, per edge, each below
/// `u16::MAX`: `ContactConfig::new` checks), end junctions (`group`, per element node)
/// and doubled bits (`doubled`, per element node, see `coincident`). Made when the
/// surface is, so that the step writes only what moves ([`edge_geometry`]).
pub(crate) fn edge_statics(
    edges: &[Edge],
    material: &[u32],
    group: &[u32],
    doubled: &[bool],
    geom: &mut [EdgeGeom],
) {
    for ((g, e), &m) in geom.iter_mut().zip(edges).zip(material) {
        let (i, j) = (e.i as usize, e.j as usize);
        g.element = e.element;
        g.group_i = group[i];
        g.group_j = group[j];
        g.material = m as u16;
        g.doubled = doubled[i] as u16 | (doubled[j] as u16) << 1;
    }
}

/// Fills the moving parts of `geom` (one entry per exposed edge, its other parts made by
/// [`edge_statics`]) from the positions `x` (per element node).
///
/// Only the geometry: the force law reads its edge's ends' displacement increments and
/// masses from the per-node arrays. A per-step table of them (64 bytes an edge, beside
/// this one) was written whole at every step for the two contacts a node has among its
/// six candidate pairs; without it this pass writes half as much, and on the Intel
/// machine the contact stage ran 8-10% faster (`contact_against_elements`, five runs
/// alternated with the code before: 1.03-1.08 times the element pass by the least
/// batches, against 1.13-1.20; two threads 0.98-1.04 against 1.10-1.14), for 3% more
/// instructions (cachegrind). The AMD machine of earlier sessions measured the law
/// reading the edge record instead of such a table 2-3% slower; not measured again.
pub(crate) fn edge_geometry(edges: &[Edge], x: &[[f64; 2]], geom: &mut [EdgeGeom]) {
    for (g, e) in geom.iter_mut().zip(edges) {
        let (i, j) = (e.i as usize, e.j as usize);
        let (xi, xj) = (x[i], x[j]);
        let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
        // `sqrt` of the sum of squares, as `Surface::tributary_length` forms it.
        let len = (ex * ex + ey * ey).sqrt();
        let inv = 1.0 / len;
        g.xi = xi;
        g.dir = [ex * inv, ey * inv];
        g.length = len;
        g.inv_length = inv;
    }
}

/// Eq. (5) from an edge's [`EdgeGeom`]: `x'` and `y'` as the touch test forms them.
#[inline(always)]
fn frame_of(p: [f64; 2], g: &EdgeGeom) -> LocalPoint {
    let [c, s] = g.dir;
    let (dx, dy) = (p[0] - g.xi[0], p[1] - g.xi[1]);
    LocalPoint {
        along: c * dx + s * dy,
        normal: c * dy - s * dx,
        length: g.length,
    }
}

/// One contact of a step as the narrow phase leaves it for the force law's sums: what
/// [`apply_contact`] needs (kept, 56 bytes, only by the waves, for their scatter; the
/// records are made from the pairs and the [`ContactNote`]s).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Contact {
    /// Element node `p`.
    pub node: u32,
    /// The edge's nodes `i`, `j` (so that the scatter reads no edge record).
    pub ends: [u32; 2],
    /// Weight of `j` at the contact point, `x'/L` clamped to `[0, 1]`.
    pub w: f64,
    /// The edge's unit direction `(c, s)`.
    pub c: f64,
    pub s: f64,
    /// Applied normal force (spring and dashpot, >= 0) [N/m].
    pub normal_force: f64,
    /// Shear force along the edge [N/m].
    pub shear_force: f64,
}

/// What a contact's record needs beyond its pair, its node and the step's edge table,
/// kept by the narrow phase of a step whose records are wanted (on any path): 24 bytes
/// a contact (the pair holds the edge, the shear force and the sliding flag; the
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
/// step) with its note, from `edges` and the step's edge table `geom`: the values the
/// force law made (the unit direction formed as it forms it).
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

/// What the narrow phase of one chunk of pairs produces: its contacts in pair order and
/// counters.
#[derive(Debug, Clone, Default)]
pub(crate) struct ChunkOut {
    /// The contacts, for the scatter (see [`update_node_pairs`]'s `APPLY`).
    pub contacts: Vec<Contact>,
    /// The notes of the contacts, for their records (see [`update_node_pairs`]'s `KEEP`).
    pub notes: Vec<ContactNote>,
    pub counts: Counts,
}

impl ChunkOut {
    /// Empties it for the next step (keeping the memory of the contacts).
    pub fn clear(&mut self) {
        self.contacts.clear();
        self.notes.clear();
        self.counts = Counts::default();
    }
}

/// The counters of one chunk's narrow phase. Kept apart from the [`ChunkOut`] while the
/// chunk runs (a local of the chunk's loop, stored into its output at the end), so that
/// they stay in registers: beside the contacts' vectors, whose growth takes their
/// address, they were stored at every contact and read back (2% of the narrow phase's
/// instructions, by cachegrind on the bench's grid).
#[derive(Debug, Clone, Copy, Default)]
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

/// The contact forces of a step, one entry per element node, as the narrow phase adds
/// into them: the caller's `&mut [[f64; 2]]` as a pointer and a length, which the
/// blocks of chunks of one colour share across threads (see `system::colour_chunks`:
/// their writes go to disjoint entries, so no entry is written by two threads, and each
/// receives its terms in an order that does not depend on the threads).
#[derive(Clone, Copy)]
pub(crate) struct ForceSink<'a> {
    ptr: *mut [f64; 2],
    len: usize,
    _forces: PhantomData<&'a mut [[f64; 2]]>,
}

// SAFETY: a sink is only written through (`apply_contact`), and the sinks written at one
// time on several threads are those of the blocks of one colour, whose writes go to
// disjoint entries (`system::colour_chunks` proves it of the pair list: no two blocks
// of one colour have a node or an edge end in common); in the waves only the scatter,
// on one thread, writes (the narrow phase there adds no force). The borrow it was made
// from outlives every use (`'a`).
#[allow(unsafe_code)]
unsafe impl Send for ForceSink<'_> {}
#[allow(unsafe_code)]
unsafe impl Sync for ForceSink<'_> {}

impl<'a> ForceSink<'a> {
    /// The sink of `force` (borrowed for as long as the sink lives).
    pub fn new(force: &'a mut [[f64; 2]]) -> Self {
        ForceSink {
            ptr: force.as_mut_ptr(),
            len: force.len(),
            _forces: PhantomData,
        }
    }

    /// The address of the first entry (for prefetch hints).
    pub fn as_ptr(&self) -> *const [f64; 2] {
        self.ptr
    }
}

/// Eqs. (10)-(15): the force of contact `ct` into `force`. The force on the edge at the
/// contact point is `F = f_s t + f_N n`; `j` takes `w F`, `i` takes `F - w F` and `p`
/// takes `-F`.
#[inline(always)]
pub(crate) fn apply_contact(force: ForceSink, ct: &Contact) {
    let (p, i, j) = (ct.node as usize, ct.ends[0] as usize, ct.ends[1] as usize);
    let (c, s) = (ct.c, ct.s);
    let (f_s, f_n) = (ct.shear_force, ct.normal_force);
    let f = [f_s * c - f_n * s, f_s * s + f_n * c];
    let fj = [ct.w * f[0], ct.w * f[1]];
    debug_assert!(p < force.len && i < force.len && j < force.len);
    // SAFETY: `p` is a candidate node and `i`, `j` the ends of an exposed edge of the
    // surface that made the pair list, all element nodes of it (`Surface::build` checks
    // every element's nodes against the node count), and the sink holds one entry per
    // element node (`compute` checks the length of the slice it is made from). No other
    // thread writes these entries meanwhile (see `ForceSink`).
    #[allow(unsafe_code)]
    let (fp, fi, fj_) = unsafe { (force.ptr.add(p), force.ptr.add(i), force.ptr.add(j)) };
    for d in 0..2 {
        // SAFETY: as above; the three may be the same entry, so each is written
        // through its pointer in turn, never through two live references.
        #[allow(unsafe_code)]
        unsafe {
            (*fp)[d] -= f[d];
            (*fi)[d] += f[d] - fj[d];
            (*fj_)[d] += fj[d];
        }
    }
}

/// Everything the per-node kernel reads.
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
    pub laws: &'a [Law],
    pub n_materials: usize,
    pub depth_limit: f64,
    pub vertex_tolerance: f64,
    /// Some law has cohesion (the force law then needs the nodes' tributary lengths).
    pub any_cohesion: bool,
}

impl<'a> StepInput<'a> {
    /// The step's geometry record of exposed edge `e`, in the kernel's two hottest reads
    /// (the touch test and the law) without a bounds check.
    ///
    /// Why: the check is two instructions on each of a node's six candidate pairs and its
    /// two contacts; without it the narrow phase runs 1.5% fewer instructions and about
    /// 1.4% faster (cachegrind; eight alternated runs of the bench's grid, 1e5 edges).
    #[inline(always)]
    #[allow(unsafe_code)]
    fn geom_of(&self, e: u32) -> &'a EdgeGeom {
        debug_assert!((e as usize) < self.geom.len());
        // SAFETY: `e` is a pair's edge. Every pair in use was made by the last refresh
        // of the pair list, which indexes the surface's edges with it (checked); the
        // system's `compute` asserts that the tables hold one entry per edge of that
        // surface, and a new surface (`update_topology`) empties the pair list until the
        // next refresh.
        unsafe { self.geom.get_unchecked(e as usize) }
    }

    /// The element nodes `i`, `j` of exposed edge `e`, without a bounds check.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn ends_of(&self, e: u32) -> [u32; 2] {
        let edges = self.surface.edges();
        debug_assert!((e as usize) < edges.len());
        // SAFETY: as in `geom_of`: `e` is an edge of the surface that made the pair list,
        // the surface the step reads.
        let edge = unsafe { edges.get_unchecked(e as usize) };
        [edge.i, edge.j]
    }

    /// The displacement increments and lumped masses of element nodes `ends` (an edge's),
    /// without bounds checks.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn ends_kinematics(&self, ends: [u32; 2]) -> ([[f64; 2]; 2], [f64; 2]) {
        let (i, j) = (ends[0] as usize, ends[1] as usize);
        debug_assert!(i.max(j) < self.du.len() && i.max(j) < self.mass.len());
        // SAFETY: edge ends are element nodes of the surface (`Surface::build` checks
        // every element's nodes against the node count), and `compute` checks that `du`
        // and `mass` hold one entry per element node.
        unsafe {
            (
                [*self.du.get_unchecked(i), *self.du.get_unchecked(j)],
                [*self.mass.get_unchecked(i), *self.mass.get_unchecked(j)],
            )
        }
    }

    /// Position, displacement increment and lumped mass of candidate node `node`, read
    /// once per node without bounds checks (three on every node: 0.4% of the narrow
    /// phase's instructions).
    #[inline(always)]
    #[allow(unsafe_code)]
    fn node_of(&self, node: u32) -> ([f64; 2], [f64; 2], f64) {
        let p = node as usize;
        debug_assert!(p < self.x.len() && p < self.du.len() && p < self.mass.len());
        // SAFETY: `node` is a candidate node of the surface that made the pair list, an
        // element node of it (`Surface::build` checks every element's nodes against the
        // node count), and `compute` checks that `x`, `du` and `mass` hold one entry
        // per element node.
        unsafe {
            (
                *self.x.get_unchecked(p),
                *self.du.get_unchecked(p),
                *self.mass.get_unchecked(p),
            )
        }
    }

    /// The law between materials `row / n_materials` (the node's, as `row =
    /// mat_p * n_materials`) and `mat_e` (the edge's), without a bounds check.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn law_of(&self, row: usize, mat_e: u32) -> &'a Law {
        let k = row + mat_e as usize;
        debug_assert!(k < self.laws.len());
        // SAFETY: both materials are below `n_materials` (`update_topology` checks every
        // element's material, and the surface's edge and node materials are those of
        // their elements), and `laws` holds `n_materials^2` laws.
        unsafe { self.laws.get_unchecked(k) }
    }

    #[inline]
    fn edge(&self, pr: &Pair) -> &Edge {
        &self.surface.edges()[pr.edge as usize]
    }

    /// Node `xp` in the frame of the edge of pair `pr`.
    #[inline]
    fn frame(&self, pr: &Pair, xp: [f64; 2]) -> LocalPoint {
        frame_of(xp, &self.geom[pr.edge as usize])
    }

    /// Whether element nodes `a` and `b` are the same surface vertex ([`one_vertex`]).
    #[inline]
    fn same_vertex(&self, a: u32, b: u32, tol: f64) -> bool {
        let (a, b) = (a as usize, b as usize);
        one_vertex(
            (self.group[a], self.doubled[a]),
            (self.group[b], self.doubled[b]),
            || (self.x[a], self.x[b], tol),
        )
    }
}

/// The rule of a surface vertex, for two element nodes given as (junction, doubled):
/// one junction, or (separated parts) both doubled (see `coincident`) and at one
/// position to within the tolerance in each coordinate. `at` gives the two positions and
/// the tolerance, made only where they are compared.
#[inline(always)]
fn one_vertex(
    (ga, da): (u32, bool),
    (gb, db): (u32, bool),
    at: impl FnOnce() -> ([f64; 2], [f64; 2], f64),
) -> bool {
    ga == gb
        || (da && db && {
            let (pa, pb, tol) = at();
            (pa[0] - pb[0]).abs() <= tol && (pa[1] - pb[1]).abs() <= tol
        })
}

/// Whether `xp` lies inside the (convex, counter-clockwise) element owning exposed edge
/// `edge`, to within `tol` (relative, per edge). A new contact needs it: eq. (6) alone
/// also accepts a node that lies *outside* the element, beyond a convex corner, in the
/// strip perpendicular to a slightly rotated neighbouring edge (a block sliding on a
/// base caught the base nodes passing under its corner so, at a depth of a quarter of
/// an element, and was shot off). A node that has really crossed the edge is inside.
#[inline(always)]
fn inside_element(inp: &StepInput, edge: u32, xp: [f64; 2], tol: f64) -> bool {
    let c = inp.surface.edge_element_nodes(edge);
    (0..4).all(|k| {
        let (xi, xj) = (inp.x[c[k] as usize], inp.x[c[(k + 1) % 4] as usize]);
        let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
        let (dx, dy) = (xp[0] - xi[0], xp[1] - xi[1]);
        // Counter-clockwise: the inside is on the left, cross(e, d) >= 0.
        ex * dy - ey * dx >= -tol * (ex * ex + ey * ey)
    })
}

/// Pair flag (transient, within one step): `p` has crossed the edge's line
/// (`0 < y' <= depth_limit`, `y' >= 0` for a contact in progress) but lies beyond one of
/// its ends by more than the vertex tolerance, within `depth_limit` of that end vertex.
const OUT: u16 = 64;
/// Pair flag (transient, reuses `OUT`'s bit once the gap is resolved): kept by step 4.
const KEPT: u16 = 64;
/// Pair flag (transient, with `OUT`): the end `p` lies beyond is `j` (without it, `i`).
/// The touch test knows it from the sign of `x'`; the reflex-gap test reads it instead of
/// forming the frames of the pairs again.
const OUT_J: u16 = 128;

/// Pair flag (transient): touching by eq. (6), without history, and not yet checked to lie
/// inside the edge's element. That check (`inside_element`, four cross products over the
/// element's corners) is made only when the pair would carry force: when the greedy
/// choice of step 4 picks it, when it would receive a handed-over history, or in the force
/// law. A pair that a kept pair rules out is never checked. Deciding the same as checking
/// every pair first, it takes the check off the pairs that lose their conflict at every
/// step (about two per node in a fully separated mesh).
const UNSURE: u16 = 256;

/// Settles an [`UNSURE`] pair: it keeps `TOUCH` only if `p` lies inside the edge's element.
/// Returns whether it still touches.
#[inline(always)]
fn settle(pr: &mut Pair, inp: &StepInput, xp: [f64; 2]) -> bool {
    if pr.flags & UNSURE != 0 {
        pr.flags &= !UNSURE;
        if !inside_element(inp, pr.edge, xp, inp.vertex_tolerance) {
            pr.flags &= !TOUCH;
            #[cfg(test)]
            test_hooks::REJECTED.set(test_hooks::REJECTED.get() + 1);
            return false;
        }
    }
    true
}

/// Switches and counters for the unit tests of the lazy inside-element check (this
/// thread's narrow phase only).
#[cfg(test)]
pub(crate) mod test_hooks {
    use std::cell::Cell;
    thread_local! {
        /// Check every touching pair at once, as before the check was made lazy.
        pub static EAGER: Cell<bool> = const { Cell::new(false) };
        /// Pairs that the lazy check found outside their edge's element.
        pub static REJECTED: Cell<usize> = const { Cell::new(0) };
        /// Run the narrow phase's baseline build even where the processor has AVX2.
        pub static BASELINE_BUILD: Cell<bool> = const { Cell::new(false) };
    }
}

/// A pair with history keeps priority over a conflicting pair (step 4) until it is deeper
/// than that one by more than this fraction of the depth limit.
const SWITCH_DEPTH: f64 = 0.25;

/// The element node whose pairs a run holds, and its index among the surface's candidate
/// nodes (both known when the pair list is made).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NodeOfRun {
    pub node: u32,
    pub cand: u32,
}

/// Steps 1-8 of the module doc for the pairs of one node (`run`: the pairs of element
/// node `node`, in edge order; `ab`: scratch, at least one entry per pair, for the touch
/// test's `[x', y']`). Writes only into `run`, `ab`, `out` and `counts`, and with `APPLY` adds
/// each contact's force into `force` as it is made ([`apply_contact`]; without, `force`
/// is not touched, and the contacts are kept in `out` for the scatter). With `KEEP`,
/// each contact's note is kept in `out`, for its record ([`ContactNote`]); without, the
/// contacts are only counted (and, without `APPLY`, kept for the scatter).
/// Inlined into each build of the narrow phase's loop (see `system::narrow_chunk_avx2`),
/// with the helpers of its common path.
// Eight arguments: the counters are a borrow of their own, apart from the output's
// vectors, so that they stay in registers (see `Counts`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn update_node_pairs<'a, const APPLY: bool, const KEEP: bool>(
    run: &mut [Pair],
    ab: &mut [[f64; 2]],
    table: &mut Touching<'a>,
    node: NodeOfRun,
    inp: &StepInput<'a>,
    out: &mut ChunkOut,
    counts: &mut Counts,
    force: ForceSink,
) {
    let NodeOfRun { node, cand } = node;
    let tol = inp.vertex_tolerance;
    // 1. Touch test; clear the last step's transient flags. `a = x'`, `b = y'` in the
    // edge's frame (its unit direction from the step's table); most candidate pairs do
    // not touch.
    let depth = inp.depth_limit;
    let depth2 = depth * depth;
    let (xp, du_p, mass_p) = inp.node_of(node);
    // The touching pairs as steps 2 and 4 rank them, made here while their `y'` is at
    // hand (made again, below, only if the reflex gap or a handover changes them).
    let switch = SWITCH_DEPTH * inp.depth_limit;
    // The touching pairs (the table holds the first few) and the table's history bits.
    let (mut touching, mut history) = (0usize, 0u32);
    let mut outside = 0usize;
    // Pairs in contact that no longer touch: the donors of step 3.
    let mut lost = 0usize;
    let ab = &mut ab[..run.len()];
    for k in 0..run.len() {
        let pr = &mut run[k];
        let g = inp.geom_of(pr.edge);
        let [c, s] = g.dir;
        let (dx, dy) = (xp[0] - g.xi[0], xp[1] - g.xi[1]);
        let b = c * dy - s * dx;
        pr.flags &= ACTIVE;
        let active = pr.flags != 0;
        lost += active as usize;
        // A new contact needs a strictly positive penetration: a node exactly on the edge
        // line carries no force yet, and creating a zero-force pair there would let a
        // crack face that a node merely grazes compete with the face it slides on.
        if !(b > 0.0 || (b == 0.0 && active)) {
            continue;
        }
        if b > depth {
            continue;
        }
        let a = c * dx + s * dy;
        // Kept for the steps below, which read it for every touching pair (and the
        // reflex gap for `OUT` pairs): no pair's frame is formed twice.
        ab[k] = [a, b];
        let (l, t) = (g.length, tol * g.length);
        if a >= -t && a <= l + t {
            // Without history, inside the element is checked only if it comes to matter.
            #[allow(unused_mut)]
            let mut f = if active { TOUCH } else { TOUCH | UNSURE };
            #[cfg(test)]
            if f & UNSURE != 0 && test_hooks::EAGER.get() {
                // The reference the lazy check is tested against: every pair at once.
                if !inside_element(inp, pr.edge, xp, tol) {
                    continue;
                }
                f = TOUCH;
            }
            pr.flags |= f;
            lost -= active as usize;
            history |= table.put(touching, k, g, b, active, switch);
            touching += 1;
        } else {
            // Beyond an end: within `depth_limit` of that vertex?
            let (o, out) = if a < 0.0 {
                (a, OUT)
            } else {
                (a - l, OUT | OUT_J)
            };
            if o * o + b * b <= depth2 {
                pr.flags |= out;
                outside += 1;
            }
        }
    }
    (table.n, table.history) = (touching, history);
    // The table no longer matches the touching pairs (or their history).
    let mut stale = false;
    if outside > 1 {
        // The gap of a reflex vertex: `p` is beyond the end of one edge and before the start
        // of the next (both crossed); it touches the one(s) whose element it is in (or that
        // it is in contact with already), the force law clamping the contact point to the
        // vertex.
        for k in 0..run.len() {
            let active = run[k].flags & ACTIVE != 0;
            if run[k].flags & OUT != 0
                && in_reflex_gap(run, k, inp)
                && (active || inside_element(inp, run[k].edge, xp, tol))
            {
                run[k].flags |= TOUCH;
                touching += 1;
                lost -= active as usize;
                stale = true;
            }
        }
    }
    // From here on only the general conflict choice reads the bits of `OUT` and `OUT_J`
    // (as `KEPT`): it clears them first. Elsewhere they stay until the next step's touch
    // test clears every transient flag.
    if lost > 0 && touching > 0 {
        // 3. Handover: a new pair takes the history of the pair that just slid off the end
        // of the consecutive edge (written into its own history fields).
        for k in 0..run.len() {
            if run[k].flags & (TOUCH | ACTIVE) != TOUCH {
                continue;
            }
            if let Some(m) = find_donor(run, k, xp, inp) {
                stale = true;
                if !settle(&mut run[k], inp, xp) {
                    continue;
                }
                run[m].flags |= DONATED;
                run[k].flags |= HANDED;
                counts.handovers += 1;
                run[k].f_n = run[m].f_n;
                run[k].f_s = run[m].f_s;
            }
        }
    }
    let mut law = NodeLaw {
        node,
        xp,
        law_row: inp.surface.node_material(cand) as usize * inp.n_materials,
        du: du_p,
        mass: mass_p,
        cand,
        trib: f64::NAN,
    };
    if touching <= CONFLICT_CACHE {
        if stale {
            table.remake(run, ab, inp, switch);
        }
        // 2 and 4. One face per element and one of two consecutive edges: greedily, in
        // priority order (history first, then least penetration, then edge order), a
        // touching pair is kept unless it conflicts with one kept already.
        let kept = if touching > 1 {
            // Builds with debug assertions (the tests) check it against the general path
            // on every node (a copy of the run: allocates, in those builds only).
            #[cfg(debug_assertions)]
            let mut general = run.to_vec();
            let kept = keep_one_face_cached(run, table, xp, inp);
            #[cfg(debug_assertions)]
            {
                clear_out_flags(&mut general);
                keep_one_face(&mut general, ab, xp, inp);
                let lasting = !(OUT | OUT_J);
                debug_assert!(
                    general
                        .iter()
                        .zip(run.iter())
                        .all(|(a, b)| a.flags == b.flags & lasting),
                    "the cached conflict resolution departs from the general one"
                );
            }
            kept
        } else {
            (1u32 << table.n) - 1
        };
        // 5-8. Force law, for the pairs kept only (in run order: the table is).
        let mut rest = kept;
        while rest != 0 {
            let k = table.index[entry(rest)] as usize;
            rest &= rest - 1;
            law.apply::<APPLY, KEEP>(&mut run[k], ab[k], inp, out, counts, force);
        }
        // Pairs not in contact now keep no history: only pairs that had one need
        // clearing (the others hold none), those that lost their touch (`lost`) or their
        // conflict.
        if lost > 0 || table.history & !kept != 0 {
            clear_history_of_the_untouched(run);
        }
    } else {
        clear_out_flags(run);
        keep_one_face(run, ab, xp, inp);
        for k in 0..run.len() {
            if run[k].flags & TOUCH != 0 {
                law.apply::<APPLY, KEEP>(&mut run[k], ab[k], inp, out, counts, force);
            }
        }
        clear_history_of_the_untouched(run);
    }
}

/// Half the summed length of candidate node `cand`'s exposed edges (as
/// `Surface::tributary_length`), from the step's edge table: the length over which the
/// joint's cohesion acts.
#[inline(always)]
fn tributary_length(inp: &StepInput, cand: u32) -> f64 {
    // Without a branch on the missing edge (one edge of each end node of an open
    // boundary): its term, read from edge 0, is replaced by zero, which adds nothing (the
    // same sums as adding the present terms only).
    let mut trib = 0.0;
    for e in inp.surface.node_edge_ids(cand) {
        let present = e != crate::surface::NONE;
        // `geom_of`'s invariant holds: a candidate node's exposed edges are edges of the
        // surface, and it has one at least, so edge 0 exists.
        let len = inp.geom_of(if present { e } else { 0 }).length;
        trib += if present { 0.5 * len } else { 0.0 };
    }
    trib
}

/// Clears the reflex-gap test's `OUT` and `OUT_J` (for [`keep_one_face`], whose `KEPT`
/// is `OUT`'s bit).
fn clear_out_flags(run: &mut [Pair]) {
    for pr in run.iter_mut() {
        pr.flags &= !(OUT | OUT_J);
    }
}

/// Pairs that carry no force this step (not touching, ruled out, or broken) keep no
/// history.
#[inline(never)]
fn clear_history_of_the_untouched(run: &mut [Pair]) {
    for pr in run.iter_mut() {
        if pr.flags & TOUCH == 0 {
            pr.flags &= !ACTIVE;
            pr.f_n = 0.0;
            pr.f_s = 0.0;
        }
    }
}

/// What the force law of one node's pairs shares: the node, its material and its
/// tributary length.
struct NodeLaw {
    node: u32,
    xp: [f64; 2],
    /// Its material times the number of materials: its row of the law table.
    law_row: usize,
    /// Its displacement increment [m] and lumped mass [kg/m].
    du: [f64; 2],
    mass: f64,
    /// Its index among the surface's candidate nodes.
    cand: u32,
    /// Its tributary length [m], made the first time one of its contacts needs it (NaN
    /// until then), and zero where no law has cohesion.
    trib: f64,
}

impl NodeLaw {
    /// The node's tributary length ([`tributary_length`]), made once per node and step,
    /// where first needed.
    #[inline(always)]
    fn lazy_tributary_length(&mut self, inp: &StepInput) -> f64 {
        if self.trib.is_nan() {
            self.trib = if inp.any_cohesion {
                tributary_length(inp, self.cand)
            } else {
                0.0
            };
        }
        self.trib
    }

    /// Steps 5-8 of the module doc for touching pair `pr` (with its touch test's
    /// `[x', y']`, `ab`): its forces, its history, its count in `counts` (with `APPLY`
    /// its force in `force`, without the contact in `out`; with `KEEP` its note in
    /// `out`). A pair that lies outside the edge's element (unsure until now) or is
    /// pulled apart loses its touch.
    #[inline(always)]
    fn apply<const APPLY: bool, const KEEP: bool>(
        &mut self,
        pr: &mut Pair,
        ab: [f64; 2],
        inp: &StepInput,
        out: &mut ChunkOut,
        counts: &mut Counts,
        force: ForceSink,
    ) {
        if !settle(pr, inp, self.xp) {
            return;
        }
        let (g, ends) = (inp.geom_of(pr.edge), inp.ends_of(pr.edge));
        let ([dui, duj], [m_i, m_j]) = inp.ends_kinematics(ends);
        // The frame (eq. 5) from the touch test's `x'` and `y'`.
        let [along, normal] = ab;
        let [c, s] = g.dir;
        let w = (along * g.inv_length).clamp(0.0, 1.0);
        let dup = self.du;
        let dcx = dup[0] - ((1.0 - w) * dui[0] + w * duj[0]);
        let dcy = dup[1] - ((1.0 - w) * dui[1] + w * duj[1]);
        let du_s = c * dcx + s * dcy;
        let du_n = -s * dcx + c * dcy;
        let law = inp.law_of(self.law_row, g.material as u32);

        let (f_n, mut f_s) = if pr.flags & (ACTIVE | HANDED) != 0 {
            (pr.f_n + law.k_n * du_n, pr.f_s + law.k_s * du_s)
        } else {
            (law.k_n * normal, 0.0)
        };
        if f_n < 0.0 {
            // 6. A pull breaks the contact.
            pr.flags = BROKEN | (pr.flags & HANDED);
            pr.f_n = 0.0;
            pr.f_s = 0.0;
            counts.broken += 1;
            return;
        }
        // 7. Coulomb limit. The cohesion's term is never negative, so a shear force within
        // the friction alone is within the limit (the same comparison in floating point:
        // adding a term >= 0 never lowers a sum): the node's tributary length is made only
        // for a shear force beyond that, where the term decides (a sticking contact, the
        // common one, needs none).
        let f_friction = f_n * law.tan_phi;
        if f_s.abs() > f_friction {
            let f_max = f_friction + law.cohesion * self.lazy_tributary_length(inp);
            if f_s.abs() > f_max {
                f_s = f_max.copysign(f_s);
                pr.flags |= SLIDING;
            }
        }
        // 8. Dashpot (not in the history).
        let mut f_applied = f_n;
        // (`inv_dt` is zero for a step without a duration, when the term adds zero.)
        if law.damping > 0.0 {
            let m_p = self.mass;
            let m_e = (1.0 - w) * m_i + w * m_j;
            let m_sum = m_p + m_e;
            if m_sum > 0.0 {
                // `2 zeta sqrt(k_n m_eff) du_n / dt`, with `2 zeta sqrt(k_n)` and `1 / dt`
                // made once: one division and one root per contact instead of two each,
                // in a chain that the store of the contact waits on.
                let m_eff = m_p * m_e / m_sum;
                f_applied += law.damping * m_eff.sqrt() * (du_n * inp.inv_dt);
            }
        }
        pr.f_n = f_n;
        pr.f_s = f_s;
        pr.flags |= ACTIVE;
        let f_applied = f_applied.max(0.0);
        let sliding = pr.flags & SLIDING != 0;
        counts.sliding += sliding as usize;
        counts.max_penetration = crate::larger(counts.max_penetration, normal);
        let ct = Contact {
            node: self.node,
            ends,
            w,
            c,
            s,
            normal_force: f_applied,
            shear_force: f_s,
        };
        counts.n_contacts += 1;
        if APPLY {
            apply_contact(force, &ct);
        } else {
            out.contacts.push(ct);
        }
        if KEEP {
            out.notes.push(ContactNote {
                w,
                penetration: normal,
                normal_force: f_applied,
            });
        }
    }
}

/// Steps 2 and 4 for a run with more than [`CONFLICT_CACHE`] touching pairs (see
/// [`keep_one_face_cached`], which decides the same).
fn keep_one_face(run: &mut [Pair], ab: &[[f64; 2]], xp: [f64; 2], inp: &StepInput) {
    let has_history = |pr: &Pair| pr.flags & (ACTIVE | HANDED) != 0;
    let switch = SWITCH_DEPTH * inp.depth_limit;
    loop {
        let mut best: Option<(usize, bool, f64)> = None;
        for k in 0..run.len() {
            if run[k].flags & (TOUCH | KEPT) != TOUCH {
                continue;
            }
            let pen = penetration(ab[k]);
            let h = has_history(&run[k]);
            // History first, within `SWITCH_DEPTH` (see the module docs, step 4):
            // compared by penetration less that allowance for a pair with history.
            let key = rank_key(pen, h, switch);
            let better = match best {
                None => true,
                Some((_, bh, bk)) => key < bk || (key == bk && h && !bh),
            };
            if better {
                best = Some((k, h, key));
            }
        }
        let Some((k, _, _)) = best else { break };
        if !settle(&mut run[k], inp, xp) {
            continue;
        }
        run[k].flags |= KEPT;
        for m in 0..run.len() {
            if run[m].flags & (TOUCH | KEPT) == TOUCH && conflicts(&run[k], &run[m], inp) {
                run[m].flags &= !(TOUCH | UNSURE);
            }
        }
    }
    for pr in run.iter_mut() {
        pr.flags &= !KEPT;
    }
}

/// The touching pairs of one node as steps 2 and 4 rank them: the first
/// [`CONFLICT_CACHE`] in run order (`n` counts them all).
pub(crate) struct Touching<'a> {
    n: usize,
    /// Index in the run.
    index: [u32; CONFLICT_CACHE],
    /// Ranking key: `y'`, less [`SWITCH_DEPTH`] of the depth limit with history.
    key: [f64; CONFLICT_CACHE],
    /// Bit `t`: pair `t` has history.
    history: u32,
    /// The record of the pair's edge, which the conflict rule reads (held, not indexed
    /// again: the touch test has it at hand).
    geom: [&'a EdgeGeom; CONFLICT_CACHE],
}

/// What the unused entries of a [`Touching`] refer to (never read).
const NO_EDGE: EdgeGeom = EdgeGeom {
    xi: [0.0; 2],
    dir: [0.0; 2],
    length: 0.0,
    inv_length: 0.0,
    element: 0,
    group_i: 0,
    group_j: 0,
    material: 0,
    doubled: 0,
};

impl<'a> Touching<'a> {
    /// No touching pair (made once per chunk: each node [`clear`](Self::clear)s it,
    /// without writing its arrays).
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Touching {
            n: 0,
            index: [0; CONFLICT_CACHE],
            key: [0.0; CONFLICT_CACHE],
            history: 0,
            geom: [&NO_EDGE; CONFLICT_CACHE],
        }
    }

    /// Empties it (the entries beyond `n` are never read).
    #[inline(always)]
    fn clear(&mut self) {
        self.n = 0;
        self.history = 0;
    }

    /// Adds touching pair `k` of edge record `g`, penetration `pen`, with history `h`.
    #[inline(always)]
    fn push(&mut self, k: usize, g: &'a EdgeGeom, pen: f64, h: bool, switch: f64) {
        self.history |= self.put(self.n, k, g, pen, h, switch);
        self.n += 1;
    }

    /// [`push`](Self::push) as entry `n`, leaving the count and the history bits to the
    /// caller (the touch test keeps them in registers): returns the entry's history bit.
    #[inline(always)]
    fn put(&mut self, n: usize, k: usize, g: &'a EdgeGeom, pen: f64, h: bool, switch: f64) -> u32 {
        if n < CONFLICT_CACHE {
            self.index[n] = k as u32;
            self.key[n] = rank_key(pen, h, switch);
            self.geom[n] = g;
            (h as u32) << n
        } else {
            0
        }
    }

    /// The table of the touching pairs of `run` as they are now (after the reflex gap or
    /// a handover changed them).
    #[inline(never)]
    fn remake(&mut self, run: &[Pair], ab: &[[f64; 2]], inp: &StepInput<'a>, switch: f64) {
        self.clear();
        for (k, pr) in run.iter().enumerate() {
            if pr.flags & TOUCH != 0 {
                let h = pr.flags & (ACTIVE | HANDED) != 0;
                let g = &inp.geom[pr.edge as usize];
                self.push(k, g, penetration(ab[k]), h, switch);
            }
        }
    }
}

/// `y'` of a touching pair from its touch test's `[x', y']`.
#[inline(always)]
fn penetration(ab: [f64; 2]) -> f64 {
    ab[1]
}

/// The ranking key of a touching pair in steps 2 and 4 (the least first): its
/// penetration `pen`, less `switch` if it has history (see [`SWITCH_DEPTH`]).
#[inline(always)]
fn rank_key(pen: f64, history: bool, switch: f64) -> f64 {
    if history {
        pen - switch
    } else {
        pen
    }
}

/// At most this many touching pairs of a node are resolved from a table of their edges'
/// ends (nearly every node: a node of a fully separated mesh touches about four).
const CONFLICT_CACHE: usize = 8;

/// The first entry of a non-empty set of [`Touching`] entries (bit `t`: entry `t`, all
/// below [`CONFLICT_CACHE`]), masked into the table's range: the same index, and the
/// table's arrays read without a bounds check (two instructions at each of the about
/// 15 reads of a node's conflict choice and law, 3% of the narrow phase's instructions by
/// cachegrind on the bench's grid; the mask is one).
#[inline(always)]
fn entry(set: u32) -> usize {
    debug_assert!(set != 0 && set < 1 << CONFLICT_CACHE);
    set.trailing_zeros() as usize & (CONFLICT_CACHE - 1)
}

/// Steps 2 and 4 (one face per element, one of two consecutive edges) for a run of at
/// most [`CONFLICT_CACHE`] touching pairs: greedily, in priority order (history first,
/// within [`SWITCH_DEPTH`], then least penetration, then edge order), a touching pair
/// is kept unless it conflicts with one kept already. The same arithmetic and order as
/// [`keep_one_face`], on a table of the touching pairs. Returns the entries kept (bit
/// `t`: entry `t`).
#[inline(always)]
fn keep_one_face_cached(run: &mut [Pair], table: &Touching, xp: [f64; 2], inp: &StepInput) -> u32 {
    let tol = inp.vertex_tolerance;
    let Touching {
        n,
        ref index,
        ref key,
        history,
        ref geom,
    } = *table;
    let mut open = (1u32 << n) - 1;
    let mut kept = 0;
    while open != 0 {
        // The best open pair (the first of equals in run order): `open` is not empty.
        let mut b = entry(open);
        let mut rest = open & (open - 1);
        while rest != 0 {
            let t = entry(rest);
            rest &= rest - 1;
            if key[t] < key[b]
                || (key[t] == key[b] && history & (1 << t) != 0 && history & (1 << b) == 0)
            {
                b = t;
            }
        }
        open &= !(1 << b);
        if !settle(&mut run[index[b] as usize], inp, xp) {
            continue;
        }
        kept |= 1 << b;
        let mut rest = open;
        while rest != 0 {
            let t = entry(rest);
            rest &= rest - 1;
            if edges_conflict(geom[b], geom[t], tol) {
                open &= !(1 << t);
                run[index[t] as usize].flags &= !(TOUCH | UNSURE);
            }
        }
    }
    kept
}

/// Whether two pairs of one node may not both carry force (steps 2 and 4): their edges
/// belong to one element, or are consecutive (the end of one and the start of the other
/// are one surface vertex: one junction, or coincident).
fn conflicts(a: &Pair, b: &Pair, inp: &StepInput) -> bool {
    let (ga, gb) = (&inp.geom[a.edge as usize], &inp.geom[b.edge as usize]);
    edges_conflict(ga, gb, inp.vertex_tolerance)
}

/// [`conflicts`] on the two edges' records (`tol`: the vertex tolerance, relative to the
/// longer edge): one element, or `meet_at` at either end. Its junction tests are made
/// first, for both ends, and its positions only where both edges have a doubled end
/// (none as a rule: in a fully separated mesh the conflict choice so compares no
/// positions; `meet_at` at each end in turn ran 4% more narrow-phase instructions,
/// cachegrind on the bench's grid).
#[inline(always)]
fn edges_conflict(a: &EdgeGeom, b: &EdgeGeom, tol: f64) -> bool {
    a.element == b.element
        || a.group_j == b.group_i
        || a.group_i == b.group_j
        || (a.doubled != 0
            && b.doubled != 0
            && (meet_at(a, true, b, tol) || meet_at(a, false, b, tol)))
}

/// Whether end `j` (`at_j`) or `i` of edge `a` and the other end of edge `b` are one
/// surface vertex (as [`StepInput::same_vertex`]): one junction, or both doubled and
/// coincident to within `tol` relative to the longer edge (`b` continues `a` there, or
/// precedes it).
#[inline(always)]
fn meet_at(a: &EdgeGeom, at_j: bool, b: &EdgeGeom, tol: f64) -> bool {
    one_vertex(a.end(at_j), b.end(!at_j), || {
        let tol = tol * a.length.max(b.length);
        (a.end_point(at_j), b.end_point(!at_j), tol)
    })
}

/// Step 1, the gap of a reflex vertex: `run[k]` is `OUT` beyond one end of its edge, and
/// the consecutive edge at that end is `OUT` beyond its other end (`p` has crossed both
/// lines and lies in the wedge between their normals at the shared vertex). Which end
/// each `OUT` pair lies beyond is its `OUT_J` flag.
#[inline(always)]
fn in_reflex_gap(run: &[Pair], k: usize, inp: &StepInput) -> bool {
    // From the step's edge records, which the touch test has just read (the shared vertex
    // compared as `edges_conflict` does; the edges and the per-node arrays were lines
    // that nothing had fetched: this test was a sixth of the narrow phase's time in the
    // bench's compressed grid, where most nodes lie beyond the ends of two edges).
    let gk = &inp.geom[run[k].edge as usize];
    // The end of `k` that `p` lies beyond.
    let beyond_j = run[k].flags & OUT_J != 0;
    run.iter().any(|pm| {
        // The other end: `m` is `OUT` before its start if `k` is beyond its end (so `m`
        // is never `k`).
        pm.flags & OUT != 0
            && (pm.flags & OUT_J != 0) != beyond_j
            && meet_at(
                gk,
                beyond_j,
                &inp.geom[pm.edge as usize],
                inp.vertex_tolerance,
            )
    })
}

/// The pair of this node that was in contact, has just slid off one end of its edge, and
/// whose edge continues into `ek` at that end (step 3). `k` is the receiving pair.
fn find_donor(run: &[Pair], k: usize, xp: [f64; 2], inp: &StepInput) -> Option<usize> {
    let tol = inp.vertex_tolerance;
    let ek = inp.edge(&run[k]);
    let len_k = inp.frame(&run[k], xp).length;
    (0..run.len()).find(|&m| {
        let d = &run[m];
        if m == k || d.flags & (ACTIVE | TOUCH | DONATED) != ACTIVE {
            return false;
        }
        let lm = inp.frame(d, xp);
        let em = inp.edge(d);
        let tm = tol * lm.length;
        let vt = tm.max(tol * len_k);
        (lm.along > lm.length + tm && inp.same_vertex(em.j, ek.i, vt))
            || (lm.along < -tm && inp.same_vertex(em.i, ek.j, vt))
    })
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

    #[test]
    fn vertex_tolerance_widens_the_range_only_along() {
        let q = to_edge_frame([2.0 + 1e-12, 0.1], [0.0, 0.0], [2.0, 0.0]);
        assert!(!q.touches(1.0));
        assert!(q.touches_within(1.0, 1e-9));
        let below = to_edge_frame([1.0, -1e-12], [0.0, 0.0], [2.0, 0.0]);
        assert!(!below.touches_within(1.0, 1e-9));
    }
}
