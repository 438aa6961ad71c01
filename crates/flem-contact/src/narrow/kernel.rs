//! The fast narrow phase: the law of [`super::law`] run node by node over a chunk of the
//! pair list, behind one entry point, [`narrow_chunk`] (and [`scatter`], the force sums of
//! the waves). It adds to the law only the ways to run it fast: the step's edge table,
//! the touching pairs gathered as the touch test finds them, the inside-element check and
//! the tributary length made only where they decide, prefetches of the edge records
//! ahead of the node, and a build for processors with AVX2.
//!
//! # Invariants (every `unsafe` site of the crate is in this file and rests on these)
//! 1. The force sink holds one entry per element node of the surface that made the pair
//!    list ([`ForceSink::new`] asserts it), and every node a contact writes (its node `p`,
//!    the ends `i`, `j` of its edge) is an element node of that surface
//!    (`Surface::build` checks every element's nodes against the node count).
//! 2. Sinks used at one time on several threads write disjoint entries: they are those of
//!    the blocks of one colour, which share no node or edge end (`schedule::Colouring::colour`
//!    establishes it at each refresh; a unit test checks it on the pair list), or, in the
//!    waves, the scatter's alone (the narrow phase there adds no force).
//! 3. The AVX2 build runs only where the processor has the features it is compiled for
//!    (detected at run time by [`has_avx2`]).
//!
//! Nothing here checks them again in the loop.

use std::marker::PhantomData;

use super::edge_table::EdgeGeom;
use super::law::{
    coulomb_limit, dashpot, edge_force, edge_frame, find_donor, inside_element, keep_one_face,
    pulled_apart, relative_increment, spring_forces, touch, touches_in_reflex_gap,
    tributary_length, weight_j, Candidate, Touch, SWITCH_DEPTH,
};
use super::{
    runs, ChunkOut, Contact, ContactNote, Counts, NodeOfRun, NodeRun, Pair, StepInput, ACTIVE,
    BROKEN, DONATED, HANDED, OUT, OUT_J, SLIDING, TOUCH,
};

/// Pair flag (transient): touching by eq. (6), without history, and not yet checked to lie
/// inside the edge's element. That check (`law::inside_element`, four cross products
/// over the element's corners) is made only when the pair would carry force: when the
/// conflict choice picks it, when it would receive a handed-over history, or in the force
/// law. It decides the same as checking every pair first (the reference does), and takes
/// the check off the pairs that lose their conflict at every step (about two per node in
/// a fully separated mesh).
const UNSURE: u16 = 256;

/// The narrow phase prefetches the edge records (the step's [`EdgeGeom`] and the surface's
/// `Edge`, whose ends the law reads) of the pairs up to this many past the end of the node
/// it works on, about two nodes ahead: the pairs are in node order but their edges are
/// scattered over the surface, and the loads of those records are where the kernel waits
/// most.
const PREFETCH_AHEAD: usize = 12;

/// The scatter prefetches the force entries of the edge nodes of the contact this many
/// ahead.
const SCATTER_AHEAD: usize = 8;

/// What the narrow phase of a chunk does with its contacts.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sums {
    /// Add each contact's force into the sink as it is made (else keep the contact in the
    /// chunk's output, for [`scatter`]).
    pub apply: bool,
    /// Keep a note of each contact, for its record.
    pub keep: bool,
}

/// The scratch of one chunk's narrow phase, as long as its longest run of one node's
/// pairs (sized with the pair list: the step allocates nothing).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    /// The touch test's `[x', y']` of each pair of the run.
    ab: Vec<[f64; 2]>,
    /// The run's touching pairs, for the conflict choice.
    cands: Vec<Candidate>,
}

impl Scratch {
    /// Sized for runs of at most `longest` pairs.
    pub fn resize(&mut self, longest: usize) {
        self.ab.resize(longest, [0.0; 2]);
        self.cands.resize(longest, Candidate::default());
    }
}

/// The contact forces of a step, one entry per element node, as the narrow phase adds
/// into them: the caller's `&mut [[f64; 2]]` as a pointer and a length, which the blocks
/// of chunks of one colour share across threads (invariant 2).
#[derive(Clone, Copy)]
pub(crate) struct ForceSink<'a> {
    ptr: *mut [f64; 2],
    len: usize,
    _forces: PhantomData<&'a mut [[f64; 2]]>,
}

// SAFETY: a sink is only written through (`apply_contact`), by threads that write
// disjoint entries (invariant 2); the borrow it was made from outlives every use (`'a`).
#[allow(unsafe_code)]
unsafe impl Send for ForceSink<'_> {}
#[allow(unsafe_code)]
unsafe impl Sync for ForceSink<'_> {}

impl<'a> ForceSink<'a> {
    /// The sink of `force`, which must hold one entry per element node of the surface of
    /// the pair list (`n_element_nodes`): invariant 1, established here.
    pub fn new(force: &'a mut [[f64; 2]], n_element_nodes: usize) -> Self {
        assert_eq!(
            force.len(),
            n_element_nodes,
            "one force entry per element node"
        );
        ForceSink {
            ptr: force.as_mut_ptr(),
            len: force.len(),
            _forces: PhantomData,
        }
    }
}

/// Eqs. (13)-(15): the force of contact `ct` into `force` (`law::edge_force`): `p` takes
/// `-F`, `i` takes `F - w F`, `j` takes `w F`.
#[inline(always)]
fn apply_contact(force: ForceSink, ct: &Contact) {
    let (p, i, j) = (ct.node as usize, ct.ends[0] as usize, ct.ends[1] as usize);
    let (f, fj) = edge_force(ct.normal_force, ct.shear_force, ct.dir, ct.w);
    debug_assert!(p < force.len && i < force.len && j < force.len);
    for d in 0..2 {
        // SAFETY: `p`, `i`, `j` are below the sink's length and no other thread writes
        // their entries meanwhile (invariants 1 and 2); each is written through its
        // pointer in turn, never through two live references.
        #[allow(unsafe_code)]
        unsafe {
            (*force.ptr.add(p))[d] -= f[d];
            (*force.ptr.add(i))[d] += f[d] - fj[d];
            (*force.ptr.add(j))[d] += fj[d];
        }
    }
}

/// Asks the processor to bring the cache line of `p` into its caches (all levels).
#[inline(always)]
#[allow(unsafe_code)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint: it never dereferences its address (any address is
    // allowed, and it cannot fault), and `sse`, which provides it, is part of every
    // x86_64 target. `unsafe` because the standard library's prefetch is not stable.
    unsafe {
        std::arch::x86_64::_mm_prefetch(p.cast::<i8>(), std::arch::x86_64::_MM_HINT_T0)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// One chunk of the pair list as the kernel works on it: its pairs, its nodes' runs, its
/// scratch and its output.
pub(crate) struct ChunkWork<'c> {
    pub pairs: &'c mut [Pair],
    pub nodes: &'c [NodeRun],
    pub scratch: &'c mut Scratch,
    pub out: &'c mut ChunkOut,
}

/// The narrow phase of one chunk, node by node, into its output (and, with
/// `sums.apply`, `force`): the one entry point of the kernel. The build for processors
/// with AVX2 where this one has it, else the target's baseline build; the two give the
/// same bits (AVX2 without FMA changes the encoding of the instructions, never a
/// rounding: Rust does not contract `a * b + c`).
pub(crate) fn narrow_chunk(chunk: ChunkWork, inp: &StepInput, force: ForceSink, sums: Sums) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the processor has the features the build needs (invariant 3).
        #[allow(unsafe_code)]
        unsafe {
            narrow_chunk_avx2(chunk, inp, force, sums)
        };
        return;
    }
    narrow_chunk_body(chunk, inp, force, sums);
}

/// Whether this processor has AVX2 and the bit instructions (BMI1, BMI2, LZCNT, POPCNT)
/// that every processor with AVX2 has had since (the detection is made once and cached
/// by the standard library).
#[cfg(target_arch = "x86_64")]
#[inline]
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// [`narrow_chunk_body`] compiled for processors with AVX2: the kernel is scalar
/// double-precision arithmetic, and in the baseline's two-operand SSE2 code a good share
/// of its instructions are register copies, which the three-operand AVX encoding drops.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
fn narrow_chunk_avx2(chunk: ChunkWork, inp: &StepInput, force: ForceSink, sums: Sums) {
    narrow_chunk_body(chunk, inp, force, sums);
}

/// The narrow phase of one chunk (inlined into each build of it).
#[inline(always)]
fn narrow_chunk_body(chunk: ChunkWork, inp: &StepInput, force: ForceSink, sums: Sums) {
    let ChunkWork {
        pairs,
        nodes,
        scratch,
        out,
    } = chunk;
    out.clear();
    let mut counts = Counts::default();
    let (geom, edges) = (inp.geom, inp.surface.edges());
    let n = pairs.len();
    // Pairs before this one have their edge records prefetched; it only moves forward.
    let mut ahead = 0;
    for (node, run) in runs(nodes) {
        let to = (run.end + PREFETCH_AHEAD).min(n);
        for pr in &pairs[ahead..to] {
            prefetch(geom.as_ptr().wrapping_add(pr.edge as usize));
            prefetch(edges.as_ptr().wrapping_add(pr.edge as usize));
        }
        ahead = to;
        let len = run.len();
        node_step(
            &mut pairs[run],
            &mut scratch.ab[..len],
            &mut scratch.cands[..len],
            node,
            inp,
            (out, &mut counts),
            force,
            sums,
        );
    }
    out.counts = counts;
}

/// Settles an [`UNSURE`] pair: it keeps `TOUCH` only if `p` lies inside the edge's element.
/// Returns whether it still touches.
#[inline(always)]
fn settle(pr: &mut Pair, inp: &StepInput, xp: [f64; 2]) -> bool {
    if pr.flags & UNSURE != 0 {
        pr.flags &= !UNSURE;
        if !inside_element(inp, pr.edge, xp, inp.vertex_tolerance) {
            pr.flags &= !TOUCH;
            return false;
        }
    }
    true
}

/// Steps 1-8 of the module doc of `narrow` for the pairs of one node (`run`, in edge
/// order; `ab` and `cands`: scratch, one entry per pair). Writes only into `run`, the
/// scratch, the output and counters, and (with `sums.apply`) `force`.
// Eight arguments: the counters are a borrow of their own, apart from the output's
// vectors, so that they stay in registers (see `Counts`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn node_step(
    run: &mut [Pair],
    ab: &mut [[f64; 2]],
    cands: &mut [Candidate],
    node: NodeOfRun,
    inp: &StepInput,
    (out, counts): (&mut ChunkOut, &mut Counts),
    force: ForceSink,
    sums: Sums,
) {
    let NodeOfRun { node, cand } = node;
    let (tol, depth) = (inp.vertex_tolerance, inp.depth_limit);
    let switch = SWITCH_DEPTH * depth;
    let p = node as usize;
    let (xp, du_p, mass_p) = (inp.x[p], inp.du[p], inp.mass[p]);
    // 1. Touch test (eq. 6), clearing the last step's transient flags; the touching pairs
    // gathered for the conflict choice while their `y'` is at hand.
    let (mut touching, mut n_cands, mut outside) = (0usize, 0usize, 0usize);
    // Pairs in contact that no longer touch: the donors of step 3.
    let mut lost = 0usize;
    for k in 0..run.len() {
        let pr = &mut run[k];
        pr.flags &= ACTIVE;
        let active = pr.flags != 0;
        lost += active as usize;
        let q = edge_frame(xp, &inp.geom[pr.edge as usize]);
        match touch(q, active, depth, tol) {
            Touch::Apart => continue,
            Touch::Over => {
                // Without history, inside the element is checked only if it comes to
                // matter.
                pr.flags |= if active { TOUCH } else { TOUCH | UNSURE };
                lost -= active as usize;
                cands[n_cands] = Candidate::new(k, pr.edge, q.normal, active, switch);
                n_cands += 1;
                touching += 1;
            }
            Touch::Beyond { at_j } => {
                pr.flags |= if at_j { OUT | OUT_J } else { OUT };
                outside += 1;
            }
        }
        ab[k] = [q.along, q.normal];
    }
    // The touching pairs changed after they were gathered (gather them again).
    let mut stale = false;
    if outside > 1 {
        // The gap of a reflex vertex: such a pair touches if `p` is inside its element (or
        // it is in contact already), the law clamping the contact point to the vertex.
        for k in 0..run.len() {
            if touches_in_reflex_gap(run, k, xp, inp) {
                run[k].flags |= TOUCH;
                touching += 1;
                lost -= (run[k].flags & ACTIVE != 0) as usize;
                stale = true;
            }
        }
    }
    if lost > 0 && touching > 0 {
        // 3. Handover: a new pair takes the history of the pair that just slid off the end
        // of the consecutive edge.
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
    if stale {
        n_cands = 0;
        for (k, pr) in run.iter().enumerate() {
            if pr.flags & TOUCH != 0 {
                let h = pr.history().is_some();
                cands[n_cands] = Candidate::new(k, pr.edge, ab[k][1], h, switch);
                n_cands += 1;
            }
        }
    }
    let cands = &mut cands[..n_cands];
    // 2 and 4. One face per element and one of two consecutive edges.
    if n_cands > 1 {
        keep_one_face(cands, inp.geom, tol, |c| {
            settle(&mut run[c.pair as usize], inp, xp)
        });
    } else if let Some(c) = cands.first_mut() {
        c.kept = true;
    }
    // 5-8. Force law, for the pairs kept, in run order; the others lose their touch.
    let mut law = NodeLaw {
        node,
        xp,
        material: inp.surface.node_material(cand),
        du: du_p,
        mass: mass_p,
        cand,
        trib: f64::NAN,
    };
    // Whether a pair with history lost its conflict (its history is then cleared).
    let mut lost_conflict = false;
    for c in cands.iter() {
        let k = c.pair as usize;
        if c.kept {
            law.apply(&mut run[k], ab[k], inp, out, counts, force, sums);
        } else {
            run[k].flags &= !(TOUCH | UNSURE);
            lost_conflict |= c.history;
        }
    }
    // Pairs not in contact now keep no history: only pairs that had one need clearing
    // (the others hold none), those that lost their touch (`lost`) or their conflict.
    if lost > 0 || lost_conflict {
        clear_history_of_the_untouched(run);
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
    material: u32,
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
    /// The node's tributary length (`law::tributary_length`), made once per node and
    /// step, where first needed.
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

    /// Steps 5-8 for touching pair `pr` (with its touch test's `[x', y']`, `ab`): its
    /// forces, its history, its counts, its force or contact, its note. A pair that lies
    /// outside the edge's element (unsure until now) or is pulled apart loses its touch.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn apply(
        &mut self,
        pr: &mut Pair,
        [along, normal]: [f64; 2],
        inp: &StepInput,
        out: &mut ChunkOut,
        counts: &mut Counts,
        force: ForceSink,
        sums: Sums,
    ) {
        if !settle(pr, inp, self.xp) {
            return;
        }
        let g: &EdgeGeom = &inp.geom[pr.edge as usize];
        let e = &inp.surface.edges()[pr.edge as usize];
        let (i, j) = (e.i as usize, e.j as usize);
        let w = weight_j(along, g.inv_length);
        let du = relative_increment(self.du, inp.du[i], inp.du[j], w, g.dir);
        let law = inp.law(self.material, g);
        let (f_n, f_s) = spring_forces(pr.history(), law, du, normal);
        if pulled_apart(f_n) {
            pr.flags = BROKEN | (pr.flags & HANDED);
            pr.f_n = 0.0;
            pr.f_s = 0.0;
            counts.broken += 1;
            return;
        }
        let (f_s, sliding) = coulomb_limit(f_s, f_n, law, || self.lazy_tributary_length(inp));
        let mut f_applied = f_n;
        let m_e = (1.0 - w) * inp.mass[i] + w * inp.mass[j];
        if let Some(f_d) = dashpot(law, self.mass, m_e, du.1, inp.inv_dt) {
            f_applied += f_d;
        }
        pr.f_n = f_n;
        pr.f_s = f_s;
        pr.flags |= ACTIVE | if sliding { SLIDING } else { 0 };
        // A fast-opening contact pushes nothing but is not broken while the spring is
        // compressed.
        let f_applied = f_applied.max(0.0);
        counts.sliding += sliding as usize;
        counts.max_penetration = crate::larger(counts.max_penetration, normal);
        counts.n_contacts += 1;
        let ct = Contact {
            node: self.node,
            ends: [e.i, e.j],
            w,
            dir: g.dir,
            normal_force: f_applied,
            shear_force: f_s,
        };
        if sums.apply {
            apply_contact(force, &ct);
        } else {
            out.contacts.push(ct);
        }
        if sums.keep {
            out.notes.push(ContactNote {
                w,
                penetration: normal,
                normal_force: f_applied,
            });
        }
    }
}

/// Eqs. (13)-(15) for the waves: each contact's force into `force`, sequentially in pair
/// order (so the sums are the same for any number of threads, and the same as the
/// one-thread narrow phase's, which adds them as it goes).
pub(crate) fn scatter<'c>(outs: impl IntoIterator<Item = &'c ChunkOut>, force: ForceSink) {
    for out in outs {
        let contacts = &out.contacts;
        for (k, ct) in contacts.iter().enumerate() {
            // The edge's nodes are scattered over the arrays: their force entries are
            // fetched a few contacts ahead.
            if let Some(ahead) = contacts.get(k + SCATTER_AHEAD) {
                prefetch(force.ptr.cast_const().wrapping_add(ahead.ends[0] as usize));
            }
            apply_contact(force, ct);
        }
    }
}
