//! The contact stage of a fully separated mesh against the element force pass, per
//! element, both on one thread and alternated in batches of one process (issue 4: the
//! contact stage should cost at most the element pass).
//!
//! - Element pass: `update_elements` of the 316 x 316 Mohr-Coulomb rectangle of the
//!   `step` bench, driven in pure shear until every sub-triangle yields (its dearest
//!   case, `mohr_coulomb_sheared_99856/element_pass/Seq` there), four passes a batch.
//! - Contact stage: `ContactSystem::compute` (edge tables, drift check, narrow phase
//!   with its forces; no refresh) of the contact bench's grid of 158 x 158 separated
//!   quads (99856 exposed edges, four per element), ten steps a batch, twice: as most
//!   steps of a run make it, keeping no contacts (no frame due:
//!   `set_keep_records(false)`), and as a frame's step makes it, keeping them (their
//!   records are not made).
//!
//! Both on one thread (`Par::Seq`), then, where rayon's pool has several threads, both
//! again on all of them (`Par::Rayon`; the steps without a frame only). Each batch is timed per element; the
//! two alternate, so that both see the same machine (a shared machine drifts by tens of
//! percent between runs) and each finds the caches as the other left them, as in a
//! step. Prints the least and the median batch of each and their ratios. Criterion is
//! not used: it measures one function at a time.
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
    common::step_until_yielding(&model, &mut state, &mut solver, &params, 4 * n_elements).unwrap();
    let mut seq = Solver::new(&model, Par::Seq);
    seq.prepare(&model, &mut state).unwrap();

    let g = contact_grid::grid(158);
    let du = vec![[0.0; 2]; g.x.len()];
    let mut force = vec![[0.0; 2]; g.x.len()];
    let contact_of = || {
        let mut c = ContactSystem::new(contact_grid::config());
        c.update_topology(&g.elements, &g.material, &g.group, &g.x)
            .unwrap();
        c
    };
    let (mut contact, mut contact_par) = (contact_of(), contact_of());
    let first = contact
        .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, Par::Seq)
        .unwrap();
    contact_par
        .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, Par::Rayon)
        .unwrap();
    let contact_elements = g.elements.len();

    // Per batch: the element pass, and the contact stage keeping no contacts and keeping
    // them, on one thread; then, where the pool has several threads, the parallel
    // element pass and contact stage (which keeps its contacts for its scatter anyway).
    let threads = rayon::current_num_threads();
    let mut element_pass = |solver: &mut Solver| {
        let t = Instant::now();
        for _ in 0..ELEMENT_PASSES {
            solver.update_elements(&model, &mut state, dt).unwrap();
        }
        per_element(t, ELEMENT_PASSES * n_elements)
    };
    let mut contact_stage = |contact: &mut ContactSystem, keep: bool, par: Par| {
        contact.set_keep_records(keep);
        let t = Instant::now();
        for _ in 0..CONTACT_STEPS {
            let stats = contact
                .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, par)
                .unwrap();
            assert!(!stats.refreshed, "the grid is at rest: no refresh");
            black_box(stats);
        }
        per_element(t, CONTACT_STEPS * contact_elements)
    };
    let mut one = [(); 3].map(|_| Vec::new());
    let mut all = [(); 2].map(|_| Vec::new());
    for _ in 0..batches {
        one[0].push(element_pass(&mut seq));
        one[1].push(contact_stage(&mut contact, false, Par::Seq));
        one[2].push(contact_stage(&mut contact, true, Par::Seq));
        if threads > 1 {
            all[0].push(element_pass(&mut solver));
            all[1].push(contact_stage(&mut contact_par, false, Par::Rayon));
        }
    }
    println!(
        "{n_elements} Mohr-Coulomb elements, every sub-triangle yielding; {} exposed edges \
         ({contact_elements} separated elements, {} candidate pairs, {} contacts); \
         {batches} alternated batches",
        4 * contact_elements,
        first.candidate_pairs,
        first.contacts,
    );
    let [element, contacts, kept] = &one;
    report(
        "one thread",
        element,
        &[
            ("a step without a frame (no contacts kept)", contacts),
            ("a frame's step (contacts kept)", kept),
        ],
    );
    if threads > 1 {
        let [element, contacts] = &all;
        report(
            &format!("{threads} threads"),
            element,
            &[("a step without a frame", contacts)],
        );
    }
}

/// Prints the least and the median batch of the element pass and of each contact stage,
/// and their ratios.
fn report(threads: &str, element: &[f64], stages: &[(&str, &Vec<f64>)]) {
    let e = summary(element.to_vec());
    println!(
        "{threads}: element pass: least {:.0} ns per element, median {:.0}",
        e.0, e.1
    );
    for (what, c) in stages {
        let ratios = c.iter().zip(element).map(|(c, e)| c / e).collect();
        let (c, r) = (summary(c.to_vec()), summary(ratios));
        println!(
            "{threads}: contact stage, {what}: least {:.0} ns per element, median {:.0}",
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
