//! How far a point's stress may move before it can reach its separation trigger, and
//! the clock that measures how far the stresses have moved: together they let the
//! separation check skip the points that cannot have failed since it last evaluated them
//! (see [`crate::separation`], "Cost and order").
//!
//! # The bound
//!
//! Measure a change of a stress `[sxx, syy, sxy, szz]` by its largest component change
//! `D`. The principal stresses are `m - r`, `m + r` and `szz` with `m = (sxx + syy)/2`
//! and `r` the in-plane radius: `m` moves by at most `D` and `r` by at most `sqrt(2) D`,
//! so each principal stress, and the largest `s3` and smallest `s1` of them, moves by at
//! most `L D` with `L = 1 + sqrt(2)`. The tension trigger `s3 >= t` has the margin
//! `t - s3`; the shear trigger `f >= 0` with `f = s3 (1 + k)/2 - s1 (1 - k)/2 - (1 - tol)
//! c cos(phi)` and `0 <= k = (1 - tol) sin(phi) < 1` (its two coefficients add up to
//! one in size) has the margin `-f`. Each moves by at most `L D`: a point whose smaller
//! margin is `M` cannot fire before its stress has moved by `M / L`, its *reach*.
//!
//! The trigger reads the corner stresses rounded to single precision. The reach keeps a
//! slack of `1e-6` of the group's largest corner-stress component and strength for that
//! rounding (a relative `6e-8` on each side) and the rounding of the margin itself, and
//! `L` is taken a relative `1e-6` larger.
//!
//! # The clock
//!
//! The node group's stress is a mean of corner stresses, so it moves no more than the
//! largest corner-stress change of its members. Each step the element pass bounds that
//! change for every element of a separating material
//! ([`crate::element::update_element_with_drift`]); the solver adds the step's largest
//! bound to its clock ([`crate::Solver::stress_clock`]). A group evaluated at clock
//! `T` with reach `R` cannot fire while the clock reads less than `T + R`, wherever in
//! the model the stresses moved: the bound is the model's largest, so the skip never
//! depends on which elements changed.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::element::Stress;

/// The clock of a [`crate::Solver`]: the sum over its steps of the largest bound on a
/// corner-stress change [Pa]. Budgets set against one clock hold only for the same
/// solver and while the clock runs forward (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressClock {
    /// Which solver's clock this is.
    pub(crate) source: u64,
    /// The running sum [Pa] (infinite once a step met a stress that is not finite).
    pub(crate) total: f64,
}

impl StressClock {
    /// A source id no other solver of this process has.
    pub(crate) fn new_source() -> u64 {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        NEXT.fetch_add(1, Ordering::Relaxed)
    }

    /// Whether budgets set at `earlier` still hold at this clock.
    pub(crate) fn continues(&self, earlier: &StressClock) -> bool {
        self.source == earlier.source && self.total >= earlier.total
    }

    /// The running sum [Pa].
    pub fn total(&self) -> f64 {
        self.total
    }
}

/// `1 / L`: `L = 1 + sqrt(2)` taken a relative 1e-6 larger (see the module docs).
const INV_LIPSCHITZ: f64 = 1.0 / ((1.0 + std::f64::consts::SQRT_2) * (1.0 + 1e-6));

/// Relative slack of the reach (see the module docs).
const SLACK: f64 = 1e-6;

/// The criterion values the reach needs: cohesion [Pa], `sin(phi)`, `cos(phi)`, the
/// tension cut-off [Pa] (infinite: none) and the relative tolerance of the trigger.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TriggerValues {
    pub cohesion: f64,
    pub sin_phi: f64,
    pub cos_phi: f64,
    pub tension: f64,
    pub tolerance: f64,
}

/// The reach [Pa] of a group whose trigger stress is `s` and whose members' corner
/// stresses are at most `scale` in any component: a component change below which the
/// trigger cannot fire. Zero when it fires now, and for a stress or a value that is not
/// finite (the group is then evaluated at the next check). The in-plane radius is
/// exact: a bound from above without the square root (`max + (sqrt(2) - 1) min` of
/// `|sxx - syy|/2` and `|sxy|`, up to 8% over) left every group of the sheared bench
/// (within 2% of its trigger) due at every step.
#[inline(always)]
pub(crate) fn reach(cr: &TriggerValues, s: &Stress, scale: f64) -> f64 {
    let m = 0.5 * (s[0] + s[1]);
    let d = 0.5 * (s[0] - s[1]);
    let r = (d * d + s[2] * s[2]).sqrt();
    let z = s[3];
    let s3 = (m + r).max(z);
    let s1 = (m - r).min(z);
    let tol = cr.tolerance;
    let slack = SLACK * (scale + cr.cohesion.abs());
    let tension = if cr.tension.is_finite() {
        ((1.0 - tol) * cr.tension).max(0.0) - s3
    } else {
        f64::INFINITY
    };
    let k = (1.0 - tol) * cr.sin_phi;
    let shear =
        (1.0 - tol) * cr.cohesion * cr.cos_phi - 0.5 * (1.0 + k) * s3 + 0.5 * (1.0 - k) * s1;
    let reach = (tension.min(shear) - slack) * INV_LIPSCHITZ;
    // `!(> 0)` also catches a NaN; `s3`, `s1` drop a NaN in `max`/`min`, so the stress
    // itself is tested.
    if reach > 0.0 && (s[0] + s[1] + s[2] + s[3]).is_finite() {
        reach
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::separation::trigger_fires;

    use crate::test_support::uniform;

    #[test]
    fn no_change_within_the_reach_fires_the_trigger_and_the_reach_is_tight() {
        // Random criteria and stresses; each stress moved by up to the reach in random
        // directions (and the corners of the cube of that size, where the bound is
        // reached) must not fire (with L = 1.5 instead of 1 + sqrt(2) it does). The bound
        // is also tight: moving 1.5 times the reach along the worst direction found fires
        // for a good share of the cases.
        let mut rng = 0x1234_5678_9abc_def1u64;
        let (mut tested, mut fired_beyond) = (0usize, 0usize);
        for i in 0..100_000 {
            let c = 1e3 + 1e5 * uniform(&mut rng);
            let phi: f64 = if i % 5 == 0 {
                0.0
            } else {
                0.7 * uniform(&mut rng)
            };
            let (sin_phi, cos_phi) = phi.sin_cos();
            let tension = match i % 4 {
                0 => f64::INFINITY,
                1 => 0.0,
                _ => c * cos_phi / sin_phi.max(1e-3) * uniform(&mut rng),
            };
            let cr = TriggerValues {
                cohesion: c,
                sin_phi,
                cos_phi,
                tension,
                tolerance: 1e-3,
            };
            // Mostly compressive normal stresses (where a point sits inside its criterion).
            let scale = 3.0 * c;
            let s: Stress = std::array::from_fn(|k| {
                let u = uniform(&mut rng);
                if k == 2 {
                    c * (u - 0.5)
                } else {
                    scale * (u - 0.8)
                }
            });
            let rch = reach(&cr, &s, scale);
            if rch == 0.0 {
                continue;
            }
            tested += 1;
            let mut worst = [0.0; 4];
            let mut worst_f = f64::MAX;
            for j in 0..40 {
                let dir: [f64; 4] = if j < 16 {
                    std::array::from_fn(|b| if j >> b & 1 == 1 { 1.0 } else { -1.0 })
                } else {
                    std::array::from_fn(|_| 2.0 * uniform(&mut rng) - 1.0)
                };
                let moved: Stress = std::array::from_fn(|b| s[b] + rch * dir[b]);
                assert!(
                    !trigger_fires(&cr, &moved),
                    "case {i}: {s:?} moved by {rch} along {dir:?} fires"
                );
                let f = margin_of(&cr, &moved);
                if f < worst_f {
                    worst_f = f;
                    worst = dir;
                }
            }
            let beyond: Stress = std::array::from_fn(|b| s[b] + 1.5 * rch * worst[b]);
            fired_beyond += trigger_fires(&cr, &beyond) as usize;
        }
        assert!(tested > 50_000, "{tested}");
        // Measured: 9065 of 71779 (13%; the worst of 40 directions is often not the
        // worst one). With the reach halved none fires.
        assert!(fired_beyond * 20 > tested, "{fired_beyond} of {tested}");
    }

    /// The smaller margin of the two triggers (the reach without the slack).
    fn margin_of(cr: &TriggerValues, s: &Stress) -> f64 {
        reach(cr, s, 0.0)
    }

    #[test]
    fn reach_is_zero_when_the_trigger_fires_or_the_stress_is_not_finite() {
        let cr = TriggerValues {
            cohesion: 1e4,
            sin_phi: 0.5,
            cos_phi: 0.75f64.sqrt(),
            tension: 1e4,
            tolerance: 1e-3,
        };
        assert_eq!(reach(&cr, &[2e4, 0.0, 0.0, 0.0], 2e4), 0.0); // tension
        assert_eq!(reach(&cr, &[-1e5, 0.0, 0.0, -5e4], 1e5), 0.0); // shear
        assert_eq!(reach(&cr, &[f64::NAN, 0.0, 0.0, 0.0], 1.0), 0.0);
        assert_eq!(reach(&cr, &[f64::INFINITY, 0.0, 0.0, 0.0], 1.0), 0.0);
        // Isotropic compression p = 1e4: the shear margin (1 - tol)(c cos(phi) + p sin(phi))
        // is the smaller one.
        let r = reach(&cr, &[-1e4, -1e4, 0.0, -1e4], 1e4);
        let expected = (1.0 - 1e-3) * (1e4 * 0.75f64.sqrt() + 1e4 * 0.5) / (1.0 + 2f64.sqrt());
        assert!((r / expected - 1.0).abs() < 1e-5, "{r} {expected}");
        // Pure shear of half the cohesion in the plane: the shear margin is
        // (1 - tol) c cos(phi) - tau = 8.66e3 (1 - 1e-3) - 5e3, over L.
        let r = reach(&cr, &[0.0, 0.0, 5e3, 0.0], 5e3);
        let expected = ((1.0 - 1e-3) * 1e4 * 0.75f64.sqrt() - 5e3) / (1.0 + 2f64.sqrt());
        assert!((r / expected - 1.0).abs() < 1e-5, "{r} {expected}");
    }

    /// A block sheared from its top with a scattered strength (two perfectly plastic
    /// materials and a softening one), stepped by the solver with separation: at every
    /// step the check with the solver's clock (which skips groups within their budget)
    /// finds exactly the events of a check that evaluates every candidate, through the
    /// three branches, while it evaluates far fewer groups. Then stresses are written by
    /// hand: kept budgets miss events, `CheckScratch::stresses_changed` restores them.
    #[test]
    fn the_check_with_budgets_finds_the_events_of_the_full_check_at_every_step() {
        use crate::model::{DofKind, Model, NodeCondition, State};
        use crate::mohr_coulomb::Softening;
        use crate::separation::{
            apply_separation, check_separation, check_separation_with, Branch, CheckScratch,
        };
        use crate::{Par, Solver, StepParams};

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
        let mut model =
            Model::new(&points, &elements, (0..ne).map(of).collect(), materials).unwrap();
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
            check_separation_with(&model, &state, &mut scratch, clock, &mut events);
            let mut full = CheckScratch::default();
            check_separation_with(&model, &state, &mut full, None, &mut expected);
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
        check_separation_with(&model, &state, &mut stale, clock, &mut events);
        assert!(
            events.len() < expected.len(),
            "{} {}",
            events.len(),
            expected.len()
        );
        scratch.stresses_changed();
        check_separation_with(&model, &state, &mut scratch, clock, &mut events);
        assert!(expected.len() > 100, "{}", expected.len());
        assert_eq!(events, expected);
    }
}
