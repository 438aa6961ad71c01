//! The schedule of the narrow phase: the pair list cut into chunks of whole nodes (the
//! unit of parallel work), the chunks coloured in blocks so that blocks of one colour
//! write disjoint force entries, and the order the chunks run in: colour by colour in
//! parallel, a sweep near block order on one thread, or, for a list that colours badly,
//! waves with a sequential scatter. Every order gives each force entry its terms in an
//! order fixed by the pair list, so the sums are the same for any number of threads.

use flem_par::Par;
use rayon::prelude::*;

use crate::narrow::kernel::{narrow_chunk, scatter, ChunkWork, ForceSink, Scratch, Sums};
use crate::narrow::law::MAX_TOUCHING;
use crate::narrow::{runs, ChunkOut, NodeOfRun, NodeRun, Pair, StepInput};
use crate::{ContactError, ContactStats, Edge, Surface};

/// Consecutive chunks coloured together and run in order, on one thread (see
/// [`Colouring::colour`]): at least this many, and more in a long list, so that it has
/// about [`COLOUR_BLOCKS`] blocks.
const MIN_COLOUR_BLOCK: usize = 8;
/// About this many blocks in a long pair list: enough for the threads to share each
/// colour evenly (a few tens a colour), few enough that each block's chunks find most
/// of their edges in the caches.
const COLOUR_BLOCKS: usize = 128;

/// At most this many colours of chunks: each is a pass of its own over the chunks, and a
/// pair list that needs more colours has little locality to run in parallel with.
const MAX_COLOURS: usize = 16;
// The colouring's marks hold one bit a colour.
const _: () = assert!(MAX_COLOURS <= u16::BITS as usize);

/// At least this many blocks a colour, on average, for the colours to be used: fewer
/// leave the threads little to share.
const MIN_BLOCKS_PER_COLOUR: usize = 4;

/// Below this many candidate pairs the narrow phase runs on one thread.
const PAR_MIN_PAIRS: usize = 4096;

/// Target number of pairs in one chunk of the pair list (a chunk ends at the first node
/// boundary after this many). The chunking depends on the pair list only, never on the
/// number of threads.
const CHUNK_PAIRS: usize = 1024;

/// Chunks per thread in one wave of the parallel narrow phase (the scatter of a wave runs
/// beside the making of the next): enough that the threads share each wave evenly, few
/// enough that the last wave's scatter, which runs alone, is short. The waves change no
/// sum (the scatter takes the chunks in order whatever their waves), so the size may
/// follow the number of threads.
const WAVE_CHUNKS_PER_THREAD: usize = 32;

/// A run of whole nodes of the sorted pair list, with the narrow phase's output for it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Chunk {
    pub pairs: Vec<Pair>,
    /// The nodes of `pairs`, in order, each with the end of its pairs.
    pub nodes: Vec<NodeRun>,
    /// Scratch of the narrow phase, for the chunk's longest run of one node's pairs.
    scratch: Scratch,
    pub out: ChunkOut,
    /// The colour of its block: blocks of one colour write disjoint force entries.
    colour: u8,
}

impl Chunk {
    /// The chunk's pairs, each with its node, in order.
    pub fn node_pairs(&self) -> impl Iterator<Item = (u32, &Pair)> + '_ {
        node_of_each_pair(&self.nodes).zip(&self.pairs)
    }

    /// As [`node_pairs`](Self::node_pairs), mutable.
    pub fn node_pairs_mut(&mut self) -> impl Iterator<Item = (u32, &mut Pair)> + '_ {
        node_of_each_pair(&self.nodes).zip(&mut self.pairs)
    }

    /// The kernel on this chunk.
    fn run(&mut self, inp: &StepInput, force: ForceSink, sums: Sums) {
        let work = ChunkWork {
            pairs: &mut self.pairs,
            nodes: &self.nodes,
            scratch: &mut self.scratch,
            out: &mut self.out,
        };
        narrow_chunk(work, inp, force, sums);
    }
}

/// The node of each pair of a chunk whose nodes are `nodes`, in pair order.
fn node_of_each_pair(nodes: &[NodeRun]) -> impl Iterator<Item = u32> + '_ {
    runs(nodes).flat_map(|(n, run)| std::iter::repeat_n(n.node, run.len()))
}

/// The pairs of `chunks` with their nodes, in order.
pub(crate) fn all_pairs(chunks: &[Chunk]) -> impl Iterator<Item = (u32, &Pair)> + '_ {
    chunks.iter().flat_map(Chunk::node_pairs)
}

/// Cuts the sorted, deduplicated pair keys `keys` (`candidate << 32 | edge`) into chunks
/// of whole nodes of about [`CHUNK_PAIRS`] pairs, reusing the memory of `chunks`; returns
/// the number of chunks in use, or the first node with more than `MAX_TOUCHING` pairs
/// (the conflict choice's limit, established here for the kernel).
pub(crate) fn fill_chunks(
    keys: &[u64],
    surface: &Surface,
    chunks: &mut Vec<Chunk>,
) -> Result<usize, ContactError> {
    let mut nc = 0;
    let mut prev = u32::MAX;
    for &key in keys {
        let (c, e) = ((key >> 32) as u32, key as u32);
        let node = surface.nodes()[c as usize];
        if nc == 0 || (node != prev && chunks[nc - 1].pairs.len() >= CHUNK_PAIRS) {
            if nc == chunks.len() {
                chunks.push(Chunk::default());
            }
            chunks[nc].pairs.clear();
            chunks[nc].nodes.clear();
            nc += 1;
        }
        let ch = &mut chunks[nc - 1];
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
    for ch in &mut chunks[..nc] {
        if let Some((node, run)) = runs(&ch.nodes).find(|(_, run)| run.len() > MAX_TOUCHING) {
            return Err(ContactError::TooManyCandidates {
                node: node.node,
                pairs: run.len(),
                max: MAX_TOUCHING,
            });
        }
        let longest = runs(&ch.nodes).map(|(_, run)| run.len()).max();
        ch.scratch.resize(longest.unwrap_or(0));
    }
    Ok(nc)
}

/// The colouring of the chunks in use, and its scratch.
#[derive(Debug, Clone, Default)]
pub(crate) struct Colouring {
    /// Colours of the chunks in use (0: the pair list colours badly, and the chunks are
    /// processed in order).
    pub n_colours: usize,
    /// Chunks a block of one colour.
    pub block: usize,
    /// The most blocks between two blocks that write one force entry (see [`sweep`]).
    pub lag: usize,
    /// Per element node: the colours of the blocks that write its force, one bit each.
    node_colours: Vec<u16>,
    /// The entries one block writes.
    written: Vec<u32>,
    /// Per edge: the last block (+ 1) that listed its ends.
    edge_stamps: Vec<u32>,
    /// Per element node: the first block that writes its force.
    first_block: Vec<u32>,
}

impl Colouring {
    /// Colours the blocks of consecutive chunks of a new pair list (of [`MIN_COLOUR_BLOCK`]
    /// chunks or more, about [`COLOUR_BLOCKS`] blocks) so that no two blocks of one colour
    /// add into one force entry (invariant 2 of the kernel): a block adds into the forces
    /// of its nodes and of the ends of its pairs' edges (a superset of what its contacts
    /// touch at any step until the next refresh). Greedily, in order, each block takes the
    /// least colour that no earlier block writing one of those entries has.
    ///
    /// Why: the blocks of one colour can then add their forces as they make them, in
    /// parallel, and each entry receives its terms in an order fixed by the pair list
    /// (colour by colour; within a colour from one block only, in pair order), without
    /// storing each contact for a sequential scatter. Nodes numbered with some locality
    /// (structured meshes, most mesh generators) give a few colours. Blocks rather than
    /// chunks: a block's chunks run in order, each finding in the caches the edges its
    /// predecessor read.
    ///
    /// A pair list that needs more than [`MAX_COLOURS`] colours, or has fewer than
    /// [`MIN_BLOCKS_PER_COLOUR`] blocks a colour, is left uncoloured (`n_colours == 0`):
    /// its chunks run in order, on several threads in waves with a sequential scatter.
    /// The choice depends on the pair list only, never on the threads.
    pub fn colour(&mut self, chunks: &mut [Chunk], edges: &[Edge], n_element_nodes: usize) {
        let n = n_element_nodes;
        self.node_colours.clear();
        self.node_colours.resize(n, 0);
        let marks = &mut self.node_colours;
        let (written, stamps) = (&mut self.written, &mut self.edge_stamps);
        stamps.clear();
        stamps.resize(edges.len(), 0);
        let first = &mut self.first_block;
        first.clear();
        first.resize(n, 0);
        let mut lag = 0;
        let mut n_colours = 0;
        let block = (chunks.len() / COLOUR_BLOCKS).max(MIN_COLOUR_BLOCK);
        self.block = block;
        for (stamp, blk) in (1..).zip(chunks.chunks_mut(block)) {
            // The entries the block writes, each edge's ends once a block.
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
        let n_blocks = chunks.len().div_ceil(block);
        self.lag = lag;
        self.n_colours = if n_colours * MIN_BLOCKS_PER_COLOUR <= n_blocks {
            n_colours
        } else {
            0
        };
    }
}

/// Runs the kernel over `chunks` (the pair list, `n_pairs` pairs, coloured by
/// `colouring`), adding the contact forces into `force`; `keep`: keep a note of each
/// contact for its record.
pub(crate) fn run_narrow_phase(
    chunks: &mut [Chunk],
    colouring: &Colouring,
    n_pairs: usize,
    inp: &StepInput,
    force: ForceSink,
    keep: bool,
    par: Par,
) {
    // A pool of one thread takes the one-thread path (the same results, bit for bit).
    let many = par == Par::Rayon && rayon::current_num_threads() > 1 && n_pairs >= PAR_MIN_PAIRS;
    let adding = Sums { apply: true, keep };
    if colouring.n_colours > 0 {
        let block = |blk: &mut [Chunk]| blk.iter_mut().for_each(|ch| ch.run(inp, force, adding));
        if many {
            // Colour by colour, the blocks of a colour in parallel (disjoint entries).
            for colour in 0..colouring.n_colours as u8 {
                chunks
                    .par_chunks_mut(colouring.block)
                    .filter(|blk| blk[0].colour == colour)
                    .for_each(block);
            }
        } else {
            // One thread: in a sweep nearly in block order, which gives every entry its
            // terms in the same order as colour by colour.
            let size = colouring.block;
            let n_in_use = chunks.len();
            let n_blocks = n_in_use.div_ceil(size);
            for (b, colour) in sweep(n_blocks, colouring.n_colours, colouring.lag) {
                let blk = &mut chunks[b * size..((b + 1) * size).min(n_in_use)];
                if blk[0].colour == colour {
                    block(blk);
                }
            }
        }
    } else if many {
        // A pair list that colours badly: in waves of consecutive chunks, the scatter of
        // one wave (sequential, in chunk order) running on one thread while the others
        // make the next wave.
        let keeping = Sums { apply: false, keep };
        let wave = WAVE_CHUNKS_PER_THREAD * rayon::current_num_threads();
        let (mut made, mut rest): (&mut [Chunk], &mut [Chunk]) = (&mut [], chunks);
        while !made.is_empty() || !rest.is_empty() {
            let w = wave.min(rest.len());
            let (now, later) = std::mem::take(&mut rest).split_at_mut(w);
            let last = std::mem::take(&mut made);
            rayon::join(
                || scatter(last.iter().map(|ch| &ch.out), force),
                || {
                    now.par_iter_mut()
                        .for_each(|ch| ch.run(inp, force, keeping))
                },
            );
            (made, rest) = (now, later);
        }
    } else {
        // One thread, in the waves' scatter order (chunk by chunk, pair by pair), each
        // contact's force added as it is made: the same sums bit for bit.
        chunks.iter_mut().for_each(|ch| ch.run(inp, force, adding));
    }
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
/// neighbours' edges in the caches.
pub(crate) fn sweep(
    n_blocks: usize,
    n_colours: usize,
    lag: usize,
) -> impl Iterator<Item = (usize, u8)> {
    let times = n_blocks + n_colours.saturating_sub(1) * lag;
    (0..times)
        .flat_map(move |t| (0..n_colours).map(move |c| (t, c)))
        .filter_map(move |(t, c)| {
            let b = t.checked_sub(c * lag)?;
            (b < n_blocks).then_some((b, c as u8))
        })
}

/// The step's counters from the chunks' outputs (sums and a maximum: independent of the
/// order).
pub(crate) fn tally(chunks: &[Chunk], stats: &mut ContactStats) {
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
pub(crate) mod tests {
    use super::*;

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

    /// The colouring's claim (invariant 2 of the kernel), checked on the chunks of a pair
    /// list that colours: no two blocks of one colour write one force entry (a block
    /// writes the forces of its nodes and of its pairs' edge ends), and two blocks that
    /// share an entry are at most the sweep's lag apart.
    pub(crate) fn check_colouring(
        chunks: &[Chunk],
        colouring: &Colouring,
        edges: &[Edge],
        n: usize,
    ) {
        let blocks: Vec<&[Chunk]> = chunks.chunks(colouring.block).collect();
        assert!(blocks.len() >= colouring.n_colours * MIN_BLOCKS_PER_COLOUR);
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
                    assert!(b2 - b1 <= colouring.lag, "entry {a}: blocks {b1}, {b2}");
                }
            }
        }
        // The check has something to check: blocks do share entries.
        assert!(shared > 0);
    }
}
