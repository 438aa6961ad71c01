//! Node separation (METHOD.md section 3): where the averaged nodal stress of a node group
//! reaches the separation criterion, the group splits, between steps.
//!
//! # Nodal stress
//!
//! The stress of element `e` at its corner `k` is the area-weighted mean of the stresses
//! of the three sub-triangles of `e` that contain corner `k` (each corner lies in three of
//! the four triangles of [`crate::element::TRIANGLES`]; the current areas weigh). The
//! stress of a node group is the plain mean of that corner stress over the group's
//! element nodes (eq. 4: every element meeting at the point counts once).
//!
//! The trigger reads the corner stresses rounded to single precision (a relative 6e-8,
//! far inside its tolerance) and sums them in double precision: the dense check keeps
//! every corner stress of a band, and the halved scratch makes it about 9% faster at
//! 100k elements (4% at 1M). The plane of a split uses the double-precision mean.
//!
//! # Criterion
//!
//! Per material a [`SeparationParams`]: cohesion `c`, friction angle `phi` and tension
//! cut-off `sigma_t`, each by default the element's own Mohr-Coulomb value at the mean
//! plastic shear strain of the three sub-triangles at the corner (so a softened element
//! separates at its softened strength); given values override them (a weaker bond). With
//! `c` or `phi` given but no `tension`, the cut-off is the element's, capped at
//! `c / tan(phi)` of the given values. For a group the criterion values are the plain
//! mean over its element nodes (like the stress); the tolerance and the mode are those of
//! the material of the group's first element node. A group separates only when every one
//! of its element nodes belongs to a Mohr-Coulomb element with separation enabled
//! (elastic elements never separate) and it has at least two element nodes.
//!
//! With the ordered principal stresses `s1 <= s2 <= s3` (`szz` included, tension
//! positive) of the group stress, `tau = (s3 - s1)/2`, `s_m = (s1 + s3)/2` and the shear
//! strength `tau_f = c cos(phi) - s_m sin(phi)` (so `f_s = tau - tau_f`), the trigger
//! with the relative tolerance `tol` (default `1e-3`) is
//!
//! ```text
//! tension   s3 > 0  and  s3 >= (1 - tol) sigma_t          (checked first)
//! shear     tau > 0 and  tau >= (1 - tol) tau_f            (f_s >= -tol tau_f)
//! ```
//!
//! The elements' plasticity keeps every sub-triangle on or inside the yield surface, so
//! an average over them reaches the surface only to within round-off: the tolerance is
//! relative to the strength at that very mean stress. Beyond the apex (`tau_f <= 0`)
//! any shear separates. With `sigma_t = 0` any tensile nodal stress separates. The check
//! evaluates both conditions without a square root (squared bounds on the in-plane
//! radius; see `trigger`): the same decisions, up to the rounding of a stress on the
//! boundary itself.
//!
//! # Modes
//!
//! [`SeparationMode::Full`] (the paper): every element node of the group becomes its own
//! group. [`SeparationMode::Plane`]: the group splits in two along a plane through the
//! point, each element node going to the side where its element's centroid lies
//! (`n . (centroid - x) >= 0` is the first side). The plane is normal to the largest
//! in-plane principal stress for tension; for shear it is one of the two Mohr-Coulomb
//! planes at `45 - phi/2` degrees from the most compressive in-plane principal
//! direction, the one whose direction is best aligned with the element edges meeting at
//! the point (largest `|cos|` to any edge; the first of `+-` on a tie). If the plane
//! leaves every element on one side, the group separates fully.
//!
//! # Cost and order
//!
//! Only groups with an element node in an element that has a sub-triangle that yielded
//! (plastic state not elastic), or in a material with given separation values, are
//! evaluated. Groups are evaluated and split in id order; the part holding a group's
//! first element node keeps the group id, the other parts get new ids after the existing
//! ones, in event order, so ids stay dense and deterministic.
//!
//! Once the solver's stress clock runs ([`crate::Solver::stress_clock`]: when more than
//! a sixty-fourth of the elements are flagged), a group that did not fire keeps a budget: the
//! clock reading at its evaluation plus its reach, the stress change it would need to
//! fire ([`crate::trigger_reach`]). It is not evaluated again until the clock passes its
//! budget. This never changes a decision (a test compares every step of a separating run
//! with the full check), and it makes the check cost the groups near their trigger
//! instead of every flagged one. Groups whose criterion softens are evaluated every time
//! (their strength moves with the plastic strain, which the clock does not bound).

use rayon::prelude::*;

use crate::element::{triangle_geometry, Stress};
use crate::error::Result;
use crate::flagged_groups::FlaggedGroups;
use crate::material::MaterialKernel;
use crate::model::{Model, State};
pub use crate::trigger_reach::StressClock;
use crate::trigger_reach::{reach, TriggerValues};

/// Default relative tolerance of the trigger.
pub const DEFAULT_TOLERANCE: f64 = 1e-3;

/// The sub-triangles (of [`crate::element::TRIANGLES`]) that contain each corner.
pub const CORNER_TRIANGLES: [[usize; 3]; 4] = [[0, 1, 3], [0, 2, 3], [0, 1, 2], [1, 2, 3]];

/// How a failed point splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeparationMode {
    /// Every element node becomes independent (the paper).
    #[default]
    Full,
    /// Two groups, split along the failure plane.
    Plane,
}

/// The separation criterion of a material (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationParams {
    /// Cohesion [Pa]; `None`: the element's own (softened) cohesion.
    pub cohesion: Option<f64>,
    /// Friction angle [rad]; `None`: the element's own.
    pub friction: Option<f64>,
    /// Tension cut-off [Pa]; `None`: the element's own (capped at `c / tan(phi)` when
    /// `c` or `phi` is given).
    pub tension: Option<f64>,
    /// Relative tolerance of the trigger, in `[0, 1)`.
    pub tolerance: f64,
    /// Full or plane split.
    pub mode: SeparationMode,
}

impl Default for SeparationParams {
    fn default() -> Self {
        SeparationParams {
            cohesion: None,
            friction: None,
            tension: None,
            tolerance: DEFAULT_TOLERANCE,
            mode: SeparationMode::Full,
        }
    }
}

impl SeparationParams {
    /// Checks the values; the message names the bad one.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if let Some(c) = self.cohesion {
            if !(c >= 0.0 && c.is_finite()) {
                return Err(format!("separation cohesion must be >= 0 Pa (got {c})"));
            }
        }
        if let Some(phi) = self.friction {
            if !(0.0..std::f64::consts::FRAC_PI_2).contains(&phi) {
                return Err(format!(
                    "separation friction must lie in [0, 90) deg (got {} deg)",
                    phi.to_degrees()
                ));
            }
        }
        if let Some(t) = self.tension {
            if !(t >= 0.0 && t.is_finite()) {
                return Err(format!("separation tension must be >= 0 Pa (got {t})"));
            }
        }
        if !(0.0..1.0).contains(&self.tolerance) {
            return Err(format!(
                "separation tolerance must lie in [0, 1) (got {})",
                self.tolerance
            ));
        }
        Ok(())
    }

    /// Whether any strength value is given (then the criterion may be weaker than the
    /// element's and is evaluated even where the elements never yielded).
    pub fn is_explicit(&self) -> bool {
        self.cohesion.is_some() || self.friction.is_some() || self.tension.is_some()
    }
}

/// Why a point separated (`as u8`: 1 shear, 2 tension, as in the output).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cause {
    /// The shear criterion was reached.
    Shear = 1,
    /// The tension cut-off was reached.
    Tension = 2,
}

/// One separation of one node group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationEvent {
    /// Initial mesh point (junction) of the group's first element node.
    pub junction: u32,
    /// The group that separated (its id before the split).
    pub group: u32,
    /// Time [s].
    pub time: f64,
    /// Step count at the separation.
    pub step: u64,
    /// Cause.
    pub cause: Cause,
    /// Unit normal of the split plane (mode plane); `None`: full separation.
    pub normal: Option<[f64; 2]>,
}

/// The criterion values of one group.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Criterion {
    cohesion: f64,
    sin_phi: f64,
    cos_phi: f64,
    tension: f64,
    tolerance: f64,
    mode: SeparationMode,
}

impl Criterion {
    /// The values a group averages: `[cohesion, sin_phi, cos_phi, tension]`.
    #[inline(always)]
    fn strength(&self) -> [f64; 4] {
        [self.cohesion, self.sin_phi, self.cos_phi, self.tension]
    }

    /// The values [`reach`] reads.
    #[inline(always)]
    fn trigger_values(&self) -> TriggerValues {
        TriggerValues {
            cohesion: self.cohesion,
            sin_phi: self.sin_phi,
            cos_phi: self.cos_phi,
            tension: self.tension,
            tolerance: self.tolerance,
        }
    }

    /// This criterion with the values of [`Criterion::strength`] replaced.
    #[inline(always)]
    fn with_strength(self, [cohesion, sin_phi, cos_phi, tension]: [f64; 4]) -> Criterion {
        Criterion {
            cohesion,
            sin_phi,
            cos_phi,
            tension,
            ..self
        }
    }
}

/// Stress of element `e` at its corner `k` (area-weighted mean of the three
/// sub-triangles that contain the corner), on the current configuration.
#[inline]
pub fn corner_stress(model: &Model, state: &State, e: usize, k: usize) -> Stress {
    let area2 = triangle_geometry(&state.corners(model, e)).area2;
    corner_stress_with(&area2, &state.stress[e], k)
}

/// The sub-triangle that does not contain each corner (the complement of
/// [`CORNER_TRIANGLES`]).
const CORNER_EXCLUDED: [usize; 4] = [2, 1, 3, 0];

/// `sum_t A_t s_t` and `sum_t A_t` over the four sub-triangles (doubled areas), in
/// triangle order: every corner's weighted sum is this less its excluded triangle.
#[inline(always)]
fn weighted_sums(area2: &[f64; 4], stress: &[Stress; 4]) -> (Stress, f64) {
    let mut sum = [0.0; 4];
    for (a, st) in area2.iter().zip(stress) {
        for (acc, v) in sum.iter_mut().zip(st) {
            *acc += a * v;
        }
    }
    (sum, area2[0] + area2[1] + area2[2] + area2[3])
}

/// Corner `k`'s stress from [`weighted_sums`] and `inv = 1 / (total - A_x)`: the three
/// contributions of its triangles are the four less the excluded one `x` (a third fewer
/// products than summing the three).
#[inline(always)]
fn corner_from_sums(
    sum: &Stress,
    inv: f64,
    area2: &[f64; 4],
    stress: &[Stress; 4],
    k: usize,
) -> Stress {
    let x = CORNER_EXCLUDED[k];
    let mut c = [0.0; 4];
    for ((out, s), v) in c.iter_mut().zip(sum).zip(stress[x]) {
        *out = (s - area2[x] * v) * inv;
    }
    c
}

/// [`corner_stress`] from the element's (doubled) sub-triangle areas.
#[inline(always)]
fn corner_stress_with(area2: &[f64; 4], stress: &[Stress; 4], k: usize) -> Stress {
    let (sum, total) = weighted_sums(area2, stress);
    let inv = 1.0 / (total - area2[CORNER_EXCLUDED[k]]);
    corner_from_sums(&sum, inv, area2, stress, k)
}

/// The four corner stresses of an element, each with exactly the arithmetic of
/// [`corner_stress_with`] (the same bits), the weighted sums shared and the four
/// reciprocals taken together (they share vector divisions: one at a time, the division
/// latency dominated the dense check's element pass).
#[inline(always)]
fn corner_stresses(area2: &[f64; 4], stress: &[Stress; 4]) -> [Stress; 4] {
    let (sum, total) = weighted_sums(area2, stress);
    let inv = CORNER_EXCLUDED.map(|x| 1.0 / (total - area2[x]));
    [0, 1, 2, 3].map(|k| corner_from_sums(&sum, inv[k], area2, stress, k))
}

/// Stress of node group `g`: the mean of its element nodes' corner stresses (eq. 4).
#[inline]
pub fn group_stress(model: &Model, state: &State, g: usize) -> Stress {
    corner_mean(model, state, g, |c| c)
}

/// A corner stress as the trigger reads it: in single precision (see the module docs,
/// "Nodal stress").
#[inline(always)]
fn stored(c: Stress) -> [f32; 4] {
    c.map(|v| v as f32)
}

/// The stress of group `g` that the trigger reads: [`group_stress`] from the [`stored`]
/// corner stresses (summed in double precision, in the same order).
#[inline]
fn trigger_stress(model: &Model, state: &State, g: usize) -> Stress {
    corner_mean(model, state, g, |c| stored(c).map(f64::from))
}

/// The mean over group `g`'s element nodes, in member order, of their corner stresses
/// as `read` gives them.
#[inline(always)]
fn corner_mean(
    model: &Model,
    state: &State,
    g: usize,
    mut read: impl FnMut(Stress) -> Stress,
) -> Stress {
    let members = model.groups.members_of(g);
    let mut s = [0.0; 4];
    for &en in members {
        let c = read(corner_stress(
            model,
            state,
            en as usize / 4,
            en as usize % 4,
        ));
        for (acc, v) in s.iter_mut().zip(c) {
            *acc += v;
        }
    }
    mean_of(s, members.len())
}

/// `sum / n`, component by component. For a power of two `n` (4 at a mesh's interior
/// point) the product with `1 / n` is that quotient exactly and costs a quarter of the
/// divisions.
#[inline(always)]
fn mean_of(sum: Stress, n: usize) -> Stress {
    let nf = n as f64;
    if n.is_power_of_two() {
        let inv = 1.0 / nf;
        sum.map(|v| v * inv)
    } else {
        sum.map(|v| v / nf)
    }
}

/// The criterion of one element node, or `None` when it cannot separate.
fn node_criterion(model: &Model, state: &State, en: usize) -> Option<Criterion> {
    let (e, k) = (en / 4, en % 4);
    let m = model.element_material[e] as usize;
    let params = model.separation.get(m).copied().flatten()?;
    let MaterialKernel::MohrCoulomb(mc) = &model.kernels[m] else {
        return None;
    };
    let kappa = CORNER_TRIANGLES[k]
        .iter()
        .map(|&t| state.points[e][t].plastic_shear_strain)
        .sum::<f64>()
        / 3.0;
    Some(criterion_at(&params, mc, kappa))
}

/// The criterion of a material at plastic shear strain `kappa`.
fn criterion_at(
    params: &SeparationParams,
    mc: &crate::mohr_coulomb::MohrCoulombConstants,
    kappa: f64,
) -> Criterion {
    let st = mc.strength(kappa);
    let cohesion = params.cohesion.unwrap_or(st.cohesion);
    let (sin_phi, cos_phi) = params
        .friction
        .map_or((st.sin_phi, st.cos_phi), |phi| phi.sin_cos());
    let tension = match params.tension {
        Some(t) => t,
        None if params.cohesion.is_some() || params.friction.is_some() => {
            if sin_phi > 0.0 {
                st.tension_cutoff.min(cohesion * cos_phi / sin_phi)
            } else {
                st.tension_cutoff
            }
        }
        None => st.tension_cutoff,
    };
    Criterion {
        cohesion,
        sin_phi,
        cos_phi,
        tension,
        tolerance: params.tolerance,
        mode: params.mode,
    }
}

/// The criterion of every element node of material `m` when it does not depend on the
/// plastic strain (a perfectly plastic material), else `None`.
fn constant_criterion(model: &Model, m: usize) -> Option<Criterion> {
    let params = model.separation.get(m).copied().flatten()?;
    let MaterialKernel::MohrCoulomb(mc) = &model.kernels[m] else {
        return None;
    };
    mc.is_perfectly_plastic()
        .then(|| criterion_at(&params, mc, 0.0))
}

/// [`group_criterion`], taking the materials' constant criteria where every element node
/// of the group is of a perfectly plastic material: the constant itself when they share
/// one material (the mean of equal values is that value), else the mean of the members'
/// constants with the arithmetic of [`group_criterion`] (the same bits). Skipping the
/// per-node work halves the cost of the check when most groups are candidates; the mean
/// of constants keeps the points between materials (a layered or a randomly varying
/// strength) as cheap. With it, whether the criterion is constant (a budget then holds).
fn group_criterion_with(
    model: &Model,
    state: &State,
    g: usize,
    constant: &[Option<Criterion>],
) -> Option<(Criterion, bool)> {
    let members = model.groups.members_of(g);
    if members.len() < 2 {
        return None;
    }
    let of = |en: u32| model.element_material[en as usize / 4] as usize;
    let m0 = of(members[0]);
    if let Some(Some(cr)) = constant.get(m0) {
        if members.iter().all(|&en| of(en) == m0) {
            return Some((*cr, true));
        }
        let each = members
            .iter()
            .map(|&en| constant.get(of(en)).copied().flatten());
        if let Some(cr) = mean_criterion(each, members.len()) {
            return Some((cr, true));
        }
    }
    group_criterion(model, state, g).map(|cr| (cr, false))
}

/// The mean of `n` criteria (`None` if any is): the strength values summed in order, then
/// [`mean_of`]; the tolerance and the mode are the first one's.
#[inline]
fn mean_criterion(each: impl Iterator<Item = Option<Criterion>>, n: usize) -> Option<Criterion> {
    let mut first: Option<Criterion> = None;
    let mut sum = [0.0; 4];
    for c in each {
        let c = c?;
        first.get_or_insert(c);
        for (acc, v) in sum.iter_mut().zip(c.strength()) {
            *acc += v;
        }
    }
    Some(first?.with_strength(mean_of(sum, n)))
}

/// The criterion of group `g` (mean over its element nodes), or `None` when it cannot
/// separate.
fn group_criterion(model: &Model, state: &State, g: usize) -> Option<Criterion> {
    let members = model.groups.members_of(g);
    if members.len() < 2 {
        return None;
    }
    let each = members
        .iter()
        .map(|&en| node_criterion(model, state, en as usize));
    mean_criterion(each, members.len())
}

/// The trigger of the module docs on a stress, without a square root: every candidate
/// of the check evaluates it, and the root was a third of the dense check's group pass.
///
/// With `m = (sxx + syy)/2`, the in-plane radius `r` (`r^2 = ((sxx - syy)/2)^2 + sxy^2`)
/// and `z = szz`, the principal stresses are `m - r`, `m + r` and `z`. Where `z` lies
/// (above `m + r`, below `m - r`, or between) fixes which are `s1` and `s3`; then each
/// trigger is a bound `r >= a` (or `b r >= a` with `b > 0`), which holds iff `a <= 0` or
/// `r^2 >= (a / b)^2` (compared as `b^2 r^2 >= a^2`). The shear trigger
/// `tau >= (1 - tol) tau_f` is, with `k = (1 - tol) sin(phi)`,
/// `s3 (1 + k)/2 - s1 (1 - k)/2 >= (1 - tol) c cos(phi)`. The result is that of the
/// formulas in the module docs, up to the rounding of a stress on the very boundary
/// (tested against them).
#[inline(always)]
fn trigger(cr: &Criterion, s: &Stress) -> Option<Cause> {
    let m = 0.5 * (s[0] + s[1]);
    let d = 0.5 * (s[0] - s[1]);
    let r2 = d * d + s[2] * s[2];
    let z = s[3];
    // `b r >= a` for `b > 0`.
    let at_least = |a: f64, b: f64| a <= 0.0 || b * b * r2 >= a * a;
    let zm = z - m;
    let above = zm >= 0.0 && zm * zm >= r2; // z >= m + r: s3 = z, s1 = m - r
    let below = !above && zm <= 0.0 && zm * zm >= r2; // z <= m - r: s3 = m + r, s1 = z
    let tol = cr.tolerance;
    if cr.tension.is_finite() {
        // s3 > 0 and s3 >= (1 - tol) sigma_t.
        let t = (1.0 - tol) * cr.tension;
        let fires = if above {
            z > 0.0 && z >= t
        } else {
            // m + r > 0 and m + r >= t.
            (m > 0.0 || r2 > m * m) && at_least(t - m, 1.0)
        };
        if fires {
            return Some(Cause::Tension);
        }
    }
    // tau > 0 unless the stress is isotropic (r = 0 and z = m).
    if r2 == 0.0 && zm == 0.0 {
        return None;
    }
    let k = (1.0 - tol) * cr.sin_phi;
    let rhs2 = 2.0 * (1.0 - tol) * cr.cohesion * cr.cos_phi;
    let shear = if above {
        // z (1 + k) - (m - r)(1 - k) >= 2 rhs
        at_least(rhs2 - z * (1.0 + k) + m * (1.0 - k), 1.0 - k)
    } else if below {
        // (m + r)(1 + k) - z (1 - k) >= 2 rhs
        at_least(rhs2 - m * (1.0 + k) + z * (1.0 - k), 1.0 + k)
    } else {
        // 2 r + 2 k m >= 2 rhs
        at_least(rhs2 - 2.0 * k * m, 2.0)
    };
    shear.then_some(Cause::Shear)
}

/// Whether [`trigger`] fires for these values (for the tests of [`crate::trigger_reach`]).
#[cfg(test)]
pub(crate) fn trigger_fires(v: &TriggerValues, s: &Stress) -> bool {
    let cr = Criterion {
        cohesion: v.cohesion,
        sin_phi: v.sin_phi,
        cos_phi: v.cos_phi,
        tension: v.tension,
        tolerance: v.tolerance,
        mode: SeparationMode::Full,
    };
    trigger(&cr, s).is_some()
}

/// Whether group `g` reaches its criterion now; the cause if so.
pub fn group_trigger(model: &Model, state: &State, g: usize) -> Option<Cause> {
    let cr = group_criterion(model, state, g)?;
    trigger(&cr, &trigger_stress(model, state, g))
}

fn unit(a: f64) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c, s]
}

/// Unit normal of the split plane of group `g` for `cause` at the group stress `s`.
fn plane_normal(
    model: &Model,
    state: &State,
    g: usize,
    cause: Cause,
    s: &Stress,
    sin_phi: f64,
) -> [f64; 2] {
    // Direction of the largest in-plane principal stress.
    let theta = 0.5 * (2.0 * s[2]).atan2(s[0] - s[1]);
    match cause {
        Cause::Tension => unit(theta),
        Cause::Shear => {
            let d1 = theta + std::f64::consts::FRAC_PI_2;
            let a = std::f64::consts::FRAC_PI_4 - 0.5 * sin_phi.clamp(-1.0, 1.0).asin();
            let candidates = [unit(d1 + a), unit(d1 - a)];
            let mut score = [0.0f64; 2];
            for &en in model.groups.members_of(g) {
                let (e, k) = (en as usize / 4, en as usize % 4);
                let x = state.corners(model, e);
                for other in [(k + 1) % 4, (k + 3) % 4] {
                    let d = [x[other][0] - x[k][0], x[other][1] - x[k][1]];
                    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    if len > 0.0 {
                        for (sc, c) in score.iter_mut().zip(&candidates) {
                            *sc = sc.max((c[0] * d[0] + c[1] * d[1]).abs() / len);
                        }
                    }
                }
            }
            let d = if score[1] > score[0] {
                candidates[1]
            } else {
                candidates[0]
            };
            [-d[1], d[0]]
        }
    }
}

/// Side of each element node of group `g` relative to the plane through the group's
/// position with unit normal `n`: `true` for `n . (centroid - x) >= 0`.
fn plane_sides<'a>(
    model: &'a Model,
    state: &'a State,
    g: usize,
    n: [f64; 2],
) -> impl Iterator<Item = bool> + 'a {
    let x0 = state.motion[g].x;
    model.groups.members_of(g).iter().map(move |&en| {
        let x = state.corners(model, en as usize / 4);
        let c = [
            0.25 * (x[0][0] + x[1][0] + x[2][0] + x[3][0]),
            0.25 * (x[0][1] + x[1][1] + x[2][1] + x[3][1]),
        ];
        n[0] * (c[0] - x0[0]) + n[1] * (c[1] - x0[1]) >= 0.0
    })
}

/// Whether material `m` can separate, and whether it must be checked where its elements
/// never yielded.
pub(crate) fn material_flags(model: &Model, m: usize) -> (bool, bool) {
    match (
        model.separation.get(m).copied().flatten(),
        &model.kernels[m],
    ) {
        (Some(p), MaterialKernel::MohrCoulomb(_)) => (true, p.is_explicit()),
        _ => (false, false),
    }
}

/// [`mean_criterion`] of the constant criteria of `members` (each of the material its
/// code names), or `None` if one has no constant criterion. Not inlined: it serves the
/// points between materials, and inlined into the dense check's group pass it slowed the
/// pass of a single material by about 4%.
#[inline(never)]
fn constant_mean(
    members: &[u32],
    code_of: impl Fn(u32) -> u8,
    constant: &[Option<Criterion>],
) -> Option<Criterion> {
    let each = members.iter().map(|&en| match code_of(en) {
        NO_CONSTANT => None,
        code => constant[code as usize],
    });
    mean_criterion(each, members.len())
}

/// Finds the groups that separate now, in id order (see the module docs). `out` is
/// cleared first. Evaluates every candidate group: a run uses [`check_separation_with`]
/// and the solver's clock.
pub fn check_separation(model: &Model, state: &State, out: &mut Vec<SeparationEvent>) {
    check_separation_with(model, state, &mut CheckScratch::default(), None, out);
}

/// Reusable buffers of [`check_separation_with`] (kept for a stage, so the check does not
/// allocate once they have grown), and the groups' budgets.
#[derive(Debug, Default, Clone)]
pub struct CheckScratch {
    /// Per group (the dense and due branches) or per evaluated group (the marked branch):
    /// 0 none, else the `Cause` code.
    causes: Vec<u8>,
    /// Per evaluated group of the marked branch, in id order: the group, the `Cause` code
    /// and the new budget.
    results: Vec<(u32, u8, f64)>,
    /// The groups with a flagged element node, kept from call to call (the branch for
    /// few flagged elements).
    flagged_groups: FlaggedGroups,
    /// Per element node of a band's elements (dense check): its corner stress, in
    /// single precision.
    corner: Vec<[f32; 4]>,
    /// Per element of a band (dense check): [`FLAGGED`] and its [`criterion code`](NO_CONSTANT).
    info: Vec<u8>,
    /// Per material: its criterion when constant (see [`constant_criterion`]).
    constant: Vec<Option<Criterion>>,
    /// Per group: the clock reading below which it cannot fire (the clock at its last
    /// evaluation plus its [`reach`]); `-inf`: evaluate it, `+inf`: it can never fire
    /// (it cannot separate, and only its own split could change that); NaN
    /// ([`UNFLAGGED`]): it had no flagged member when last looked at, and is looked at
    /// again at every call (a member may have yielded since).
    budget: Vec<f64>,
    /// The clock the budgets were set against.
    clock: Option<StressClock>,
    /// Groups evaluated by the last call.
    evaluated: usize,
    /// The branch the last call took.
    branch: Branch,
    /// Whether the last call was dense and set budgets.
    dense_budgets: bool,
    /// Dense calls left that set no budgets (see [`BUDGETLESS_DENSE`]).
    budgetless: u8,
    /// Whether the last call counted more flagged elements than the dense threshold.
    flagged_above: bool,
}

/// Dense calls without budgets after budgets set by a dense call did not spare the next
/// call the dense branch. Computing every evaluated group's reach costs the dense branch
/// about 15% (100k elements); where the stresses move faster than most groups' reach
/// (every group due at every step) that buys nothing, so the reach is taken only at
/// every eighth dense call there, to notice when the run calms down.
const BUDGETLESS_DENSE: u8 = 7;

impl CheckScratch {
    /// How many groups the last check evaluated (the others were not candidates, or
    /// were skipped within their budget).
    pub fn evaluated(&self) -> usize {
        self.evaluated
    }

    /// Forgets the budgets: call it after changing the stresses other than by the steps
    /// of the solver whose clock the checks get (the next check evaluates every
    /// candidate).
    pub fn stresses_changed(&mut self) {
        self.budget.clear();
        self.clock = None;
        self.dense_budgets = false;
        self.budgetless = 0;
    }

    /// The branch the last check took.
    #[cfg(test)]
    pub(crate) fn branch(&self) -> Branch {
        self.branch
    }
}

/// The budget of a group that had no flagged member when last looked at: due at every
/// call (`due` is true for NaN), but not counted among the due groups that choose the
/// dense branch. A model yielding through a sixth of its elements has most of its groups
/// unflagged: counted as due, they sent every call to the dense branch (every group's
/// corners, a fifth of the step) where the budgets leave a tenth of the groups to
/// evaluate.
const UNFLAGGED: f64 = f64::NAN;

/// Which branch of [`check_separation_with`] ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Branch {
    /// Nothing to evaluate.
    #[default]
    None,
    /// Every group, in bands (most groups flagged and due).
    Dense,
    /// The due groups, found by looking at each (most groups flagged, few due).
    Due,
    /// The due groups with a flagged element, found in the kept list of the groups of
    /// the flagged elements (few flagged, or most groups unflagged; see
    /// [`MARKED_UNFLAGGED`]).
    Marked,
}

/// Per-element byte of the dense check: the element is flagged.
const FLAGGED: u8 = 0x80;
/// Per-element byte of the dense check: its material has no constant criterion (or an
/// index of 127 or more); otherwise the low bits are the material index.
const NO_CONSTANT: u8 = 0x7f;

/// Above this fraction of flagged elements every group is a candidate and the corner
/// stresses of every element are computed once, in element order, before the groups sum
/// them (see the dense branch of [`check_separation_with`]). Below it the few candidates
/// compute their own (a pass over every element would cost more than they). The same
/// fraction of groups due (their budget spent, and not known to be [`UNFLAGGED`])
/// decides between the dense branch and evaluating only the due groups.
const DENSE_FRACTION: f64 = 0.125;

/// When the dense branch is not taken and more than this fraction of the groups is known
/// to be [`UNFLAGGED`], the due groups are found among the groups of the flagged
/// elements (a list kept from call to call, [`crate::flagged_groups`]); otherwise by
/// looking at each due group's members, which costs a look at every unflagged group at
/// every call. Measured (2 threads, with marks set at each call before the kept list): a
/// block failing through 14-17% of its elements (80k, most groups unflagged, a tenth due)
/// 8.4% of the step with marks against 11.5-12% with the looks; a hash-scattered quarter of the elements yielding (100k, about a third of the
/// groups unflagged) about the same either way (0.34 ms, 1.8% of the step).
const MARKED_UNFLAGGED: f64 = 0.5;

/// Groups per band of the dense check. Each band costs two parallel passes, each ending
/// in a join that waits for the slowest thread, and a band without a flagged element is
/// skipped. Measured at 1M elements, every element flagged, this project's shared 2-core
/// machine: with double-precision corners, 74 ms with bands of 2048 groups, 48 with
/// 16384, 39 with 65536, 37 with 262144 (the joins outweighed the cache); with the
/// current check (single-precision corners, about 4 MB of scratch per band here), 27.7 ms
/// with 65536 against 30.9 ms with 262144, and a quarter of the model yielding costs
/// 10.5 ms instead of all 27.7 (100k elements: 1.9 against 3.0 ms). A mesh row computed
/// twice at each band's edge costs about 1%.
const DENSE_BAND: usize = 65536;

/// What one evaluation of a group gives: the `Cause` code (0 none) and its new budget.
#[inline(always)]
fn outcome(
    cr: Option<(Criterion, bool)>,
    mean: &Stress,
    scale: f64,
    now: Option<f64>,
) -> (u8, f64) {
    let Some((cr, constant)) = cr else {
        return (0, f64::INFINITY);
    };
    match trigger(&cr, mean) {
        Some(c) => (c as u8, f64::NEG_INFINITY),
        // A criterion that changes with the plastic strain has no budget, nor has any
        // group without a clock.
        None => match now {
            Some(t) if constant => (0, t + reach(&cr.trigger_values(), mean, scale)),
            _ => (0, f64::NEG_INFINITY),
        },
    }
}

/// Whether a group with this budget must be evaluated at clock `now` (without a clock
/// every group is).
#[inline(always)]
fn due(budget: f64, now: Option<f64>) -> bool {
    !(budget > now.unwrap_or(f64::INFINITY))
}

/// Evaluates group `g` on its own (the sparse paths): whether a member is flagged, its
/// criterion, [`trigger_stress`] and the budget.
fn evaluate_group(
    model: &Model,
    state: &State,
    g: usize,
    constant: &[Option<Criterion>],
    is_flagged: &(impl Fn(usize) -> bool + Sync),
    now: Option<f64>,
) -> Option<(u8, f64)> {
    let members = model.groups.members_of(g);
    if members.len() < 2 {
        return Some((0, f64::INFINITY));
    }
    if !members.iter().any(|&en| is_flagged(en as usize / 4)) {
        return None;
    }
    let cr = group_criterion_with(model, state, g, constant);
    if cr.is_none() {
        return Some((0, f64::INFINITY));
    }
    let mut scale = 0.0f32;
    let mean = corner_mean(model, state, g, |c| {
        let st = stored(c);
        for v in st {
            scale = scale.max(v.abs());
        }
        st.map(f64::from)
    });
    Some(outcome(cr, &mean, f64::from(scale), now))
}

/// [`check_separation`] with reusable buffers and the budgets of the groups (pass the
/// clock of the solver that steps `state`, [`crate::Solver::stress_clock`]; `None`
/// evaluates every candidate). The criterion of every candidate is evaluated in parallel
/// (each writes only its own slot); the events are then collected in candidate order, so
/// the result does not depend on the thread count. The budgets never change a decision:
/// a group is skipped only while it cannot fire ([`crate::trigger_reach`]).
pub fn check_separation_with(
    model: &Model,
    state: &State,
    scratch: &mut CheckScratch,
    clock: Option<StressClock>,
    out: &mut Vec<SeparationEvent>,
) {
    let CheckScratch {
        causes,
        results,
        flagged_groups,
        corner,
        info,
        constant,
        budget,
        clock: set_at,
        evaluated,
        branch,
        dense_budgets,
        budgetless,
        flagged_above,
    } = scratch;
    out.clear();
    (*evaluated, *branch) = (0, Branch::None);
    let after_dense_budgets = std::mem::take(dense_budgets);
    // The budgets hold only against the clock they were set on, running forward.
    let holds = matches!((&clock, &*set_at), (Some(c), Some(at)) if c.continues(at));
    if !holds {
        budget.clear();
        flagged_groups.invalidate();
    }
    *set_at = clock;
    let now = clock.map(|c| c.total);
    let ng = model.groups.len();
    // Groups made by a separation since (and the first call) are due.
    budget.resize(ng, f64::NEG_INFINITY);
    let n_mat = model.materials.len();
    let mut flags = [(false, false); 16];
    let mut any = false;
    let small = n_mat <= flags.len();
    if small {
        for (m, f) in flags.iter_mut().enumerate().take(n_mat) {
            *f = material_flags(model, m);
            any |= f.0;
        }
        if !any {
            return;
        }
    }
    // An element is flagged when its material separates and it has yielded (or the
    // material has given bond values, checked everywhere).
    let is_flagged = |e: usize| {
        let m = model.element_material[e] as usize;
        let (enabled, always) = if small {
            flags[m]
        } else {
            material_flags(model, m)
        };
        // `&`, `|`: no branch on the (scattered) plastic state.
        enabled & (always | (state.plastic[e] != [0; 4]))
    };
    // Flagged elements, counted until the dense threshold is passed (the decision is the
    // same whatever the thread count: only the total matters); the count notes the
    // elements flagged since the last one for the kept list of their groups.
    let ne = model.n_elements();
    let threshold = (DENSE_FRACTION * ne as f64) as usize;
    // Where every material separates once yielded (the usual case) the count reads the
    // plastic states directly.
    let yielded = (0..n_mat)
        .all(|m| material_flags(model, m) == (true, false))
        .then_some(state.plastic.as_slice());
    // Due groups: all of them, and those not known to be unflagged (which choose the
    // branch: an unflagged group costs only a look at its members' flags). Needed only
    // above the dense threshold of flagged elements (below it the branch is `Marked`,
    // whatever the budgets), so counted before the flagged elements only where the last
    // call was above it (there nothing may be due, and the count of the flagged
    // elements is spared): an order of work, never a decision.
    let count_due = |budget: &[f64]| {
        budget
            .par_iter()
            .with_min_len(1 << 14)
            .fold(
                || (0usize, 0usize),
                |(all, flagged), &b| {
                    let d = due(b, now);
                    (all + d as usize, flagged + (d && !b.is_nan()) as usize)
                },
            )
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    };
    let mut due_counts = None;
    if *flagged_above {
        let counts = count_due(budget);
        if counts.0 == 0 {
            return;
        }
        due_counts = Some(counts);
    }
    let flagged = flagged_groups.scan(ne, &is_flagged, yielded, threshold);
    *flagged_above = flagged > threshold;
    if flagged == 0 {
        return;
    }
    let (n_due, n_due_flagged) = match due_counts {
        Some(counts) => counts,
        None if flagged > threshold => {
            let counts = count_due(budget);
            if counts.0 == 0 {
                return;
            }
            counts
        }
        None => (0, 0), // not read: the branch is `Marked`
    };
    constant.clear();
    constant.extend((0..n_mat).map(|m| constant_criterion(model, m)));
    let constant = constant.as_slice();
    // The three branches; `causes` is per group for the first two, per candidate for the
    // third.
    let dense = flagged > threshold && n_due_flagged as f64 > DENSE_FRACTION * ng as f64;
    let unflagged = n_due - n_due_flagged;
    let per_group =
        dense || (flagged > threshold && (unflagged as f64) <= MARKED_UNFLAGGED * ng as f64);
    if dense {
        (*evaluated, *branch) = (n_due, Branch::Dense);
        if after_dense_budgets {
            *budgetless = BUDGETLESS_DENSE;
        }
        let now = if *budgetless > 0 {
            *budgetless -= 1;
            None
        } else {
            now
        };
        *dense_budgets = now.is_some();
        dense_check(
            model,
            state,
            causes,
            budget,
            corner,
            info,
            constant,
            &is_flagged,
            now,
        );
    } else if per_group {
        // Most groups hold a flagged element but few are due: only those are evaluated,
        // each on its own (an unflagged one only looked at).
        (*evaluated, *branch) = (n_due_flagged, Branch::Due);
        causes.clear();
        causes.resize(ng, 0);
        causes
            .par_iter_mut()
            .zip(budget.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(g, (cause, b))| {
                if due(*b, now) {
                    (*cause, *b) = evaluate_group(model, state, g, constant, &is_flagged, now)
                        .unwrap_or((0, UNFLAGGED));
                }
            });
    } else {
        // The due groups among those with a flagged element node (kept from call to
        // call, see `crate::flagged_groups`), in id order.
        flagged_groups.finish_scan(flagged, &is_flagged, yielded);
        let listed = flagged_groups.groups(model, &is_flagged);
        // Found and evaluated in one parallel pass (the collection keeps the order).
        let budget_ro = &*budget;
        results.clear();
        results.par_extend(listed.par_iter().with_min_len(1024).filter_map(|&g| {
            due(budget_ro[g as usize], now).then(|| {
                let (c, b) = evaluate_group(model, state, g as usize, constant, &is_flagged, now)
                    .unwrap_or((0, UNFLAGGED));
                (g, c, b)
            })
        }));
        (*evaluated, *branch) = (results.len(), Branch::Marked);
        causes.clear();
        for &(g, c, b) in results.iter() {
            causes.push(c);
            budget[g as usize] = b;
        }
    }
    for (i, &code) in causes.iter().enumerate() {
        if code == 0 {
            continue;
        }
        let g = if per_group { i } else { results[i].0 as usize };
        // Only the (rare) groups that separate are evaluated again, for the plane.
        let Some(cr) = group_criterion(model, state, g) else {
            continue;
        };
        let s = group_stress(model, state, g);
        let cause = if code == Cause::Tension as u8 {
            Cause::Tension
        } else {
            Cause::Shear
        };
        let normal = match cr.mode {
            SeparationMode::Full => None,
            SeparationMode::Plane => {
                let n = plane_normal(model, state, g, cause, &s, cr.sin_phi);
                let (mut a, mut b) = (false, false);
                for side in plane_sides(model, state, g, n) {
                    a |= side;
                    b |= !side;
                }
                // A plane that leaves every element on one side cannot split: full.
                (a && b).then_some(n)
            }
        };
        out.push(SeparationEvent {
            junction: model.nodes.junction[model.groups.members_of(g)[0] as usize],
            group: g as u32,
            time: state.time,
            step: state.step,
            cause,
            normal,
        });
    }
}

/// The dense branch of [`check_separation_with`]: most groups are candidates and due, so
/// all are taken, each checks its own members, in bands of consecutive groups. Per band,
/// one parallel pass in element order writes the corner stress of every element node of
/// the band's elements (each element's geometry and stresses read once, in memory order,
/// instead of once per corner in group order), then the band's groups sum 32 bytes per
/// element node. Bands bound the scratch (see [`DENSE_BAND`]). Elements shared by two
/// bands are computed twice (the same values); a mesh numbered without locality makes a
/// band's element range large, which costs time and scratch, never correctness.
#[allow(clippy::too_many_arguments)]
fn dense_check(
    model: &Model,
    state: &State,
    causes: &mut Vec<u8>,
    budget: &mut [f64],
    corner: &mut Vec<[f32; 4]>,
    info: &mut Vec<u8>,
    constant: &[Option<Criterion>],
    is_flagged: &(impl Fn(usize) -> bool + Sync),
    now: Option<f64>,
) {
    let ng = model.groups.len();
    causes.clear();
    causes.resize(ng, 0);
    let gs = &model.groups;
    let bands = causes
        .chunks_mut(DENSE_BAND)
        .zip(budget.chunks_mut(DENSE_BAND));
    for (b, (band, band_budget)) in bands.enumerate() {
        let g0 = b * DENSE_BAND;
        let ms = &gs.members[gs.start[g0] as usize..gs.start[g0 + band.len()] as usize];
        let (lo, hi) = ms
            .par_iter()
            .with_min_len(1 << 16)
            .fold(
                || (u32::MAX, 0),
                |(lo, hi), &en| (lo.min(en / 4), hi.max(en / 4)),
            )
            .reduce(|| (u32::MAX, 0), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        if lo > hi {
            continue; // no members (the causes stay 0)
        }
        let (lo, n) = (lo as usize, (hi - lo) as usize + 1);
        // A band whose elements have none flagged has no candidate (its causes stay 0):
        // a yielding zone that fills some bands costs only those.
        if !(lo..lo + n).into_par_iter().any(is_flagged) {
            band_budget.fill(UNFLAGGED);
            continue;
        }
        // Grown to the largest band, then reused: no allocation once grown.
        if corner.len() < 4 * n {
            corner.resize(4 * n, [0.0; 4]);
            info.resize(n, 0);
        }
        // The criterion code of each material: its index when its criterion is constant
        // (and the index fits), else `NO_CONSTANT`.
        let material_code = |m: usize| match constant.get(m) {
            Some(Some(_)) if m < NO_CONSTANT as usize => m as u8,
            _ => NO_CONSTANT,
        };
        corner[..4 * n]
            .par_chunks_mut(4)
            .zip(info[..n].par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (c, f))| {
                let e = lo + i;
                *f = material_code(model.element_material[e] as usize)
                    | if is_flagged(e) { FLAGGED } else { 0 };
                let area2 = triangle_geometry(&state.corners(model, e)).area2;
                let cs = corner_stresses(&area2, &state.stress[e]);
                for (dst, src) in c.iter_mut().zip(cs) {
                    *dst = stored(src);
                }
            });
        let (corner, info) = (&corner[..4 * n], &info[..n]);
        band.par_iter_mut()
            .zip(band_budget.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (cause, budget))| {
                let g = g0 + i;
                let members = gs.members_of(g);
                *cause = 0;
                if members.len() < 2 {
                    *budget = f64::INFINITY; // a lone element node cannot separate
                    return;
                }
                // One pass over the members: whether one is flagged, whether all share
                // one constant criterion, the sum of [`trigger_stress`] in its order
                // (the same result) and the largest component (for the budget).
                let code_of = |en: u32| info[en as usize / 4 - lo] & !FLAGGED;
                let code0 = code_of(members[0]);
                let (mut any, mut same) = (0u8, true);
                let mut s = [0.0; 4];
                let mut scale = [0.0f32; 4];
                for &en in members {
                    let code = info[en as usize / 4 - lo];
                    any |= code;
                    same &= code & !FLAGGED == code0;
                    let c = corner[en as usize - 4 * lo];
                    for k in 0..4 {
                        s[k] += f64::from(c[k]);
                        scale[k] = scale[k].max(c[k].abs());
                    }
                }
                if any & FLAGGED == 0 {
                    *budget = UNFLAGGED;
                    return;
                }
                // [`group_criterion_with`], without its reads when every member shares
                // one constant criterion.
                let cr = if same && code0 != NO_CONSTANT {
                    constant[code0 as usize].map(|cr| (cr, true))
                } else {
                    // A point between materials: the mean of their constant criteria,
                    // else the criterion per element node.
                    constant_mean(members, code_of, constant)
                        .map(|cr| (cr, true))
                        .or_else(|| group_criterion_with(model, state, g, constant))
                };
                let scale = scale[0].max(scale[1]).max(scale[2].max(scale[3]));
                let mean = mean_of(s, members.len());
                (*cause, *budget) = outcome(cr, &mean, f64::from(scale), now);
            });
    }
}

/// Splits the groups of `events` (from [`check_separation`] on this very model and
/// state), rebuilds the groups (masses from the members, conditions re-applied per
/// element node) and extends the motion: every new group starts with the position and
/// velocity of the group it came from. Call [`crate::Solver::resize`] afterwards.
pub fn apply_separation(
    model: &mut Model,
    state: &mut State,
    events: &[SeparationEvent],
) -> Result<()> {
    if events.is_empty() {
        return Ok(());
    }
    // New groups are pushed onto the motion as they are made, so that positions read
    // while later events are split stay valid (`model.groups` is the old grouping until
    // the rebuild; the members of an unsplit old group are unchanged).
    let mut next = model.groups.len() as u32;
    for ev in events {
        let g = ev.group as usize;
        let members = model.groups.members_of(g).to_vec();
        let mut new_group = |state: &mut State| {
            state.motion.push(state.motion[g]);
            state.reaction.push([0.0; 2]);
            next += 1;
            next - 1
        };
        match ev.normal {
            None => {
                for &en in &members[1..] {
                    let id = new_group(state);
                    model.nodes.group[en as usize] = id;
                }
            }
            Some(n) => {
                let sides: Vec<bool> = plane_sides(model, state, g, n).collect();
                let mut other = None;
                for (&en, &side) in members.iter().zip(&sides) {
                    if side != sides[0] {
                        let id = match other {
                            Some(id) => id,
                            None => {
                                let id = new_group(state);
                                other = Some(id);
                                id
                            }
                        };
                        model.nodes.group[en as usize] = id;
                    }
                }
            }
        }
    }
    model.rebuild_groups()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{ElasticParams, Material};
    use crate::mohr_coulomb::{MohrCoulombParams, Softening};

    /// The trigger as the module docs write it (principal stresses with their square
    /// root), with the distance of its decision from the boundary (0 where the two
    /// conditions of the deciding trigger tie).
    fn reference_trigger(cr: &Criterion, s: &Stress) -> (Option<Cause>, f64) {
        let p = crate::mohr_coulomb::principal_stresses(s);
        let (s1, s3) = (p[0], p[2]);
        let tol = cr.tolerance;
        let t = (1.0 - tol) * cr.tension;
        let tension_margin = (s3 - t)
            .abs()
            .min(if t == 0.0 { s3.abs() } else { f64::MAX });
        if cr.tension.is_finite() && s3 > 0.0 && s3 >= t {
            return (Some(Cause::Tension), tension_margin);
        }
        let tau = 0.5 * (s3 - s1);
        let tau_f = cr.cohesion * cr.cos_phi - 0.5 * (s1 + s3) * cr.sin_phi;
        let margin = (tau - (1.0 - tol) * tau_f).abs().min(tau.abs());
        let margin = if cr.tension.is_finite() {
            margin.min(tension_margin)
        } else {
            margin
        };
        if tau > 0.0 && tau >= (1.0 - tol) * tau_f {
            return (Some(Cause::Shear), margin);
        }
        (None, margin)
    }

    use crate::test_support::uniform;

    #[test]
    fn the_trigger_without_square_root_decides_as_the_formulas() {
        // Random criteria and stresses (every position of szz, tension and compression,
        // beyond the apex), and stresses scaled onto each side of the boundary (1e-9
        // relative): wherever the formulas decide by more than round-off, the trigger
        // agrees.
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let (mut compared, mut fired) = (0usize, [0usize; 3]);
        for i in 0..200_000 {
            let c = 1e3 + 1e5 * uniform(&mut rng);
            let phi = if i % 7 == 0 {
                0.0
            } else {
                0.8 * uniform(&mut rng)
            };
            let tension = match i % 5 {
                0 => f64::INFINITY,
                1 => 0.0,
                _ => c / phi.tan().max(1e-3) * uniform(&mut rng),
            };
            let cr = Criterion {
                cohesion: c,
                sin_phi: phi.sin(),
                cos_phi: phi.cos(),
                tension,
                tolerance: 1e-3 * uniform(&mut rng),
                mode: SeparationMode::Full,
            };
            let mut s = [0.0; 4].map(|_| 4.0 * c * (uniform(&mut rng) - 0.6));
            if i % 2 == 1 {
                // Onto the boundary along the ray from the mean stress: bisect the scale
                // of the deviator, then step just inside or outside.
                let p = (s[0] + s[1] + s[3]) / 3.0;
                let at = |l: f64| {
                    [
                        p + l * (s[0] - p),
                        p + l * (s[1] - p),
                        l * s[2],
                        p + l * (s[3] - p),
                    ]
                };
                let (mut lo, mut hi) = (0.0, 1.0);
                if reference_trigger(&cr, &at(lo)).0.is_some() {
                    continue;
                }
                while reference_trigger(&cr, &at(hi)).0.is_none() && hi < 1e6 {
                    hi *= 2.0;
                }
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if reference_trigger(&cr, &at(mid)).0.is_some() {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let l = if i % 4 == 1 {
                    lo * (1.0 - 1e-9)
                } else {
                    hi * (1.0 + 1e-9)
                };
                s = at(l);
            }
            let (expected, margin) = reference_trigger(&cr, &s);
            let scale = c + s.iter().map(|v| v.abs()).fold(0.0, f64::max);
            if margin <= 1e-12 * scale {
                continue;
            }
            compared += 1;
            fired[expected.map_or(0, |c| c as usize)] += 1;
            assert_eq!(trigger(&cr, &s), expected, "{s:?} {cr:?} margin {margin}");
        }
        assert!(compared > 150_000, "{compared}");
        assert!(fired.iter().all(|&n| n > 10_000), "{fired:?}");
    }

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
        let centre = ev.iter().find(|e| e.junction == 4).unwrap();
        assert_eq!(centre.cause, Cause::Shear);
        let n = centre.normal.unwrap();
        assert!(
            n[0].abs() < 1e-12 && (n[1].abs() - 1.0).abs() < 1e-12,
            "{n:?}"
        );
        let mut groups = centre_groups(&model);
        groups.sort();
        assert_eq!(groups, vec![vec![0, 1], vec![2, 3]]);
        // Just below the criterion: nothing.
        let (mut model, mut state) = block(SeparationMode::Plane, 30.0);
        let mut below = stress;
        let shrink = 0.99;
        below[0] = s_m + shrink * (stress[0] - s_m);
        below[1] = s_m + shrink * (stress[1] - s_m);
        below[2] *= shrink;
        assert!(separate(&mut model, &mut state, below).is_empty());
    }

    #[test]
    fn corner_stresses_are_those_of_each_corner() {
        let area2 = [0.7, 1.3, 0.9, 1.1];
        let stress = [
            [1.1e3, -2.3e3, 0.7e3, 0.3],
            [-4.1e3, 2.9e3, -1.7e3, 5.5],
            [3.3e3, 1.9e3, 2.1e3, -0.1],
            [0.9e3, -0.2e3, -3.7e3, 1e-3],
        ];
        let all = corner_stresses(&area2, &stress);
        for (k, c) in all.iter().enumerate() {
            let one = corner_stress_with(&area2, &stress, k);
            assert_eq!(c.map(f64::to_bits), one.map(f64::to_bits), "corner {k}");
        }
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
        check_separation_with(&model, &state, &mut scratch, clock(0.0), &mut events);
        assert!(events.is_empty());
        assert_eq!(scratch.branch(), Branch::Dense);
        check_separation_with(&model, &state, &mut scratch, clock(1.0), &mut events);
        assert!(events.is_empty());
        assert_eq!(scratch.branch(), Branch::Marked);
        assert_eq!(scratch.evaluated(), 0);
        // A member that yields since is seen at the next call: its group is evaluated
        // (here: its stress set onto the trigger, so that it fires).
        let e = ne - 1;
        state.plastic[e] = [1; 4];
        state.stress[e] = [[3e4, 0.0, 0.0, 1e3]; 4];
        check_separation_with(&model, &state, &mut scratch, clock(2.0), &mut events);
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
}
