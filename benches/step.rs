//! Throughput of the elastic explicit step: the element pass, the junction
//! gather/integrate pass and the whole step, at 10k, 100k and 1M elements, sequential
//! (`Par::Seq`) and parallel (`Par::Rayon` on the global pool; set RAYON_NUM_THREADS).
//!
//! Criterion's throughput is in elements, so "elem/s" reads as element-steps per second.
//! Run: `cargo bench --bench step` (add `-- 1000000` style filters to pick a size).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flem::core::model::{DofKind, NodeCondition};
use flem::core::{
    critical_time_step, ElasticParams, Material, Model, Par, Solver, State, StepParams,
};
use std::time::Duration;

/// A gravity-loaded rectangle of `n x n` unit elements on a fixed base.
fn model(n: u32) -> (Model, State, f64) {
    let mesh = flem::io::mesh::rectangle("bench", [0.0, 0.0], [n as f64, n as f64], n, n).unwrap();
    let mat = Material::Elastic(ElasticParams {
        density: 2000.0,
        young: 1e8,
        poisson: 0.3,
    });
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

fn bench_step(c: &mut Criterion) {
    for n in [100u32, 316, 1000] {
        let (model, fresh, dt) = model(n);
        let ne = model.n_elements() as u64;
        let mut group = c.benchmark_group(format!("elastic_{ne}"));
        group.throughput(Throughput::Elements(ne));
        group.warm_up_time(Duration::from_secs(1));
        group.measurement_time(Duration::from_secs(if n >= 1000 { 6 } else { 3 }));
        group.sample_size(10);
        let params = StepParams {
            dt,
            local_damping: 0.8,
            viscous_alpha: 0.0,
            track_unbalanced: false,
        };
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

criterion_group!(benches, bench_step);
criterion_main!(benches);
