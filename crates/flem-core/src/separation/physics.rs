//! The physics of separation (METHOD.md section 3): the averaged nodal stress of eq. 4,
//! the Mohr-Coulomb criterion with its tension cut-off applied to it, and the plane along
//! which a failed point splits. Every function here evaluates one corner, one element
//! node or one node group; which groups are evaluated, and when, is the schedule's
//! business ([`super::schedule`]), and [`super::reference`] evaluates all of them.
//!
//! The criterion reads a material's strength through [`material_bond`] and its
//! [`SeparationParams`], never the constitutive model's internals, so that a material
//! with another stress update can separate by giving its bond values.

pub use crate::element::CORNER_TRIANGLES;
use crate::element::{triangle_geometry, Stress};
use crate::material::MaterialKernel;
use crate::model::{DofKind, Model, State};
use crate::separation_params::{SeparationMode, SeparationParams, SeparationTrigger};

/// The sub-triangle that does not contain each corner (the complement of
/// [`CORNER_TRIANGLES`]).
const CORNER_EXCLUDED: [usize; 4] = [2, 1, 3, 0];

/// Why a point separated (`as u8`: 1 shear, 2 tension, as in the output).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cause {
    /// The shear criterion was reached.
    Shear = 1,
    /// The tension cut-off was reached.
    Tension = 2,
}

impl Cause {
    /// The cause of a nonzero code `c as u8`.
    pub(crate) fn from_code(code: u8) -> Cause {
        if code == Cause::Tension as u8 {
            Cause::Tension
        } else {
            Cause::Shear
        }
    }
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

// ---------------------------------------------------------------------------------------
// Eq. 4: the nodal stress.
// ---------------------------------------------------------------------------------------

/// Stress of element `e` at its corner `k` (eq. 4's stress "at a point very close to the
/// node"): the mean of the three sub-triangles that contain the corner, weighted by their
/// current areas.
#[inline]
pub fn corner_stress(model: &Model, state: &State, e: usize, k: usize) -> Stress {
    let area2 = triangle_geometry(&state.corners(model, e)).area2;
    corner_stress_with(&area2, &state.stress[e], k)
}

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

/// [`corner_stress`] from the element's (doubled) sub-triangle areas and stresses.
#[inline(always)]
pub(crate) fn corner_stress_with(area2: &[f64; 4], stress: &[Stress; 4], k: usize) -> Stress {
    let (sum, total) = weighted_sums(area2, stress);
    let inv = 1.0 / (total - area2[CORNER_EXCLUDED[k]]);
    corner_from_sums(&sum, inv, area2, stress, k)
}

/// The four corner stresses of an element, each with exactly the arithmetic of
/// [`corner_stress_with`] (the same bits), the weighted sums shared and the four
/// reciprocals taken together (they share vector divisions).
#[inline(always)]
pub(crate) fn corner_stresses(area2: &[f64; 4], stress: &[Stress; 4]) -> [Stress; 4] {
    let (sum, total) = weighted_sums(area2, stress);
    let inv = CORNER_EXCLUDED.map(|x| 1.0 / (total - area2[x]));
    [0, 1, 2, 3].map(|k| corner_from_sums(&sum, inv[k], area2, stress, k))
}

/// Stress of node group `g` (eq. 4's averaged nodal stress): the plain mean of its
/// element nodes' corner stresses, every element meeting at the point counting once.
/// The split plane is taken on this stress.
#[inline]
pub fn group_stress(model: &Model, state: &State, g: usize) -> Stress {
    corner_mean(model, state, g, |c| c)
}

/// A corner stress as the trigger reads it: in single precision (a relative 6e-8, far
/// inside the trigger's tolerance; it halves the scratch of the check that keeps the
/// corner stresses of many elements).
#[inline(always)]
pub(crate) fn stored(c: Stress) -> [f32; 4] {
    c.map(|v| v as f32)
}

/// The stress of group `g` that the trigger reads: [`group_stress`] from the [`stored`]
/// corner stresses (summed in double precision, in member order).
#[inline]
pub(crate) fn trigger_stress(model: &Model, state: &State, g: usize) -> Stress {
    corner_mean(model, state, g, |c| stored(c).map(f64::from))
}

/// The mean over group `g`'s element nodes, in member order, of their corner stresses
/// as `read` gives them.
#[inline(always)]
pub(crate) fn corner_mean(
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
pub(crate) fn mean_of(sum: Stress, n: usize) -> Stress {
    let nf = n as f64;
    if n.is_power_of_two() {
        let inv = 1.0 / nf;
        sum.map(|v| v * inv)
    } else {
        sum.map(|v| v / nf)
    }
}

// ---------------------------------------------------------------------------------------
// The criterion applied to eq. 4's stress.
// ---------------------------------------------------------------------------------------

/// A material's own bond strength at one corner: cohesion `c` [Pa], `sin(phi)`,
/// `cos(phi)` and the tension cut-off `sigma_t` [Pa] (infinite: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bond {
    pub(crate) cohesion: f64,
    pub(crate) sin_phi: f64,
    pub(crate) cos_phi: f64,
    pub(crate) tension: f64,
}

/// The bond of a material's element at plastic shear strain `kappa`, given the
/// material's separation values `params`: a Mohr-Coulomb element's own (softened)
/// strength ([`criterion_at`] then lets `params` override it); an elastic element has no
/// strength of its own, so its bond is built from `params` alone ([`elastic_bond`]).
/// `None`: the points never separate.
#[inline]
pub(crate) fn material_bond(
    kernel: &MaterialKernel,
    params: &SeparationParams,
    kappa: f64,
) -> Option<Bond> {
    match kernel {
        MaterialKernel::MohrCoulomb(mc) => {
            let st = mc.strength(kappa);
            Some(Bond {
                cohesion: st.cohesion,
                sin_phi: st.sin_phi,
                cos_phi: st.cos_phi,
                tension: st.tension_cutoff,
            })
        }
        MaterialKernel::Elastic(_) => elastic_bond(params),
    }
}

/// The bond of an elastic material from its separation values: the given cohesion, else
/// none (infinite: no shear failure, for a pure tension cut-off `tension = T`); the given
/// friction, else 0; the given tension cut-off, else the apex `c / tan(phi)` of the
/// criterion, else none (friction 0). `None` when neither a cohesion nor a tension is
/// given (no strength at all: [`SeparationParams::validate_elastic`] refuses it).
#[inline]
pub(crate) fn elastic_bond(params: &SeparationParams) -> Option<Bond> {
    if params.cohesion.is_none() && params.tension.is_none() {
        return None;
    }
    let cohesion = params.cohesion.unwrap_or(f64::INFINITY);
    let (sin_phi, cos_phi) = params.friction.unwrap_or(0.0).sin_cos();
    let tension = params.tension.unwrap_or(if sin_phi > 0.0 {
        cohesion * cos_phi / sin_phi
    } else {
        f64::INFINITY
    });
    Some(Bond {
        cohesion,
        sin_phi,
        cos_phi,
        tension,
    })
}

/// Whether [`material_bond`] is the same at every plastic strain.
#[inline]
pub(crate) fn bond_is_constant(kernel: &MaterialKernel) -> bool {
    match kernel {
        MaterialKernel::MohrCoulomb(mc) => mc.is_perfectly_plastic(),
        MaterialKernel::Elastic(_) => true,
    }
}

/// The criterion values of one element node or one group: its bond, the trigger's
/// relative tolerance and the split mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Criterion {
    pub(crate) cohesion: f64,
    pub(crate) sin_phi: f64,
    pub(crate) cos_phi: f64,
    pub(crate) tension: f64,
    pub(crate) tolerance: f64,
    pub(crate) mode: SeparationMode,
    /// The shear trigger: `None` eq. 4 on the stress; `Some` the softening trigger, with
    /// what the corner (for a group: any of its element nodes) is.
    pub(crate) softened: Option<Softened>,
}

/// What corners are under the softening trigger: a group fires when one of its corners
/// opens a joint and another is still intact (the point lies on the edge of a softened
/// band).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Softened {
    /// Reached the critical strain and may open (or carry on) a joint ([`JointRole`]).
    pub(crate) opens: bool,
    /// Below the critical strain.
    pub(crate) intact: bool,
}

impl Criterion {
    /// The values a group averages: `[cohesion, sin_phi, cos_phi, tension]`.
    #[inline(always)]
    fn strength(&self) -> [f64; 4] {
        [self.cohesion, self.sin_phi, self.cos_phi, self.tension]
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

/// The criterion of a material's element node whose own bond is `own`: each value given
/// in `params` overrides the element's; with `c` or `phi` given but no tension, the
/// cut-off is the element's capped at `c / tan(phi)` of the values in force (section 3:
/// the cut-off is at most `c / tan(phi)`).
#[inline]
pub(crate) fn criterion_at(params: &SeparationParams, own: &Bond) -> Criterion {
    let cohesion = params.cohesion.unwrap_or(own.cohesion);
    let (sin_phi, cos_phi) = params
        .friction
        .map_or((own.sin_phi, own.cos_phi), |phi| phi.sin_cos());
    let tension = match params.tension {
        Some(t) => t,
        None if params.cohesion.is_some() || params.friction.is_some() => {
            if sin_phi > 0.0 {
                own.tension.min(cohesion * cos_phi / sin_phi)
            } else {
                own.tension
            }
        }
        None => own.tension,
    };
    Criterion {
        cohesion,
        sin_phi,
        cos_phi,
        tension,
        tolerance: params.tolerance,
        mode: params.mode,
        softened: None,
    }
}

/// The mean plastic shear strain of the three sub-triangles at corner `k` of element `e`
/// (a softened element separates at the strength of its corner).
#[inline]
fn corner_plastic_strain(state: &State, e: usize, k: usize) -> f64 {
    CORNER_TRIANGLES[k]
        .iter()
        .map(|&t| state.points[e][t].plastic_shear_strain)
        .sum::<f64>()
        / 3.0
}

/// The criterion of element node `en`, or `None` when it cannot separate.
#[inline]
pub(crate) fn node_criterion(model: &Model, state: &State, en: usize) -> Option<Criterion> {
    let (e, k) = (en / 4, en % 4);
    let m = model.element_material[e] as usize;
    let params = model.separation.get(m).copied().flatten()?;
    let kappa = corner_plastic_strain(state, e, k);
    let own = material_bond(&model.kernels[m], &params, kappa)?;
    let mut cr = criterion_at(&params, &own);
    if let SeparationTrigger::Softening { critical_strain } = params.trigger {
        let reached = kappa >= critical_strain;
        cr.softened = Some(Softened {
            opens: reached && joint_role(model, e, k) != JointRole::Closed,
            intact: !reached,
        });
    }
    Some(cr)
}

/// What a softened corner may do at its point under the softening trigger.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum JointRole {
    /// Nothing: its element is already part of a joint along another edge.
    Closed,
    /// Start a joint: its element has not come apart at any corner yet.
    Opens,
    /// Carry a joint on: the point is the far end of an edge along which its element has
    /// already come apart from its neighbour.
    Continues,
}

/// The [`JointRole`] of corner `k` of element `e`. A band one element thick has its
/// corners on both of its edges; if both opened, the band would come loose as a strip
/// between the two sides (which jammed and shook the push in direct shear,
/// `data/direct_shear/README.md`). So an element takes part in one joint: the first edge
/// to open keeps it, and the joint runs on along that edge.
pub(crate) fn joint_role(model: &Model, e: usize, k: usize) -> JointRole {
    let nodes = &model.nodes;
    let group_of = |en: usize| nodes.group[en] as usize;
    let split = |en: usize| {
        model.groups.members_of(group_of(en)).len()
            < model.junction_size[nodes.junction[en] as usize] as usize
    };
    let mut claimed = false;
    for j in [(k + 1) % 4, (k + 3) % 4] {
        let at_j = 4 * e + j;
        if !split(at_j) {
            continue;
        }
        claimed = true;
        // The neighbour across edge (j, k): another element at this point with a
        // corner at j's mesh point. The edge is open where that corner is in another
        // group than e's.
        let jj = nodes.junction[at_j];
        for &other in model.groups.members_of(group_of(4 * e + k)) {
            let f = other as usize / 4;
            if f == e {
                continue;
            }
            if let Some(c) = (0..4).find(|&c| nodes.junction[4 * f + c] == jj) {
                if group_of(4 * f + c) != group_of(at_j) {
                    return JointRole::Continues;
                }
            }
        }
    }
    // A joint starts only where the band meets a free surface: a point of the mesh
    // boundary that no condition holds. Inside the body (or at a point a frame holds) a
    // softened band stays a continuum until a joint reaches it.
    let at = 4 * e + k;
    let free_surface = model.on_boundary[nodes.junction[at] as usize]
        && model.groups.dof[group_of(at)]
            .kind
            .iter()
            .all(|&d| d == DofKind::Free);
    if claimed || split(4 * e + (k + 2) % 4) || split(at) || !free_surface {
        JointRole::Closed
    } else {
        JointRole::Opens
    }
}

/// The criterion of every element node of material `m` when it does not depend on the
/// plastic strain, else `None`.
#[inline]
pub(crate) fn constant_criterion(model: &Model, m: usize) -> Option<Criterion> {
    let params = model.separation.get(m).copied().flatten()?;
    let kernel = &model.kernels[m];
    if !bond_is_constant(kernel) || params.trigger != SeparationTrigger::Stress {
        return None;
    }
    Some(criterion_at(&params, &material_bond(kernel, &params, 0.0)?))
}

/// The mean of `n` criteria (`None` if any is): the strength values summed in order, then
/// [`mean_of`]; the tolerance, the mode and the kind of shear trigger are the first
/// one's; a softening trigger has fired if any member's corner reached its critical
/// strain (the point is as strong as its weakest corner: see [`crate::separation`],
/// "Softening trigger").
#[inline]
pub(crate) fn mean_criterion(
    each: impl Iterator<Item = Option<Criterion>>,
    n: usize,
) -> Option<Criterion> {
    let mut first: Option<Criterion> = None;
    let mut sum = [0.0; 4];
    let mut softened = Softened::default();
    for c in each {
        let c = c?;
        first.get_or_insert(c);
        if let Some(s) = c.softened {
            softened.opens |= s.opens;
            softened.intact |= s.intact;
        }
        for (acc, v) in sum.iter_mut().zip(c.strength()) {
            *acc += v;
        }
    }
    let mut cr = first?.with_strength(mean_of(sum, n));
    if cr.softened.is_some() {
        cr.softened = Some(softened);
    }
    Some(cr)
}

/// The criterion of group `g`: the plain mean over its element nodes (like the stress),
/// the tolerance and mode of its first one; `None` when it cannot separate (a lone
/// element node, or a member that cannot).
#[inline]
pub(crate) fn group_criterion(model: &Model, state: &State, g: usize) -> Option<Criterion> {
    let members = model.groups.members_of(g);
    if members.len() < 2 {
        return None;
    }
    let each = members
        .iter()
        .map(|&en| node_criterion(model, state, en as usize));
    mean_criterion(each, members.len())
}

/// The Mohr-Coulomb criterion with tension cut-off applied to eq. 4's stress `s`. With
/// the ordered principal stresses `s1 <= s2 <= s3` (`szz` included), `tau = (s3 - s1)/2`,
/// `s_m = (s1 + s3)/2` and `tau_f = c cos(phi) - s_m sin(phi)`, and the relative
/// tolerance `tol`:
///
/// ```text
/// tension   s3 > 0  and  s3 >= (1 - tol) sigma_t          (checked first)
/// shear     tau > 0 and  tau >= (1 - tol) tau_f
/// ```
///
/// Evaluated without a square root (every evaluated group takes it): with
/// `m = (sxx + syy)/2`, the in-plane radius `r` (`r^2 = ((sxx - syy)/2)^2 + sxy^2`) and
/// `z = szz`, the principal stresses are `m - r`, `m + r` and `z`. Where `z` lies
/// (above `m + r`, below `m - r`, or between) fixes which are `s1` and `s3`; then each
/// trigger is a bound `r >= a` (or `b r >= a` with `b > 0`), which holds iff `a <= 0` or
/// `r^2 >= (a / b)^2` (compared as `b^2 r^2 >= a^2`). The shear trigger is, with
/// `k = (1 - tol) sin(phi)`, `s3 (1 + k)/2 - s1 (1 - k)/2 >= (1 - tol) c cos(phi)`. The
/// result is that of the formulas above up to the rounding of a stress on the very
/// boundary (tested against them).
#[inline(always)]
pub(crate) fn trigger(cr: &Criterion, s: &Stress) -> Option<Cause> {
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
    if let Some(s) = cr.softened {
        return (s.opens && s.intact).then_some(Cause::Shear);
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

/// Whether group `g` reaches its criterion now (the group's candidacy aside, see
/// [`super::reference`]); the cause if so.
pub fn group_trigger(model: &Model, state: &State, g: usize) -> Option<Cause> {
    let cr = group_criterion(model, state, g)?;
    trigger(&cr, &trigger_stress(model, state, g))
}

/// Whether element `e` makes its groups candidates: its material separates and it has
/// yielded, or its material gives bond values of its own (checked everywhere).
#[inline]
pub(crate) fn element_flagged(model: &Model, state: &State, e: usize) -> bool {
    let (enabled, always) = model.separation_role(model.element_material[e] as usize);
    enabled && (always || state.plastic[e] != [0; 4])
}

// ---------------------------------------------------------------------------------------
// The split.
// ---------------------------------------------------------------------------------------

fn unit(a: f64) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c, s]
}

/// Unit normal of the split plane of group `g` for `cause` at the group stress `s`: for
/// tension normal to the largest in-plane principal stress; for shear one of the two
/// Mohr-Coulomb planes at `45 - phi/2` degrees from the most compressive in-plane
/// principal direction, the one whose direction is best aligned with the element edges
/// meeting at the point (largest `|cos|` to any edge; the first of `+-` on a tie).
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
pub(crate) fn plane_sides<'a>(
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

/// The separation of group `g`, which reached its criterion by `cause`: in mode full no
/// plane; in mode plane the plane of [`plane_normal`] on [`group_stress`], or none (a
/// full separation) when it leaves every element node on one side. `None` when the group
/// cannot separate.
pub(crate) fn event(
    model: &Model,
    state: &State,
    g: usize,
    cause: Cause,
) -> Option<SeparationEvent> {
    let cr = group_criterion(model, state, g)?;
    let normal = match cr.mode {
        SeparationMode::Full => None,
        SeparationMode::Plane => {
            let s = group_stress(model, state, g);
            let n = plane_normal(model, state, g, cause, &s, cr.sin_phi);
            let (mut a, mut b) = (false, false);
            for side in plane_sides(model, state, g, n) {
                a |= side;
                b |= !side;
            }
            // A point split by the softening trigger keeps its parts: a part of softened
            // corners is softened still, and freeing it fully would take the band apart
            // element by element (see [`crate::separation`], "Softening trigger").
            if !(a && b) && cr.softened.is_some() {
                return None;
            }
            (a && b).then_some(n)
        }
    };
    Some(SeparationEvent {
        junction: model.nodes.junction[model.groups.members_of(g)[0] as usize],
        group: g as u32,
        time: state.time,
        step: state.step,
        cause,
        normal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::uniform;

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
                softened: None,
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

    /// c = 10 kPa, phi = 30 deg, cut-off 5 kPa, tolerance 1e-3.
    fn criterion(tension: f64) -> Criterion {
        let (sin_phi, cos_phi) = 30f64.to_radians().sin_cos();
        Criterion {
            cohesion: 1e4,
            sin_phi,
            cos_phi,
            tension,
            tolerance: 1e-3,
            mode: SeparationMode::Full,
            softened: None,
        }
    }

    #[test]
    fn the_corner_stress_is_the_area_weighted_mean_of_its_three_triangles() {
        // Doubled areas 1, 2, 3, 4 and triangle stresses 10, 20, 30, 40 (every component):
        // corner k's mean over CORNER_TRIANGLES[k], by hand.
        let area2 = [1.0, 2.0, 3.0, 4.0];
        let stress = [10.0, 20.0, 30.0, 40.0].map(|v| [v, -v, 0.5 * v, 2.0 * v]);
        let expected = [210.0 / 7.0, 260.0 / 8.0, 140.0 / 6.0, 290.0 / 9.0];
        for (k, want) in expected.into_iter().enumerate() {
            let c = corner_stress_with(&area2, &stress, k);
            let want = [want, -want, 0.5 * want, 2.0 * want];
            for (got, want) in c.iter().zip(want) {
                assert!(
                    (got - want).abs() <= 1e-13 * want.abs(),
                    "corner {k}: {c:?}"
                );
            }
        }
    }

    #[test]
    fn the_tension_cut_off_fires_on_the_largest_principal_stress() {
        let cr = criterion(5e3);
        // Uniaxial tension at the cut-off, and just inside its tolerance band.
        assert_eq!(trigger(&cr, &[5e3, 0.0, 0.0, 0.0]), Some(Cause::Tension));
        assert_eq!(
            trigger(&cr, &[4.996e3, 0.0, 0.0, 0.0]),
            Some(Cause::Tension)
        );
        // Below (1 - tol) sigma_t = 4995 Pa, and far inside the shear criterion.
        assert_eq!(trigger(&cr, &[4.994e3, 0.0, 0.0, 0.0]), None);
        // szz the largest (s3 = szz): the out-of-plane stress counts.
        assert_eq!(trigger(&cr, &[-1e3, -1e3, 0.0, 5e3]), Some(Cause::Tension));
        // The in-plane principal stress s3 = m + r = 1e3 + 4e3 from a shear stress.
        let r = (4e3f64 * 4e3 - 1e3 * 1e3).sqrt();
        assert_eq!(trigger(&cr, &[2e3, 0.0, r, 0.0]), Some(Cause::Tension));
        // A cut-off of 0: any tensile principal stress fires.
        assert_eq!(
            trigger(&criterion(0.0), &[1.0, -1e3, 0.0, -1e3]),
            Some(Cause::Tension)
        );
    }

    #[test]
    fn the_shear_criterion_fires_at_the_mohr_coulomb_strength() {
        // Pure shear tau on an isotropic compression p (szz = -p lies between s1 and
        // s3): s_m = -p, tau_f = c cos(phi) + p sin(phi); fires at (1 - tol) tau_f.
        let cr = criterion(5e3);
        let p = 2e4;
        let tau_f = cr.cohesion * cr.cos_phi + p * cr.sin_phi;
        let at = |tau: f64| trigger(&cr, &[-p, -p, tau, -p]);
        assert_eq!(at((1.0 - 1e-3) * tau_f * (1.0 + 1e-9)), Some(Cause::Shear));
        assert_eq!(at((1.0 - 1e-3) * tau_f * (1.0 - 1e-9)), None);
        assert_eq!(at(0.99 * tau_f), None);
        // The same with szz the most compressive (s1 = szz): tau = (s3 - s1)/2 with
        // s3 = sxx = syy = -p and s1 = -p - 2 tau.
        let at = |tau: f64| trigger(&cr, &[-p, -p, 0.0, -p - 2.0 * tau]);
        // s_m = -p - tau: the strength grows with tau; solve tau = (1 - tol) tau_f(tau).
        let k = (1.0 - 1e-3) * cr.sin_phi;
        let tau = (1.0 - 1e-3) * (cr.cohesion * cr.cos_phi + p * cr.sin_phi) / (1.0 - k);
        assert_eq!(at(tau * (1.0 + 1e-9)), Some(Cause::Shear));
        assert_eq!(at(tau * (1.0 - 1e-9)), None);
    }

    #[test]
    fn beyond_the_apex_any_shear_fires_and_an_isotropic_stress_never_does() {
        // No cut-off: past the apex s_m > c / tan(phi) the strength tau_f is negative.
        let cr = criterion(f64::INFINITY);
        let apex = cr.cohesion * cr.cos_phi / cr.sin_phi;
        assert_eq!(
            trigger(&cr, &[1.1 * apex, 1.1 * apex, 1.0, 1.1 * apex]),
            Some(Cause::Shear)
        );
        let p = 1.1 * apex;
        assert_eq!(trigger(&cr, &[p, p, 0.0, p]), None);
    }

    #[test]
    fn given_bond_values_override_the_element_and_cap_its_cut_off() {
        let (sin30, cos30) = 30f64.to_radians().sin_cos();
        let own = Bond {
            cohesion: 1e4,
            sin_phi: sin30,
            cos_phi: cos30,
            tension: 5e3,
        };
        let params = SeparationParams::default();
        let cr = criterion_at(&params, &own);
        assert_eq!(
            (cr.cohesion, cr.sin_phi, cr.cos_phi, cr.tension),
            (1e4, sin30, cos30, 5e3)
        );
        // A weaker cohesion: the element's cut-off capped at c / tan(phi) = 3464 Pa.
        let weak = SeparationParams {
            cohesion: Some(2e3),
            ..params
        };
        let cr = criterion_at(&weak, &own);
        assert_eq!(cr.cohesion, 2e3);
        assert!(
            (cr.tension - 2e3 * cos30 / sin30).abs() < 1e-9,
            "{}",
            cr.tension
        );
        // A given friction angle and tension: taken as given.
        let given = SeparationParams {
            friction: Some(40f64.to_radians()),
            tension: Some(1e3),
            ..params
        };
        let cr = criterion_at(&given, &own);
        assert_eq!((cr.sin_phi, cr.tension), (40f64.to_radians().sin(), 1e3));
        assert_eq!(cr.cohesion, 1e4);
    }

    #[test]
    fn an_elastic_bond_is_built_from_the_given_values_alone() {
        let none = SeparationParams::default();
        assert_eq!(elastic_bond(&none), None);
        assert!(none.validate_elastic().is_err());
        // A pure tension cut-off: no shear failure, however large the shear.
        let bar = SeparationParams {
            tension: Some(2e4),
            ..none
        };
        bar.validate_elastic().unwrap();
        let cr = criterion_at(&bar, &elastic_bond(&bar).unwrap());
        assert_eq!(
            (cr.cohesion, cr.sin_phi, cr.tension),
            (f64::INFINITY, 0.0, 2e4)
        );
        assert_eq!(
            trigger(&cr, &[-1e12, 1e12, 1e12, 0.0]),
            Some(Cause::Tension)
        );
        assert_eq!(trigger(&cr, &[-1e12, -1e12, 1e12, -1e12]), None);
        assert_eq!(
            trigger(&cr, &[0.999 * 2e4, 0.0, 0.0, 0.0]),
            Some(Cause::Tension)
        );
        assert_eq!(trigger(&cr, &[0.998 * 2e4, 0.0, 0.0, 0.0]), None);
        // Its reach is finite: the tension margin over L.
        let r = super::super::reach::reach(&cr, &[1e4, 0.0, 0.0, 0.0], 1e4);
        let expected = ((1.0 - 1e-3) * 2e4 - 1e4) / (1.0 + 2f64.sqrt());
        assert!((r / expected - 1.0).abs() < 1e-5, "{r} {expected}");
        // A cohesion alone: friction 0 and no cut-off; with a friction, the apex.
        let c = SeparationParams {
            cohesion: Some(1e4),
            ..none
        };
        let b = elastic_bond(&c).unwrap();
        assert_eq!(
            (b.cohesion, b.sin_phi, b.tension),
            (1e4, 0.0, f64::INFINITY)
        );
        let (sin30, cos30) = 30f64.to_radians().sin_cos();
        let cf = SeparationParams {
            friction: Some(30f64.to_radians()),
            ..c
        };
        let b = elastic_bond(&cf).unwrap();
        assert_eq!((b.sin_phi, b.tension), (sin30, 1e4 * cos30 / sin30));
        // A friction without a cohesion is refused (a cohesionless bond is `c = 0`).
        let f = SeparationParams {
            friction: Some(30f64.to_radians()),
            tension: Some(1e3),
            ..none
        };
        assert!(f.validate_elastic().unwrap_err().contains("cohesion"));
    }
}
