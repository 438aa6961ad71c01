//! Contact stages at 1e4, 1e5 and 1e6 exposed edges: a grid of fully separated quads (every
//! element its own group), compressed by 1 % so that every node touches its neighbours,
//! with a small jitter.
//!
//! `cargo bench -p flem-contact --bench contact -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flem_contact::{BroadPhase, ContactConfig, ContactParams, ContactSystem, Surface};

struct Grid {
    elements: Vec<[u32; 4]>,
    material: Vec<u32>,
    group: Vec<u32>,
    x: Vec<[f64; 2]>,
    mass: Vec<f64>,
}

fn grid(n: usize) -> Grid {
    let (h, pitch) = (1.0, 0.99);
    let mut seed = 0x9e3779b97f4a7c15u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut g = Grid {
        elements: Vec::new(),
        material: Vec::new(),
        group: Vec::new(),
        x: Vec::new(),
        mass: Vec::new(),
    };
    for j in 0..n {
        for i in 0..n {
            let n0 = g.x.len() as u32;
            g.elements.push([n0, n0 + 1, n0 + 2, n0 + 3]);
            g.material.push(0);
            let (x0, y0) = (i as f64 * pitch, j as f64 * pitch);
            for (dx, dy) in [(0.0, 0.0), (h, 0.0), (h, h), (0.0, h)] {
                g.group.push(g.x.len() as u32);
                g.x.push([x0 + dx + 0.004 * rnd(), y0 + dy + 0.004 * rnd()]);
                g.mass.push(0.25);
            }
        }
    }
    g
}

fn config(parallel: bool) -> ContactConfig {
    let p = ContactParams {
        normal_stiffness: 1.614e6,
        shear_stiffness: 4.03e5,
        friction: 30f64.to_radians(),
        cohesion: 9806.65,
        damping_ratio: 0.1,
    };
    let mut c = ContactConfig::uniform(0.02, 0.1, p).unwrap();
    c.parallel = parallel;
    c
}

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
        let cfg = config(true);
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
            let mut sys = ContactSystem::new(config(parallel));
            sys.update_topology(&g.elements, &g.material, &g.group, &g.x)
                .unwrap();
            let st = sys
                .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force)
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
                            .compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force)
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
                        sys.compute(&g.x, &du, &g.mass, &g.group, 1e-4, &mut force)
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
                            .compute(&shifted, &du, &g.mass, &g.group, 1e-4, &mut force)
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
