//! How far a point's stress may move before it can reach its separation trigger: with
//! the stress clock ([`crate::stress_clock`]), which measures how far the stresses have
//! moved, it lets the scheduled check skip the points that cannot have failed since it
//! last evaluated them (see [`crate::separation`], "Cost and order").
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
//! # Why a budget holds
//!
//! The node group's stress is a mean of corner stresses, so it moves no more than the
//! largest corner-stress change of its members. The stress clock adds up, step by step,
//! the model's largest bound on that change. A group evaluated at clock `T` with reach
//! `R` cannot fire while the clock reads less than `T + R`, wherever in the model the
//! stresses moved: the bound is the model's largest, so the skip never depends on which
//! elements changed.

use super::physics::Criterion;
use crate::element::Stress;

/// `1 / L`: `L = 1 + sqrt(2)` taken a relative 1e-6 larger (see the module docs).
const INV_LIPSCHITZ: f64 = 1.0 / ((1.0 + std::f64::consts::SQRT_2) * (1.0 + 1e-6));

/// Relative slack of the reach (see the module docs).
const SLACK: f64 = 1e-6;

/// The reach [Pa] of a group whose trigger stress is `s` and whose members' corner
/// stresses are at most `scale` in any component: a component change below which the
/// trigger cannot fire. Zero when it fires now, and for a stress or a value that is not
/// finite (the group is then evaluated at the next check). The in-plane radius is
/// exact: a cheaper bound from above would leave the groups near their trigger due at
/// every step.
#[inline(always)]
pub(crate) fn reach(cr: &Criterion, s: &Stress, scale: f64) -> f64 {
    let m = 0.5 * (s[0] + s[1]);
    let d = 0.5 * (s[0] - s[1]);
    let r = (d * d + s[2] * s[2]).sqrt();
    let z = s[3];
    let s3 = (m + r).max(z);
    let s1 = (m - r).min(z);
    let tol = cr.tolerance;
    // A bond without shear failure (an elastic tension cut-off) has an infinite
    // cohesion: its strength scale is then its cut-off.
    let strength = if cr.cohesion.is_finite() {
        cr.cohesion.abs()
    } else {
        cr.tension
    };
    let slack = SLACK * (scale + strength);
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
    use super::super::physics::trigger;
    use super::*;
    use crate::separation_params::SeparationMode;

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
            let cr = Criterion {
                cohesion: c,
                sin_phi,
                cos_phi,
                tension,
                tolerance: 1e-3,
                mode: SeparationMode::Full,
                softened: None,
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
                    trigger(&cr, &moved).is_none(),
                    "case {i}: {s:?} moved by {rch} along {dir:?} fires"
                );
                let f = margin_of(&cr, &moved);
                if f < worst_f {
                    worst_f = f;
                    worst = dir;
                }
            }
            let beyond: Stress = std::array::from_fn(|b| s[b] + 1.5 * rch * worst[b]);
            fired_beyond += trigger(&cr, &beyond).is_some() as usize;
        }
        assert!(tested > 50_000, "{tested}");
        // Measured: 9065 of 71779 (13%; the worst of 40 directions is often not the
        // worst one). With the reach halved none fires.
        assert!(fired_beyond * 20 > tested, "{fired_beyond} of {tested}");
    }

    /// The smaller margin of the two triggers (the reach without the slack).
    fn margin_of(cr: &Criterion, s: &Stress) -> f64 {
        reach(cr, s, 0.0)
    }

    #[test]
    fn reach_is_zero_when_the_trigger_fires_or_the_stress_is_not_finite() {
        let cr = Criterion {
            cohesion: 1e4,
            sin_phi: 0.5,
            cos_phi: 0.75f64.sqrt(),
            tension: 1e4,
            tolerance: 1e-3,
            mode: SeparationMode::Full,
            softened: None,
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
}
