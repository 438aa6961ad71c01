//! The contact system: surface, broad phase, pair list with history, and the per-step call.

use std::sync::{Mutex, OnceLock};

use flem_par::Par;
use rayon::prelude::*;

use crate::coincident::coincident_nodes;
use crate::history::{self, HistoryEntry};
use crate::narrow::edge_table::{edge_geometry, edge_statics, EdgeGeom};
use crate::narrow::kernel::ForceSink;
use crate::narrow::{record_of_pair, Pair, StepInput, ACTIVE};
use crate::params::Law;
use crate::schedule::{all_pairs, fill_chunks, run_narrow_phase, tally, Chunk, Colouring};
use crate::{BroadPhase, ContactConfig, ContactError, Edge, Surface};

/// Below this many candidate pairs the pair list is sorted on one thread.
const PAR_MIN_PAIRS: usize = 4096;

/// Below this many exposed edges the per-step edge table is made on one thread.
const PAR_MIN_EDGES: usize = 16384;

/// Edges per parallel task of the edge table.
const GEOM_CHUNK: usize = 4096;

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
/// Per step, [`compute`](Self::compute) runs as named stages: the skin check, the refresh
/// of the trees and of the candidate pair list where the skin is exceeded (or the
/// topology or history changed), the step's edge table, the narrow phase (in the order
/// the `schedule` module gives the pair list's chunks) and the tally of the counters.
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
    /// The colours of the chunks in use, and the colouring's scratch.
    colouring: Colouring,
    /// Per element node: it coincided with a node of another junction when the surface
    /// was made (see `coincident`).
    doubled: Vec<bool>,
    /// The step's edge table (one entry per exposed edge).
    geom: Vec<EdgeGeom>,
    /// The broad phase's pair keys (`candidate << 32 | edge`), scratch of the refresh.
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
        let laws = law_table(&config);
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
            colouring: Colouring::default(),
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

    /// Replaces the laws (material pairs and joints) by those of `config`, keeping the
    /// surface, the pair list and the history: the strength reduction's trials. `config`
    /// must differ from the current one in its laws only
    /// ([`ContactConfig::same_geometry`]).
    pub fn set_laws(&mut self, config: &ContactConfig) -> Result<(), ContactError> {
        if !config.same_geometry(&self.config) {
            return Err(ContactError::InvalidParameter {
                name: "config",
                value: f64::NAN,
                reason: "differs in more than its laws (skin, depth limit, materials or \
                         joint faces); make a new contact system",
            });
        }
        self.laws = law_table(config);
        self.any_cohesion = self.laws.iter().any(|l| l.cohesion > 0.0);
        self.config = config.clone();
        Ok(())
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
        // The law column of each edge: its face's joint, or its element's material.
        let columns: Vec<u32> = edges
            .iter()
            .zip(materials)
            .map(|(e, &m)| self.config.face_column(e.element, e.local, m))
            .collect();
        self.geom.clear();
        self.geom.resize(edges.len(), EdgeGeom::default());
        edge_statics(edges, &columns, group, &self.doubled, &mut self.geom);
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
    /// [`update_topology`](Self::update_topology)), `dt`: the step [s] (dashpot only),
    /// `par`: on this thread or the rayon pool (the same bits either way). All slices have
    /// one entry per element node. Allocates nothing once the buffers have grown to the
    /// problem (except when a refresh finds more pairs than ever before).
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        x: &[[f64; 2]],
        du: &[[f64; 2]],
        mass: &[f64],
        group: &[u32],
        dt: f64,
        force: &mut [[f64; 2]],
        par: Par,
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
        // A pool of one thread has nothing to share: the one-thread path, the same bits.
        let par = if rayon::current_num_threads() > 1 {
            par
        } else {
            Par::Seq
        };

        let refreshed = self.skin_exceeded(x, par) || self.pairs_stale;
        if refreshed {
            self.refresh_pairs(group, par)?;
        }
        self.make_edge_table(x, par);

        // The narrow phase over the pair list, adding the contact forces into `force`.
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
            n_columns: self.config.n_columns(),
            depth_limit: self.config.depth_limit(),
            vertex_tolerance: self.config.vertex_tolerance(),
            any_cohesion: self.any_cohesion,
        };
        let sink = ForceSink::new(force, n);
        let chunks = &mut self.chunks[..self.n_chunks];
        let keep = self.keep_records;
        run_narrow_phase(chunks, &self.colouring, self.n_pairs, &inp, sink, keep, par);

        let mut stats = ContactStats {
            candidate_pairs: self.n_pairs,
            refreshed,
            ..ContactStats::default()
        };
        tally(&self.chunks[..self.n_chunks], &mut stats);
        self.n_contacts = stats.contacts;
        self.records_kept = self.keep_records;
        Ok(stats)
    }

    /// The skin check: whether a candidate node moved more than `margin / 2` since the
    /// trees were last fitted (then it refits or rebuilds them).
    fn skin_exceeded(&mut self, x: &[[f64; 2]], par: Par) -> bool {
        let half = 0.5 * self.config.margin();
        let drifted = self.broad.max_drift_sq(&self.surface, x, par) > half * half;
        if drifted {
            self.update_trees(x);
        }
        drifted
    }

    /// The step's edge table at `x` (its other parts were made with the surface).
    fn make_edge_table(&mut self, x: &[[f64; 2]], par: Par) {
        let edges = self.surface.edges();
        assert!(self.geom.len() == edges.len(), "one table entry per edge");
        if par == Par::Rayon && edges.len() >= PAR_MIN_EDGES {
            self.geom
                .par_chunks_mut(GEOM_CHUNK)
                .zip(edges.par_chunks(GEOM_CHUNK))
                .for_each(|(g, e)| edge_geometry(e, x, g));
        } else {
            edge_geometry(edges, x, &mut self.geom);
        }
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

    /// The refresh: a new candidate pair list from the trees, with the history carried
    /// over, cut into chunks and coloured.
    fn refresh_pairs(&mut self, group: &[u32], par: Par) -> Result<(), ContactError> {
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
        if par == Par::Rayon && self.raw.len() >= PAR_MIN_PAIRS {
            self.raw.par_sort_unstable();
        } else {
            self.raw.sort_unstable();
        }
        self.raw.dedup();
        // No pair list in use until the new one is whole.
        (self.n_chunks, self.n_pairs) = (0, 0);
        let nc = fill_chunks(&self.raw, s, &mut self.chunks)?;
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
        let n = s.n_element_nodes();
        self.colouring.colour(&mut self.chunks[..nc], edges, n);
        Ok(())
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
    /// sequential scatter; see `schedule::Colouring::colour` in the source).
    pub fn chunk_colours(&self) -> usize {
        self.colouring.n_colours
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

/// The law of every (node material, edge column) pair, row by node material (see
/// [`ContactConfig::column_params`]).
///
/// A joint's cohesion `c_j` is halved in its law: across a closed joint contact is
/// checked both ways, the nodes of each side against the edges of the other, and each
/// pair adds `c_j` times its node's tributary length to its shear limit, so the two sides
/// together carry `2 c_j` per metre of joint (the planar sliding test of
/// `tests/verification_fos.rs` measured the factor of safety of a cohesive joint at
/// `1 + 2 c_j A / (W sin psi)` without the halving). Friction needs no such share: the
/// two sides' pairs share the normal force.
fn law_table(config: &ContactConfig) -> Vec<Law> {
    let (n, cols) = (config.n_materials() as u32, config.n_columns() as u32);
    (0..n)
        .flat_map(|a| {
            (0..cols).map(move |b| {
                let mut law = Law::from(config.column_params(a, b));
                if b >= n {
                    law.cohesion *= 0.5;
                }
                law
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narrow::reference::Reference;
    use crate::schedule::tests::check_colouring;
    use crate::ContactParams;

    /// The colouring's claim, checked directly on a pair list that colours (the 64 x 64
    /// grid). The bitwise thread-count tests would catch a race only by chance.
    #[test]
    fn no_two_blocks_of_one_colour_write_one_force_entry() {
        let (elements, material, group, x) = shaken_grid(64);
        let params = plain_params();
        let cfg = ContactConfig::new(0.02, 0.1, 2, vec![params; 4]).unwrap();
        let mut sys = ContactSystem::new(cfg);
        sys.update_topology(&elements, &material, &group, &x)
            .unwrap();
        let n = x.len();
        let (du, mass, mut force) = (vec![[0.0; 2]; n], vec![1.0; n], vec![[0.0; 2]; n]);
        sys.compute(&x, &du, &mass, &group, 1e-4, &mut force, Par::Rayon)
            .unwrap();
        assert!(sys.chunk_colours() >= 2, "colours: {}", sys.chunk_colours());
        let chunks = &sys.chunks[..sys.n_chunks];
        check_colouring(chunks, &sys.colouring, sys.surface.edges(), n);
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

    /// The shaken grid's motion at step `s`: sheared, with a wobble per element.
    fn shake(x: &mut [[f64; 2]], du: &mut [[f64; 2]], side: usize, s: usize, amplitude: f64) {
        let t = s as f64 * 1e-3;
        for k in 0..x.len() {
            let (px, py) = (x[k][0], x[k][1]);
            let e = (k / 4) as f64;
            du[k] = [
                2e-5 * (py - 0.5 * side as f64) * (1.0 + (t + 0.1 * e).sin())
                    + amplitude * (3.0 * t + e).cos(),
                -1e-5 * py / side as f64 + amplitude * (2.0 * t + 0.7 * e + px).sin(),
            ];
            x[k] = [px + du[k][0], py + du[k][1]];
        }
    }

    /// The shaken grid's two materials: cohesion and damping on the diagonal of the table.
    fn shaken_params() -> Vec<ContactParams> {
        let p = |cohesion: f64, zeta: f64| ContactParams {
            normal_stiffness: 1.614e6,
            shear_stiffness: 4.03e5,
            friction: 30f64.to_radians(),
            cohesion,
            damping_ratio: zeta,
        };
        vec![p(9806.65, 0.1), p(0.0, 0.0), p(0.0, 0.0), p(100.0, 0.3)]
    }

    /// The contact system of the shaken grid of `side` (two materials, [`shaken_params`]),
    /// with its junctions, positions and masses.
    fn shaken_system(side: usize) -> (ContactSystem, Vec<u32>, Vec<[f64; 2]>, Vec<f64>) {
        let (elements, material, group, x) = shaken_grid(side);
        let cfg = ContactConfig::new(0.02, 0.1, 2, shaken_params()).unwrap();
        let mut sys = ContactSystem::new(cfg);
        sys.update_topology(&elements, &material, &group, &x)
            .unwrap();
        let mass: Vec<f64> = (0..x.len()).map(|k| 0.2 + 0.01 * (k % 7) as f64).collect();
        (sys, group, x, mass)
    }

    /// What [`run_keeping`] saw: per step the forces, the counters and the number of
    /// contact records (`None` where none were kept); the history at the end.
    struct Seen {
        forces: Vec<Vec<[f64; 2]>>,
        stats: Vec<ContactStats>,
        records: Vec<Option<usize>>,
        history: Vec<HistoryEntry>,
    }

    /// Runs the grid sheared and shaken for `steps` steps on one thread, keeping the
    /// contact records at the steps `keep` says.
    fn run_keeping(side: usize, steps: usize, keep: impl Fn(usize) -> bool) -> Seen {
        let (mut sys, group, mut x, mass) = shaken_system(side);
        let n = x.len();
        let mut du = vec![[0.0; 2]; n];
        let mut seen = Seen {
            forces: Vec::with_capacity(steps),
            stats: Vec::with_capacity(steps),
            records: Vec::with_capacity(steps),
            history: Vec::new(),
        };
        for s in 0..steps {
            shake(&mut x, &mut du, side, s, 3e-5);
            let mut force = vec![[0.0; 2]; n];
            sys.set_keep_records(keep(s));
            let stats = sys
                .compute(&x, &du, &mass, &group, 1e-4, &mut force, Par::Seq)
                .unwrap();
            seen.forces.push(force);
            seen.stats.push(stats);
            seen.records
                .push(sys.try_contacts().map(<[ContactRecord]>::len));
        }
        seen.history = sys.history();
        seen
    }

    #[test]
    fn steps_that_keep_no_contact_records_give_the_same_forces_counters_and_history() {
        let (side, steps) = (12, 600);
        let kept = run_keeping(side, steps, |_| true);
        let some = run_keeping(side, steps, |s| s % 3 == 0);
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
        let cfg = ContactConfig::new(0.02, 0.1, 1, vec![params]).unwrap();
        let mut sys = ContactSystem::new(cfg);
        sys.update_topology(&elements, &vec![0; elements.len()], &group, &x)
            .unwrap();
        let n = x.len();
        let (du, mass, mut force) = (vec![[0.0; 2]; n], vec![1.0; n], vec![[0.0; 2]; n]);
        sys.set_keep_records(false);
        let st = sys
            .compute(&x, &du, &mass, &group, 1e-4, &mut force, Par::Seq)
            .unwrap();
        assert!(st.contacts > 0 && sys.try_contacts().is_none());
        let _ = sys.contacts();
    }

    #[test]
    fn a_node_with_more_candidate_pairs_than_the_narrow_phase_takes_is_refused_by_name() {
        // Twenty separate quads, smaller than the depth limit, stacked on one place: each
        // node meets the 76 edges of the other nineteen.
        let quad = [[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]];
        let elements: Vec<[u32; 4]> = (0..20u32)
            .map(|e| [4 * e, 4 * e + 1, 4 * e + 2, 4 * e + 3])
            .collect();
        let x: Vec<[f64; 2]> = (0..20).flat_map(|_| quad).collect();
        let group: Vec<u32> = (0..x.len() as u32).collect();
        let mut sys =
            ContactSystem::new(ContactConfig::new(0.02, 0.1, 1, vec![plain_params()]).unwrap());
        sys.update_topology(&elements, &[0; 20], &group, &x)
            .unwrap();
        let n = x.len();
        let (du, mass, mut force) = (vec![[0.0; 2]; n], vec![1.0; n], vec![[0.0; 2]; n]);
        let err = sys
            .compute(&x, &du, &mass, &group, 1e-4, &mut force, Par::Seq)
            .unwrap_err();
        assert_eq!(
            err,
            ContactError::TooManyCandidates {
                node: 0,
                pairs: 76,
                max: 64
            }
        );
        assert!(
            err.to_string().contains("lower the contact `margin`"),
            "{err}"
        );
    }

    /// The bits of a record's values, for a comparison that tells -0 from 0.
    fn record_bits(r: &ContactRecord) -> (u32, u32, [u64; 7], bool) {
        let v = [
            r.point[0],
            r.point[1],
            r.normal[0],
            r.normal[1],
            r.penetration,
            r.normal_force,
            r.shear_force,
        ];
        (r.node, r.edge, v.map(f64::to_bits), r.sliding)
    }

    /// Totals over a run of [`kernel_against_reference`].
    #[derive(Debug, Default)]
    struct Totals {
        contacts: usize,
        sliding: usize,
        broken: usize,
        handovers: usize,
        refreshes: usize,
        /// Steps whose pair list was coloured.
        coloured: usize,
    }

    /// Runs the shaken grid (`side`, `steps`, wobble `amplitude`) through the system
    /// (`par`) and the reference narrow phase on the same candidate pairs, and compares
    /// at every step: each contact's record and the counters bit for bit, the history
    /// bit for bit, and the summed forces bit for bit where the list is uncoloured (the
    /// kernel then sums in pair order, as the reference does) or else to the round-off
    /// of a sum of the same terms taken in another order (colour by colour): per entry
    /// and component `n eps sum |t|` for its `n` terms `t`.
    fn kernel_against_reference(side: usize, steps: usize, amplitude: f64, par: Par) -> Totals {
        let (mut sys, group, mut x, mass) = shaken_system(side);
        let n = x.len();
        let mut du = vec![[0.0; 2]; n];
        let mut reference = Reference::default();
        let mut totals = Totals::default();
        let mut geom = vec![EdgeGeom::default(); sys.surface.edges().len()];
        let edges = sys.surface.edges().to_vec();
        edge_statics(
            &edges,
            sys.surface.edge_materials(),
            &group,
            &sys.doubled,
            &mut geom,
        );
        for s in 0..steps {
            shake(&mut x, &mut du, side, s, amplitude);
            let mut force = vec![[0.0; 2]; n];
            let st = sys
                .compute(&x, &du, &mass, &group, 1e-4, &mut force, par)
                .unwrap();
            edge_geometry(&edges, &x, &mut geom);
            let inp = StepInput {
                x: &x,
                du: &du,
                mass: &mass,
                group: &group,
                doubled: &sys.doubled,
                inv_dt: 1e4,
                surface: &sys.surface,
                geom: &geom,
                laws: &sys.laws,
                n_columns: 2,
                depth_limit: sys.config.depth_limit(),
                vertex_tolerance: sys.config.vertex_tolerance(),
                any_cohesion: sys.any_cohesion,
            };
            let pairs: Vec<(u32, u32)> = sys.candidate_pairs().collect();
            let r = reference.step(&pairs, &inp);
            let fast: Vec<_> = sys.contacts().iter().map(record_bits).collect();
            let slow: Vec<_> = r.records.iter().map(record_bits).collect();
            assert_eq!(fast.len(), slow.len(), "step {s}: contacts");
            for (a, b) in fast.iter().zip(&slow) {
                assert_eq!(a, b, "step {s}: kernel, reference");
            }
            let c = r.counts;
            assert_eq!(
                (st.contacts, st.sliding, st.broken, st.handovers),
                (c.n_contacts, c.sliding, c.broken, c.handovers),
                "step {s}: counters"
            );
            assert_eq!(st.max_penetration.to_bits(), c.max_penetration.to_bits());
            let history: Vec<_> = sys
                .history()
                .iter()
                .map(|h| (h.node, h.element, h.local, h.normal_force, h.shear_force))
                .map(|(node, el, l, f_n, f_s)| (node, el, l, f_n.to_bits(), f_s.to_bits()))
                .collect();
            let expected: Vec<_> = reference
                .history()
                .iter()
                .map(|&(node, e, f_n, f_s)| {
                    let e = &edges[e as usize];
                    (node, e.element, e.local, f_n.to_bits(), f_s.to_bits())
                })
                .collect();
            assert_eq!(history, expected, "step {s}: history");
            let in_pair_order = sys.chunk_colours() == 0;
            for a in 0..n {
                for d in 0..2 {
                    let (fa, fb) = (force[a][d], r.force[a][d]);
                    if in_pair_order {
                        assert_eq!(fa.to_bits(), fb.to_bits(), "step {s}, entry {a}");
                    } else {
                        let bound = r.terms[a] as f64 * f64::EPSILON * r.magnitude[a][d];
                        assert!((fa - fb).abs() <= bound, "step {s}, entry {a}: {fa} {fb}");
                    }
                }
            }
            totals.contacts += st.contacts;
            totals.sliding += st.sliding;
            totals.broken += st.broken;
            totals.handovers += st.handovers;
            totals.refreshes += st.refreshed as usize;
            totals.coloured += !in_pair_order as usize;
        }
        totals
    }

    #[test]
    fn the_kernel_gives_the_reference_narrow_phase_contact_by_contact() {
        // 12 x 12: too few chunks to colour, summed in pair order (bitwise); shaken hard
        // enough that contacts break, slide and hand over.
        let t = kernel_against_reference(12, 400, 2e-4, Par::Seq);
        assert!(t.contacts > 10_000 && t.sliding > 0, "{t:?}");
        assert!(t.broken > 0 && t.handovers > 0 && t.refreshes > 1, "{t:?}");
    }

    #[test]
    fn the_kernel_gives_the_reference_narrow_phase_on_coloured_chunks_and_threads() {
        // 64 x 64: coloured, one thread (the sweep) and three (colour by colour).
        let steps = 40;
        let t = kernel_against_reference(64, steps, 2e-4, Par::Seq);
        assert!(t.coloured == steps && t.contacts > 10_000, "{t:?}");
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let t = pool.install(|| kernel_against_reference(64, steps, 2e-4, Par::Rayon));
        assert!(t.coloured == steps && t.contacts > 10_000, "{t:?}");
    }
}
