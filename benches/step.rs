//! Throughput of the explicit step: the element pass, the junction
//! gather/integrate pass and the whole step, at 10k, 100k and 1M elements, sequential
//! (`Par::Seq`) and parallel (`Par::Rayon` on the global pool; set RAYON_NUM_THREADS).
//!
//! Criterion's throughput is in elements, so "elem/s" reads as element-steps per second.
//! Also the Mohr-Coulomb step and the separation check at 100k and 1M elements, at rest,
//! with every element yielding (`mohr_coulomb_sheared_*`) and with a scattered quarter
//! of them yielding (`mohr_coulomb_scattered_*`), and in a block failing and separating
//! as it is sheared (`mohr_coulomb_failing_*`).
//! Run: `cargo bench --bench step` (add `-- 1000000` style filters to pick a size).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use flem::core::model::{DofKind, NodeCondition};
use flem::core::mohr_coulomb::Softening;
use flem::core::separation::{
    apply_separation, check_separation_with, CheckScratch, SeparationTrigger,
};
use flem::core::{critical_time_step, Material, Model, Par, Solver, State, StepParams};
use std::time::Duration;

mod common;
use common::{
    drive_in_shear, elastic, model_of, model_of_materials, mohr_coulomb, mohr_coulomb_model,
    sheared_model, step_until_yielding, yielding_in_shear,
};

/// A gravity-loaded rectangle of `n x n` unit elements on a fixed base.
fn model(n: u32) -> (Model, State, f64) {
    model_of(n, elastic())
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
    // The separation check on the rayon pool, as under a solver with `Par::Rayon`.
    let par = Par::Rayon;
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
            b.iter(|| check_separation_with(&model, &state, &mut scratch, None, &mut events, par))
        });
        // Part of the model yielding: a band of whole rows (yielding zones are
        // contiguous), a quarter and a half of the elements.
        for percent in [25usize, 50] {
            let yielding = model.n_elements() * percent / 100;
            for (e, p) in state.plastic.iter_mut().enumerate() {
                *p = if e < yielding { [1; 4] } else { [0; 4] };
            }
            group.bench_function(format!("separation_check_{percent}pct_yielding"), |b| {
                b.iter(|| {
                    check_separation_with(&model, &state, &mut scratch, None, &mut events, par);
                    assert!(events.is_empty());
                })
            });
        }
        for p in &mut state.plastic {
            *p = [1; 4];
        }
        group.bench_function("separation_check_all_yielding", |b| {
            b.iter(|| {
                check_separation_with(&model, &state, &mut scratch, None, &mut events, par);
                assert!(events.is_empty());
            })
        });
        group.finish();

        // The worst case measured on a state that is really in it: every sub-triangle
        // yielding in shear now, so the step runs the return mapping everywhere (the step
        // at rest above takes the elastic branch) and the check evaluates every group.
        // And on a random strength field (`scattered_model`): a quarter of the elements
        // yielding, scattered over the whole model.
        // (Built one at a time: at 1M each model holds about half a gigabyte.)
        for name in ["sheared", "scattered"] {
            let (model, mut state, dt) = match name {
                "sheared" => sheared_model(n),
                _ => scattered_model(n),
            };
            let mut group = step_group(c, &format!("mohr_coulomb_{name}_{ne}"), ne);
            let params = StepParams {
                local_damping: 0.0,
                ..damped_step(dt)
            };
            let mut solver = Solver::new(&model, Par::Rayon);
            solver.prepare(&model, &mut state).unwrap();
            // Until the sub-triangles of the weak material yield in shear.
            let weak = 4 * model.element_material.iter().filter(|&&m| m == 0).count();
            step_until_yielding(&model, &mut state, &mut solver, &params, weak).unwrap();
            group.bench_function("step/Rayon", |b| {
                b.iter(|| solver.step(&model, &mut state, &params).unwrap())
            });
            if name == "sheared" {
                // The element force pass alone on one thread, every sub-triangle yielding:
                // the pass a fully separated (hence Mohr-Coulomb) model runs beside its
                // contact stage (`cargo bench -p flem-contact`, per element and thread).
                let mut seq = Solver::new(&model, Par::Seq);
                let mut copy = state.clone();
                seq.prepare(&model, &mut copy).unwrap();
                group.bench_function("element_pass/Seq", |b| {
                    b.iter(|| seq.update_elements(&model, &mut copy, dt).unwrap())
                });
            }
            assert_eq!(
                yielding_in_shear(&state),
                weak,
                "the weak sub-triangles yield, only they"
            );
            // Every group evaluated (no clock: every budget spent), the worst case.
            group.bench_function("separation_check", |b| {
                b.iter(|| {
                    check_separation_with(&model, &state, &mut scratch, None, &mut events, par);
                    assert!(events.is_empty());
                })
            });
            // As a run checks, after each step with the solver's clock: only the groups
            // that the stress changes since their last evaluation could have brought to
            // their trigger are evaluated. The steps are not timed.
            let mut scratch = CheckScratch::default();
            group.bench_function("separation_check_in_run", |b| {
                b.iter_custom(|iters| {
                    let mut spent = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        solver.step(&model, &mut state, &params).unwrap();
                        let clock = solver.stress_clock();
                        let start = std::time::Instant::now();
                        check_separation_with(
                            &model,
                            &state,
                            &mut scratch,
                            clock,
                            &mut events,
                            par,
                        );
                        spent += start.elapsed();
                        assert!(events.is_empty());
                    }
                    spent
                })
            });
            group.finish();
        }
    }
}

/// A random strength field: a quarter of the elements, scattered by a hash, of the weak
/// material of [`sheared_model`] (bond 1.02 c) and the rest a hundred times stronger
/// (bond their own c), driven in the same pure shear. The weak elements yield at every
/// step after about a hundred; the strong stay elastic for some ten thousand steps. Most
/// points join both materials (their criterion is the mean of the two) and about two
/// thirds have a yielding element, so nearly every group is evaluated while the step
/// runs the return mapping in only a quarter of the elements: the check's dearest case
/// relative to the step.
fn scattered_model(n: u32) -> (Model, State, f64) {
    let weak = |e: usize| ((e as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40).is_multiple_of(4);
    let (mut model, state, dt) =
        model_of_materials(n, vec![mohr_coulomb(1e4), mohr_coulomb(1e6)], |e| {
            if weak(e) {
                0
            } else {
                1
            }
        });
    for (m, p) in model.separation.iter_mut().enumerate() {
        if let Some(p) = p {
            p.cohesion = Some(if m == 0 { 1.02e4 } else { 1e6 });
        }
    }
    drive_in_shear(&mut model, dt);
    (model, state, dt)
}

/// A 2:1 block of `nx` x `nx/2` unit elements, a scattered 30% of them weak (c = 10
/// kPa, the rest 15 kPa, both with the default separation), base fixed and top driven
/// in x at 0.1 m/s, local damping 0.8: the weak elements yield from about step 100, more
/// than an eighth of the model is flagged (the check's dense branch) from about step
/// 1100, and points separate throughout.
/// With `softening`, both materials soften (the cohesion to 0 at a plastic shear strain
/// of 0.01) and separate by the softening trigger instead of eq. 4.
fn failing_block(nx: u32, softening: bool) -> (Model, State, StepParams) {
    let ny = nx / 2;
    let weak = |e: usize| (e * 2_654_435_761) % 97 < 30;
    let mesh =
        flem::io::mesh::rectangle("failing", [0.0, 0.0], [nx as f64, ny as f64], nx, ny).unwrap();
    let ids = (0..mesh.elements.len())
        .map(|e| if weak(e) { 0 } else { 1 })
        .collect();
    let mut materials = vec![mohr_coulomb(1e4), mohr_coulomb(1.5e4)];
    if softening {
        for m in &mut materials {
            if let Material::MohrCoulomb(p) = m {
                p.softening = Some(Softening {
                    cohesion_residual: 0.0,
                    friction_angle_residual: p.friction_angle,
                    tension_cutoff_residual: None,
                    plastic_strain_residual: 0.01,
                });
            }
        }
    }
    let mut model = Model::new(&mesh.points, &mesh.elements, ids, materials).unwrap();
    if softening {
        for p in model.separation.iter_mut().flatten() {
            p.trigger = SeparationTrigger::Softening {
                critical_strain: 0.01,
            };
        }
    }
    model.gravity = [0.0, 0.0];
    let top = ny as f64;
    let conditions = (0..model.nodes.len())
        .filter_map(|en| {
            let y = model.nodes.reference[en][1];
            let kind = if y == 0.0 {
                [DofKind::Fixed; 2]
            } else if y == top {
                [DofKind::Velocity, DofKind::Fixed]
            } else {
                return None;
            };
            Some(NodeCondition {
                node: en as u32,
                kind,
                velocity: [0.1, 0.0],
                curve: None,
            })
        })
        .collect();
    model.set_stage_loads(conditions, vec![], vec![]).unwrap();
    let state = State::at_rest(&model);
    let dt = 0.5 * critical_time_step(&model, &state, Par::Rayon).0;
    (model, state, damped_step(dt))
}

/// Which part of a run segment [`run_segment`] times.
#[derive(Clone, Copy, PartialEq)]
enum Timed {
    Step,
    Check,
}

/// One step, the separation check with the solver's clock and the split of what
/// separates, as a run does them; the time of the step and of the check.
fn step_and_check(
    model: &mut Model,
    state: &mut State,
    solver: &mut Solver,
    scratch: &mut CheckScratch,
    events: &mut Vec<flem::core::SeparationEvent>,
    params: &StepParams,
) -> (Duration, Duration) {
    let t = std::time::Instant::now();
    solver.step(model, state, params).unwrap();
    let t_step = t.elapsed();
    let t = std::time::Instant::now();
    check_separation_with(
        model,
        state,
        scratch,
        solver.stress_clock(),
        events,
        solver.par,
    );
    let t_check = t.elapsed();
    if !events.is_empty() {
        apply_separation(model, state, events).unwrap();
        solver.resize(model);
    }
    (t_step, t_check)
}

/// `steps` steps of a run from the snapshot `(model, state)`, each followed by the
/// separation check with the solver's clock and the split of what separates, as a run
/// does; restarted from the snapshot every 100 steps so that the state stays in its
/// phase. Returns the time spent in the steps or in the checks.
fn run_segment(
    snapshot: &(Model, State),
    params: &StepParams,
    steps: u64,
    timed: Timed,
) -> Duration {
    let mut spent = Duration::ZERO;
    let mut done = 0;
    while done < steps {
        let (mut model, mut state) = snapshot.clone();
        let mut solver = Solver::new(&model, Par::Rayon);
        solver.prepare(&model, &mut state).unwrap();
        let mut scratch = CheckScratch::default();
        let mut events = Vec::new();
        for _ in 0..100.min(steps - done) {
            let (t_step, t_check) = step_and_check(
                &mut model,
                &mut state,
                &mut solver,
                &mut scratch,
                &mut events,
                params,
            );
            spent += if timed == Timed::Step {
                t_step
            } else {
                t_check
            };
            done += 1;
        }
    }
    spent
}

/// The separation check in a run where the failing material is scattered through the
/// model (its share of the step, unlike the steady states of `bench_mohr_coulomb`, is
/// what a failing model pays): early (about 8% of the elements flagged)
/// and late (about 15%, most groups near their trigger).
fn bench_failing(c: &mut Criterion) {
    bench_failing_with(c, false);
    bench_failing_with(c, true);
}

/// [`bench_failing`] with eq. 4 (`mohr_coulomb_failing_N`) or, with `softening`, the
/// softening trigger (`mohr_coulomb_failing_softening_N`).
fn bench_failing_with(c: &mut Criterion, softening: bool) {
    let (model0, state0, params) = failing_block(400, softening);
    let ne = model0.n_elements() as u64;
    let kind = if softening { "_softening" } else { "" };
    let mut group = step_group(c, &format!("mohr_coulomb_failing{kind}_{ne}"), ne);
    let mut model = model0;
    let mut state = state0;
    let mut solver = Solver::new(&model, Par::Rayon);
    solver.prepare(&model, &mut state).unwrap();
    let mut scratch = CheckScratch::default();
    let mut events = Vec::new();
    let mut snapshots = Vec::new();
    for k in 1..=1300u32 {
        step_and_check(
            &mut model,
            &mut state,
            &mut solver,
            &mut scratch,
            &mut events,
            &params,
        );
        if k == 700 || k == 1300 {
            snapshots.push((model.clone(), state.clone()));
        }
    }
    // On a worker of a pool of the global pool's size, as `flem run` works (see
    // `src/main.rs`): the passes then split among the workers without a hand-over from
    // the bench's thread.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for (phase, snapshot) in ["early", "late"].into_iter().zip(&snapshots) {
        group.bench_function(format!("{phase}/step"), |b| {
            b.iter_custom(|iters| {
                pool.install(|| run_segment(snapshot, &params, iters, Timed::Step))
            })
        });
        group.bench_function(format!("{phase}/separation_check_in_run"), |b| {
            b.iter_custom(|iters| {
                pool.install(|| run_segment(snapshot, &params, iters, Timed::Check))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step, bench_mohr_coulomb, bench_failing);
criterion_main!(benches);
