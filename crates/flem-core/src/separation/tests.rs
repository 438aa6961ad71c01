//! The separation check as a whole: the scheduled check against the reference on
//! models where points yield and separate, and the splits of both modes.

use super::dense::DENSE_BAND;
use super::physics::{group_trigger, Cause};
use super::schedule::Branch;
use super::{apply_separation, check_separation, check_separation_with, CheckScratch};
use super::{SeparationEvent, SeparationMode, SeparationTrigger, StressClock};
use crate::element::Stress;
use crate::material::{ElasticParams, Material};
use crate::model::{DofKind, Model, NodeCondition, State};
use crate::mohr_coulomb::{MohrCoulombParams, Softening};
use crate::{Par, Solver, StepParams};

/// 2 x 2 unit elements around the centre point 4 (mesh points 3 x 3).
fn block(mode: SeparationMode, phi_deg: f64) -> (Model, State) {
    let mut points = Vec::new();
    for j in 0..3 {
        for i in 0..3 {
            points.push([i as f64, j as f64]);
        }
    }
    let mut elements = Vec::new();
    for j in 0..2u32 {
        for i in 0..2u32 {
            let p = j * 3 + i;
            elements.push([p, p + 1, p + 4, p + 3]);
        }
    }
    let mc = Material::MohrCoulomb(MohrCoulombParams {
        elastic: ElasticParams {
            density: 2000.0,
            young: 1e8,
            poisson: 0.3,
        },
        cohesion: 1e4,
        friction_angle: phi_deg.to_radians(),
        dilation_angle: 0.0,
        tension_cutoff: Some(5e3),
        softening: None,
    });
    let mut model = Model::new(&points, &elements, vec![0; 4], vec![mc]).unwrap();
    model.separation[0].as_mut().unwrap().mode = mode;
    let mut state = State::at_rest(&model);
    for p in &mut state.plastic {
        *p = [1; 4];
    }
    (model, state)
}

fn centre_groups(model: &Model) -> Vec<Vec<u32>> {
    // Element nodes at mesh point 4, grouped.
    let at: Vec<u32> = (0..model.nodes.len() as u32)
        .filter(|&en| model.nodes.junction[en as usize] == 4)
        .collect();
    let mut groups: Vec<u32> = at
        .iter()
        .map(|&en| model.nodes.group[en as usize])
        .collect();
    groups.sort_unstable();
    groups.dedup();
    groups
        .iter()
        .map(|&g| {
            at.iter()
                .copied()
                .filter(|&en| model.nodes.group[en as usize] == g)
                .map(|en| en / 4)
                .collect()
        })
        .collect()
}

fn separate(model: &mut Model, state: &mut State, stress: Stress) -> Vec<SeparationEvent> {
    for s in &mut state.stress {
        *s = [stress; 4];
    }
    let mut events = Vec::new();
    check_separation(model, state, &mut events);
    let before = model.groups.len();
    apply_separation(model, state, &events).unwrap();
    assert_eq!(state.motion.len(), model.groups.len());
    assert!(model.groups.len() >= before);
    events
}

#[test]
fn below_the_criterion_nothing_separates() {
    let (mut model, mut state) = block(SeparationMode::Full, 30.0);
    let ev = separate(&mut model, &mut state, [4.9e3, 0.0, 0.0, 1.47e3]);
    assert!(ev.is_empty(), "{ev:?}");
    assert_eq!(model.groups.len(), 9);
}

#[test]
fn full_mode_frees_every_element_node_in_tension() {
    let (mut model, mut state) = block(SeparationMode::Full, 30.0);
    let ev = separate(&mut model, &mut state, [5e3, 0.0, 0.0, 1.5e3]);
    // Every point with >= 2 element nodes: 4 edge midpoints and the centre.
    assert_eq!(ev.len(), 5, "{ev:?}");
    assert!(ev.iter().all(|e| e.cause == Cause::Tension));
    assert_eq!(centre_groups(&model).len(), 4);
    // 16 element nodes, every one its own group now.
    assert_eq!(model.groups.len(), 16);
    assert!((0..16).all(|g| model.groups.members_of(g).len() == 1));
}

#[test]
fn plane_mode_tension_splits_normal_to_the_largest_stress() {
    // Tension along x: the plane is vertical, elements 0, 2 (left) against 1, 3.
    let (mut model, mut state) = block(SeparationMode::Plane, 30.0);
    let ev = separate(&mut model, &mut state, [5e3, 0.0, 0.0, 1.5e3]);
    let centre = ev.iter().find(|e| e.junction == 4).unwrap();
    let n = centre.normal.unwrap();
    assert!(
        (n[0].abs() - 1.0).abs() < 1e-12 && n[1].abs() < 1e-12,
        "{n:?}"
    );
    let mut groups = centre_groups(&model);
    groups.sort();
    assert_eq!(groups, vec![vec![0, 2], vec![1, 3]]);
    // The bottom midpoint (elements 0 and 1) splits too; the left one (0, 2) does
    // not lie across the plane: it separates fully.
    assert_eq!(ev.len(), 5);
}

/// The centre point 4 separated in shear along y = 1: elements 0, 1 below, 2, 3 above.
fn assert_centre_split_between_the_rows(model: &Model, ev: &[SeparationEvent]) {
    let centre = ev
        .iter()
        .find(|e| e.junction == 4)
        .expect("the centre splits");
    assert_eq!(centre.cause, Cause::Shear);
    let n = centre.normal.unwrap();
    assert!(
        n[0].abs() < 1e-12 && (n[1].abs() - 1.0).abs() < 1e-12,
        "{n:?}"
    );
    let mut groups = centre_groups(model);
    groups.sort();
    assert_eq!(groups, vec![vec![0, 1], vec![2, 3]]);
}

#[test]
fn plane_mode_shear_takes_the_plane_along_the_mesh() {
    // phi = 30: the planes lie at 30 deg from the most compressive direction. With
    // that direction at 30 deg from x, one plane is horizontal (along the mesh) and
    // the other at 60 deg: the horizontal one splits bottom (0, 1) from top (2, 3).
    let (c, phi) = (1e4, 30f64.to_radians());
    let (s_m, r) = (-1e4, 0.0);
    // Radius at the criterion for this mean stress: tau_f = c cos - s_m sin.
    let tau = c * phi.cos() - s_m * phi.sin() + r;
    let a = 30f64.to_radians() + std::f64::consts::FRAC_PI_2; // major (tensile) direction
    let stress = [
        s_m + tau * (2.0 * a).cos(),
        s_m - tau * (2.0 * a).cos(),
        tau * (2.0 * a).sin(),
        s_m,
    ];
    let (mut model, mut state) = block(SeparationMode::Plane, 30.0);
    let ev = separate(&mut model, &mut state, stress);
    assert_centre_split_between_the_rows(&model, &ev);
    // Just below the criterion: nothing.
    let (mut model, mut state) = block(SeparationMode::Plane, 30.0);
    let mut below = stress;
    let shrink = 0.99;
    below[0] = s_m + shrink * (stress[0] - s_m);
    below[1] = s_m + shrink * (stress[1] - s_m);
    below[2] *= shrink;
    assert!(separate(&mut model, &mut state, below).is_empty());
}

/// The dense check (bands of groups, corner stresses computed per band) finds exactly
/// the groups that [`group_trigger`] finds one by one, across several bands, with
/// stresses near the cut-off (some groups separate, most do not) and distorted
/// elements (unequal sub-triangle areas).
#[test]
fn dense_check_matches_the_group_by_group_trigger() {
    // More groups than one band holds: the band boundaries are crossed, and bands
    // without a flagged element are skipped. Three materials in a pattern, so that
    // points join one material, two or three with constant criteria (their mean is
    // taken from the constants), or one that softens (criterion per element node).
    let (nx, ny) = (600u32, 450u32);
    let (points, elements) = crate::test_support::grid(nx, ny, |i, j| {
        let shift = 0.2 * (((i * 7 + j * 13) % 5) as f64 / 5.0 - 0.4);
        [shift, -shift]
    });
    let mc = |cohesion: f64, cutoff: f64, softening: Option<Softening>| {
        crate::test_support::mohr_coulomb(cohesion, Some(cutoff), softening)
    };
    let softening = Softening {
        cohesion_residual: 5e3,
        friction_angle_residual: 25f64.to_radians(),
        tension_cutoff_residual: Some(4.9e3),
        plastic_strain_residual: 0.01,
    };
    let materials = vec![
        mc(1e4, 5e3, None),
        mc(1.1e4, 4.998e3, None),
        mc(1e4, 5e3, Some(softening)),
    ];
    let ne = elements.len();
    // Mostly material 0; every 5th element material 1, every 23rd material 2.
    let of = |e: usize| match (e % 23, e % 5) {
        (0, _) => 2,
        (_, 0) => 1,
        _ => 0,
    };
    let model = Model::new(&points, &elements, (0..ne).map(of).collect(), materials).unwrap();
    assert!(model.groups.len() > DENSE_BAND, "two bands");
    let mut state = State::at_rest(&model);
    for point in state.points.iter_mut().flatten() {
        point.plastic_shear_strain = 1e-4;
    }
    for (e, (s, p)) in state.stress.iter_mut().zip(&mut state.plastic).enumerate() {
        for (t, st) in s.iter_mut().enumerate() {
            let f = 0.994 + 0.01 * (((e * 31 + t * 17) % 11) as f64 / 10.0);
            *st = [5e3 * f, 0.0, 0.0, 1.5e3];
        }
        // Flagged only below row 140: the bands above have none (skipped), yet more
        // than the dense fraction of the model is flagged.
        *p = if e % 7 == 0 || e >= 140 * nx as usize {
            [0; 4]
        } else {
            [1; 4]
        };
    }
    let mut events = Vec::new();
    check_separation(&model, &state, &mut events);
    let expected: Vec<(u32, Cause)> = (0..model.groups.len())
        .filter_map(|g| {
            let any = model
                .groups
                .members_of(g)
                .iter()
                .any(|&en| state.plastic[en as usize / 4] != [0; 4]);
            let cause = group_trigger(&model, &state, g)?;
            any.then_some((g as u32, cause))
        })
        .collect();
    let got: Vec<(u32, Cause)> = events.iter().map(|e| (e.group, e.cause)).collect();
    let n = expected.len();
    assert!(n > 50 && n < model.groups.len() / 2, "{n}");
    // Points of materials 0 and 1 (the mean of constants), and points with material 2
    // (per element node), decide both ways, so their criteria are exercised.
    let kinds = |g: u32| {
        let ms = model.groups.members_of(g as usize);
        let m: Vec<u32> = ms.iter().map(|&en| of(en as usize / 4)).collect();
        (m.iter().any(|&k| k != m[0]), m.contains(&2))
    };
    for softening in [false, true] {
        let of_kind = |g: &u32| kinds(*g) == (true, softening);
        let fired = expected.iter().filter(|(g, _)| of_kind(g)).count();
        let flagged = (0..model.groups.len() as u32)
            .filter(|g| of_kind(g) && (*g as usize) < 130 * nx as usize)
            .count();
        assert!(
            fired > 1000 && fired < flagged,
            "softening {softening}: {fired} of about {flagged}"
        );
    }
    assert_eq!(got, expected);
}

#[test]
fn groups_without_a_flagged_member_do_not_send_the_check_to_the_dense_branch() {
    // A quarter of the elements flagged (the lowest rows), far from their trigger; the
    // rest elastic. Once a first check has looked at every group, the next one (the
    // clock a little further on, within every budget) evaluates nothing: the groups
    // without a flagged member are looked at again, but they do not count as due
    // groups (counted, they sent it to the dense branch, which evaluates all).
    let (nx, ny) = (40u32, 40u32);
    let (points, elements) = crate::test_support::grid(nx, ny, |_, _| [0.0, 0.0]);
    let ne = elements.len();
    let materials = vec![crate::test_support::mohr_coulomb(1e4, None, None)];
    let model = Model::new(&points, &elements, vec![0; ne], materials).unwrap();
    let mut state = State::at_rest(&model);
    for (e, (s, p)) in state.stress.iter_mut().zip(&mut state.plastic).enumerate() {
        *s = [[2e3, 0.0, 0.0, 1e3]; 4];
        *p = if e < ne / 4 { [1; 4] } else { [0; 4] };
    }
    let source = StressClock::new_source();
    let clock = |total: f64| Some(StressClock { source, total });
    let (mut scratch, mut events) = (CheckScratch::default(), Vec::new());
    check_separation_with(
        &model,
        &state,
        &mut scratch,
        clock(0.0),
        &mut events,
        Par::Rayon,
    );
    assert!(events.is_empty());
    assert_eq!(scratch.branch(), Branch::Dense);
    check_separation_with(
        &model,
        &state,
        &mut scratch,
        clock(1.0),
        &mut events,
        Par::Rayon,
    );
    assert!(events.is_empty());
    assert_eq!(scratch.branch(), Branch::Marked);
    assert_eq!(scratch.evaluated(), 0);
    // A member that yields since is seen at the next call: its group is evaluated
    // (here: its stress set onto the trigger, so that it fires).
    let e = ne - 1;
    state.plastic[e] = [1; 4];
    state.stress[e] = [[3e4, 0.0, 0.0, 1e3]; 4];
    check_separation_with(
        &model,
        &state,
        &mut scratch,
        clock(2.0),
        &mut events,
        Par::Rayon,
    );
    let mut full = Vec::new();
    check_separation(&model, &state, &mut full);
    assert!(!full.is_empty());
    assert_eq!(events, full);
}

#[test]
fn elastic_and_unyielded_elements_never_separate() {
    let (mut model, mut state) = block(SeparationMode::Full, 30.0);
    for p in &mut state.plastic {
        *p = [0; 4];
    }
    assert!(separate(&mut model, &mut state, [5e3, 0.0, 0.0, 1.5e3]).is_empty());
    model.separation[0] = None;
    for p in &mut state.plastic {
        *p = [2; 4];
    }
    assert!(separate(&mut model, &mut state, [5e3, 0.0, 0.0, 1.5e3]).is_empty());
}

/// A block sheared from its top with a scattered strength (two perfectly plastic
/// materials and a softening one), stepped by the solver with separation: at every
/// step the check with the solver's clock (which skips groups within their budget)
/// finds exactly the events of a check that evaluates every candidate, through the
/// three branches, while it evaluates far fewer groups. Then stresses are written by
/// hand: kept budgets miss events, `CheckScratch::stresses_changed` restores them.
#[test]
fn the_check_with_budgets_finds_the_events_of_the_full_check_at_every_step() {
    let (nx, ny) = (40u32, 20u32);
    let (points, elements) = crate::test_support::grid(nx, ny, |_, _| [0.0; 2]);
    let mc = |cohesion: f64, softening: Option<Softening>| {
        crate::test_support::mohr_coulomb(cohesion, None, softening)
    };
    let softening = Softening {
        cohesion_residual: 5e3,
        friction_angle_residual: 25f64.to_radians(),
        tension_cutoff_residual: None,
        plastic_strain_residual: 0.01,
    };
    let materials = vec![mc(1e4, None), mc(1.5e4, None), mc(1e4, Some(softening))];
    let of = |e: usize| match (e * 2_654_435_761) % 97 {
        0..=1 => 2,
        2..=31 => 0,
        _ => 1,
    };
    let ne = elements.len();
    let mut model = Model::new(&points, &elements, (0..ne).map(of).collect(), materials).unwrap();
    model.gravity = [0.0, 0.0];
    let top = f64::from(ny);
    // The top driven in x, the base fixed.
    let conditions = |model: &Model, vx: f64| -> Vec<NodeCondition> {
        (0..model.nodes.len())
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
                    velocity: [vx, 0.0],
                    curve: None,
                })
            })
            .collect()
    };
    let driven = conditions(&model, 0.05);
    model.set_stage_loads(driven, vec![], vec![]).unwrap();
    let mut state = State::at_rest(&model);
    let dt = 0.5 * crate::critical_time_step(&model, &state, Par::Rayon).0;
    let params = StepParams {
        dt,
        local_damping: 0.8,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    let mut solver = Solver::new(&model, Par::Rayon);
    solver.prepare(&model, &mut state).unwrap();
    let mut scratch = CheckScratch::default();
    let (mut events, mut expected) = (Vec::new(), Vec::new());
    let (mut with_budget, mut without, mut separated) = (0usize, 0usize, 0usize);
    let mut branches = Vec::new();
    let mut clock_from = None;
    for step in 0..3000 {
        // Then held: the stresses settle, few groups stay due (the `Due` branch).
        if step == 1500 {
            let held = conditions(&model, 0.0);
            model.set_stage_loads(held, vec![], vec![]).unwrap();
        }
        solver.step(&model, &mut state, &params).unwrap();
        let clock = solver.stress_clock();
        // The clock starts once more than a sixty-fourth of the elements are flagged,
        // and then runs.
        let flagged = state.plastic.iter().filter(|p| **p != [0; 4]).count();
        match clock_from {
            None if clock.is_some() => {
                assert!(flagged * 64 > ne, "step {step}: {flagged}");
                clock_from = Some(step);
            }
            None => assert!(flagged * 64 <= ne, "step {step}: {flagged}"),
            Some(_) => assert!(clock.is_some()),
        }
        check_separation_with(&model, &state, &mut scratch, clock, &mut events, Par::Rayon);
        let mut full = CheckScratch::default();
        check_separation_with(&model, &state, &mut full, None, &mut expected, Par::Seq);
        assert_eq!(events, expected, "step {step}");
        check_separation(&model, &state, &mut expected);
        assert_eq!(events, expected, "step {step}");
        with_budget += scratch.evaluated();
        without += full.evaluated();
        if !branches.contains(&scratch.branch()) {
            branches.push(scratch.branch());
        }
        separated += events.len();
        apply_separation(&mut model, &mut state, &events).unwrap();
        solver.resize(&model);
    }
    assert!(separated > 20, "{separated}");
    // Not before some elements yielded (measured: after step 2).
    assert!(clock_from.is_some_and(|s| s > 0), "{clock_from:?}");
    for b in [Branch::Dense, Branch::Due, Branch::Marked] {
        assert!(branches.contains(&b), "{b:?} not taken: {branches:?}");
    }
    // Measured: 68 separations, 1238214 of 2878663 group evaluations (43%; see
    // `BUDGETLESS_DENSE` for the dense calls that set no budgets).
    assert!(with_budget * 2 < without, "{with_budget} of {without}");

    // Stresses written other than by a step (here: a tension far beyond the cut-off
    // everywhere): the budgets no longer hold. Kept, they skip groups that now fire;
    // after `stresses_changed` the check finds what the full check finds.
    for s in &mut state.stress {
        *s = [[1e6, 1e6, 0.0, 1e6]; 4];
    }
    let clock = solver.stress_clock();
    check_separation(&model, &state, &mut expected);
    let mut stale = scratch.clone();
    check_separation_with(&model, &state, &mut stale, clock, &mut events, Par::Rayon);
    assert!(
        events.len() < expected.len(),
        "{} {}",
        events.len(),
        expected.len()
    );
    scratch.stresses_changed();
    check_separation_with(&model, &state, &mut scratch, clock, &mut events, Par::Rayon);
    assert!(expected.len() > 100, "{}", expected.len());
    assert_eq!(events, expected);
}

/// The scheduled check (with the solver's clock) against the reference at every step:
/// the same events in the same order, bit for bit (planes included). Returns every event.
fn step_against_reference(
    model: &mut Model,
    state: &mut State,
    params: &StepParams,
    steps: usize,
    mut load: impl FnMut(&mut Model, usize),
) -> Vec<SeparationEvent> {
    let mut solver = Solver::new(model, Par::Rayon);
    solver.prepare(model, state).unwrap();
    // The same schedule on the calling thread alongside.
    let (mut scratch, mut seq_scratch) = (CheckScratch::default(), CheckScratch::default());
    let (mut events, mut expected, mut all) = (Vec::new(), Vec::new(), Vec::new());
    let mut seq_events = Vec::new();
    for step in 0..steps {
        load(model, step);
        solver.step(model, state, params).unwrap();
        let clock = solver.stress_clock();
        check_separation_with(model, state, &mut scratch, clock, &mut events, Par::Rayon);
        check_separation_with(
            model,
            state,
            &mut seq_scratch,
            clock,
            &mut seq_events,
            Par::Seq,
        );
        check_separation(model, state, &mut expected);
        assert_eq!(events, expected, "step {step}");
        assert_eq!(seq_events, expected, "step {step}, Par::Seq");
        all.extend_from_slice(&events);
        apply_separation(model, state, &events).unwrap();
        solver.resize(model);
        solver.topology_changed(model, state).unwrap();
    }
    all
}

/// A block shaken at its base (a horizontal velocity reversing every 150 steps) and
/// pulled up at its top, split in mode plane, of two scattered materials whose bonds are
/// given below their plastic strength (checked everywhere, also where they never
/// yielded): points separate in tension and in shear (37 and 62 of them), along planes
/// and fully, and the scheduled check finds exactly the reference's events at every
/// step.
#[test]
fn the_scheduled_check_finds_the_reference_events_in_a_shaken_pulled_block() {
    let (nx, ny) = (30u32, 30u32);
    let (points, elements) = crate::test_support::grid(nx, ny, |i, j| {
        let shift = 0.15 * (((i * 7 + j * 13) % 5) as f64 / 5.0 - 0.4);
        [shift, -shift]
    });
    let materials = vec![
        crate::test_support::mohr_coulomb(2e4, Some(5e3), None),
        crate::test_support::mohr_coulomb(5e4, None, None),
    ];
    let of = |e: usize| u32::from((e * 2_654_435_761) % 7 >= 4);
    let ne = elements.len();
    let mut model = Model::new(&points, &elements, (0..ne).map(of).collect(), materials).unwrap();
    model.gravity = [0.0, 0.0];
    for p in model.separation.iter_mut().flatten() {
        p.mode = SeparationMode::Plane;
    }
    if let Some(p) = model.separation[0].as_mut() {
        (p.cohesion, p.tension) = (Some(1e4), Some(2e3));
    }
    if let Some(p) = model.separation[1].as_mut() {
        p.cohesion = Some(3e4);
    }
    let top = f64::from(ny);
    let conditions = |model: &Model, vx: f64| -> Vec<NodeCondition> {
        (0..model.nodes.len())
            .filter_map(|en| {
                let y = model.nodes.reference[en][1];
                let velocity = if y == 0.0 {
                    [vx, 0.0]
                } else if y == top {
                    [0.0, 0.05]
                } else {
                    return None;
                };
                Some(NodeCondition {
                    node: en as u32,
                    kind: [DofKind::Velocity; 2],
                    velocity,
                    curve: None,
                })
            })
            .collect()
    };
    let mut state = State::at_rest(&model);
    let dt = 0.5 * crate::critical_time_step(&model, &state, Par::Rayon).0;
    let params = StepParams {
        dt,
        local_damping: 0.0,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    let events = step_against_reference(&mut model, &mut state, &params, 1500, |model, step| {
        if step % 150 == 0 {
            let vx = if step % 300 == 0 { 0.03 } else { -0.03 };
            let loads = conditions(model, vx);
            model.set_stage_loads(loads, vec![], vec![]).unwrap();
        }
    });
    let count = |f: &dyn Fn(&SeparationEvent) -> bool| events.iter().filter(|e| f(e)).count();
    let tension = count(&|e| e.cause == Cause::Tension);
    let shear = count(&|e| e.cause == Cause::Shear);
    let planes = count(&|e| e.normal.is_some());
    assert!(
        tension > 20 && shear > 30 && planes > 20 && planes < events.len(),
        "{tension} tension, {shear} shear, {planes} planes of {}",
        events.len()
    );
}

#[test]
fn the_group_stress_is_the_plain_mean_over_the_elements_at_the_point() {
    // Eq. 4: element e holds the uniform stress (e + 1) kPa, so each corner stress is its
    // element's; the centre point averages the four elements (2.5 kPa), the bottom
    // midpoint elements 0 and 1 (1.5 kPa), a corner of the block holds one element.
    let (model, mut state) = block(SeparationMode::Full, 30.0);
    for (e, s) in state.stress.iter_mut().enumerate() {
        let v = (e + 1) as f64 * 1e3;
        *s = [[v, -v, 0.5 * v, 2.0 * v]; 4];
    }
    let group_at = |junction: u32| {
        model.nodes.group[model
            .nodes
            .junction
            .iter()
            .position(|&j| j == junction)
            .unwrap()] as usize
    };
    for (junction, mean) in [(4, 2.5e3), (1, 1.5e3), (0, 1e3), (8, 4e3)] {
        let s = super::group_stress(&model, &state, group_at(junction));
        let want = [mean, -mean, 0.5 * mean, 2.0 * mean];
        for (got, want) in s.iter().zip(want) {
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "point {junction}: {s:?}"
            );
        }
    }
}

/// The block of [`block`] with a softening material (`c` to 0 at a plastic strain of
/// 0.02) whose points separate by the softening trigger, in mode plane.
fn softening_block() -> (Model, State) {
    let (model, state) = block(SeparationMode::Plane, 30.0);
    let soft = Softening {
        cohesion_residual: 0.0,
        friction_angle_residual: 30f64.to_radians(),
        tension_cutoff_residual: Some(0.0),
        plastic_strain_residual: 0.02,
    };
    let Material::MohrCoulomb(mut p) = model.materials[0] else {
        unreachable!()
    };
    p.softening = Some(soft);
    let mut model = Model::new(
        &(0..9)
            .map(|i| [(i % 3) as f64, (i / 3) as f64])
            .collect::<Vec<_>>(),
        &[[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]],
        vec![0; 4],
        vec![Material::MohrCoulomb(p)],
    )
    .unwrap();
    let sep = model.separation[0].as_mut().unwrap();
    sep.mode = SeparationMode::Plane;
    sep.trigger = SeparationTrigger::Softening {
        critical_strain: 0.02,
    };
    let mut state2 = State::at_rest(&model);
    state2.plastic.clone_from(&state.plastic);
    (model, state2)
}

/// Sets the plastic shear strain of every sub-triangle of the elements `soft` to
/// `kappa` and of the others to a tenth of it.
fn soften(state: &mut State, soft: &[usize], kappa: f64) {
    for (e, pts) in state.points.iter_mut().enumerate() {
        for p in pts.iter_mut() {
            p.plastic_shear_strain = if soft.contains(&e) {
                kappa
            } else {
                0.1 * kappa
            };
        }
    }
}

#[test]
fn the_softening_trigger_splits_softened_corners_from_intact_ones() {
    // A shear stress on the Mohr-Coulomb plane along the mesh (as in
    // `plane_mode_shear_takes_the_plane_along_the_mesh`) but far inside the residual
    // criterion by eq. 4: the softening trigger alone decides.
    let (s_m, a) = (-1e4, 30f64.to_radians() + std::f64::consts::FRAC_PI_2);
    let tau = 0.2 * (-s_m) * 0.5;
    let stress = [
        s_m + tau * (2.0 * a).cos(),
        s_m - tau * (2.0 * a).cos(),
        tau * (2.0 * a).sin(),
        s_m,
    ];
    // The upper row (elements 2, 3) at the residual strain, the lower below it. A joint
    // starts where the band meets the free surface: the side midpoints 3 and 5 split
    // first; the centre (inside the body) follows at the next check, carrying their
    // joints on along y = 1.
    let (mut model, mut state) = softening_block();
    soften(&mut state, &[2, 3], 0.02);
    let ev = separate(&mut model, &mut state, stress);
    assert!(ev.iter().all(|e| e.cause == Cause::Shear), "{ev:?}");
    let mut junctions: Vec<u32> = ev.iter().map(|e| e.junction).collect();
    junctions.sort_unstable();
    assert_eq!(junctions, vec![3, 5]);
    let ev = separate(&mut model, &mut state, stress);
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_centre_split_between_the_rows(&model, &ev);
    // The top midpoint 7 (two softened corners, no intact one) stays whole, and the
    // parts are not split again.
    let mut again = Vec::new();
    check_separation(&model, &state, &mut again);
    assert!(again.is_empty(), "{again:?}");

    // Inside the body nothing starts: the same band with the sides held (a frame at the
    // side midpoints) does not separate.
    let (mut model, mut state) = softening_block();
    soften(&mut state, &[2, 3], 0.02);
    let held: Vec<NodeCondition> = (0..model.nodes.len())
        .filter(|&en| model.nodes.reference[en][0] != 1.0)
        .map(|en| NodeCondition {
            node: en as u32,
            kind: [DofKind::Fixed, DofKind::Free],
            velocity: [0.0; 2],
            curve: None,
        })
        .collect();
    model.set_stage_loads(held, vec![], vec![]).unwrap();
    assert!(separate(&mut model, &mut state, stress).is_empty());

    // Just below the critical strain: nothing. Every corner softened: nothing (a point
    // inside a band stays whole; the band's edges split).
    for (soft, kappa) in [(vec![2, 3], 0.0199), (vec![0, 1, 2, 3], 0.02)] {
        let (mut model, mut state) = softening_block();
        soften(&mut state, &soft, kappa);
        let ev = separate(&mut model, &mut state, stress);
        assert!(ev.is_empty(), "{soft:?} at {kappa}: {ev:?}");
    }
    // The tension cut-off still fires by eq. 4 (the residual cut-off is 0 here, the
    // elements' strain below the residual: the cut-off in force is interpolated).
    let (mut model, mut state) = softening_block();
    soften(&mut state, &[], 0.0);
    let ev = separate(&mut model, &mut state, [6e3, 0.0, 0.0, 1.8e3]);
    assert!(
        !ev.is_empty() && ev.iter().all(|e| e.cause == Cause::Tension),
        "{ev:?}"
    );
}

/// A softening block sheared at its top with the softening trigger: the scheduled check
/// finds the reference's events at every step, and the points separate in shear along
/// the band (measured: see the assertion).
#[test]
fn the_scheduled_check_finds_the_softening_trigger_events_of_the_reference() {
    let (nx, ny) = (16u32, 8u32);
    let (points, elements) = crate::test_support::grid(nx, ny, |i, j| {
        let shift = 0.1 * (((i * 7 + j * 13) % 5) as f64 / 5.0 - 0.4);
        [shift, -shift]
    });
    let soft = Softening {
        cohesion_residual: 0.0,
        friction_angle_residual: 30f64.to_radians(),
        tension_cutoff_residual: None,
        plastic_strain_residual: 0.01,
    };
    let materials = vec![crate::test_support::mohr_coulomb(1e4, None, Some(soft))];
    let ne = elements.len();
    let mut model = Model::new(&points, &elements, vec![0; ne], materials).unwrap();
    model.gravity = [0.0, 0.0];
    let sep = model.separation[0].as_mut().unwrap();
    sep.mode = SeparationMode::Plane;
    sep.trigger = SeparationTrigger::Softening {
        critical_strain: 0.01,
    };
    let top = f64::from(ny);
    let driven: Vec<NodeCondition> = (0..model.nodes.len())
        .filter_map(|en| {
            let y = model.nodes.reference[en][1];
            let velocity = if y == 0.0 {
                [0.0, 0.0]
            } else if y == top {
                [0.05, 0.0]
            } else {
                return None;
            };
            Some(NodeCondition {
                node: en as u32,
                kind: [DofKind::Velocity, DofKind::Fixed],
                velocity,
                curve: None,
            })
        })
        .collect();
    model.set_stage_loads(driven, vec![], vec![]).unwrap();
    let mut state = State::at_rest(&model);
    let dt = 0.5 * crate::critical_time_step(&model, &state, Par::Rayon).0;
    let params = StepParams {
        dt,
        local_damping: 0.8,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    let events = step_against_reference(&mut model, &mut state, &params, 2000, |_, _| {});
    let shear = events.iter().filter(|e| e.cause == Cause::Shear).count();
    println!("{} events, {shear} in shear", events.len());
    assert!(shear > 10, "{shear} of {}", events.len());
}
