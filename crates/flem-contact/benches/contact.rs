//! Contact stages at 1e4, 1e5 and 1e6 exposed edges: a grid of fully separated quads (every
//! element its own group), compressed by 1 % so that every node touches its neighbours,
//! with a small jitter.
//!
//! `cargo bench -p flem-contact --bench contact -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flem_contact::{BroadPhase, ContactSystem, Par, Surface};

mod common;
use common::{config, grid};

/// Elements per side for about 1e4, 1e5, 1e6 exposed edges (4 per element).
const SIDES: [usize; 3] = [50, 158, 500];

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("contact");
    group.sample_size(10);
    for &side in &SIDES {
        let g = grid(side);
        let n_edges = 4 * side * side;
        // Throughput in exposed edges: criterion's "elem/s" is edges per second.
        group.throughput(Throughput::Elements(n_edges as u64));
        let surface = Surface::build(&g.elements, &g.material, &g.group).unwrap();
        assert_eq!(surface.edges().len(), n_edges);
        let cfg = config();
        let mut broad = BroadPhase::new(cfg.margin(), cfg.depth_limit(), cfg.vertex_tolerance());
        broad.build(&surface, &g.x);

        group.bench_with_input(BenchmarkId::new("surface", n_edges), &g, |b, g| {
            b.iter(|| Surface::build(&g.elements, &g.material, &g.group).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("broad_build", n_edges), &g, |b, g| {
            b.iter(|| broad.build(&surface, black_box(&g.x)))
        });
        group.bench_with_input(BenchmarkId::new("broad_rebuild", n_edges), &g, |b, g| {
            b.iter(|| broad.rebuild(&surface, black_box(&g.x)))
        });
        group.bench_with_input(BenchmarkId::new("broad_refit", n_edges), &g, |b, g| {
            b.iter(|| broad.refit(&surface, black_box(&g.x)))
        });
        let mut raw = Vec::new();
        group.bench_function(BenchmarkId::new("pair_traversal", n_edges), |b| {
            b.iter(|| {
                raw.clear();
                broad.find_pairs(&mut raw);
                raw.sort_unstable();
                raw.len()
            })
        });

        let n = g.x.len();
        let du = vec![[0.0; 2]; n];
        let mut force = vec![[0.0; 2]; n];
        for parallel in [false, true] {
            let par = if parallel { Par::Rayon } else { Par::Seq };
            let mut sys = ContactSystem::new(config());
            sys.update_topology(&g.elements, &g.material, &g.group, &g.x)
                .unwrap();
            let st = sys
                .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, par)
                .unwrap();
            if parallel {
                eprintln!(
                    "{n_edges} edges: {} candidate nodes, {} raw box pairs, {} candidate pairs, {} contacts",
                    sys.candidate_nodes().len(),
                    raw.len(),
                    st.candidate_pairs,
                    st.contacts
                );
            }
            // As the steps between output frames make it: no contacts kept for records
            // (one thread then only counts them; several keep them for their scatter).
            sys.set_keep_records(false);
            let tag = if parallel { "par" } else { "seq" };
            // A step with no refresh (skin not exceeded), stated per exposed edge and per
            // element of the fully separated grid (4 exposed edges each), to set beside
            // flem-core's element force pass. Median of 7 batches of ~2e6 edge visits.
            let reps = (2_000_000 / n_edges).max(2);
            let mut per_edge: Vec<f64> = (0..7)
                .map(|_| {
                    let t0 = Instant::now();
                    for _ in 0..reps {
                        let st = sys
                            .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, par)
                            .unwrap();
                        assert!(!st.refreshed);
                        black_box(st);
                    }
                    t0.elapsed().as_secs_f64() / (reps * n_edges) as f64
                })
                .collect();
            per_edge.sort_by(f64::total_cmp);
            let med = per_edge[per_edge.len() / 2];
            eprintln!(
                "compute_no_refresh_{tag}/{n_edges}: {:.1} ns per exposed edge, {:.1} ns per element ({} elements)",
                1e9 * med,
                4e9 * med,
                side * side
            );
            group.bench_function(
                BenchmarkId::new(format!("compute_no_refresh_{tag}"), n_edges),
                |b| {
                    b.iter(|| {
                        sys.compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force, par)
                            .unwrap()
                    })
                },
            );
            if parallel {
                // Every call moves all nodes past the skin: a refresh (refit, or rebuild
                // every `rebuild_interval`-th) plus the narrow phase.
                let mut shifted = g.x.clone();
                let mut flip = false;
                group.bench_function(BenchmarkId::new("step_with_refresh", n_edges), |b| {
                    b.iter(|| {
                        flip = !flip;
                        let d = if flip { 0.011 } else { -0.011 };
                        for (s, p) in shifted.iter_mut().zip(&g.x) {
                            s[0] = p[0] + d;
                        }
                        let st = sys
                            .compute(&shifted, &du, &g.mass, &g.group, 1e-4, &mut force, par)
                            .unwrap();
                        assert!(st.refreshed);
                        st
                    })
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
