//! Throughput of the explicit step: the element pass, the junction
//! gather/integrate pass and the whole step, at 10k, 100k and 1M elements, sequential
//! (`Par::Seq`) and parallel (`Par::Rayon` on the global pool; set RAYON_NUM_THREADS).
//!
//! Criterion's throughput is in elements, so "elem/s" reads as element-steps per second.
//! Also the Mohr-Coulomb step and the separation check at 100k and 1M elements.
//! Run: `cargo bench --bench step` (add `-- 1000000` style filters to pick a size).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flem::core::model::{DofKind, NodeCondition};
use flem::core::mohr_coulomb::MohrCoulombParams;
use flem::core::separation::{check_separation_with, CheckScratch};
use flem::core::{
    critical_time_step, ElasticParams, Material, Model, Par, Solver, State, StepParams,
};
use std::time::Duration;

/// A gravity-loaded rectangle of `n x n` unit elements on a fixed base.
fn model(n: u32) -> (Model, State, f64) {
    model_of(
        n,
        Material::Elastic(ElasticParams {
            density: 2000.0,
            young: 1e8,
            poisson: 0.3,
        }),
    )
}

/// The same rectangle of a Mohr-Coulomb material (separation on by default).
fn mohr_coulomb_model(n: u32) -> (Model, State, f64) {
    model_of(
        n,
        Material::MohrCoulomb(MohrCoulombParams {
            elastic: ElasticParams {
                density: 2000.0,
                young: 1e8,
                poisson: 0.3,
            },
            cohesion: 1e4,
            friction_angle: 30f64.to_radians(),
            dilation_angle: 0.0,
            tension_cutoff: None,
            softening: None,
        }),
    )
}

fn model_of(n: u32, mat: Material) -> (Model, State, f64) {
    let mesh = flem::io::mesh::rectangle("bench", [0.0, 0.0], [n as f64, n as f64], n, n).unwrap();
    let mut model = Model::new(
        &mesh.points,
        &mesh.elements,
        vec![0; mesh.elements.len()],
        vec![mat],
    )
    .unwrap();
    model.gravity = [0.0, -9.81];
    let base = (0..model.nodes.len())
        .filter(|&en| model.nodes.reference[en][1] == 0.0)
        .map(|en| NodeCondition {
            node: en as u32,
            kind: [DofKind::Fixed; 2],
            velocity: [0.0; 2],
            curve: None,
        })
        .collect();
    model.set_stage_loads(base, vec![], vec![]).unwrap();
    let state = State::at_rest(&model);
    let (dt, _) = critical_time_step(&model, &state);
    (model, state, 0.8 * dt)
}

/// A group counting element-steps, 10 samples, longer for the 1M models.
fn step_group<'a>(
    c: &'a mut Criterion,
    name: &str,
    ne: u64,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(ne));
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(if ne >= 1_000_000 { 6 } else { 3 }));
    group.sample_size(10);
    group
}

/// The step of an equilibrium stage (local damping 0.8).
fn damped_step(dt: f64) -> StepParams {
    StepParams {
        dt,
        local_damping: 0.8,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    }
}

fn bench_step(c: &mut Criterion) {
    for n in [100u32, 316, 1000] {
        let (model, fresh, dt) = model(n);
        let ne = model.n_elements() as u64;
        let mut group = step_group(c, &format!("elastic_{ne}"), ne);
        let params = damped_step(dt);
        for par in [Par::Seq, Par::Rayon] {
            let mut solver = Solver::new(&model, par);
            // Each measurement starts from the state at rest: the junction pass alone
            // (without the element pass) lets the nodes drift.
            let mut state = fresh.clone();
            solver.prepare(&model, &mut state).unwrap();
            group.bench_function(BenchmarkId::new("step", format!("{par:?}")), |b| {
                b.iter(|| solver.step(&model, &mut state, &params).unwrap())
            });
            let mut state = fresh.clone();
            solver.prepare(&model, &mut state).unwrap();
            group.bench_function(BenchmarkId::new("element_pass", format!("{par:?}")), |b| {
                b.iter(|| solver.update_elements(&model, &mut state, dt).unwrap())
            });
            let mut state = fresh.clone();
            solver.prepare(&model, &mut state).unwrap();
            group.bench_function(BenchmarkId::new("junction_pass", format!("{par:?}")), |b| {
                b.iter(|| {
                    solver
                        .integrate_groups(&model, &mut state, &params)
                        .unwrap()
                })
            });
        }
        group.finish();
    }
}

/// Mohr-Coulomb step and the separation check between steps, at 100k and 1M elements.
/// `separation_check_all_yielding` is the worst case: every element flagged as yielding,
/// so every group is evaluated (none separates: the stresses are far from failure).
fn bench_mohr_coulomb(c: &mut Criterion) {
    for n in [316u32, 1000] {
        let (model, fresh, dt) = mohr_coulomb_model(n);
        let ne = model.n_elements() as u64;
        let mut group = step_group(c, &format!("mohr_coulomb_{ne}"), ne);
        let params = damped_step(dt);
        let mut solver = Solver::new(&model, Par::Rayon);
        let mut state = fresh.clone();
        solver.prepare(&model, &mut state).unwrap();
        group.bench_function("step/Rayon", |b| {
            b.iter(|| solver.step(&model, &mut state, &params).unwrap())
        });
        // The checks run on the state at rest (no element yielding, stresses zero), so
        // they measure the cost of the check itself, not of separations.
        let mut state = fresh.clone();
        let mut scratch = CheckScratch::default();
        let mut events = Vec::new();
        group.bench_function("separation_check_elastic", |b| {
            b.iter(|| check_separation_with(&model, &state, &mut scratch, &mut events))
        });
        for p in &mut state.plastic {
            *p = [1; 4];
        }
        group.bench_function("separation_check_all_yielding", |b| {
            b.iter(|| {
                check_separation_with(&model, &state, &mut scratch, &mut events);
                assert!(events.is_empty());
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench_step, bench_mohr_coulomb);
criterion_main!(benches);
