//! Implicit start of a gravity block: n x n elements of 1 m (E = 1e10 Pa, nu = 0.3,
//! rho = 2000 kg/m^3), rollers on the sides, fixed base; one full
//! `solve_elastic_equilibrium` (assembly, AMD + symbolic, numeric Cholesky, solves and
//! corrections) per iteration, model building excluded.
//!
//! 316 x 316 (~100k elements) always; 1000 x 1000 (1M elements, about a minute per solve
//! on 2 cores, so ten samples take over ten minutes) only with `FLEM_BENCH_1M=1`:
//!
//! ```text
//! cargo bench -p flem-core --bench implicit
//! FLEM_BENCH_1M=1 cargo bench -p flem-core --bench implicit
//! ```

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flem_core::{
    solve_elastic_equilibrium, DofKind, ElasticParams, Material, Model, NodeCondition, State,
};

fn block(n: usize) -> (Model, State) {
    let mut points = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            points.push([i as f64, j as f64]);
        }
    }
    let p = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut quads = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            quads.push([p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    let material = Material::Elastic(ElasticParams {
        density: 2000.0,
        young: 1e10,
        poisson: 0.3,
    });
    let mut model =
        Model::new(&points, &quads, vec![0; quads.len()], vec![material]).expect("valid block");
    model.gravity = [0.0, -9.81];
    let w = n as f64;
    let conditions = model
        .nodes
        .reference
        .iter()
        .enumerate()
        .filter(|(_, x)| x[1] == 0.0 || x[0] == 0.0 || x[0] == w)
        .map(|(en, x)| NodeCondition {
            node: en as u32,
            kind: [
                DofKind::Fixed,
                if x[1] == 0.0 {
                    DofKind::Fixed
                } else {
                    DofKind::Free
                },
            ],
            velocity: [0.0; 2],
            curve: None,
        })
        .collect();
    model
        .set_stage_loads(conditions, vec![], vec![])
        .expect("consistent conditions");
    let state = State::at_rest(&model);
    (model, state)
}

fn implicit(c: &mut Criterion) {
    let mut sizes = vec![316];
    if std::env::var_os("FLEM_BENCH_1M").is_some() {
        sizes.push(1000);
    } else {
        eprintln!("implicit/1000000 skipped (about 10 minutes): set FLEM_BENCH_1M=1 to run it");
    }
    let mut group = c.benchmark_group("implicit");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500));
    for n in sizes {
        // Ten samples of one solve each fit: ~1.2 s at 100k, ~42 s at 1M (2 cores).
        group.measurement_time(Duration::from_secs(if n >= 1000 { 450 } else { 20 }));
        let (model, at_rest) = block(n);
        group.bench_function(BenchmarkId::from_parameter(n * n), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let mut state = at_rest.clone();
                    let t = Instant::now();
                    solve_elastic_equilibrium(&model, &mut state).expect("supported block");
                    total += t.elapsed();
                    black_box(&state);
                }
                total
            })
        });
    }
    group.finish();
}

criterion_group!(benches, implicit);
criterion_main!(benches);
