//! The contact law of METHOD.md section 4, one function per equation or rule, in safe
//! scalar code: the readable reference of the narrow phase. The fast kernel (`kernel`)
//! and the plain narrow phase the tests compare it with (`reference`) are both built from
//! these functions, so a reviewer checks the physics here only.
//!
//! Sign conventions: `x'` along the edge from `i` to `j`, `y'` to its left, into the
//! element that owns the edge (elements are counter-clockwise); `y' > 0` is penetration.

use super::edge_table::EdgeGeom;
use super::{Pair, StepInput, ACTIVE, DONATED, OUT, OUT_J, TOUCH};
use crate::params::Law;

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

/// Eq. (5) on the step's record of an edge: `T (x_p - x_i)` with `T` from the edge's unit
/// direction `(c, s)`, `x' = c dx + s dy`, `y' = c dy - s dx`.
#[inline(always)]
pub(crate) fn edge_frame(p: [f64; 2], g: &EdgeGeom) -> LocalPoint {
    let [c, s] = g.dir;
    let (dx, dy) = (p[0] - g.xi[0], p[1] - g.xi[1]);
    LocalPoint {
        along: c * dx + s * dy,
        normal: c * dy - s * dx,
        length: g.length,
    }
}

/// Where eq. (6) puts a node relative to an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Touch {
    /// Not in contact: not across the edge line, deeper than the depth limit, or beyond
    /// an end by more than the depth limit.
    Apart,
    /// Over the edge: across its line within the depth limit, and `-tol L <= x' <= L +
    /// tol L`.
    Over,
    /// Across the line but beyond end `i` (`at_j` false) or `j`, within the depth limit
    /// of that vertex: a candidate for the gap of a reflex vertex ([`in_reflex_gap`]).
    Beyond { at_j: bool },
}

/// Eq. (6) with the vertex tolerance `tol` (relative to the edge length) and the depth
/// limit. A new contact needs a strictly positive penetration; a contact in progress
/// (`has_history`) persists down to `y' = 0`: a node exactly on the line carries no force
/// yet, and a zero-force pair there would let a crack face that a node merely grazes
/// compete with the face it slides on.
#[inline(always)]
pub(crate) fn touch(q: LocalPoint, has_history: bool, depth_limit: f64, tol: f64) -> Touch {
    let b = q.normal;
    if !(b > 0.0 || (b == 0.0 && has_history)) || b > depth_limit {
        return Touch::Apart;
    }
    let (a, l, t) = (q.along, q.length, tol * q.length);
    if a >= -t && a <= l + t {
        return Touch::Over;
    }
    let (o, at_j) = if a < 0.0 { (a, false) } else { (a - l, true) };
    if o * o + b * b <= depth_limit * depth_limit {
        Touch::Beyond { at_j }
    } else {
        Touch::Apart
    }
}

/// Whether `xp` lies inside the (convex, counter-clockwise) element owning exposed edge
/// `edge`, to within `tol` (relative, per edge). A new contact needs it: eq. (6) alone
/// also accepts a node that lies *outside* the element, beyond a convex corner, in the
/// strip perpendicular to a slightly rotated neighbouring edge (a block sliding on a
/// base caught the base nodes passing under its corner so, at a depth of a quarter of
/// an element, and was shot off). A node that has really crossed the edge is inside.
#[inline(always)]
pub(crate) fn inside_element(inp: &StepInput, edge: u32, xp: [f64; 2], tol: f64) -> bool {
    let c = inp.surface.edge_element_nodes(edge);
    (0..4).all(|k| {
        let (xi, xj) = (inp.x[c[k] as usize], inp.x[c[(k + 1) % 4] as usize]);
        let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
        let (dx, dy) = (xp[0] - xi[0], xp[1] - xi[1]);
        // Counter-clockwise: the inside is on the left, cross(e, d) >= 0.
        ex * dy - ey * dx >= -tol * (ex * ex + ey * ey)
    })
}

/// The rule of a surface vertex, for two element nodes given as (junction, doubled):
/// one junction, or (separated parts) both doubled (see `coincident`) and at one
/// position to within the tolerance in each coordinate. `at` gives the two positions and
/// the tolerance, made only where they are compared.
#[inline(always)]
pub(crate) fn one_vertex(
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

/// Whether end `j` (`at_j`) or `i` of edge `a` and the other end of edge `b` are one
/// surface vertex ([`one_vertex`], positions within `tol` relative to the longer edge):
/// `b` continues `a` there, or precedes it.
#[inline(always)]
pub(crate) fn meet_at(a: &EdgeGeom, at_j: bool, b: &EdgeGeom, tol: f64) -> bool {
    one_vertex(a.end(at_j), b.end(!at_j), || {
        let tol = tol * a.length.max(b.length);
        (a.end_point(at_j), b.end_point(!at_j), tol)
    })
}

/// Steps 2 and 4: two touching pairs of one node may not both carry force when their
/// edges belong to one element, or are consecutive (the end of one and the start of the
/// other are one surface vertex, [`meet_at`]). The junction tests come first, for both
/// ends; the positions are compared only where both edges have a doubled end (in a fully
/// separated mesh, none).
#[inline(always)]
pub(crate) fn edges_conflict(a: &EdgeGeom, b: &EdgeGeom, tol: f64) -> bool {
    a.element == b.element
        || a.group_j == b.group_i
        || a.group_i == b.group_j
        || (a.doubled != 0
            && b.doubled != 0
            && (meet_at(a, true, b, tol) || meet_at(a, false, b, tol)))
}

/// A pair with history keeps priority over a conflicting pair (step 4) until it is deeper
/// than that one by more than this fraction of the depth limit.
pub(crate) const SWITCH_DEPTH: f64 = 0.25;

/// The ranking key of a touching pair in the conflict choice (the least first): its
/// penetration `pen`, less `switch` (= [`SWITCH_DEPTH`] times the depth limit) if it has
/// history.
#[inline(always)]
pub(crate) fn rank_key(pen: f64, history: bool, switch: f64) -> f64 {
    if history {
        pen - switch
    } else {
        pen
    }
}

/// One touching pair of a node as the conflict choice sees it.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Candidate {
    /// Index of the pair in the node's run.
    pub pair: u32,
    /// Its exposed edge.
    pub edge: u32,
    /// [`rank_key`].
    pub key: f64,
    /// It has history (its own or handed over).
    pub history: bool,
    /// Kept: it carries force this step.
    pub kept: bool,
}

impl Candidate {
    /// Touching pair `pair` of edge `edge`, penetration `pen`, with `history` or not.
    #[inline(always)]
    pub fn new(pair: usize, edge: u32, pen: f64, history: bool, switch: f64) -> Self {
        Candidate {
            pair: pair as u32,
            edge,
            key: rank_key(pen, history, switch),
            history,
            kept: false,
        }
    }

    /// Whether `self` is taken before `other`: a smaller key, or an equal key with
    /// history against none (of equals otherwise, the first in run order).
    #[inline(always)]
    fn outranks(&self, other: &Candidate) -> bool {
        self.key < other.key || (self.key == other.key && self.history && !other.history)
    }
}

/// At most this many touching pairs a node (the conflict choice holds its open pairs in
/// one 64-bit set): `schedule::fill_chunks` refuses a pair list with a node of more
/// candidate pairs, which is more than any node has in a mesh whose contact margin is a
/// fraction of its element size.
pub(crate) const MAX_TOUCHING: usize = 64;

/// Steps 2 and 4, the one conflict choice: greedily, in priority order (history first,
/// within [`SWITCH_DEPTH`], then least penetration, then run order), a touching pair is
/// kept unless its edge conflicts ([`edges_conflict`]) with that of a pair kept already.
/// `confirm(c)` is asked of each pair before it is kept (the narrow phase checks there
/// that a new contact lies inside its edge's element); a pair it refuses is dropped
/// without ruling anything out. Leaves `kept` set on the pairs kept (the others are
/// ruled out or refused). At most [`MAX_TOUCHING`] pairs.
#[inline(always)]
pub(crate) fn keep_one_face(
    cands: &mut [Candidate],
    geom: &[EdgeGeom],
    tol: f64,
    mut confirm: impl FnMut(&Candidate) -> bool,
) {
    debug_assert!(cands.len() <= MAX_TOUCHING);
    if cands.is_empty() {
        return;
    }
    // The pairs still to be decided, bit `t` for `cands[t]`.
    let mut open = u64::MAX >> (MAX_TOUCHING - cands.len());
    while open != 0 {
        // The best open pair (of equals, the first in run order).
        let mut b = open.trailing_zeros() as usize;
        let mut rest = open & (open - 1);
        while rest != 0 {
            let t = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            if cands[t].outranks(&cands[b]) {
                b = t;
            }
        }
        open &= !(1 << b);
        if !confirm(&cands[b]) {
            continue;
        }
        cands[b].kept = true;
        let gb = &geom[cands[b].edge as usize];
        let mut rest = open;
        while rest != 0 {
            let t = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            if edges_conflict(gb, &geom[cands[t].edge as usize], tol) {
                open &= !(1 << t);
            }
        }
    }
}

/// Step 1, the gap of a reflex vertex: `run[k]` is `OUT` beyond one end of its edge, and
/// the consecutive edge at that end is `OUT` beyond its other end (`p` has crossed both
/// lines and lies in the wedge between their normals at the shared vertex, which neither
/// strip of eq. (6) covers). Which end each `OUT` pair lies beyond is its `OUT_J` flag.
#[inline(always)]
pub(crate) fn in_reflex_gap(run: &[Pair], k: usize, inp: &StepInput) -> bool {
    let gk = &inp.geom[run[k].edge as usize];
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

/// Step 1 for pair `k`, beyond an end of its edge (`OUT`): it touches in the gap of a
/// reflex vertex ([`in_reflex_gap`]) where `p` lies inside its element or it is in contact
/// already (the law then clamps its contact point to the vertex).
#[inline(always)]
pub(crate) fn touches_in_reflex_gap(run: &[Pair], k: usize, xp: [f64; 2], inp: &StepInput) -> bool {
    run[k].flags & OUT != 0
        && in_reflex_gap(run, k, inp)
        && (run[k].flags & ACTIVE != 0
            || inside_element(inp, run[k].edge, xp, inp.vertex_tolerance))
}

/// Step 3, history handover: the pair of this node that was in contact, has just slid off
/// one end of its edge (beyond the vertex tolerance), no longer touches, and whose edge
/// continues into the edge of pair `k` (the receiver) at that end.
pub(crate) fn find_donor(run: &[Pair], k: usize, xp: [f64; 2], inp: &StepInput) -> Option<usize> {
    let tol = inp.vertex_tolerance;
    let ek = &inp.surface.edges()[run[k].edge as usize];
    let len_k = inp.geom[run[k].edge as usize].length;
    (0..run.len()).find(|&m| {
        let d = &run[m];
        if m == k || d.flags & (ACTIVE | TOUCH | DONATED) != ACTIVE {
            return false;
        }
        let lm = edge_frame(xp, &inp.geom[d.edge as usize]);
        let em = &inp.surface.edges()[d.edge as usize];
        let tm = tol * lm.length;
        let vt = tm.max(tol * len_k);
        (lm.along > lm.length + tm && inp.same_vertex(em.j, ek.i, vt))
            || (lm.along < -tm && inp.same_vertex(em.i, ek.j, vt))
    })
}

/// Eq. (7)'s weight of `j` at the contact point, `x'/L` clamped to `[0, 1]` (a node in
/// the gap of a reflex vertex has its contact point at the vertex).
#[inline(always)]
pub(crate) fn weight_j(along: f64, inv_length: f64) -> f64 {
    (along * inv_length).clamp(0.0, 1.0)
}

/// Eqs. (7)-(8), turned to the edge frame: the increment of `p` relative to the edge's
/// contact point, `du_c = du_p - ((1 - w) du_i + w du_j)`, as (shear `x'`, normal `y'`).
#[inline(always)]
pub(crate) fn relative_increment(
    du_p: [f64; 2],
    du_i: [f64; 2],
    du_j: [f64; 2],
    w: f64,
    [c, s]: [f64; 2],
) -> (f64, f64) {
    let dcx = du_p[0] - ((1.0 - w) * du_i[0] + w * du_j[0]);
    let dcy = du_p[1] - ((1.0 - w) * du_i[1] + w * du_j[1]);
    (c * dcx + s * dcy, -s * dcx + c * dcy)
}

/// Eq. (9), the incremental springs: `f_n += k_n du_n`, `f_s += k_s du_s` from the
/// history `(f_n, f_s)` (its own or handed over). A pair seen for the first time starts
/// from `f_n = k_n y'`, `f_s = 0`: for a node that entered during the step that is what
/// the incremental law gives from the moment of entry, and it keeps the law sound for
/// pairs that appear already penetrated (after a separation, a restart, or a refresh
/// after a large step).
#[inline(always)]
pub(crate) fn spring_forces(
    history: Option<(f64, f64)>,
    law: &Law,
    (du_s, du_n): (f64, f64),
    penetration: f64,
) -> (f64, f64) {
    match history {
        Some((f_n, f_s)) => (f_n + law.k_n * du_n, f_s + law.k_s * du_s),
        None => (law.k_n * penetration, 0.0),
    }
}

/// No tension: a normal spring force below zero (the node pulled out) breaks the
/// contact, which then carries nothing and keeps no history.
#[inline(always)]
pub(crate) fn pulled_apart(f_n: f64) -> bool {
    f_n < 0.0
}

/// The Coulomb limit with cohesion, `|f_s| <= f_n tan(phi_j) + c_j l` (`l` the node's
/// tributary length, made by `tributary` only where the cohesion's term decides: the
/// term is never negative, so a shear force within friction alone is within the limit).
/// Returns the shear force, clipped to the limit (sliding: what the history keeps), and
/// whether it was clipped.
#[inline(always)]
pub(crate) fn coulomb_limit(
    f_s: f64,
    f_n: f64,
    law: &Law,
    tributary: impl FnOnce() -> f64,
) -> (f64, bool) {
    let f_friction = f_n * law.tan_phi;
    if f_s.abs() > f_friction {
        let f_max = f_friction + law.cohesion * tributary();
        if f_s.abs() > f_max {
            return (f_max.copysign(f_s), true);
        }
    }
    (f_s, false)
}

/// The normal dashpot `2 zeta sqrt(k_n m_eff) du_n / dt`, with `m_eff` the reduced mass
/// of `p` (`m_p`) and the edge's mass at the contact point (`m_e`); `None` where there is
/// none (no damping, or no mass). Added to the applied normal force, not to the history.
/// `law.damping` holds `2 zeta sqrt(k_n)` and `inv_dt` is `1 / dt` (zero for a step
/// without a duration).
#[inline(always)]
pub(crate) fn dashpot(law: &Law, m_p: f64, m_e: f64, du_n: f64, inv_dt: f64) -> Option<f64> {
    if !(law.damping > 0.0) {
        return None;
    }
    let m_sum = m_p + m_e;
    if !(m_sum > 0.0) {
        return None;
    }
    let m_eff = m_p * m_e / m_sum;
    Some(law.damping * m_eff.sqrt() * (du_n * inv_dt))
}

/// Eqs. (10)-(12): the force on the edge at the contact point, `F = f_s t + f_N n` (`t`
/// the unit direction `(c, s)`, `n = (-s, c)`), and the share `w F` of end `j`; end `i`
/// takes `F - w F` and `p` takes `-F` (eqs. 13-15), so the pair's forces sum to zero to
/// round-off.
#[inline(always)]
pub(crate) fn edge_force(f_n: f64, f_s: f64, [c, s]: [f64; 2], w: f64) -> ([f64; 2], [f64; 2]) {
    let f = [f_s * c - f_n * s, f_s * s + f_n * c];
    (f, [w * f[0], w * f[1]])
}

/// Half the summed length of candidate node `cand`'s exposed edges (as
/// `Surface::tributary_length`), from the step's edge table: the `l` of the cohesion term.
#[inline(always)]
pub(crate) fn tributary_length(inp: &StepInput, cand: u32) -> f64 {
    // A missing edge (one edge of each end node of an open boundary) adds zero: the same
    // sums as adding the present terms only, without a branch.
    let mut trib = 0.0;
    for e in inp.surface.node_edge_ids(cand) {
        let present = e != crate::surface::NONE;
        let len = inp.geom[if present { e } else { 0 } as usize].length;
        trib += if present { 0.5 * len } else { 0.0 };
    }
    trib
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(k_n: f64, k_s: f64, tan_phi: f64, cohesion: f64, damping: f64) -> Law {
        Law {
            k_n,
            k_s,
            tan_phi,
            cohesion,
            damping,
        }
    }

    /// An edge record from `xi` to `xj`, of element `element`, end junctions `groups`.
    fn edge(xi: [f64; 2], xj: [f64; 2], element: u32, groups: [u32; 2], doubled: u16) -> EdgeGeom {
        let (ex, ey) = (xj[0] - xi[0], xj[1] - xi[1]);
        let len = (ex * ex + ey * ey).sqrt();
        EdgeGeom {
            xi,
            dir: [ex / len, ey / len],
            length: len,
            inv_length: 1.0 / len,
            element,
            group_i: groups[0],
            group_j: groups[1],
            column: 0,
            doubled,
        }
    }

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
        // The step's record gives the same frame to round-off.
        let g = edge([1.0, 0.0], [1.0, 2.0], 0, [0, 1], 0);
        let r = edge_frame([-0.1, 0.5], &g);
        assert!((r.along - 0.5).abs() < 1e-15 && (r.normal - 1.1).abs() < 1e-15);
    }

    #[test]
    fn vertex_tolerance_widens_the_range_only_along() {
        let q = to_edge_frame([2.0 + 1e-12, 0.1], [0.0, 0.0], [2.0, 0.0]);
        assert!(!q.touches(1.0));
        assert!(q.touches_within(1.0, 1e-9));
        let below = to_edge_frame([1.0, -1e-12], [0.0, 0.0], [2.0, 0.0]);
        assert!(!below.touches_within(1.0, 1e-9));
    }

    #[test]
    fn touch_test_branch_by_branch() {
        let at = |along: f64, normal: f64| LocalPoint {
            along,
            normal,
            length: 1.0,
        };
        let (depth, tol) = (0.1, 1e-9);
        assert_eq!(touch(at(0.5, 0.05), false, depth, tol), Touch::Over);
        // Not across the line; on it only with history.
        assert_eq!(touch(at(0.5, -0.01), true, depth, tol), Touch::Apart);
        assert_eq!(touch(at(0.5, 0.0), false, depth, tol), Touch::Apart);
        assert_eq!(touch(at(0.5, 0.0), true, depth, tol), Touch::Over);
        // Deeper than the depth limit.
        assert_eq!(touch(at(0.5, 0.11), true, depth, tol), Touch::Apart);
        // Within the tolerance of an end: over.
        assert_eq!(touch(at(1.0 + 1e-10, 0.05), false, depth, tol), Touch::Over);
        assert_eq!(touch(at(-1e-10, 0.05), false, depth, tol), Touch::Over);
        // Beyond an end, within the depth limit of the vertex, or not.
        let beyond_j = Touch::Beyond { at_j: true };
        assert_eq!(touch(at(1.05, 0.05), false, depth, tol), beyond_j);
        let beyond_i = Touch::Beyond { at_j: false };
        assert_eq!(touch(at(-0.05, 0.05), false, depth, tol), beyond_i);
        assert_eq!(touch(at(1.09, 0.09), false, depth, tol), Touch::Apart);
    }

    #[test]
    fn one_vertex_by_junction_or_by_doubled_position() {
        let near = || ([0.0, 0.0], [1e-10, 0.0], 1e-9);
        let far = || ([0.0, 0.0], [1e-8, 0.0], 1e-9);
        assert!(one_vertex((3, false), (3, false), far));
        assert!(!one_vertex((3, true), (4, false), near));
        assert!(one_vertex((3, true), (4, true), near));
        assert!(!one_vertex((3, true), (4, true), far));
    }

    #[test]
    fn edges_conflict_by_element_by_junction_and_by_coincident_ends() {
        let tol = 1e-9;
        let a = edge([0.0, 0.0], [1.0, 0.0], 0, [10, 11], 0);
        // The same element.
        assert!(edges_conflict(
            &a,
            &edge([1.0, 0.0], [1.0, 1.0], 0, [12, 13], 0),
            tol
        ));
        // Consecutive through a junction, at either end.
        assert!(edges_conflict(
            &a,
            &edge([1.0, 0.0], [2.0, 0.0], 1, [11, 20], 0),
            tol
        ));
        assert!(edges_conflict(
            &a,
            &edge([-1.0, 0.0], [0.0, 0.0], 1, [20, 10], 0),
            tol
        ));
        // Another element, no shared junction: no conflict, even where ends coincide but
        // are not doubled.
        let b = edge([1.0, 0.0], [2.0, 0.0], 1, [21, 20], 0);
        assert!(!edges_conflict(&a, &b, tol));
        // Doubled ends at one position: one vertex.
        let a2 = edge([0.0, 0.0], [1.0, 0.0], 0, [10, 11], 2);
        let b2 = edge([1.0, 0.0], [2.0, 0.0], 1, [21, 20], 1);
        assert!(edges_conflict(&a2, &b2, tol));
        let b3 = edge([1.0 + 1e-6, 0.0], [2.0, 0.0], 1, [21, 20], 1);
        assert!(!edges_conflict(&a2, &b3, tol));
    }

    #[test]
    fn the_conflict_choice_keeps_one_face_per_element_in_priority_order() {
        let tol = 1e-9;
        // A depth limit of 1: the allowance is 0.25 (all values exact in binary).
        let switch = SWITCH_DEPTH * 1.0;
        // Edges 0 and 1 of element 0 (a corner), edge 2 of element 1, unrelated.
        let geom = [
            edge([0.0, 0.0], [1.0, 0.0], 0, [0, 1], 0),
            edge([1.0, 0.0], [1.0, 1.0], 0, [1, 2], 0),
            edge([5.0, 0.0], [6.0, 0.0], 1, [4, 5], 0),
        ];
        let cands = |pens: &[(f64, bool)]| -> Vec<Candidate> {
            let c =
                |(k, &(pen, h)): (usize, &(f64, bool))| Candidate::new(k, k as u32, pen, h, switch);
            pens.iter().enumerate().map(c).collect()
        };
        // (kept, ruled out), each in run order.
        let choose = |pens: &[(f64, bool)]| {
            let mut c = cands(pens);
            keep_one_face(&mut c, &geom, tol, |_| true);
            let pairs = |kept: bool| -> Vec<u32> {
                c.iter()
                    .filter(|c| c.kept == kept)
                    .map(|c| c.pair)
                    .collect()
            };
            (pairs(true), pairs(false))
        };
        // Least penetration first: pair 1 (edge 1) rules out pair 0 (its element's other
        // edge); pair 2, of another element, is kept too.
        let none = |pen: f64| (pen, false);
        let with = |pen: f64| (pen, true);
        assert_eq!(
            choose(&[none(0.5), none(0.25), none(0.75)]),
            (vec![1, 2], vec![0])
        );
        // History outranks depth by the allowance, and no further.
        assert_eq!(choose(&[with(0.375), none(0.25)]), (vec![0], vec![1]));
        assert_eq!(choose(&[with(0.625), none(0.25)]), (vec![1], vec![0]));
        // Equal keys: history first, else run order.
        assert_eq!(choose(&[none(0.25), with(0.5)]).0, vec![1]);
        assert_eq!(choose(&[none(0.25), none(0.25)]).0, vec![0]);
        // A pair the confirmation refuses rules nothing out.
        let mut c = cands(&[none(0.5), none(0.25)]);
        keep_one_face(&mut c, &geom, tol, |c| c.pair != 1);
        assert!(c[0].kept && !c[1].kept);
    }

    #[test]
    fn contact_point_and_relative_increment() {
        assert_eq!(weight_j(0.25, 2.0), 0.5);
        assert_eq!(weight_j(-0.1, 2.0), 0.0);
        assert_eq!(weight_j(0.7, 2.0), 1.0);
        // Along +x: `p` moves down by 1, the edge up by 1 at both ends: 2 more penetration
        // (y' is up, into the element), no shear.
        let (du_s, du_n) = relative_increment([0.0, -1.0], [0.0, 1.0], [0.0, 1.0], 0.5, [1.0, 0.0]);
        assert_eq!((du_s, du_n), (0.0, -2.0));
        // The edge's point interpolates its ends: `j` moving alone by 1 moves it by `w`.
        let (du_s, _) = relative_increment([0.0; 2], [0.0; 2], [1.0, 0.0], 0.25, [1.0, 0.0]);
        assert_eq!(du_s, -0.25);
    }

    #[test]
    fn springs_start_from_the_penetration_or_add_to_the_history() {
        let l = law(100.0, 10.0, 0.5, 0.0, 0.0);
        assert_eq!(spring_forces(None, &l, (0.3, 0.2), 0.01), (1.0, 0.0));
        assert_eq!(
            spring_forces(Some((2.0, 1.0)), &l, (0.5, 0.01), 0.9),
            (3.0, 6.0)
        );
        assert!(pulled_apart(-1e-300) && !pulled_apart(0.0));
    }

    #[test]
    fn coulomb_limit_with_and_without_cohesion() {
        let l = law(1.0, 1.0, 0.5, 0.0, 0.0);
        // Within friction: kept, and the tributary length is not made.
        assert_eq!(
            coulomb_limit(0.4, 1.0, &l, || panic!("not needed")),
            (0.4, false)
        );
        // Beyond: clipped with its sign.
        assert_eq!(coulomb_limit(-0.7, 1.0, &l, || 1.0), (-0.5, true));
        // Cohesion times the tributary length raises the limit.
        let c = law(1.0, 1.0, 0.5, 2.0, 0.0);
        assert_eq!(coulomb_limit(0.7, 1.0, &c, || 0.25), (0.7, false));
        assert_eq!(coulomb_limit(1.5, 1.0, &c, || 0.25), (1.0, true));
    }

    #[test]
    fn dashpot_of_the_reduced_mass() {
        // 2 zeta sqrt(k_n) = 4, m_eff = 1 * 3 / 4, du_n / dt = 2.
        let l = law(1.0, 1.0, 0.0, 0.0, 4.0);
        let d = dashpot(&l, 1.0, 3.0, 0.2, 10.0).unwrap();
        assert!((d - 4.0 * 0.75f64.sqrt() * 2.0).abs() < 1e-14);
        assert_eq!(
            dashpot(&law(1.0, 1.0, 0.0, 0.0, 0.0), 1.0, 3.0, 0.2, 10.0),
            None
        );
        assert_eq!(dashpot(&l, 0.0, 0.0, 0.2, 10.0), None);
    }

    #[test]
    fn edge_force_is_shared_by_the_contact_point_and_balances() {
        // Edge along +y (c, s) = (0, 1): n = (-1, 0).
        let (f, fj) = edge_force(2.0, 1.0, [0.0, 1.0], 0.25);
        assert_eq!(f, [-2.0, 1.0]);
        assert_eq!(fj, [-0.5, 0.25]);
        // p takes -F, i takes F - w F, j takes w F: the three sum to zero.
        for d in 0..2 {
            assert_eq!(-f[d] + (f[d] - fj[d]) + fj[d], 0.0);
        }
    }
}
