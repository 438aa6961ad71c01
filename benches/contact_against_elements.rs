//! The contact stage of a fully separated mesh against the element force pass, per
//! element, both on one thread and alternated in batches of one process (issue 4: the
//! contact stage should cost at most the element pass).
//!
//! - Element pass: `update_elements` of the 316 x 316 Mohr-Coulomb rectangle of the
//!   `step` bench, driven in pure shear until every sub-triangle yields (its dearest
//!   case, `mohr_coulomb_sheared_99856/element_pass/Seq` there), four passes a batch.
//! - Contact stage: `ContactSystem::compute` (edge tables, drift check, narrow phase,
//!   scatter; no refresh) of the contact bench's grid of 158 x 158 separated quads
//!   (99856 exposed edges, four per element), ten steps a batch, twice: as most steps of
//!   a run make it, keeping no contacts (no frame due: `set_keep_records(false)`), and as
//!   a frame's step makes it, keeping them (their records are not made).
//!
//! Each batch is timed per element; the two alternate, so that both see the same
//! machine (a shared machine drifts by tens of percent between runs) and each finds the
//! caches as the other left them, as in a step. Prints the least and the median batch of
//! each and their ratios. Criterion is not used: it measures one function at a time.
//!
//! Run: `cargo bench --bench contact_against_elements` (add a number of batches, 15 by
//! default).

use std::hint::black_box;
use std::time::Instant;

use flem::contact::ContactSystem;
use flem::core::{Par, Solver, StepParams};

mod common;
#[path = "../crates/flem-contact/benches/common/mod.rs"]
mod contact_grid;

/// Element passes and contact steps per batch.
const ELEMENT_PASSES: usize = 4;
const CONTACT_STEPS: usize = 10;

fn main() {
    // `cargo bench` passes `--bench`; a plain number is the batch count.
    let batches = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(15)
        .max(1);

    let (model, mut state, dt) = common::sheared_model(316);
    let params = StepParams {
        dt,
        local_damping: 0.0,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    let mut solver = Solver::new(&model, Par::Rayon);
    solver.prepare(&model, &mut state).unwrap();
    let n_elements = model.n_elements();
    common::step_until_yielding(&model, &mut state, &mut solver, &params, 4 * n_elements);
    let mut seq = Solver::new(&model, Par::Seq);
    seq.prepare(&model, &mut state).unwrap();

    let g = contact_grid::grid(158);
    let mut contact = ContactSystem::new(contact_grid::config(false));
    contact
        .update_topology(&g.elements, &g.material, &g.group, &g.x)
        .unwrap();
    let du = vec![[0.0; 2]; g.x.len()];
    let mut force = vec![[0.0; 2]; g.x.len()];
    let first = contact
        .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force)
        .unwrap();
    let contact_elements = g.elements.len();

    // Per batch: the element pass, and the contact stage keeping no contacts and keeping
    // them.
    let (mut element, mut contacts, mut kept) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..ELEMENT_PASSES {
            seq.update_elements(&model, &mut state, dt).unwrap();
        }
        element.push(per_element(t, ELEMENT_PASSES * n_elements));
        for (keep, times) in [(false, &mut contacts), (true, &mut kept)] {
            contact.set_keep_records(keep);
            let t = Instant::now();
            for _ in 0..CONTACT_STEPS {
                let stats = contact
                    .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force)
                    .unwrap();
                assert!(!stats.refreshed, "the grid is at rest: no refresh");
                black_box(stats);
            }
            times.push(per_element(t, CONTACT_STEPS * contact_elements));
        }
    }
    let ratio = |c: &[f64]| -> Vec<f64> { c.iter().zip(&element).map(|(c, e)| c / e).collect() };
    let (r, rk) = (summary(ratio(&contacts)), summary(ratio(&kept)));
    let (e, c, k) = (summary(element), summary(contacts), summary(kept));
    println!(
        "{n_elements} Mohr-Coulomb elements, every sub-triangle yielding; {} exposed edges \
         ({contact_elements} separated elements, {} candidate pairs, {} contacts); one \
         thread, {batches} alternated batches",
        4 * contact_elements,
        first.candidate_pairs,
        first.contacts,
    );
    println!(
        "element pass:  least {:.0} ns per element, median {:.0}",
        e.0, e.1
    );
    for (what, c, r) in [
        ("a step without a frame (no contacts kept)", c, r),
        ("a frame's step (contacts kept)", k, rk),
    ] {
        println!(
            "contact stage, {what}: least {:.0} ns per element, median {:.0}",
            c.0, c.1
        );
        println!(
            "  contact / element pass: {:.2} by the least batches, {:.2} by the medians, \
             median of the batch ratios {:.2}",
            c.0 / e.0,
            c.1 / e.1,
            r.1
        );
    }
}

/// Nanoseconds per element since `t` for `n` element-steps.
fn per_element(t: Instant, n: usize) -> f64 {
    t.elapsed().as_secs_f64() / n as f64 * 1e9
}

/// The least and the median of `v`.
fn summary(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}
