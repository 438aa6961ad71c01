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
use flem_core::{solve_elastic_equilibrium, Par};

#[path = "../examples/support/block.rs"]
mod block;
use block::block;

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
        let (model, at_rest) = block(n, 1e10);
        group.bench_function(BenchmarkId::from_parameter(n * n), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let mut state = at_rest.clone();
                    let t = Instant::now();
                    solve_elastic_equilibrium(&model, &mut state, Par::Rayon)
                        .expect("supported block");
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
