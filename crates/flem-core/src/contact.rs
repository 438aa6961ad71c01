//! Stage 4 of the step: edge-to-node contact (METHOD.md section 4), adapting the
//! element-node storage to flem-contact's plain slices.
//!
//! flem-contact knows nothing of groups and motions: it wants, per element node, the
//! position, the displacement increment of the step and the junction id. This stage
//! gathers them from the groups (a parallel, element-node-wise copy: each slot is written
//! once, so the result does not depend on the thread count), calls the contact system
//! and lets it add the contact forces into `State::force` (per element node, the very
//! array the junction pass gathers).
//!
//! The contact system keeps the contact history from step to step. It lives with the
//! solver (as rapier's `NarrowPhase` keeps its contact graph next to, not inside, the
//! body set): the solver is then no longer scratch only, and a checkpoint has to save
//! [`ContactStage::history`] with the state.

use flem_contact::{ContactConfig, ContactRecord, ContactStats, ContactSystem, HistoryEntry};
use rayon::prelude::*;

use crate::error::{CoreError, Result};
use crate::model::{Model, State};
use crate::par::{Par, GROUP_CHUNK};

/// The contact pipeline of a model with contact, and its gather buffers.
pub struct ContactStage {
    system: ContactSystem,
    /// Quadrilateral connectivity in element nodes: element `e` owns `4e..4e+4`.
    elements: Vec<[u32; 4]>,
    /// Position of every element node (its group's).
    x: Vec<[f64; 2]>,
    /// Displacement increment of every element node over the step.
    du: Vec<[f64; 2]>,
    stats: ContactStats,
    /// How the gather and the contact system run (the same bits either way).
    par: Par,
}

impl std::fmt::Debug for ContactStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactStage")
            .field("elements", &self.elements.len())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

fn contact_error(e: flem_contact::ContactError) -> CoreError {
    CoreError::Contact(e.to_string())
}

impl ContactStage {
    /// The contact stage of `model` (its surface built from the current grouping), its
    /// passes run as `par` says (the solver's parallelism; the same bits either way).
    pub fn new(model: &Model, state: &State, config: &ContactConfig, par: Par) -> Result<Self> {
        let n_en = model.nodes.len();
        let elements = (0..model.n_elements() as u32)
            .map(|e| [4 * e, 4 * e + 1, 4 * e + 2, 4 * e + 3])
            .collect();
        let mut stage = ContactStage {
            system: ContactSystem::new(config.clone()),
            elements,
            x: vec![[0.0; 2]; n_en],
            du: vec![[0.0; 2]; n_en],
            stats: ContactStats::default(),
            par,
        };
        stage.topology_changed(model, state)?;
        Ok(stage)
    }

    /// Rebuilds the contact surface after the grouping changed (separation). The history
    /// of the pairs in contact is kept.
    pub fn topology_changed(&mut self, model: &Model, state: &State) -> Result<()> {
        self.gather(model, state, 0.0);
        self.system
            .update_topology(
                &self.elements,
                &model.element_material,
                &model.nodes.group,
                &self.x,
            )
            .map_err(contact_error)
    }

    /// Replaces the contact laws by those of `config` (which must differ from the stage's
    /// in its laws only): the strength reduction's trials.
    pub fn set_laws(&mut self, config: &ContactConfig) -> Result<()> {
        self.system.set_laws(config).map_err(contact_error)
    }

    /// Adds the contact forces on the current configuration into `state.force`, with the
    /// displacement increment `v dt` of the step just taken (`dt = 0` when the forces are
    /// only being refreshed, at the start of a stage: no increment, the history stays).
    pub fn apply(&mut self, model: &Model, state: &mut State, dt: f64) -> Result<()> {
        self.gather(model, state, dt);
        self.stats = self
            .system
            .compute(
                &self.x,
                &self.du,
                &model.nodes.mass,
                &model.nodes.group,
                dt,
                &mut state.force,
                self.par,
            )
            .map_err(contact_error)?;
        Ok(())
    }

    fn gather(&mut self, model: &Model, state: &State, dt: f64) {
        let group = &model.nodes.group;
        let motion = &state.motion;
        // Each slot written once from its own group: any order gives the same bits.
        let fill = |base: usize, x: &mut [[f64; 2]], du: &mut [[f64; 2]]| {
            for (k, (x, du)) in x.iter_mut().zip(du.iter_mut()).enumerate() {
                let m = &motion[group[base + k] as usize];
                *x = m.x;
                *du = [m.v[0] * dt, m.v[1] * dt];
            }
        };
        let size = 4 * GROUP_CHUNK;
        match self.par {
            Par::Seq => self
                .x
                .chunks_mut(size)
                .zip(self.du.chunks_mut(size))
                .enumerate()
                .for_each(|(c, (x, du))| fill(size * c, x, du)),
            Par::Rayon => self
                .x
                .par_chunks_mut(size)
                .zip(self.du.par_chunks_mut(size))
                .enumerate()
                .for_each(|(c, (x, du))| fill(size * c, x, du)),
        }
    }

    /// Counters of the last step.
    pub fn stats(&self) -> ContactStats {
        self.stats
    }

    /// Number of contacts of the last step (cheap: the records are not built).
    pub fn contact_count(&self) -> usize {
        self.system.contact_count()
    }

    /// The contacts of the last step, in (node, edge) order (built on the first call
    /// after a step).
    ///
    /// # Panics
    /// Where that step kept no contacts (see [`set_keep_records`](Self::set_keep_records)).
    pub fn contacts(&self) -> &[ContactRecord] {
        self.system.contacts()
    }

    /// The contacts of the last step, or `None` where it kept none.
    pub fn try_contacts(&self) -> Option<&[ContactRecord]> {
        self.system.try_contacts()
    }

    /// Whether the following steps keep their contacts for [`contacts`](Self::contacts)
    /// (default: yes; see `flem_contact::ContactSystem::set_keep_records`).
    pub fn set_keep_records(&mut self, keep: bool) {
        self.system.set_keep_records(keep);
    }

    /// The contact history (for checkpoints).
    pub fn history(&self) -> Vec<HistoryEntry> {
        self.system.history()
    }

    /// Restores a history saved by [`history`](Self::history).
    pub fn set_history(&mut self, entries: &[HistoryEntry]) {
        self.system.set_history(entries);
    }

    /// The exposed edges (element, local index, end nodes).
    pub fn exposed_edges(&self) -> &[flem_contact::Edge] {
        self.system.exposed_edges()
    }
}

/// The stable time step of the contact springs [s] (`None` without contact): the bound
/// of [`ContactConfig::critical_dt`] for half the lightest element node's mass.
///
/// Half, because contact is checked both ways: where two surfaces meet point to point,
/// an element node is pushed by its own contact *and*, as the end of an edge, by the
/// node of the other side that sits on that edge, so it feels twice `k_n` (two blocks
/// colliding face to face gained energy at 0.8 of the single-spring bound).
pub fn contact_critical_dt(model: &Model) -> Option<f64> {
    let config = model.contact.as_ref()?;
    let m_min = model
        .nodes
        .mass
        .iter()
        .copied()
        .filter(|&m| m > 0.0)
        .fold(f64::INFINITY, f64::min);
    m_min.is_finite().then(|| config.critical_dt(0.5 * m_min))
}
