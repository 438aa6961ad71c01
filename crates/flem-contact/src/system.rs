//! The contact system: surface, broad phase, pair list with history, and the per-step call.

use std::ops::Range;
use std::sync::{Mutex, OnceLock};

use rayon::prelude::*;

use crate::coincident::coincident_nodes;
use crate::history::{self, HistoryEntry};
use crate::narrow::{
    apply_contact, edge_geometry, edge_statics, record_of_pair, update_node_pairs, ChunkOut,
    Counts, EdgeGeom, ForceSink, NodeOfRun, Pair, StepInput, Touching, ACTIVE,
};
use crate::params::Law;
use crate::{BroadPhase, ContactConfig, ContactError, Edge, Surface};

/// Consecutive chunks coloured together and run in order, on one thread (see
/// [`ContactSystem::colour_chunks`]): at least this many, and more in a long list, so
/// that it has about [`COLOUR_BLOCKS`] blocks.
const MIN_COLOUR_BLOCK: usize = 8;
/// About this many blocks in a long pair list: enough for the threads to share each
/// colour evenly (a few tens a colour), few enough that each block's chunks find most
/// of their edges in the caches (a block's first chunks read edges its neighbours,
/// which run in another colour, read too).
const COLOUR_BLOCKS: usize = 128;

/// At most this many colours of chunks (see [`ContactSystem::colour_chunks`]): each is a
/// pass of its own over the chunks, and a pair list that needs more colours has little
/// locality to run in parallel with.
const MAX_COLOURS: usize = 16;
// The colouring's marks hold one bit a colour.
const _: () = assert!(MAX_COLOURS <= u16::BITS as usize);

/// At least this many blocks a colour, on average, for the colours to be used (see
/// [`ContactSystem::colour_chunks`]): fewer leave the threads little to share.
const MIN_BLOCKS_PER_COLOUR: usize = 4;

/// Below this many candidate pairs the narrow phase runs sequentially.
const PAR_MIN_PAIRS: usize = 4096;

/// Below this many exposed edges the per-step edge geometry is made sequentially.
const PAR_MIN_EDGES: usize = 16384;

/// Edges per parallel task of the edge geometry.
const GEOM_CHUNK: usize = 4096;

/// Target number of pairs in one chunk of the pair list (a chunk ends at the first node
/// boundary after this many): the unit of parallel work of the narrow phase. The chunking
/// depends on the pair list only, never on the number of threads.
const CHUNK_PAIRS: usize = 1024;

/// The narrow phase prefetches the edge records (the step's [`EdgeGeom`] and the surface's
/// [`Edge`], whose ends the law reads) of the pairs up to this many past the end of the
/// node it works on, about
/// two nodes ahead. The pairs are in node order but their edges are scattered over the
/// surface, and the loads of those records were where the kernel waited most (perf, 1e5
/// edges, one thread). Measured with the bench's grid, one thread, prefetching on and
/// off in alternated batches of one process: 4-13% less time per edge at 1e5 edges,
/// 11-18% at 1e6, and 2-3% more at 1e4, where everything is in cache and only the
/// prefetches' own instructions count. 8 pairs gained less; prefetching also the
/// displacement increments of the edges' nodes gained nothing more. (The [`Edge`] record
/// took the place of a per-step table of the ends' kinematics, see `edge_geometry`:
/// without its prefetch the stage ran 4% slower on the Intel machine, eight alternated
/// runs.)
const PREFETCH_AHEAD: usize = 12;

/// Chunks per thread in one wave of the parallel narrow phase (the scatter of a wave runs
/// beside the making of the next): enough that the threads share each wave evenly, few
/// enough that the last wave's scatter, which runs alone, is short. The waves change no
/// sum (the scatter takes the chunks in order whatever their waves), so the size may
/// follow the number of threads. Measured on two threads, 1e5 edges, alternated runs (very
/// noisy): 32 the fastest of 2, 8, 32 and 64 by the least run of each in two sets of
/// three, and 8-16% faster than one scatter after the whole narrow phase by the same
/// measure.
const WAVE_CHUNKS_PER_THREAD: usize = 32;

/// The scatter prefetches the force entries of the edge nodes of the contact this many
/// ahead.
const SCATTER_AHEAD: usize = 8;

/// Asks the processor to bring the cache line of `p` into its caches (all levels).
#[inline(always)]
#[allow(unsafe_code)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint: it never dereferences its address (any address is
    // allowed, and it cannot fault), and `sse`, which provides it, is part of every
    // x86_64 target. The `unsafe` is for the measured gain given at `PREFETCH_AHEAD`:
    // the standard library's prefetch is not stable.
    unsafe {
        std::arch::x86_64::_mm_prefetch(p.cast::<i8>(), std::arch::x86_64::_MM_HINT_T0)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// A run of whole nodes of the sorted pair list, with the narrow phase's output for it.
#[derive(Debug, Clone, Default)]
struct Chunk {
    pairs: Vec<Pair>,
    /// The nodes of `pairs`, in order: each with the end of its pairs (the start is the
    /// previous node's end). Made with the pair list, so that no step looks for the
    /// boundaries, and the pairs need not carry their node.
    nodes: Vec<NodeRun>,
    /// Scratch of the narrow phase, as long as the chunk's longest run of one node's
    /// pairs (sized with the pair list: the step allocates nothing).
    scratch: Vec<[f64; 2]>,
    out: ChunkOut,
    /// The colour of its block: blocks of one colour write disjoint force entries (see
    /// [`ContactSystem::colour_chunks`]).
    colour: u8,
}

/// One node of a [`Chunk`]: its pairs end before `end`.
#[derive(Debug, Clone, Copy)]
struct NodeRun {
    node: NodeOfRun,
    end: u32,
}

impl Chunk {
    /// The chunk's pairs, each with its node, in order.
    fn node_pairs(&self) -> impl Iterator<Item = (u32, &Pair)> + '_ {
        node_of_each_pair(&self.nodes).zip(&self.pairs)
    }

    /// As [`node_pairs`](Self::node_pairs), mutable.
    fn node_pairs_mut(&mut self) -> impl Iterator<Item = (u32, &mut Pair)> + '_ {
        node_of_each_pair(&self.nodes).zip(&mut self.pairs)
    }
}

/// The runs of a chunk whose nodes are `nodes`: each node with the range of its pairs.
fn runs(nodes: &[NodeRun]) -> impl Iterator<Item = (NodeOfRun, Range<usize>)> + '_ {
    let mut start = 0;
    nodes.iter().map(move |r| {
        let run = start..r.end as usize;
        start = run.end;
        (r.node, run)
    })
}

/// The node of each pair of a chunk whose nodes are `nodes`, in pair order.
fn node_of_each_pair(nodes: &[NodeRun]) -> impl Iterator<Item = u32> + '_ {
    runs(nodes).flat_map(|(n, run)| std::iter::repeat_n(n.node, run.len()))
}

/// One contact of the current step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// Element node `p` that penetrates.
    pub node: u32,
    /// Index of the edge in [`ContactSystem::exposed_edges`].
    pub edge: u32,
    /// Element owning the edge.
    pub element: u32,
    /// Local index of the edge in its element.
    pub local: u8,
    /// Contact point on the edge (projection of `p`) [m].
    pub point: [f64; 2],
    /// Unit normal of the edge, into its element (`y'`) [-]; the force on `p` is
    /// `-(normal_force * normal + shear_force * t)` with `t = (normal[1], -normal[0])`.
    pub normal: [f64; 2],
    /// Penetration `y'_p` [m].
    pub penetration: f64,
    /// Applied normal force [N/m] (spring plus dashpot, >= 0).
    pub normal_force: f64,
    /// Shear force [N/m] along the edge (`i -> j`).
    pub shear_force: f64,
    /// The shear force is at the Coulomb limit.
    pub sliding: bool,
}

/// Counters of one [`ContactSystem::compute`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactStats {
    /// Candidate (node, edge) pairs from the broad phase.
    pub candidate_pairs: usize,
    /// Pairs in contact (force carried).
    pub contacts: usize,
    /// Contacts at the Coulomb limit.
    pub sliding: usize,
    /// Contacts broken by a pull this step.
    pub broken: usize,
    /// Histories handed over to a consecutive edge this step.
    pub handovers: usize,
    /// The pair list was rebuilt this step (skin exceeded, topology or history changed).
    pub refreshed: bool,
    /// Largest penetration among the contacts [m].
    pub max_penetration: f64,
}

/// Edge-to-node contact between the separated parts of a FLEM mesh (METHOD.md section 4).
///
/// Owns the contact surface, the broad phase, the candidate pair list with the contact
/// history, and scratch buffers; the state it keeps across steps is the history
/// ([`history`](Self::history) / [`set_history`](Self::set_history) for restarts).
///
/// Per step, [`compute`](Self::compute):
/// 1. skin check: if a candidate node moved more than `margin / 2` since the last
///    refresh, refit the trees (rebuild them every `rebuild_interval` refreshes) and
///    rebuild the candidate pair list by a tree-against-tree traversal, dropping excluded
///    pairs, sorted by (node, edge), history carried over by key;
/// 2. narrow phase node by node, each contact's force added into `force` as it is made:
///    the pair list's chunks in blocks coloured (at the refresh) so that the blocks of
///    one colour write disjoint force entries, colour by colour, the blocks of a colour
///    in parallel; so each entry receives its terms in an order fixed by the pair list,
///    and the sums are the same for any number of threads;
/// 3. only for a pair list that colours badly (nodes numbered without locality), on
///    several threads: the narrow phase in waves that keep their contacts, each wave
///    scattered into `force` sequentially in pair order beside the making of the next
///    (one thread adds them as it makes them, in that same order).
pub struct ContactSystem {
    config: ContactConfig,
    laws: Vec<Law>,
    /// Some law has cohesion (the force law then needs the nodes' tributary lengths).
    any_cohesion: bool,
    surface: Surface,
    broad: BroadPhase,
    /// The sorted candidate pair list, cut into chunks of whole nodes; only the first
    /// `n_chunks` are in use (the rest keep their memory for the next refresh).
    chunks: Vec<Chunk>,
    n_chunks: usize,
    n_pairs: usize,
    /// Colours of the chunks in use (0: the pair list colours badly, and the chunks are
    /// processed in order; see [`colour_chunks`](Self::colour_chunks)).
    n_colours: usize,
    /// Chunks a block of one colour (see [`colour_chunks`](Self::colour_chunks)).
    colour_block: usize,
    /// The most blocks between two blocks that write one force entry (see [`sweep`]).
    colour_lag: usize,
    /// Scratch of the colouring: the colours of the blocks that write each element
    /// node's force, one bit each ([`MAX_COLOURS`] bits), and the entries one block
    /// writes.
    node_colours: Vec<u16>,
    colour_scratch: Vec<u32>,
    edge_stamps: Vec<u32>,
    first_block: Vec<u32>,
    /// Per element node: it coincided with a node of another junction when the surface
    /// was made (see `coincident`).
    doubled: Vec<bool>,
    /// Per-step edge geometry (one entry per exposed edge).
    geom: Vec<EdgeGeom>,
    raw: Vec<u64>,
    /// History waiting to be merged into the next pair list.
    pending: Vec<HistoryEntry>,
    /// `pending` is the authoritative history (set by a topology change or a restore).
    pending_set: bool,
    /// The pair list must be rebuilt before the next narrow phase.
    pairs_stale: bool,
    has_topology: bool,
    refreshes_since_rebuild: u32,
    /// Contacts of the last step: made on demand by [`contacts`](Self::contacts) from the
    /// chunks' narrow-phase output (most steps nobody reads them).
    records: OnceLock<Vec<ContactRecord>>,
    /// The memory of the last step's `records`, kept for the next.
    spare: Mutex<Vec<ContactRecord>>,
    n_contacts: usize,
    /// Whether the next [`compute`](Self::compute) is to keep its contacts for
    /// [`contacts`](Self::contacts) (see [`set_keep_records`](Self::set_keep_records)).
    keep_records: bool,
    /// Whether the last step kept a note of each contact (its records can be made).
    records_kept: bool,
}

impl ContactSystem {
    /// A system with no surface yet; call [`update_topology`](Self::update_topology)
    /// before the first [`compute`](Self::compute).
    pub fn new(config: ContactConfig) -> Self {
        let n = config.n_materials();
        let mut laws = Vec::with_capacity(n * n);
        for a in 0..n as u32 {
            for b in 0..n as u32 {
                laws.push(Law::from(config.params(a, b)));
            }
        }
        let broad = BroadPhase::new(
            config.margin(),
            config.depth_limit(),
            config.vertex_tolerance(),
        );
        let any_cohesion = laws.iter().any(|l| l.cohesion > 0.0);
        ContactSystem {
            config,
            laws,
            any_cohesion,
            surface: Surface::new(),
            broad,
            chunks: Vec::new(),
            n_chunks: 0,
            n_pairs: 0,
            n_colours: 0,
            colour_block: MIN_COLOUR_BLOCK,
            colour_lag: 0,
            node_colours: Vec::new(),
            colour_scratch: Vec::new(),
            edge_stamps: Vec::new(),
            first_block: Vec::new(),
            doubled: Vec::new(),
            geom: Vec::new(),
            raw: Vec::new(),
            pending: Vec::new(),
            pending_set: false,
            pairs_stale: true,
            has_topology: false,
            refreshes_since_rebuild: 0,
            records: OnceLock::new(),
            spare: Mutex::new(Vec::new()),
            n_contacts: 0,
            keep_records: true,
            records_kept: true,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ContactConfig {
        &self.config
    }

    /// Rebuilds the surface (exposed edges, candidate nodes) and the broad-phase trees for
    /// connectivity `elements`, materials `element_material`, junctions `group` and
    /// positions `x`. Call once at the start and after every separation event (whenever
    /// `group` changes). The contact history is kept (it is keyed by node, element and
    /// local edge). Allocates.
    pub fn update_topology(
        &mut self,
        elements: &[[u32; 4]],
        element_material: &[u32],
        group: &[u32],
        x: &[[f64; 2]],
    ) -> Result<(), ContactError> {
        let n_mat = self.config.n_materials();
        if let Some((e, &m)) = element_material
            .iter()
            .enumerate()
            .find(|(_, &m)| m as usize >= n_mat)
        {
            return Err(ContactError::MaterialOutOfRange {
                element: e as u32,
                material: m,
                n_materials: n_mat,
            });
        }
        check_len("x", x.len(), group.len())?;
        let surface = Surface::build(elements, element_material, group)?;
        if !self.pending_set {
            self.pending.clear();
            history::extract(
                all_pairs(&self.chunks[..self.n_chunks]),
                self.surface.edges(),
                &mut self.pending,
            );
            self.pending_set = true;
        }
        // The last step's contacts stay readable over the new topology.
        let _ = self.try_contacts();
        self.surface = surface;
        self.doubled = coincident_nodes(&self.surface, group, x, self.coincidence_window(x));
        let (edges, materials) = (self.surface.edges(), self.surface.edge_materials());
        self.geom.clear();
        self.geom.resize(edges.len(), EdgeGeom::default());
        edge_statics(edges, materials, group, &self.doubled, &mut self.geom);
        self.n_chunks = 0;
        self.n_pairs = 0;
        self.broad.build(&self.surface, x);
        self.refreshes_since_rebuild = 0;
        self.pairs_stale = true;
        self.has_topology = true;
        Ok(())
    }

    /// The distance within which two surface nodes of different junctions count as
    /// doubled when the surface is made: twice the vertex tolerance of the longest exposed
    /// edge at `x` (the position rule compares within the tolerance of the longer of two
    /// edges; the slack covers edges that lengthen a little before the nodes part).
    fn coincidence_window(&self, x: &[[f64; 2]]) -> f64 {
        let longest = self.surface.edges().iter().fold(0.0f64, |m, e| {
            let (a, b) = (x[e.i as usize], x[e.j as usize]);
            m.max((b[0] - a[0]).hypot(b[1] - a[1]))
        });
        2.0 * self.config.vertex_tolerance() * longest
    }

    /// Adds the contact forces of this step into `force` (per element node) and returns the
    /// step's counters.
    ///
    /// `x`: current positions (end of the step's displacement), `du`: displacement
    /// increments over the step, `mass`: lumped mass per element node (used by the dashpot
    /// only), `group`: junction of each element node (must be the one given to the last
    /// [`update_topology`](Self::update_topology)), `dt`: the step [s] (dashpot only).
    /// All slices have one entry per element node. Allocates nothing once the buffers have
    /// grown to the problem (except when a refresh finds more pairs than ever before).
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        x: &[[f64; 2]],
        du: &[[f64; 2]],
        mass: &[f64],
        group: &[u32],
        dt: f64,
        force: &mut [[f64; 2]],
    ) -> Result<ContactStats, ContactError> {
        if !self.has_topology {
            return Err(ContactError::NoTopology);
        }
        let n = self.surface.n_element_nodes();
        check_len("x", x.len(), n)?;
        check_len("du", du.len(), n)?;
        check_len("mass", mass.len(), n)?;
        check_len("group", group.len(), n)?;
        check_len("force", force.len(), n)?;

        if let Some(v) = self.records.take() {
            *self.spare.get_mut().unwrap_or_else(|e| e.into_inner()) = v;
        }
        self.n_contacts = 0;
        let half = 0.5 * self.config.margin();
        // A pool of one thread takes the one-thread path (the same results, bit for bit):
        // it has nothing to share.
        let parallel = self.config.parallel && rayon::current_num_threads() > 1;
        let drifted = self.broad.max_drift_sq(&self.surface, x, parallel) > half * half;
        let refreshed = drifted || self.pairs_stale;
        if drifted {
            self.update_trees(x);
        }
        if refreshed {
            self.refresh_pairs(group);
        }

        // The tables' other parts were made with the surface (`group` is the one given
        // to `update_topology`).
        let edges = self.surface.edges();
        // The narrow phase reads the tables unchecked by pair edge: see `StepInput::geom_of`.
        assert!(self.geom.len() == edges.len());
        if parallel && edges.len() >= PAR_MIN_EDGES {
            self.geom
                .par_chunks_mut(GEOM_CHUNK)
                .zip(edges.par_chunks(GEOM_CHUNK))
                .for_each(|(g, e)| edge_geometry(e, x, g));
        } else {
            edge_geometry(edges, x, &mut self.geom);
        }

        let inp = StepInput {
            x,
            du,
            mass,
            group,
            doubled: &self.doubled,
            inv_dt: if dt > 0.0 { 1.0 / dt } else { 0.0 },
            surface: &self.surface,
            geom: &self.geom,
            laws: &self.laws,
            n_materials: self.config.n_materials(),
            depth_limit: self.config.depth_limit(),
            vertex_tolerance: self.config.vertex_tolerance(),
            any_cohesion: self.any_cohesion,
        };
        let chunks = &mut self.chunks[..self.n_chunks];
        let many = parallel && self.n_pairs >= PAR_MIN_PAIRS;
        let sink = ForceSink::new(force);
        let keep = self.keep_records;
        let waves = many && self.n_colours == 0;
        if self.n_colours > 0 {
            // Colour by colour, each block adding its contacts' forces as it makes them:
            // the blocks of one colour write disjoint entries (in parallel), so each entry
            // receives its terms colour by colour, and within a colour from one block in
            // pair order, whatever the threads (see `colour_chunks`).
            let block = |blk: &mut [Chunk]| {
                for ch in blk {
                    narrow_chunk_keeping::<true>(ch, &inp, sink, keep);
                }
            };
            if many {
                for colour in 0..self.n_colours as u8 {
                    let of_colour = |blk: &&mut [Chunk]| blk[0].colour == colour;
                    chunks
                        .par_chunks_mut(self.colour_block)
                        .filter(of_colour)
                        .for_each(block);
                }
            } else {
                // One thread: in a sweep nearly in block order (see `sweep`), which
                // gives every entry its terms in the same order as colour by colour.
                let size = self.colour_block;
                let n_in_use = chunks.len();
                let n_blocks = n_in_use.div_ceil(size);
                for (b, colour) in sweep(n_blocks, self.n_colours, self.colour_lag) {
                    let blk = &mut chunks[b * size..((b + 1) * size).min(n_in_use)];
                    if blk[0].colour == colour {
                        block(blk);
                    }
                }
            }
        } else if waves {
            // A pair list that colours badly (nodes numbered without locality): in waves
            // of consecutive chunks, the scatter of one wave (sequential, in chunk order,
            // so the sums are the same for any number of threads) running on one thread
            // while the others make the next wave, instead of after the last.
            let wave = WAVE_CHUNKS_PER_THREAD * rayon::current_num_threads();
            let (mut made, mut rest) = (&mut [][..], &mut chunks[..]);
            while !made.is_empty() || !rest.is_empty() {
                let w = wave.min(rest.len());
                let (now, later) = std::mem::take(&mut rest).split_at_mut(w);
                let last = std::mem::take(&mut made);
                rayon::join(
                    || scatter(last, sink),
                    || {
                        now.par_iter_mut()
                            .for_each(|ch| narrow_chunk_keeping::<false>(ch, &inp, sink, keep))
                    },
                );
                (made, rest) = (now, later);
            }
        } else {
            // One thread, the same order as the waves' scatter (chunk by chunk, pair by
            // pair), each contact's force added as it is made: the same sums bit for bit,
            // and the contacts are not read a second time.
            for ch in chunks.iter_mut() {
                narrow_chunk_keeping::<true>(ch, &inp, sink, keep);
            }
        }

        let mut stats = ContactStats {
            candidate_pairs: self.n_pairs,
            refreshed,
            ..ContactStats::default()
        };
        tally(chunks, &mut stats);
        self.n_contacts = stats.contacts;
        self.records_kept = keep;
        Ok(stats)
    }

    /// All candidate pairs with their nodes, in (node, edge) order.
    fn pairs(&self) -> impl Iterator<Item = (u32, &Pair)> + '_ {
        all_pairs(&self.chunks[..self.n_chunks])
    }

    /// Refit or rebuild the trees at `x` (skin exceeded).
    fn update_trees(&mut self, x: &[[f64; 2]]) {
        self.refreshes_since_rebuild += 1;
        if self.refreshes_since_rebuild >= self.config.rebuild_interval.max(1) {
            self.broad.rebuild(&self.surface, x);
            self.refreshes_since_rebuild = 0;
        } else {
            self.broad.refit(&self.surface, x);
        }
    }

    /// New candidate pair list from the trees, with the history carried over.
    fn refresh_pairs(&mut self, group: &[u32]) {
        if !self.pending_set {
            self.pending.clear();
            history::extract(
                all_pairs(&self.chunks[..self.n_chunks]),
                self.surface.edges(),
                &mut self.pending,
            );
        }
        self.raw.clear();
        self.broad.find_pairs(&mut self.raw);
        let s = &self.surface;
        let edges = s.edges();
        // Exclusions (rule 3): no contact with the node's own element, nor with an edge
        // joined to it through an intact junction at either end.
        self.raw.retain(|&key| {
            let (c, e) = ((key >> 32) as u32, key as u32);
            let edge = &edges[e as usize];
            let p = s.nodes()[c as usize] as usize;
            s.node_element(c) != edge.element
                && group[p] != group[edge.i as usize]
                && group[p] != group[edge.j as usize]
        });
        // Keys are unique, so an unstable sort gives one order whatever the threads.
        if self.config.parallel && self.raw.len() >= PAR_MIN_PAIRS {
            self.raw.par_sort_unstable();
        } else {
            self.raw.sort_unstable();
        }
        self.raw.dedup();
        let mut nc = 0;
        let mut prev = u32::MAX;
        for &key in &self.raw {
            let (c, e) = ((key >> 32) as u32, key as u32);
            let node = s.nodes()[c as usize];
            if nc == 0 || (node != prev && self.chunks[nc - 1].pairs.len() >= CHUNK_PAIRS) {
                if nc == self.chunks.len() {
                    self.chunks.push(Chunk::default());
                }
                self.chunks[nc].pairs.clear();
                self.chunks[nc].nodes.clear();
                nc += 1;
            }
            let ch = &mut self.chunks[nc - 1];
            if node != prev || ch.nodes.is_empty() {
                ch.nodes.push(NodeRun {
                    node: NodeOfRun { node, cand: c },
                    end: 0,
                });
            }
            ch.pairs.push(Pair {
                edge: e,
                ..Pair::default()
            });
            let end = ch.pairs.len() as u32;
            if let Some(r) = ch.nodes.last_mut() {
                r.end = end;
            }
            prev = node;
        }
        for ch in &mut self.chunks[..nc] {
            let longest = runs(&ch.nodes).map(|(_, run)| run.len()).max();
            ch.scratch.resize(longest.unwrap_or(0), [0.0; 2]);
        }
        self.n_chunks = nc;
        self.n_pairs = self.raw.len();
        history::merge(
            self.chunks[..nc].iter_mut().flat_map(Chunk::node_pairs_mut),
            edges,
            &self.pending,
        );
        self.pending.clear();
        self.pending_set = false;
        self.pairs_stale = false;
        self.colour_chunks();
    }

    /// Colours the blocks of consecutive chunks of the new pair list (of
    /// [`MIN_COLOUR_BLOCK`] chunks or more, about [`COLOUR_BLOCKS`] blocks) so that no two
    /// blocks of one colour add into one force entry: a block adds into the forces of its
    /// nodes and of the ends of its pairs' edges (a superset of what its contacts touch
    /// at any step until the next refresh). Greedily, in order, each block takes the
    /// least colour that no earlier block writing one of those entries has.
    ///
    /// Why: the blocks of one colour can then add their forces as they make them, in
    /// parallel, and each entry receives its terms in an order fixed by the pair list
    /// (colour by colour; within a colour from one block only, in pair order), so the
    /// sums are the same for any number of threads, without storing each contact for a
    /// sequential scatter. Nodes numbered with some locality (structured meshes, most
    /// mesh generators) give a few colours (two in the bench's fully separated grid).
    /// Blocks rather than chunks: a block's chunks run in order, each finding in the
    /// caches the edges its predecessor read (chunk by chunk, six colours, one thread ran
    /// 4-5% slower than in the natural order; in blocks of eight, within 1-3%).
    ///
    /// A pair list that needs more than [`MAX_COLOURS`] colours, or has fewer than
    /// [`MIN_BLOCKS_PER_COLOUR`] blocks a colour (nodes numbered without locality, or a
    /// small list), is left uncoloured (`n_colours == 0`): its chunks are processed in
    /// order, on several threads in waves with a sequential scatter. The choice depends
    /// on the pair list only, never on the threads.
    ///
    /// Cost: one sequential pass over the pairs, about 2.3 ms at 1e5 exposed edges (the
    /// bench's grid), 3% of a step with a refresh there.
    fn colour_chunks(&mut self) {
        let n = self.surface.n_element_nodes();
        self.node_colours.clear();
        self.node_colours.resize(n, 0);
        let (marks, edges) = (&mut self.node_colours, self.surface.edges());
        // The entries a block writes, gathered once into a list (the marks are read and
        // then set from it), each edge's ends once a block (an edge is in about six
        // pairs, nearly all of one block): `stamps` holds the last block (+ 1) that
        // listed each edge.
        let (written, stamps) = (&mut self.colour_scratch, &mut self.edge_stamps);
        stamps.clear();
        stamps.resize(edges.len(), 0);
        // The first block that writes each entry (where its mark is set), and the most
        // blocks between two that write one entry (the one-thread sweep's lag).
        let first = &mut self.first_block;
        first.clear();
        first.resize(n, 0);
        let mut lag = 0;
        let mut n_colours = 0;
        let block = (self.n_chunks / COLOUR_BLOCKS).max(MIN_COLOUR_BLOCK);
        self.colour_block = block;
        for (stamp, blk) in (1..).zip(self.chunks[..self.n_chunks].chunks_mut(block)) {
            written.clear();
            for ch in blk.iter() {
                for (node, run) in runs(&ch.nodes) {
                    written.push(node.node);
                    for pr in &ch.pairs[run] {
                        let e = pr.edge as usize;
                        if stamps[e] != stamp {
                            stamps[e] = stamp;
                            written.extend([edges[e].i, edges[e].j]);
                        }
                    }
                }
            }
            // The colours of the earlier blocks that write an entry this one writes.
            let taken = written.iter().fold(0, |t, &a| t | marks[a as usize]);
            let colour = (!taken).trailing_zeros() as usize;
            if colour >= MAX_COLOURS {
                self.n_colours = 0;
                return;
            }
            n_colours = n_colours.max(colour + 1);
            let bit = 1 << colour;
            let this = stamp as usize - 1;
            for &a in written.iter() {
                let a = a as usize;
                if marks[a] == 0 {
                    first[a] = this as u32;
                } else {
                    lag = lag.max(this - first[a] as usize);
                }
                marks[a] |= bit;
            }
            for ch in blk.iter_mut() {
                ch.colour = colour as u8;
            }
        }
        // Too few blocks a colour to share among threads (a small list, or nodes
        // numbered without locality): the waves instead.
        let n_blocks = self.n_chunks.div_ceil(block);
        self.colour_lag = lag;
        self.n_colours = if n_colours * MIN_BLOCKS_PER_COLOUR <= n_blocks {
            n_colours
        } else {
            0
        };
    }

    /// Whether the next [`compute`](Self::compute) calls keep their contacts, so that
    /// [`contacts`](Self::contacts) can make their records (default: yes). A driver that
    /// knows no one will read a step's contacts (no output frame is due) says no before
    /// it: the narrow phase then only counts them instead of keeping a 24-byte note of
    /// each. The forces, the history and the counters are the same either way, and so is
    /// the answer of [`try_contacts`](Self::try_contacts), on any number of threads.
    pub fn set_keep_records(&mut self, keep: bool) {
        self.keep_records = keep;
    }

    /// The contacts of the last [`compute`](Self::compute), in (node, edge) order, or
    /// `None` where that step did not keep them ([`set_keep_records`](Self::set_keep_records)).
    ///
    /// Made from the narrow phase's output on the first call after a step (so a step that
    /// nobody asks about pays nothing for them).
    pub fn try_contacts(&self) -> Option<&[ContactRecord]> {
        self.records_kept.then(|| self.records())
    }

    /// The contacts of the last [`compute`](Self::compute), in (node, edge) order (see
    /// [`try_contacts`](Self::try_contacts)).
    ///
    /// # Panics
    /// Where the last step did not keep its contacts: call `set_keep_records(true)`
    /// before the step whose contacts are wanted.
    pub fn contacts(&self) -> &[ContactRecord] {
        self.try_contacts().expect(
            "the last contact step did not keep its contacts: call \
             `set_keep_records(true)` before the step whose contacts are wanted",
        )
    }

    /// The records of the last step's kept contacts (made on first call).
    fn records(&self) -> &[ContactRecord] {
        self.records.get_or_init(|| {
            let mut v = std::mem::take(&mut *self.spare.lock().unwrap_or_else(|e| e.into_inner()));
            v.clear();
            v.reserve(self.n_contacts);
            let (edges, geom) = (self.surface.edges(), &self.geom);
            for ch in &self.chunks[..self.n_chunks] {
                // The contacts are the pairs the step left in contact, in pair order,
                // one note each.
                let mut notes = ch.out.notes.iter();
                for (node, pr) in ch.node_pairs().filter(|(_, pr)| pr.flags & ACTIVE != 0) {
                    let note = notes.next().expect("one note per pair left in contact");
                    v.push(record_of_pair(node, pr, note, edges, geom));
                }
                assert!(notes.next().is_none(), "one pair left in contact per note");
            }
            v
        })
    }

    /// Colours of the current pair list's chunks: each colour's chunks run in parallel,
    /// the colours one after another (0: the list colours badly and runs in waves with a
    /// sequential scatter; see `colour_chunks` in the source).
    pub fn chunk_colours(&self) -> usize {
        self.n_colours
    }

    /// Number of contacts of the last step.
    pub fn contact_count(&self) -> usize {
        self.n_contacts
    }

    /// Candidate (node, edge) pairs of the current list, as (element node, edge index).
    pub fn candidate_pairs(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.pairs().map(|(node, p)| (node, p.edge))
    }

    /// The contact history (pairs in contact at the end of the last step, or the history
    /// given to [`set_history`](Self::set_history) / kept over
    /// [`update_topology`](Self::update_topology) and not yet used), sorted by key.
    pub fn history(&self) -> Vec<HistoryEntry> {
        if self.pending_set {
            self.pending.clone()
        } else {
            let mut out = Vec::new();
            history::extract(self.pairs(), self.surface.edges(), &mut out);
            out
        }
    }

    /// Replaces the contact history (restart from a checkpoint). Entries whose pair is not
    /// a broad-phase candidate at the next step are dropped.
    pub fn set_history(&mut self, entries: &[HistoryEntry]) {
        self.pending.clear();
        self.pending.extend_from_slice(entries);
        self.pending.sort_unstable_by_key(HistoryEntry::key);
        self.pending.dedup_by(|a, b| a.key() == b.key());
        self.pending_set = true;
        self.pairs_stale = true;
    }

    /// Forgets all contact history: every pair starts afresh at the next step. Keeps the
    /// candidate pair list (no refresh).
    pub fn clear_history(&mut self) {
        // The last step's records are made from the pairs: made now, before the pairs
        // forget.
        let _ = self.try_contacts();
        self.pending.clear();
        for c in &mut self.chunks[..self.n_chunks] {
            for p in &mut c.pairs {
                *p = Pair {
                    edge: p.edge,
                    ..Pair::default()
                };
            }
        }
    }

    /// Exposed edges of the current surface, in (element, local) order.
    pub fn exposed_edges(&self) -> &[Edge] {
        self.surface.edges()
    }

    /// Candidate nodes (element nodes on exposed edges), ascending.
    pub fn candidate_nodes(&self) -> &[u32] {
        self.surface.nodes()
    }

    /// The contact surface.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// The broad phase (for inspection and benchmarks).
    pub fn broad_phase(&self) -> &BroadPhase {
        &self.broad
    }
}

/// [`narrow_chunk`] with `KEEP` chosen at run time (`keep`: the step keeps a note of each
/// contact for its records): the one place the three paths of `compute` pick the build.
#[inline(always)]
fn narrow_chunk_keeping<const APPLY: bool>(
    ch: &mut Chunk,
    inp: &StepInput,
    force: ForceSink,
    keep: bool,
) {
    if keep {
        narrow_chunk::<APPLY, true>(ch, inp, force);
    } else {
        narrow_chunk::<APPLY, false>(ch, inp, force);
    }
}

/// The narrow phase of one chunk, node by node, into its output: [`narrow_chunk_avx2`]
/// where the processor has AVX2, else the build for the target's baseline.
fn narrow_chunk<const APPLY: bool, const KEEP: bool>(
    ch: &mut Chunk,
    inp: &StepInput,
    force: ForceSink,
) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: `narrow_chunk_avx2` needs nothing but a processor with AVX2 and the bit
        // instructions it is built with, which `has_avx2` has just detected. The `unsafe`
        // is for the measured gain given at `narrow_chunk_avx2`.
        #[allow(unsafe_code)]
        unsafe {
            narrow_chunk_avx2::<APPLY, KEEP>(ch, inp, force)
        };
        return;
    }
    narrow_chunk_body::<APPLY, KEEP>(ch, inp, force);
}

/// Whether this processor has AVX2 and the bit instructions (BMI1, BMI2, LZCNT, POPCNT)
/// that every processor with AVX2 has had since (the detection is made once and cached
/// by the standard library). Tests can turn it off for their thread, to compare the two
/// builds.
#[cfg(target_arch = "x86_64")]
#[inline]
fn has_avx2() -> bool {
    #[cfg(test)]
    if crate::narrow::test_hooks::BASELINE_BUILD.get() {
        return false;
    }
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// [`narrow_chunk_body`] compiled for processors with AVX2 (nearly every x86_64
/// processor since 2013-2015; the build's target, x86_64's baseline, has SSE2 only).
///
/// Why: the kernel is scalar double-precision arithmetic, and in the baseline's
/// two-operand SSE2 code about a tenth of its instructions are register copies; with the
/// three-operand AVX encoding they go. Measured with the bench's grid at 1e5 edges, one
/// thread, the two builds alternated in batches of one process (five processes): 11%
/// fewer instructions in the narrow phase (cachegrind), 4-8% less time per edge by the
/// least batch, 1-19% by the median.
///
/// With it, the bit instructions of the same processors: the conflict choice and the law
/// walk bit sets (`trailing_zeros`, `x & (x - 1)`), one instruction each with BMI1
/// (`tzcnt`, `blsr`) instead of two or three: 2.3% fewer instructions in the narrow
/// phase (cachegrind, the same grid).
///
/// The same arithmetic: AVX2 without FMA changes how the instructions are encoded, never
/// a rounding (Rust does not contract `a * b + c` into a fused multiply-add), so the
/// forces are the same bit for bit with either build (tested), on any x86_64 processor.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
fn narrow_chunk_avx2<const APPLY: bool, const KEEP: bool>(
    ch: &mut Chunk,
    inp: &StepInput,
    force: ForceSink,
) {
    narrow_chunk_body::<APPLY, KEEP>(ch, inp, force);
}

/// The narrow phase of one chunk (inlined into each build of it).
#[inline(always)]
fn narrow_chunk_body<const APPLY: bool, const KEEP: bool>(
    ch: &mut Chunk,
    inp: &StepInput,
    force: ForceSink,
) {
    ch.out.clear();
    // The chunk's counters, stored into its output at the end (see `Counts`).
    let mut counts = Counts::default();
    let (geom, edges) = (inp.geom, inp.surface.edges());
    let pairs = &mut ch.pairs[..];
    let n = pairs.len();
    // Pairs before this one have their edge records prefetched (see `PREFETCH_AHEAD`); it
    // only moves forward, as `end` does.
    let mut ahead = 0;
    // The touching pairs of a node, for its conflict choice (see `update_node_pairs`).
    let mut table = Touching::new();
    for (node, run) in runs(&ch.nodes) {
        let to = (run.end + PREFETCH_AHEAD).min(n);
        for pr in &pairs[ahead..to] {
            prefetch(geom.as_ptr().wrapping_add(pr.edge as usize));
            prefetch(edges.as_ptr().wrapping_add(pr.edge as usize));
        }
        ahead = to;
        let ab = &mut ch.scratch[..run.len()];
        update_node_pairs::<APPLY, KEEP>(
            &mut pairs[run],
            ab,
            &mut table,
            node,
            inp,
            &mut ch.out,
            &mut counts,
            force,
        );
    }
    ch.out.counts = counts;
}

/// The order in which one thread runs the blocks `0..n_blocks` of `n_colours` colours:
/// at each time `t` (from 0), for each colour `c` in turn, block `t - c * lag`, if it has
/// that colour (the caller checks: the sweep yields `(block, colour)`).
///
/// Why: any order in which, of two blocks that write one entry, the one of lower colour
/// runs first gives each entry its terms in the order the colours do one after another
/// (each entry is written by at most one block a colour), so the sums are those of
/// several threads. Two such blocks are at most `lag` blocks apart, so block `b` of
/// colour `c` runs at `t = b + c * lag` no earlier than any block of lower colour it
/// shares an entry with (and after it at the same `t`). The sweep stays near block
/// order (two colours, `lag` 1: blocks 0, 2, 1, 4, 3, ...), each block finding its
/// neighbours' edges in the caches; colour by colour, one thread ran 1-3% slower.
fn sweep(n_blocks: usize, n_colours: usize, lag: usize) -> impl Iterator<Item = (usize, u8)> {
    let times = n_blocks + n_colours.saturating_sub(1) * lag;
    (0..times)
        .flat_map(move |t| (0..n_colours).map(move |c| (t, c)))
        .filter_map(move |(t, c)| {
            let b = t.checked_sub(c * lag)?;
            (b < n_blocks).then_some((b, c as u8))
        })
}

/// The pairs of `chunks` with their nodes, in order.
fn all_pairs(chunks: &[Chunk]) -> impl Iterator<Item = (u32, &Pair)> + '_ {
    chunks.iter().flat_map(Chunk::node_pairs)
}

fn check_len(what: &'static str, len: usize, expected: usize) -> Result<(), ContactError> {
    if len == expected {
        Ok(())
    } else {
        Err(ContactError::LengthMismatch {
            what,
            len,
            expected,
        })
    }
}

/// Eqs. (10)-(15): each contact's force into `force`, sequentially in pair order (so the
/// sums are the same for any number of threads, and the same as the one-thread narrow
/// phase's, which adds them as it goes).
fn scatter(chunks: &[Chunk], force: ForceSink) {
    for ch in chunks {
        let contacts = &ch.out.contacts;
        for (k, ct) in contacts.iter().enumerate() {
            // The edge's nodes are scattered over the arrays: their force entries are
            // fetched a few contacts ahead (see `SCATTER_AHEAD`).
            if let Some(ahead) = contacts.get(k + SCATTER_AHEAD) {
                prefetch(force.as_ptr().wrapping_add(ahead.ends[0] as usize));
            }
            apply_contact(force, ct);
        }
    }
}

/// The step's counters from the chunks' outputs (sums and a maximum: independent of the
/// order).
fn tally(chunks: &[Chunk], stats: &mut ContactStats) {
    for ch in chunks {
        let o = &ch.out.counts;
        stats.broken += o.broken;
        stats.handovers += o.handovers;
        stats.sliding += o.sliding;
        stats.max_penetration = stats.max_penetration.max(o.max_penetration);
        stats.contacts += o.n_contacts;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narrow::test_hooks::{BASELINE_BUILD, EAGER, REJECTED};
    use crate::ContactParams;

    /// The one-thread sweep runs every block once, and of two blocks at most `lag`
    /// apart the one of lower colour first (as colour by colour does), for colourings
    /// of every kind; two alternating colours with `lag` 1 stay near block order.
    #[test]
    fn the_sweep_runs_each_block_once_lower_colours_first_within_the_lag() {
        let mut seed = 7u64;
        let mut rnd = |m: usize| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as usize % m
        };
        for _ in 0..200 {
            let (n_blocks, n_colours, lag) = (1 + rnd(40), 1 + rnd(5), rnd(6));
            let colour: Vec<u8> = (0..n_blocks).map(|_| rnd(n_colours) as u8).collect();
            let order: Vec<usize> = sweep(n_blocks, n_colours, lag)
                .filter(|&(b, c)| colour[b] == c)
                .map(|(b, _)| b)
                .collect();
            let mut seen = order.clone();
            seen.sort_unstable();
            assert_eq!(
                seen,
                (0..n_blocks).collect::<Vec<_>>(),
                "{colour:?} lag {lag}"
            );
            let at: Vec<usize> = {
                let mut at = vec![0; n_blocks];
                order.iter().enumerate().for_each(|(k, &b)| at[b] = k);
                at
            };
            for a in 0..n_blocks {
                for b in a.saturating_sub(lag)..(a + lag + 1).min(n_blocks) {
                    if colour[a] < colour[b] {
                        assert!(at[a] < at[b], "{colour:?} lag {lag}: {a} before {b}");
                    }
                }
            }
        }
        let alternating: Vec<usize> = sweep(6, 2, 1)
            .filter(|&(b, c)| b % 2 == c as usize)
            .map(|(b, _)| b)
            .collect();
        assert_eq!(alternating, [0, 2, 1, 4, 3, 5]);
    }

    /// The colouring's claim, checked directly on a pair list that colours (the 64 x 64
    /// grid): no two blocks of one colour write one force entry (a block writes the
    /// forces of its nodes and of its pairs' edge ends), and two blocks that share an
    /// entry are at most the sweep's lag apart. The bitwise thread-count tests would
    /// catch a race only by chance.
    #[test]
    fn no_two_blocks_of_one_colour_write_one_force_entry() {
        let (elements, material, group, x) = shaken_grid(64);
        let params = plain_params();
        let mut cfg = ContactConfig::new(0.02, 0.1, 2, vec![params; 4]).unwrap();
        cfg.parallel = true;
        let mut sys = ContactSystem::new(cfg);
        sys.update_topology(&elements, &material, &group, &x)
            .unwrap();
        let n = x.len();
        let (du, mass, mut force) = (vec![[0.0; 2]; n], vec![1.0; n], vec![[0.0; 2]; n]);
        sys.compute(&x, &du, &mass, &group, 1e-4, &mut force)
            .unwrap();
        assert!(sys.n_colours >= 2, "colours: {}", sys.n_colours);
        let edges = sys.surface.edges();
        let blocks: Vec<&[Chunk]> = sys.chunks[..sys.n_chunks]
            .chunks(sys.colour_block)
            .collect();
        assert!(blocks.len() >= sys.n_colours * MIN_BLOCKS_PER_COLOUR);
        // Per entry, the blocks that write it, each once, in block order.
        let mut writers: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (b, blk) in blocks.iter().enumerate() {
            assert!(blk.iter().all(|ch| ch.colour == blk[0].colour), "block {b}");
            for ch in blk.iter() {
                for (node, run) in runs(&ch.nodes) {
                    let edge = |pr: &Pair| &edges[pr.edge as usize];
                    let ends = ch.pairs[run].iter().flat_map(|pr| [edge(pr).i, edge(pr).j]);
                    for a in std::iter::once(node.node).chain(ends) {
                        let w = &mut writers[a as usize];
                        if w.last() != Some(&b) {
                            w.push(b);
                        }
                    }
                }
            }
        }
        let colour = |b: usize| blocks[b][0].colour;
        let mut shared = 0;
        for (a, w) in writers.iter().enumerate() {
            for (k, &b1) in w.iter().enumerate() {
                for &b2 in &w[k + 1..] {
                    shared += 1;
                    assert_ne!(colour(b1), colour(b2), "entry {a}: blocks {b1}, {b2}");
                    assert!(b2 - b1 <= sys.colour_lag, "entry {a}: blocks {b1}, {b2}");
                }
            }
        }
        // The check has something to check: blocks do share entries.
        assert!(shared > 0);
    }

    /// A contact law without cohesion or damping, for the tests that look at the pair
    /// list rather than the forces.
    fn plain_params() -> ContactParams {
        ContactParams {
            normal_stiffness: 1e6,
            shear_stiffness: 1e6,
            friction: 0.5,
            cohesion: 0.0,
            damping_ratio: 0.0,
        }
    }

    /// Connectivity, materials, junctions and positions of a mesh.
    type Mesh = (Vec<[u32; 4]>, Vec<u32>, Vec<u32>, Vec<[f64; 2]>);

    /// A grid of `side x side` separate unit quads at a pitch of 0.995 (every node a
    /// little inside its neighbours, near their corners), jittered, two materials.
    fn shaken_grid(side: usize) -> Mesh {
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (mut elements, mut material, mut group, mut x) = (vec![], vec![], vec![], vec![]);
        for j in 0..side {
            for i in 0..side {
                let n0 = x.len() as u32;
                elements.push([n0, n0 + 1, n0 + 2, n0 + 3]);
                material.push(((i + j) % 2) as u32);
                let (x0, y0) = (i as f64 * 0.995, j as f64 * 0.995);
                for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                    group.push(x.len() as u32);
                    x.push([x0 + dx + 0.004 * rnd(), y0 + dy + 0.004 * rnd()]);
                }
            }
        }
        (elements, material, group, x)
    }

    /// Runs the grid sheared and shaken for `steps` steps; returns every step's forces.
    fn run(eager: bool, side: usize, steps: usize) -> Vec<Vec<[f64; 2]>> {
        run_keeping(eager, side, steps, |_| true).forces
    }

    /// What [`run_keeping`] saw: per step the forces, the counters and the number of
    /// contact records (`None` where none were kept); the history at the end.
    struct Seen {
        forces: Vec<Vec<[f64; 2]>>,
        stats: Vec<ContactStats>,
        records: Vec<Option<usize>>,
        history: Vec<HistoryEntry>,
    }

    /// [`run`], keeping the contact records at the steps `keep` says.
    fn run_keeping(eager: bool, side: usize, steps: usize, keep: impl Fn(usize) -> bool) -> Seen {
        let (elements, material, group, mut x) = shaken_grid(side);
        let p = |cohesion: f64, zeta: f64| ContactParams {
            normal_stiffness: 1.614e6,
            shear_stiffness: 4.03e5,
            friction: 30f64.to_radians(),
            cohesion,
            damping_ratio: zeta,
        };
        let params = vec![p(9806.65, 0.1), p(0.0, 0.0), p(0.0, 0.0), p(100.0, 0.3)];
        let mut cfg = ContactConfig::new(0.02, 0.1, 2, params).unwrap();
        cfg.parallel = false;
        let mut sys = ContactSystem::new(cfg);
        sys.update_topology(&elements, &material, &group, &x)
            .unwrap();
        let n = x.len();
        let mass: Vec<f64> = (0..n).map(|k| 0.2 + 0.01 * (k % 7) as f64).collect();
        let mut du = vec![[0.0; 2]; n];
        let mut seen = Seen {
            forces: Vec::with_capacity(steps),
            stats: Vec::with_capacity(steps),
            records: Vec::with_capacity(steps),
            history: Vec::new(),
        };
        EAGER.set(eager);
        for s in 0..steps {
            let t = s as f64 * 1e-3;
            for k in 0..n {
                let (px, py) = (x[k][0], x[k][1]);
                let e = (k / 4) as f64;
                du[k] = [
                    2e-5 * (py - 0.5 * side as f64) * (1.0 + (t + 0.1 * e).sin())
                        + 3e-5 * (3.0 * t + e).cos(),
                    -1e-5 * py / side as f64 + 3e-5 * (2.0 * t + 0.7 * e + px).sin(),
                ];
                x[k] = [px + du[k][0], py + du[k][1]];
            }
            let mut force = vec![[0.0; 2]; n];
            sys.set_keep_records(keep(s));
            let stats = sys
                .compute(&x, &du, &mass, &group, 1e-4, &mut force)
                .unwrap();
            seen.forces.push(force);
            seen.stats.push(stats);
            seen.records
                .push(sys.try_contacts().map(<[ContactRecord]>::len));
        }
        EAGER.set(false);
        seen.history = sys.history();
        seen
    }

    #[test]
    fn steps_that_keep_no_contact_records_give_the_same_forces_counters_and_history() {
        let (side, steps) = (12, 600);
        let kept = run_keeping(false, side, steps, |_| true);
        let some = run_keeping(false, side, steps, |s| s % 3 == 0);
        for s in 0..steps {
            for (k, (fa, fb)) in kept.forces[s].iter().zip(&some.forces[s]).enumerate() {
                assert!(
                    fa[0].to_bits() == fb[0].to_bits() && fa[1].to_bits() == fb[1].to_bits(),
                    "step {s}, node {k}: records kept {fa:?}, not kept {fb:?}"
                );
            }
            let st = kept.stats[s];
            assert_eq!(st, some.stats[s], "step {s}: counters");
            assert_eq!(kept.records[s], Some(st.contacts), "step {s}: records kept");
            let expected = (s % 3 == 0).then_some(st.contacts);
            assert_eq!(
                some.records[s], expected,
                "step {s}: records asked for or not"
            );
        }
        assert_eq!(kept.history, some.history);
        assert!(kept.stats.iter().all(|st| st.contacts > 100));
    }

    #[test]
    #[should_panic(expected = "did not keep its contacts")]
    fn contacts_of_a_step_that_kept_none_are_refused_with_the_fix() {
        let (elements, _, group, x) = shaken_grid(4);
        let params = plain_params();
        let mut cfg = ContactConfig::new(0.02, 0.1, 1, vec![params]).unwrap();
        cfg.parallel = false;
        let mut sys = ContactSystem::new(cfg);
        sys.update_topology(&elements, &vec![0; elements.len()], &group, &x)
            .unwrap();
        let n = x.len();
        let (du, mass, mut force) = (vec![[0.0; 2]; n], vec![1.0; n], vec![[0.0; 2]; n]);
        sys.set_keep_records(false);
        let st = sys
            .compute(&x, &du, &mass, &group, 1e-4, &mut force)
            .unwrap();
        assert!(st.contacts > 0 && sys.try_contacts().is_none());
        let _ = sys.contacts();
    }

    #[test]
    fn the_avx2_build_of_the_narrow_phase_gives_the_same_forces_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("this processor has no AVX2: both runs use the baseline build");
        }
        let (side, steps) = (12, 800);
        let dispatched = run(false, side, steps);
        BASELINE_BUILD.set(true);
        let baseline = run(false, side, steps);
        BASELINE_BUILD.set(false);
        for (s, (a, b)) in dispatched.iter().zip(&baseline).enumerate() {
            for (k, (fa, fb)) in a.iter().zip(b).enumerate() {
                assert!(
                    fa[0].to_bits() == fb[0].to_bits() && fa[1].to_bits() == fb[1].to_bits(),
                    "step {s}, node {k}: AVX2 build {fa:?}, baseline build {fb:?}"
                );
            }
        }
        assert!(dispatched.iter().flatten().any(|f| f[0] != 0.0));
    }

    #[test]
    fn the_lazy_inside_element_check_decides_as_checking_every_pair_at_once() {
        let (side, steps) = (12, 1500);
        REJECTED.set(0);
        let lazy = run(false, side, steps);
        let rejected = REJECTED.get();
        let eager = run(true, side, steps);
        for (s, (a, b)) in lazy.iter().zip(&eager).enumerate() {
            for (k, (fa, fb)) in a.iter().zip(b).enumerate() {
                assert!(
                    fa[0].to_bits() == fb[0].to_bits() && fa[1].to_bits() == fb[1].to_bits(),
                    "step {s}, node {k}: lazy {fa:?}, eager {fb:?}"
                );
            }
        }
        // The check did decide: pairs the lazy path took up were found outside their
        // element (without the check, those would carry force and the forces differ).
        assert!(rejected > 100, "only {rejected} pairs rejected");
        assert!(lazy.iter().flatten().any(|f| f[0] != 0.0));
    }
}
