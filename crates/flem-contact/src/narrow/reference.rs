//! A plain narrow phase built from the law alone (tests only): node by node over a
//! candidate pair list, every touching pair checked to lie inside its element at once,
//! the touching pairs in a plain list, the history in a map, each contact's force added
//! into the sums as it is made, in pair order. The fast kernel is tested against it.

use std::collections::BTreeMap;

use super::law::{
    coulomb_limit, dashpot, edge_force, edge_frame, find_donor, inside_element, keep_one_face,
    pulled_apart, relative_increment, spring_forces, touch, touches_in_reflex_gap,
    tributary_length, weight_j, Candidate, Touch, SWITCH_DEPTH,
};
use super::{Counts, Pair, StepInput, ACTIVE, BROKEN, DONATED, HANDED, OUT, OUT_J, SLIDING, TOUCH};
use crate::ContactRecord;

/// What one step of the reference gives.
pub(crate) struct ReferenceStep {
    /// The contact forces per element node, summed in pair order.
    pub force: Vec<[f64; 2]>,
    /// Per element node and component: the sum of the magnitudes of its terms, and their
    /// number (the bound on the round-off of a sum taken in another order).
    pub magnitude: Vec<[f64; 2]>,
    pub terms: Vec<u32>,
    /// The contacts, in pair order.
    pub records: Vec<ContactRecord>,
    pub counts: Counts,
}

/// The reference narrow phase and the contact history it carries from step to step,
/// keyed by (node, edge) (one surface throughout).
#[derive(Debug, Default)]
pub(crate) struct Reference {
    history: BTreeMap<(u32, u32), (f64, f64)>,
}

impl Reference {
    /// The history, as (node, edge, normal force, shear force) in key order.
    pub fn history(&self) -> Vec<(u32, u32, f64, f64)> {
        self.history
            .iter()
            .map(|(&(node, edge), &(f_n, f_s))| (node, edge, f_n, f_s))
            .collect()
    }

    /// One step over the candidate pairs `pairs` (node, edge), sorted by node then edge.
    pub fn step(&mut self, pairs: &[(u32, u32)], inp: &StepInput) -> ReferenceStep {
        let n = inp.x.len();
        let mut step = ReferenceStep {
            force: vec![[0.0; 2]; n],
            magnitude: vec![[0.0; 2]; n],
            terms: vec![0; n],
            records: Vec::new(),
            counts: Counts::default(),
        };
        let mut history = BTreeMap::new();
        for run in pairs.chunk_by(|a, b| a.0 == b.0) {
            let node = run[0].0;
            let mut pairs: Vec<Pair> = run
                .iter()
                .map(|&(_, edge)| match self.history.get(&(node, edge)) {
                    Some(&(f_n, f_s)) => Pair {
                        edge,
                        f_n,
                        f_s,
                        flags: ACTIVE,
                    },
                    None => Pair {
                        edge,
                        ..Pair::default()
                    },
                })
                .collect();
            node_step(node, &mut pairs, inp, &mut step);
            for pr in pairs.iter().filter(|pr| pr.flags & ACTIVE != 0) {
                history.insert((node, pr.edge), (pr.f_n, pr.f_s));
            }
        }
        self.history = history;
        step
    }
}

/// Steps 1-8 of the module doc of `narrow` for the pairs `run` of node `node`.
fn node_step(node: u32, run: &mut [Pair], inp: &StepInput, step: &mut ReferenceStep) {
    let (tol, depth) = (inp.vertex_tolerance, inp.depth_limit);
    let p = node as usize;
    let xp = inp.x[p];
    // 1. Touch test, with the inside-element check for new contacts; the reflex gap.
    let frames: Vec<_> = run
        .iter()
        .map(|pr| edge_frame(xp, &inp.geom[pr.edge as usize]))
        .collect();
    for (pr, q) in run.iter_mut().zip(&frames) {
        let active = pr.flags & ACTIVE != 0;
        match touch(*q, active, depth, tol) {
            Touch::Apart => {}
            Touch::Over => {
                if active || inside_element(inp, pr.edge, xp, tol) {
                    pr.flags |= TOUCH;
                }
            }
            Touch::Beyond { at_j } => pr.flags |= if at_j { OUT | OUT_J } else { OUT },
        }
    }
    for k in 0..run.len() {
        if touches_in_reflex_gap(run, k, xp, inp) {
            run[k].flags |= TOUCH;
        }
    }
    // 3. Handover.
    for k in 0..run.len() {
        if run[k].flags & (TOUCH | ACTIVE) != TOUCH {
            continue;
        }
        if let Some(m) = find_donor(run, k, xp, inp) {
            run[m].flags |= DONATED;
            run[k].flags |= HANDED;
            step.counts.handovers += 1;
            run[k].f_n = run[m].f_n;
            run[k].f_s = run[m].f_s;
        }
    }
    // 2 and 4. The conflict choice.
    let switch = SWITCH_DEPTH * depth;
    let mut cands: Vec<Candidate> = (0..run.len())
        .filter(|&k| run[k].flags & TOUCH != 0)
        .map(|k| {
            let h = run[k].history().is_some();
            Candidate::new(k, run[k].edge, frames[k].normal, h, switch)
        })
        .collect();
    keep_one_face(&mut cands, inp.geom, tol, |_| true);
    // 5-8. The law of the pairs kept; the others carry nothing and keep no history.
    let mut kept = vec![false; run.len()];
    cands
        .iter()
        .filter(|c| c.kept)
        .for_each(|c| kept[c.pair as usize] = true);
    let cand = inp.surface.candidate_index(node).expect("a candidate node");
    let material = inp.surface.node_material(cand);
    for (k, pr) in run.iter_mut().enumerate() {
        let contact = kept[k] && law(node, cand, material, pr, frames[k], inp, step);
        if !contact {
            pr.flags &= !(TOUCH | ACTIVE);
            pr.f_n = 0.0;
            pr.f_s = 0.0;
        }
    }
}

/// Steps 5-8 for the kept pair `pr` of node `node` (candidate `cand`, of `material`):
/// its forces into the step's sums and its record; whether it is in contact (not pulled
/// apart).
fn law(
    node: u32,
    cand: u32,
    material: u32,
    pr: &mut Pair,
    q: super::LocalPoint,
    inp: &StepInput,
    step: &mut ReferenceStep,
) -> bool {
    let g = &inp.geom[pr.edge as usize];
    let e = &inp.surface.edges()[pr.edge as usize];
    let (p, i, j) = (node as usize, e.i as usize, e.j as usize);
    let w = weight_j(q.along, g.inv_length);
    let du = relative_increment(inp.du[p], inp.du[i], inp.du[j], w, g.dir);
    let law = inp.law(material, g);
    let (f_n, f_s) = spring_forces(pr.history(), law, du, q.normal);
    if pulled_apart(f_n) {
        step.counts.broken += 1;
        pr.flags = BROKEN;
        return false;
    }
    let trib = if inp.any_cohesion {
        tributary_length(inp, cand)
    } else {
        0.0
    };
    let (f_s, sliding) = coulomb_limit(f_s, f_n, law, || trib);
    let m_e = (1.0 - w) * inp.mass[i] + w * inp.mass[j];
    let f_applied = match dashpot(law, inp.mass[p], m_e, du.1, inp.inv_dt) {
        Some(f_d) => f_n + f_d,
        None => f_n,
    }
    .max(0.0);
    pr.f_n = f_n;
    pr.f_s = f_s;
    pr.flags = ACTIVE | if sliding { SLIDING } else { 0 };
    let c = &mut step.counts;
    c.n_contacts += 1;
    c.sliding += sliding as usize;
    c.max_penetration = c.max_penetration.max(q.normal);
    // Eqs. (10)-(15).
    let (f, fj) = edge_force(f_applied, f_s, g.dir, w);
    for d in 0..2 {
        for (a, t) in [(p, -f[d]), (i, f[d] - fj[d]), (j, fj[d])] {
            step.force[a][d] += t;
            step.magnitude[a][d] += t.abs();
        }
    }
    for a in [p, i, j] {
        step.terms[a] += 1;
    }
    let [cs, sn] = g.dir;
    step.records.push(ContactRecord {
        node,
        edge: pr.edge,
        element: e.element,
        local: e.local,
        point: g.at(w * g.length),
        normal: [-sn, cs],
        penetration: q.normal,
        normal_force: f_applied,
        shear_force: f_s,
        sliding,
    });
    true
}
