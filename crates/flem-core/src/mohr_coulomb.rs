//! Elasto-plastic Mohr-Coulomb with a tension cut-off, plane strain, explicit return
//! mapping exactly in principal stress space (the scheme of explicit continuum codes
//! such as FLAC, with exact corner, edge and apex returns).
//!
//! # Conventions
//!
//! Stress `[sxx, syy, sxy, szz]` [Pa], **tension positive**; strain increment
//! `[dexx, deyy, dgxy]` (engineering shear), `dezz = 0`. `szz` is always a principal
//! stress (out of plane). The three principal stresses, `szz` included, are ordered
//!
//! ```text
//! s1 <= s2 <= s3        (s1 the most compressive, s3 the most tensile)
//! ```
//!
//! # Yield functions (yielding when `f > 0`)
//!
//! ```text
//! shear    f_s = (s3 - s1)/2 + (s1 + s3)/2 sin(phi) - c cos(phi)
//!              = (1 - sin(phi))/2 * (N_phi s3 - s1 - 2 c sqrt(N_phi)),
//!          N_phi = (1 + sin(phi)) / (1 - sin(phi))
//! tension  f_t = s3 - sigma_t,           sigma_t <= c / tan(phi)
//! ```
//!
//! Plastic potentials (non-associated shear flow with the dilation angle `psi`):
//! `g_s = N_psi s3 - s1` and `g_t = s3`, so a shear plastic strain increment is
//! `lambda (-1, 0, N_psi)` in the principal axes `(1, 2, 3)` and a tensile one
//! `lambda (0, 0, 1)`.
//!
//! # Return mapping
//!
//! The yield surfaces are planes in principal space and the flow directions are constant,
//! so every return is closed-form: for an active set `J` of planes `f_i = a_i . s - k_i`
//! with flow directions `b_j`, the corrected stress is `s = s_trial - sum_j lambda_j D b_j`
//! with `sum_j (a_i . D b_j) lambda_j = f_i(s_trial)` (`D` the isotropic elastic matrix in
//! principal axes: `(D b)_i = 2G b_i + lambda_L (b_1 + b_2 + b_3)`). In the ordered
//! sector the planes that can be active are
//!
//! ```text
//! S13: N_phi s3 - s1 - 2c sqrt(N_phi)   (the shear face)
//! S12: N_phi s2 - s1 - 2c sqrt(N_phi)   (with S13: the edge s2 = s3, "extension")
//! S23: N_phi s3 - s2 - 2c sqrt(N_phi)   (with S13: the edge s1 = s2, "compression")
//! T3, T2, T1: s3, s2, s1 - sigma_t      (the cut-off face, its edge s2 = s3 = sigma_t
//!                                        and its apex s1 = s2 = s3 = sigma_t)
//! ```
//!
//! The active set is the first (by size: faces, then edges/corners, then vertices/apex)
//! for which all multipliers are `>= 0` and the corrected stress satisfies every yield
//! function and keeps the principal order (the Kuhn-Tucker conditions of multi-surface
//! plasticity). This reproduces FLAC's regions — shear face, tension face, and the corner
//! between them — but bounds the corner by the two return directions themselves (the
//! planes spanned by `D b_s` and `D b_t` through the corner) instead of FLAC's diagonal
//! `h = 0`, so that after any return `f_s <= 0` and `f_t <= 0` hold exactly (FLAC's
//! diagonal can send a tension return outside the shear surface). The edge returns
//! (two principal stresses equal after the return) and the apex are exact too. With the
//! default cut-off `c / tan(phi)` the cut-off face shrinks to the pyramid's apex, where
//! all six planes meet: every admissible active set there gives the same stress and the
//! first one found fixes the split between shear and tensile plastic strain.
//! No `phi = 0` cut-off given (Tresca): the tension planes are left out.
//!
//! # Internal variables
//!
//! The plastic shear strain `kappa` (FLAC's shear hardening parameter) accumulates, per
//! update, `d kappa = sqrt(1/2 sum_i (de_i - de_m)^2)` with `de` the plastic principal
//! strain increment of the shear planes only and `de_m` its mean; for `psi = 0` and a
//! face return this is the multiplier itself. The plastic tensile strain accumulates the
//! sum of the tension multipliers (FLAC's `|de3|` for the tension face). Softening
//! properties are evaluated at the `kappa` of the start of the update (explicit, as FLAC
//! does).

use crate::elastic::MaterialConstants;
use crate::material_params::max_cutoff;
pub use crate::material_params::{MohrCoulombParams, Softening};

impl MohrCoulombParams {
    /// Precomputes the constants of the stress update. Call [`Self::validate`] first:
    /// invalid values give meaningless constants.
    pub fn constants(&self) -> MohrCoulombConstants {
        let e = self.elastic;
        let elastic = MaterialConstants {
            lambda: e.lame_lambda(),
            shear: e.shear_modulus(),
        };
        let (c, phi, psi) = (self.cohesion, self.friction_angle, self.dilation_angle);
        let sin_psi = psi.sin();
        let t0 = self.tension_cutoff.unwrap_or(max_cutoff(c, phi));
        let initial = Strength::new(c, phi.sin_cos(), sin_psi, t0);
        let softening = self.softening.map(|s| {
            let (cr, phir) = (s.cohesion_residual, s.friction_angle_residual);
            let t1 = s.tension_cutoff_residual.unwrap_or(max_cutoff(cr, phir));
            SofteningLaw {
                start: [c, phi, t0],
                end: [cr, phir, t1],
                kappa_residual: s.plastic_strain_residual,
                residual: Strength::new(cr, phir.sin_cos(), sin_psi.min(phir.sin()), t1),
            }
        });
        MohrCoulombConstants {
            elastic,
            initial,
            dilation_angle: psi,
            sin_psi,
            softening,
        }
    }
}

/// The strength at one value of the plastic shear strain, in the forms the return uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Strength {
    /// Cohesion `c` [Pa].
    pub cohesion: f64,
    /// `sin(phi)` [-].
    pub sin_phi: f64,
    /// `cos(phi)` [-].
    pub cos_phi: f64,
    /// `N_phi = (1 + sin phi) / (1 - sin phi)` [-].
    pub n_phi: f64,
    /// `sqrt(N_phi) = cos phi / (1 - sin phi)` [-].
    pub sqrt_n_phi: f64,
    /// `N_psi = (1 + sin psi) / (1 - sin psi)` [-], with `psi <= phi` enforced.
    pub n_psi: f64,
    /// Tension cut-off `sigma_t` [Pa], at most `c / tan(phi)`; infinite: no cut-off.
    pub tension_cutoff: f64,
}

impl Strength {
    /// From `c`, `(sin phi, cos phi)`, `sin psi` and the cut-off (clamped to `c / tan phi`).
    fn new(c: f64, (sin_phi, cos_phi): (f64, f64), sin_psi: f64, t: f64) -> Self {
        let sin_psi = sin_psi.min(sin_phi);
        let t = if sin_phi > 0.0 {
            t.min(c * cos_phi / sin_phi)
        } else {
            t
        };
        Strength {
            cohesion: c,
            sin_phi,
            cos_phi,
            n_phi: (1.0 + sin_phi) / (1.0 - sin_phi),
            sqrt_n_phi: cos_phi / (1.0 - sin_phi),
            n_psi: (1.0 + sin_psi) / (1.0 - sin_psi),
            tension_cutoff: t,
        }
    }

    /// `(f_s, f_t)` [Pa] of ordered principal stresses `s1 <= s2 <= s3`.
    pub fn yield_functions_principal(&self, s: [f64; 3]) -> (f64, f64) {
        let f_s =
            0.5 * (s[2] - s[0]) + 0.5 * (s[0] + s[2]) * self.sin_phi - self.cohesion * self.cos_phi;
        (f_s, s[2] - self.tension_cutoff)
    }

    /// `(f_s, f_t)` [Pa] of a stress `[sxx, syy, sxy, szz]`.
    pub fn yield_functions(&self, stress: &[f64; 4]) -> (f64, f64) {
        self.yield_functions_principal(principal_stresses(stress))
    }
}

/// Linear interpolation of `(c, phi, sigma_t)` between `start` and `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SofteningLaw {
    start: [f64; 3],
    end: [f64; 3],
    kappa_residual: f64,
    residual: Strength,
}

/// Constants read by [`update_stress`], made by [`MohrCoulombParams::constants`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MohrCoulombConstants {
    /// Elastic constants (Lamé lambda, shear modulus G) [Pa].
    pub elastic: MaterialConstants,
    /// The strength at zero plastic shear strain.
    pub initial: Strength,
    /// Dilation angle `psi` [rad].
    pub dilation_angle: f64,
    /// `sin(psi)` [-].
    pub sin_psi: f64,
    softening: Option<SofteningLaw>,
}

impl MohrCoulombConstants {
    /// Whether the strength is the same at every plastic strain (no softening).
    pub fn is_perfectly_plastic(&self) -> bool {
        self.softening.is_none()
    }

    /// The strength at plastic shear strain `kappa` (one `sin_cos` call only while
    /// `0 < kappa < plastic_strain_residual` with softening on).
    pub fn strength(&self, kappa: f64) -> Strength {
        let Some(s) = &self.softening else {
            return self.initial;
        };
        if !(kappa > 0.0) {
            return self.initial;
        }
        if kappa >= s.kappa_residual {
            return s.residual;
        }
        let r = kappa / s.kappa_residual;
        let v: [f64; 3] = std::array::from_fn(|i| {
            if s.start[i] == s.end[i] {
                s.start[i]
            } else {
                s.start[i] + r * (s.end[i] - s.start[i])
            }
        });
        Strength::new(v[0], v[1].sin_cos(), self.sin_psi, v[2])
    }
}

/// Plastic state of a point after an update (stored as `u8`).
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlasticState {
    /// Never yielded.
    Elastic = 0,
    /// Yielding in shear now (shear face or edge).
    Shear = 1,
    /// Yielding in tension now (cut-off face, its edge or apex, or a shear-tension corner).
    Tension = 2,
    /// Elastic now, yielded in an earlier update.
    YieldedInPast = 3,
}

/// Per-point internal variables (one per sub-triangle in the element).
#[derive(Debug, Clone, Copy, Default, PartialEq, bytemuck::Zeroable)]
pub struct PointState {
    /// Accumulated plastic shear strain `kappa` [-] (drives the softening).
    pub plastic_shear_strain: f64,
    /// Accumulated plastic tensile strain [-].
    pub plastic_tensile_strain: f64,
    /// Whether the point has ever yielded.
    pub yielded: bool,
}

/// Ordered principal stresses `[s1, s2, s3]` (`s1 <= s2 <= s3`) of `[sxx, syy, sxy, szz]`.
pub fn principal_stresses(stress: &[f64; 4]) -> [f64; 3] {
    Principal::of(stress).s
}

/// `(f_s, f_t)` [Pa] of a stress with the initial (unsoftened) strength; see
/// [`Strength::yield_functions`] for a softened one.
pub fn yield_functions(params: &MohrCoulombConstants, stress: &[f64; 4]) -> (f64, f64) {
    params.initial.yield_functions(stress)
}

/// Principal decomposition that remembers how to rotate back: `s` ordered, `zz` the slot
/// of `szz`, `(c2, s2)` = `(cos 2t, sin 2t)` of the larger in-plane principal direction.
#[derive(Debug, Clone, Copy)]
struct Principal {
    s: [f64; 3],
    zz: usize,
    c2: f64,
    s2: f64,
}

impl Principal {
    fn of(st: &[f64; 4]) -> Self {
        let m = 0.5 * (st[0] + st[1]);
        let d = 0.5 * (st[0] - st[1]);
        let r = (d * d + st[2] * st[2]).sqrt();
        let (c2, s2) = if r > 0.0 {
            (d / r, st[2] / r)
        } else {
            (1.0, 0.0)
        };
        let (lo, hi, z) = (m - r, m + r, st[3]);
        let (s, zz) = if z <= lo {
            ([z, lo, hi], 0)
        } else if z <= hi {
            ([lo, z, hi], 1)
        } else {
            ([lo, hi, z], 2)
        };
        Principal { s, zz, c2, s2 }
    }

    /// The stress with principal values `s` (same slots) in the remembered directions.
    fn stress_with(&self, s: [f64; 3]) -> [f64; 4] {
        let (lo, hi) = match self.zz {
            0 => (s[1], s[2]),
            1 => (s[0], s[2]),
            _ => (s[0], s[1]),
        };
        let m = 0.5 * (hi + lo);
        let r = 0.5 * (hi - lo);
        [m + r * self.c2, m - r * self.c2, r * self.s2, s[self.zz]]
    }
}

/// Indices of the yield planes (see the module docs).
const S13: usize = 0;
const T3: usize = 1;
const S12: usize = 2;
const S23: usize = 3;
const T2: usize = 4;
const T1: usize = 5;

/// One yield plane `f = a . s - k` with flow direction `b` and its elastic image `D b`.
#[derive(Debug, Clone, Copy)]
struct Plane {
    a: [f64; 3],
    k: f64,
    b: [f64; 3],
    db: [f64; 3],
    tension: bool,
}

fn plane(a: [f64; 3], k: f64, b: [f64; 3], el: &MaterialConstants, tension: bool) -> Plane {
    let tr = b[0] + b[1] + b[2];
    let db = std::array::from_fn(|i| 2.0 * el.shear * b[i] + el.lambda * tr);
    Plane {
        a,
        k,
        b,
        db,
        tension,
    }
}

/// The six planes, indexed by `S13 .. T1`.
fn planes(st: &Strength, el: &MaterialConstants) -> [Plane; 6] {
    let (n, np) = (st.n_phi, st.n_psi);
    let k = 2.0 * st.cohesion * st.sqrt_n_phi;
    let t = st.tension_cutoff;
    let e = |i: usize| -> [f64; 3] { std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 }) };
    let tension = |i: usize| plane(e(i), t, e(i), el, true);
    let mut pl = [tension(2); 6];
    pl[S13] = plane([-1.0, 0.0, n], k, [-1.0, 0.0, np], el, false);
    pl[S12] = plane([-1.0, n, 0.0], k, [-1.0, np, 0.0], el, false);
    pl[S23] = plane([0.0, -1.0, n], k, [0.0, -1.0, np], el, false);
    pl[T3] = tension(2);
    pl[T2] = tension(1);
    pl[T1] = tension(0);
    pl
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Active sets to try, in order: 6 single planes, 15 pairs, 20 triples (`len` used).
const ACTIVE_SETS: [([usize; 3], usize); 41] = active_sets();

const fn active_sets() -> [([usize; 3], usize); 41] {
    let mut out = [([0; 3], 0); 41];
    let mut n = 0;
    let mut i = 0;
    while i < 6 {
        out[n] = ([i, 0, 0], 1);
        n += 1;
        i += 1;
    }
    i = 0;
    while i < 6 {
        let mut j = i + 1;
        while j < 6 {
            out[n] = ([i, j, 0], 2);
            n += 1;
            j += 1;
        }
        i += 1;
    }
    i = 0;
    while i < 6 {
        let mut j = i + 1;
        while j < 6 {
            let mut k = j + 1;
            while k < 6 {
                out[n] = ([i, j, k], 3);
                n += 1;
                k += 1;
            }
            j += 1;
        }
        i += 1;
    }
    assert!(n == 41);
    out
}

/// Stress tolerance [Pa] of one update (`1e-12` of the stress scale); a multiplier
/// counts as `>= 0` when its stress correction is above `-stress`.
#[derive(Debug, Clone, Copy)]
struct Tolerance {
    stress: f64,
}

impl Tolerance {
    fn new(st: &Strength, s: [f64; 3]) -> Self {
        let t = if st.tension_cutoff.is_finite() {
            st.tension_cutoff.abs()
        } else {
            0.0
        };
        let scale = s[0].abs().max(s[2].abs()) + st.cohesion + t;
        Tolerance {
            stress: 1e-12 * scale.max(f64::MIN_POSITIVE),
        }
    }
}

/// Outcome of a return: corrected ordered principal stresses and the multipliers
/// (zero for inactive planes).
#[derive(Debug, Clone, Copy)]
struct Return {
    s: [f64; 3],
    lambda: [f64; 6],
}

/// Solves `A x = r` for `m <= 3` unknowns by Gauss elimination with partial pivoting;
/// `None` when a pivot is negligible (dependent planes).
fn solve(mut a: [[f64; 3]; 3], mut r: [f64; 3], m: usize) -> Option<[f64; 3]> {
    let norm = a.iter().flatten().fold(0.0f64, |x, v| x.max(v.abs()));
    for col in 0..m {
        let p = (col..m).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if !(a[p][col].abs() > 1e-12 * norm) {
            return None;
        }
        a.swap(col, p);
        r.swap(col, p);
        for row in col + 1..m {
            let f = a[row][col] / a[col][col];
            for c in col..m {
                a[row][c] -= f * a[col][c];
            }
            r[row] -= f * r[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..m).rev() {
        let tail: f64 = (row + 1..m).map(|c| a[row][c] * x[c]).sum();
        x[row] = (r[row] - tail) / a[row][row];
    }
    Some(x)
}

/// Whether ordered principal stresses `s` satisfy every plane and the order.
fn admissible(pl: &[Plane; 6], s: &[f64; 3], cutoff: bool, tol: Tolerance) -> bool {
    let ordered = s[0] <= s[1] + tol.stress && s[1] <= s[2] + tol.stress;
    ordered
        && pl.iter().all(|p| {
            let scale = p.a.iter().fold(0.0f64, |x, v| x.max(v.abs()));
            (p.tension && !cutoff) || dot(&p.a, s) - p.k <= tol.stress * scale
        })
}

/// The return with planes `set[..m]` active, if it meets the Kuhn-Tucker conditions.
fn try_active(
    pl: &[Plane; 6],
    (set, m): ([usize; 3], usize),
    trial: [f64; 3],
    cutoff: bool,
    tol: Tolerance,
) -> Option<Return> {
    if !cutoff && set[..m].iter().any(|&j| pl[j].tension) {
        return None;
    }
    let mut a = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for (i, &pi) in set[..m].iter().enumerate() {
        r[i] = dot(&pl[pi].a, &trial) - pl[pi].k;
        for (j, &pj) in set[..m].iter().enumerate() {
            a[i][j] = dot(&pl[pi].a, &pl[pj].db);
        }
    }
    let x = solve(a, r, m)?;
    let mut out = Return {
        s: trial,
        lambda: [0.0; 6],
    };
    for (j, &pj) in set[..m].iter().enumerate() {
        let reach = pl[pj].db.iter().fold(0.0f64, |v, d| v.max(d.abs()));
        if !(x[j] * reach >= -tol.stress) {
            return None;
        }
        out.lambda[pj] = x[j].max(0.0);
        for i in 0..3 {
            out.s[i] -= x[j] * pl[pj].db[i];
        }
    }
    admissible(pl, &out.s, cutoff, tol).then_some(out)
}

/// The first admissible return over [`ACTIVE_SETS`].
fn return_map(pl: &[Plane; 6], trial: [f64; 3], cutoff: bool, tol: Tolerance) -> Option<Return> {
    ACTIVE_SETS
        .iter()
        .find_map(|&set| try_active(pl, set, trial, cutoff, tol))
}

/// `(d kappa, d tensile)`: plastic shear strain increment (deviatoric measure of the
/// shear planes' plastic strain) and plastic tensile strain increment.
fn plastic_increments(pl: &[Plane; 6], ret: &Return) -> (f64, f64) {
    let mut e = [0.0; 3];
    let mut tensile = 0.0;
    for (p, &l) in pl.iter().zip(&ret.lambda) {
        if p.tension {
            tensile += l;
        } else {
            for i in 0..3 {
                e[i] += l * p.b[i];
            }
        }
    }
    let m = (e[0] + e[1] + e[2]) / 3.0;
    let j = (e[0] - m).powi(2) + (e[1] - m).powi(2) + (e[2] - m).powi(2);
    ((0.5 * j).sqrt(), tensile)
}

/// Mohr-Coulomb stress update of one point: adds the elastic increment of `de` to the
/// (already rotated) `stress`, returns it to the yield surface if needed, and updates
/// the point's internal variables. No allocation; no trigonometry unless softening is
/// active and between its end points. Returns the state of this update ("yielding now"
/// beats "yielded in the past"). A non-finite trial stress is left as it is (reported
/// as `Shear`), for the caller's own checks to catch.
pub fn update_stress(
    params: &MohrCoulombConstants,
    stress: &mut [f64; 4],
    de: [f64; 3],
    point: &mut PointState,
) -> PlasticState {
    let ds = params.elastic.elastic_increment(de);
    for (s, d) in stress.iter_mut().zip(ds) {
        *s += d;
    }
    let strength = params.strength(point.plastic_shear_strain);
    let p = Principal::of(stress);
    let tol = Tolerance::new(&strength, p.s);
    let (fs, ft) = strength.yield_functions_principal(p.s);
    if fs <= tol.stress && ft <= tol.stress {
        return if point.yielded {
            PlasticState::YieldedInPast
        } else {
            PlasticState::Elastic
        };
    }
    let pl = planes(&strength, &params.elastic);
    let cutoff = strength.tension_cutoff.is_finite();
    let Some(ret) = return_map(&pl, p.s, cutoff, tol) else {
        debug_assert!(p.s.iter().any(|v| !v.is_finite()), "no admissible return");
        return PlasticState::Shear;
    };
    *stress = p.stress_with(ret.s);
    let (dk, dt) = plastic_increments(&pl, &ret);
    point.plastic_shear_strain += dk;
    point.plastic_tensile_strain += dt;
    point.yielded = true;
    if dt > 0.0 {
        PlasticState::Tension
    } else {
        PlasticState::Shear
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material_params::ElasticParams;

    const C: f64 = 1e4;

    fn rad(d: f64) -> f64 {
        d.to_radians()
    }

    fn params(phi: f64, psi: f64, cutoff: Option<f64>) -> MohrCoulombParams {
        MohrCoulombParams {
            elastic: ElasticParams {
                density: 2000.0,
                young: 1e7,
                poisson: 0.3,
            },
            cohesion: C,
            friction_angle: rad(phi),
            dilation_angle: rad(psi),
            tension_cutoff: cutoff,
            softening: None,
        }
    }

    fn consts(phi: f64, psi: f64, cutoff: Option<f64>) -> MohrCoulombConstants {
        let p = params(phi, psi, cutoff);
        p.validate().unwrap();
        p.constants()
    }

    /// Isotropic elastic map in principal axes, written independently of the module.
    fn d_apply(k: &MohrCoulombConstants, v: [f64; 3]) -> [f64; 3] {
        let (l, g) = (k.elastic.lambda, k.elastic.shear);
        let tr = v[0] + v[1] + v[2];
        [
            (l + 2.0 * g) * v[0] + l * (tr - v[0]),
            (l + 2.0 * g) * v[1] + l * (tr - v[1]),
            (l + 2.0 * g) * v[2] + l * (tr - v[2]),
        ]
    }

    /// Gradient of the brief's `g = (s3 - s1)/2 + (s1 + s3)/2 sin(psi)` in `(s1, s2, s3)`.
    fn dg_shear(psi: f64) -> [f64; 3] {
        [-(1.0 - psi.sin()) / 2.0, 0.0, (1.0 + psi.sin()) / 2.0]
    }

    fn add(a: [f64; 3], b: [f64; 3], f: f64) -> [f64; 3] {
        [a[0] + f * b[0], a[1] + f * b[1], a[2] + f * b[2]]
    }

    /// A stress with in-plane principal values `lo <= hi` (the larger at angle `beta`
    /// from x) and `szz`.
    fn from_principal(lo: f64, hi: f64, szz: f64, beta: f64) -> [f64; 4] {
        let (m, r) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let (s2, c2) = (2.0 * beta).sin_cos();
        [m + r * c2, m - r * c2, r * s2, szz]
    }

    /// Active rotation of a stress tensor by `beta` in the plane.
    fn rotate(s: [f64; 4], beta: f64) -> [f64; 4] {
        let (sn, cs) = beta.sin_cos();
        [
            cs * cs * s[0] - 2.0 * cs * sn * s[2] + sn * sn * s[1],
            sn * sn * s[0] + 2.0 * cs * sn * s[2] + cs * cs * s[1],
            cs * sn * (s[0] - s[1]) + (cs * cs - sn * sn) * s[2],
            s[3],
        ]
    }

    fn rotate_strain(de: [f64; 3], beta: f64) -> [f64; 3] {
        let r = rotate([de[0], de[1], 0.5 * de[2], 0.0], beta);
        [r[0], r[1], 2.0 * r[2]]
    }

    /// Update of a trial stress given directly (zero strain increment).
    fn ret(k: &MohrCoulombConstants, trial: [f64; 4]) -> ([f64; 4], PlasticState, PointState) {
        let mut s = trial;
        let mut pt = PointState::default();
        let st = update_stress(k, &mut s, [0.0; 3], &mut pt);
        (s, st, pt)
    }

    fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
        assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
    }

    fn assert_ordered_inside(k: &MohrCoulombConstants, s: &[f64; 4], tol: f64) {
        let (fs, ft) = yield_functions(k, s);
        assert!(
            fs <= tol && ft <= tol,
            "outside after return: f_s {fs}, f_t {ft}"
        );
    }

    #[test]
    fn small_increment_inside_is_exactly_elastic() {
        let k = consts(30.0, 10.0, None);
        let s0 = [-30e3, -20e3, 2e3, -25e3];
        let de = [-1e-5, 2e-5, 3e-5];
        let mut s = s0;
        let mut pt = PointState::default();
        let st = update_stress(&k, &mut s, de, &mut pt);
        let ds = k.elastic.elastic_increment(de);
        assert_eq!(st, PlasticState::Elastic);
        for i in 0..4 {
            assert_eq!(s[i], s0[i] + ds[i]);
        }
        assert_eq!(pt, PointState::default());
    }

    #[test]
    fn shear_return_follows_the_dilation_angle() {
        for psi in [0.0, 15.0, 30.0] {
            let k = consts(30.0, psi, None);
            // In-plane (-83.1, -6.9) kPa at 20 deg, szz = -30 kPa intermediate: f_s ~ +7 kPa.
            let trial = from_principal(-83.08e3, -6.92e3, -30e3, rad(20.0));
            let (s, st, pt) = ret(&k, trial);
            assert_eq!(st, PlasticState::Shear, "psi {psi}");
            let (fs, ft) = yield_functions(&k, &s);
            assert!(fs.abs() <= 1e-10 * C, "psi {psi}: f_s {fs}");
            assert!(ft <= 0.0);
            let (p0, p1) = (principal_stresses(&trial), principal_stresses(&s));
            assert!(p1[0] < p1[1] && p1[1] < p1[2], "order {p1:?}");
            assert_eq!(s[3], p1[1], "szz stays the intermediate principal stress");
            // Principal directions are kept: the in-plane deviators are parallel.
            let cross = trial[2] * (s[0] - s[1]) - s[2] * (trial[0] - trial[1]);
            assert!(cross.abs() <= 1e-10 * trial[2].abs() * (s[0] - s[1]).abs());
            // Correction parallel to D dg/dsigma (g with psi), pointing inwards.
            let corr = [p0[0] - p1[0], p0[1] - p1[1], p0[2] - p1[2]];
            let dir = d_apply(&k, dg_shear(rad(psi)));
            let n = |v: [f64; 3]| dot(&v, &v).sqrt();
            let cr = [
                corr[1] * dir[2] - corr[2] * dir[1],
                corr[2] * dir[0] - corr[0] * dir[2],
                corr[0] * dir[1] - corr[1] * dir[0],
            ];
            assert!(n(cr) <= 1e-10 * n(corr) * n(dir), "psi {psi}: not parallel");
            assert!(dot(&corr, &dir) > 0.0);
            let dmean = (corr[0] + corr[1] + corr[2]) / 3.0;
            if psi == 0.0 {
                // No dilation: no plastic volume change, so the mean stress is unchanged.
                assert!(dmean.abs() <= 1e-10 * n(corr), "psi 0: dmean {dmean}");
            } else {
                assert!(
                    dmean > 1e-3 * n(corr),
                    "psi {psi}: dilation lowers the mean stress"
                );
            }
            assert!(pt.plastic_shear_strain > 0.0 && pt.plastic_tensile_strain == 0.0);
        }
    }

    #[test]
    fn face_return_recovers_the_multiplier_as_plastic_shear_strain() {
        // Trial = point on the face + lambda D dg (psi = 0, dg = (-1, 0, 1) lambda).
        let k = consts(30.0, 0.0, None);
        let st = &k.initial;
        let s3 = -10e3;
        let on = [st.n_phi * s3 - 2.0 * C * st.sqrt_n_phi, -30e3, s3];
        let lambda = 2e-4;
        let trial_p = add(on, d_apply(&k, [-1.0, 0.0, 1.0]), lambda);
        let (s, state, pt) = ret(&k, from_principal(trial_p[0], trial_p[2], trial_p[1], 0.3));
        assert_eq!(state, PlasticState::Shear);
        let p = principal_stresses(&s);
        for i in 0..3 {
            assert_close(p[i], on[i], 1e-10 * C, "face point");
        }
        assert_close(pt.plastic_shear_strain, lambda, 1e-12, "kappa");
    }

    #[test]
    fn tension_return_hits_the_cutoff() {
        let t = 5e3;
        let k = consts(30.0, 10.0, Some(t));
        let trial = [-10e3, 8e3, 0.0, 0.0];
        let (s, st, pt) = ret(&k, trial);
        assert_eq!(st, PlasticState::Tension);
        assert_eq!(s[1], t, "s3 = sigma_t exactly");
        let (l, g) = (k.elastic.lambda, k.elastic.shear);
        let shift = (trial[1] - t) * l / (l + 2.0 * g);
        assert_close(s[0], trial[0] - shift, 1e-9, "s1");
        assert_close(s[3], trial[3] - shift, 1e-9, "szz");
        assert_eq!(s[2], 0.0);
        let (fs, _) = yield_functions(&k, &s);
        assert!(fs < 0.0);
        assert_close(
            pt.plastic_tensile_strain,
            (trial[1] - t) / (l + 2.0 * g),
            1e-15,
            "et",
        );
        assert_eq!(pt.plastic_shear_strain, 0.0);
    }

    #[test]
    fn strong_tension_returns_to_the_apex() {
        for cutoff in [Some(5e3), None] {
            let k = consts(30.0, 20.0, cutoff);
            let t = k.initial.tension_cutoff;
            let trial = [40e3, 42e3, 1e3, 41e3];
            let (s, st, pt) = ret(&k, trial);
            assert_eq!(st, PlasticState::Tension);
            for (i, v) in principal_stresses(&s).iter().enumerate() {
                assert_close(*v, t, 1e-10 * C, &format!("apex s{}", i + 1));
            }
            assert_close(s[2], 0.0, 1e-10 * C, "no shear at the apex");
            assert_ordered_inside(&k, &s, 1e-10 * C);
            assert!(pt.plastic_tensile_strain > 0.0);
        }
    }

    #[test]
    fn corner_return_is_exact_and_inside_both_surfaces() {
        // Trial = corner (s1 = sigma_P, s3 = sigma_t) + positive shear and tension flows.
        let (t, psi) = (5e3, rad(10.0));
        let k = consts(30.0, 10.0, Some(t));
        let st = &k.initial;
        let sigma_p = t * st.n_phi - 2.0 * C * st.sqrt_n_phi;
        let corner = [sigma_p, -5e3, t];
        let trial_p = add(
            add(corner, d_apply(&k, dg_shear(psi)), 2e-3),
            d_apply(&k, [0.0, 0.0, 1.0]),
            1e-3,
        );
        assert!(trial_p[0] < trial_p[1] && trial_p[1] < trial_p[2]);
        let trial = from_principal(trial_p[0], trial_p[2], trial_p[1], rad(-35.0));
        let (s, state, pt) = ret(&k, trial);
        assert_eq!(state, PlasticState::Tension);
        let p = principal_stresses(&s);
        for i in 0..3 {
            assert_close(p[i], corner[i], 1e-10 * C, "corner");
        }
        let (fs, ft) = yield_functions(&k, &s);
        assert!(fs.abs() <= 1e-10 * C && ft.abs() <= 1e-10 * C);
        assert_close(pt.plastic_tensile_strain, 1e-3, 1e-12, "tension multiplier");
        assert!(pt.plastic_shear_strain > 0.0);
    }

    #[test]
    fn corner_region_is_bounded_by_the_return_directions_not_flac_diagonal() {
        // FLAC's h = s3 - sigma_t + alpha_P (s1 - sigma_P) > 0 picks the tension return
        // for this trial, which would leave it outside the shear surface.
        let t = 8e3;
        let k = consts(30.0, 10.0, Some(t));
        let st = &k.initial;
        let trial = [-10e3, 0.0, 12e3];
        let sigma_p = t * st.n_phi - 2.0 * C * st.sqrt_n_phi;
        let alpha_p = (1.0 + st.n_phi * st.n_phi).sqrt() + st.n_phi;
        let h = trial[2] - t + alpha_p * (trial[0] - sigma_p);
        assert!(h > 0.0);
        let (l, g) = (k.elastic.lambda, k.elastic.shear);
        let flac = [trial[0] - (trial[2] - t) * l / (l + 2.0 * g), 0.0, t];
        assert!(st.yield_functions_principal(flac).0 > 0.01 * C);
        assert_eq!(active_set(&k, trial), vec![S13, T3]);
        let (s, state, _) = ret(&k, [trial[0], trial[2], 0.0, trial[1]]);
        assert_eq!(state, PlasticState::Tension);
        let (fs, ft) = yield_functions(&k, &s);
        assert!(fs.abs() <= 1e-10 * C && ft.abs() <= 1e-10 * C, "{fs} {ft}");
    }

    /// The plain one-plane (S13) return of ordered principal stresses, computed independently.
    fn plain_shear_return(k: &MohrCoulombConstants, s: [f64; 3], psi: f64) -> [f64; 3] {
        let st = &k.initial;
        let f =
            |s: [f64; 3]| 0.5 * (s[2] - s[0]) + 0.5 * (s[0] + s[2]) * st.sin_phi - C * st.cos_phi;
        let a = [-(1.0 - st.sin_phi) / 2.0, 0.0, (1.0 + st.sin_phi) / 2.0];
        let db = d_apply(k, dg_shear(psi));
        add(s, db, -f(s) / dot(&a, &db))
    }

    #[test]
    fn edge_returns_keep_the_principal_order() {
        let psi = rad(30.0);
        let k = consts(30.0, 30.0, None);
        let st = &k.initial;
        let kk = 2.0 * C * st.sqrt_n_phi;
        let np = st.n_psi;
        // Extension edge s2 = s3 (szz is s2) and compression edge s1 = s2 (szz is s1).
        let x = -20e3;
        let ext = [st.n_phi * x - kk, x, x];
        let comp = [st.n_phi * x - kk, st.n_phi * x - kk, x];
        let cases = [
            (ext, [-1.0, 0.0, np], [-1.0, np, 0.0], 1usize),
            (comp, [-1.0, 0.0, np], [0.0, -1.0, np], 0usize),
        ];
        for (edge, b1, b2, zz) in cases {
            let trial_p = add(add(edge, d_apply(&k, b1), 1e-3), d_apply(&k, b2), 2e-4);
            assert!(trial_p[0] < trial_p[1] && trial_p[1] < trial_p[2]);
            let plain = plain_shear_return(&k, trial_p, psi);
            assert!(
                !(plain[0] <= plain[1] && plain[1] <= plain[2]),
                "the plain return must swap the order here: {plain:?}"
            );
            let (lo, hi) = if zz == 1 {
                (trial_p[0], trial_p[2])
            } else {
                (trial_p[1], trial_p[2])
            };
            let trial = from_principal(lo, hi, trial_p[zz], rad(55.0));
            let (s, state, _) = ret(&k, trial);
            assert_eq!(state, PlasticState::Shear);
            let p = principal_stresses(&s);
            for i in 0..3 {
                assert_close(p[i], edge[i], 1e-10 * C, "edge point");
            }
            let (fs, _) = yield_functions(&k, &s);
            assert!(fs.abs() <= 1e-10 * C, "f_s {fs}");
            assert!(p[0] <= p[1] + 1e-10 * C && p[1] <= p[2] + 1e-10 * C);
        }
    }

    /// The active set `return_map` picks for ordered principal trial stresses.
    fn active_set(k: &MohrCoulombConstants, trial: [f64; 3]) -> Vec<usize> {
        let st = &k.initial;
        let tol = Tolerance::new(st, trial);
        let pl = planes(st, &k.elastic);
        let cutoff = st.tension_cutoff.is_finite();
        let (set, m) = ACTIVE_SETS
            .into_iter()
            .find(|&set| try_active(&pl, set, trial, cutoff, tol).is_some())
            .unwrap();
        set[..m].to_vec()
    }

    #[test]
    fn update_is_invariant_under_in_plane_rotation() {
        let t = 8e3;
        let k = consts(30.0, 10.0, Some(t));
        let st = &k.initial;
        let (n, np, kk) = (st.n_phi, st.n_psi, 2.0 * C * st.sqrt_n_phi);
        let db = |b: [f64; 3]| d_apply(&k, b);
        let x = -20e3;
        let sp = t * n - kk;
        let trials = [
            (
                add([n * x - kk, -30e3, x], db([-1.0, 0.0, np]), 2e-4),
                vec![S13],
            ),
            (
                add(
                    add([n * x - kk, x, x], db([-1.0, 0.0, np]), 1e-3),
                    db([-1.0, np, 0.0]),
                    2e-4,
                ),
                vec![S13, S12],
            ),
            (
                add(
                    add([n * x - kk, n * x - kk, x], db([-1.0, 0.0, np]), 1e-3),
                    db([0.0, -1.0, np]),
                    2e-4,
                ),
                vec![S13, S23],
            ),
            ([-5e3, 0.0, 12e3], vec![T3]),
            ([18e3, 24e3, 35e3], vec![T3, T2]),
            (
                add(
                    add([sp, -5e3, t], db([-1.0, 0.0, np]), 1e-3),
                    db([0.0, 0.0, 1.0]),
                    1e-3,
                ),
                vec![S13, T3],
            ),
            ([40e3, 41e3, 42e3], vec![T3, T2, T1]),
        ];
        let de = [-1e-3, 2e-3, 5e-4];
        let ds = k.elastic.elastic_increment(de);
        for (p, expected) in trials {
            assert_eq!(active_set(&k, p), expected, "trial {p:?}");
            for zz in 0..3 {
                let (lo, hi) = match zz {
                    0 => (p[1], p[2]),
                    1 => (p[0], p[2]),
                    _ => (p[0], p[1]),
                };
                let trial = from_principal(lo, hi, p[zz], 0.4);
                let s0: [f64; 4] = std::array::from_fn(|i| trial[i] - ds[i]);
                let mut s_ref = s0;
                let mut pt_ref = PointState::default();
                let st_ref = update_stress(&k, &mut s_ref, de, &mut pt_ref);
                assert_ne!(st_ref, PlasticState::Elastic);
                for beta in [0.3, 1.2, -2.0] {
                    let mut s = rotate(s0, beta);
                    let mut pt = PointState::default();
                    let st = update_stress(&k, &mut s, rotate_strain(de, beta), &mut pt);
                    let back = rotate(s, -beta);
                    assert_eq!(st, st_ref);
                    for i in 0..4 {
                        assert_close(back[i], s_ref[i], 1e-10 * 5e4, "rotated result");
                    }
                    let (a, b) = (pt.plastic_shear_strain, pt_ref.plastic_shear_strain);
                    assert_close(a, b, 1e-13, "kappa");
                }
            }
        }
    }

    /// Plane-strain compression: `dexx` prescribed, `deyy` found so that `syy = -p`.
    /// Returns the history of `sxx` and the final point state.
    fn drive(k: &MohrCoulombConstants, p: f64, dexx: f64, steps: usize) -> (Vec<f64>, PointState) {
        let mut s = [-p, -p, 0.0, -p];
        let mut pt = PointState::default();
        let mut out = Vec::with_capacity(steps);
        let (l, g) = (k.elastic.lambda, k.elastic.shear);
        for _ in 0..steps {
            let resid = |deyy: f64| {
                let (mut s1, mut p1) = (s, pt);
                update_stress(k, &mut s1, [dexx, deyy, 0.0], &mut p1);
                (s1[1] + p, s1, p1)
            };
            let mut x0 = -l / (l + 2.0 * g) * dexx;
            let mut x1 = x0 + 1e-3 * dexx.abs();
            let (mut r0, _, _) = resid(x0);
            let mut best = resid(x1);
            for _ in 0..50 {
                if best.0.abs() <= 1e-9 * (p + C) || best.0 == r0 {
                    break;
                }
                let x2 = x1 - best.0 * (x1 - x0) / (best.0 - r0);
                (x0, r0, x1) = (x1, best.0, x2);
                best = resid(x1);
            }
            assert!(
                best.0.abs() <= 1e-6 * (p + C),
                "lateral iteration: {}",
                best.0
            );
            (s, pt) = (best.1, best.2);
            out.push(s[0]);
        }
        (out, pt)
    }

    #[test]
    fn plane_strain_compression_reaches_the_mohr_coulomb_peak() {
        for (psi, p) in [(0.0, 0.0), (15.0, 0.0), (0.0, 50e3), (30.0, 50e3)] {
            let k = consts(30.0, psi, None);
            let st = &k.initial;
            let peak = p * st.n_phi + 2.0 * C * st.sqrt_n_phi;
            if p == 0.0 {
                let phi = rad(30.0);
                assert_close(
                    peak,
                    2.0 * C * phi.cos() / (1.0 - phi.sin()),
                    1e-6,
                    "p = 0 form",
                );
            }
            let (sxx, pt) = drive(&k, p, -5e-5, 600);
            let max = sxx.iter().fold(0.0f64, |m, v| m.max(-v));
            assert!(
                (max - peak).abs() <= 1e-3 * peak,
                "psi {psi} p {p}: {max} vs {peak}"
            );
            assert!(
                (-sxx.last().unwrap() - peak).abs() <= 1e-3 * peak,
                "plateau"
            );
            assert!(pt.plastic_shear_strain > 1e-3, "the point yielded");
        }
    }

    #[test]
    fn cohesion_softens_linearly_with_plastic_shear_strain() {
        let mut prm = params(30.0, 0.0, None);
        let (cr, kr) = (2e3, 0.01);
        prm.softening = Some(Softening {
            cohesion_residual: cr,
            friction_angle_residual: rad(30.0),
            tension_cutoff_residual: None,
            plastic_strain_residual: kr,
        });
        prm.validate().unwrap();
        let k = prm.constants();
        for r in [0.0, 0.25, 0.5, 1.0, 2.0] {
            let c = k.strength(r * kr).cohesion;
            assert_close(c, C + (cr - C) * r.min(1.0), 1e-9, "c(kappa)");
        }
        let n = k.initial.sqrt_n_phi;
        let t_half = k.strength(0.5 * kr).tension_cutoff;
        assert_close(
            t_half,
            0.5 * (C + cr) / rad(30.0).tan(),
            1e-6,
            "sigma_t(kappa)",
        );
        // Drive until kappa is about half the residual strain: the stress sits on the
        // surface of c(kappa), well inside the initial one.
        let mut s = [0.0; 4];
        let mut pt = PointState::default();
        let (l, g) = (k.elastic.lambda, k.elastic.shear);
        let mut checked = false;
        for _ in 0..20000 {
            // Uniaxial-strain-free path: dsyy = 0 elastically (deyy from the elastic ratio).
            let de = [-3e-6, l / (l + 2.0 * g) * 3e-6, 0.0];
            update_stress(&k, &mut s, de, &mut pt);
            if !checked && pt.plastic_shear_strain >= 0.5 * kr {
                let (fs, _) = k.strength(pt.plastic_shear_strain).yield_functions(&s);
                assert!(fs.abs() <= 1e-3 * C, "on the softened surface: {fs}");
                let (f0, _) = yield_functions(&k, &s);
                assert!(f0 < -0.3 * C, "inside the initial surface: {f0}");
                checked = true;
            }
        }
        assert!(
            checked && pt.plastic_shear_strain > kr,
            "kappa {}",
            pt.plastic_shear_strain
        );
        let (fs, _) = k.strength(pt.plastic_shear_strain).yield_functions(&s);
        assert!(fs.abs() <= 1e-9 * C, "residual surface: {fs}");
        let p = principal_stresses(&s);
        let (fs_r, _) =
            Strength::new(cr, rad(30.0).sin_cos(), 0.0, f64::INFINITY).yield_functions_principal(p);
        assert!(fs_r.abs() <= 1e-9 * C);
        assert!(n > 1.0);
    }

    #[test]
    fn validation_messages_name_the_problem() {
        let bad = |f: &dyn Fn(&mut MohrCoulombParams)| {
            let mut p = params(30.0, 10.0, None);
            f(&mut p);
            p.validate().unwrap_err()
        };
        assert_eq!(
            bad(&|p| p.dilation_angle = rad(40.0)),
            "dilation_angle: psi (40 deg) must not exceed phi (30 deg)"
        );
        let e = bad(&|p| p.tension_cutoff = Some(20e3));
        assert!(
            e.contains("tension_cutoff (20000 Pa) must not exceed c / tan(phi)"),
            "{e}"
        );
        assert!(bad(&|p| p.cohesion = -1.0).contains("cohesion must be >= 0"));
        assert!(bad(&|p| p.friction_angle = rad(90.0)).contains("[0, 90) deg (got 90 deg)"));
        let e = bad(&|p| {
            p.friction_angle = 0.0;
            p.dilation_angle = 0.0;
            p.cohesion = 0.0
        });
        assert!(e.contains("> 0 Pa when phi = 0"), "{e}");
        assert!(bad(&|p| p.elastic.poisson = 0.5).contains("poisson"));
        let soft = Softening {
            cohesion_residual: 1e3,
            friction_angle_residual: rad(25.0),
            tension_cutoff_residual: None,
            plastic_strain_residual: 0.0,
        };
        assert!(bad(&|p| p.softening = Some(soft)).contains("plastic_strain_residual"));
        let e = bad(&|p| {
            p.softening = Some(Softening {
                friction_angle_residual: 0.0,
                plastic_strain_residual: 0.1,
                ..soft
            })
        });
        assert!(e.contains("both be finite"), "{e}");
        // Tresca without a cut-off is fine and never returns in tension.
        let mut p = params(0.0, 0.0, None);
        p.validate().unwrap();
        p.tension_cutoff = Some(1e6);
        p.validate().unwrap();
        let k = params(0.0, 0.0, None).constants();
        let (s, st, _) = ret(&k, [1e6, 1.01e6, 0.0, 1.0e6]);
        assert_eq!(st, PlasticState::Elastic);
        assert_eq!(s, [1e6, 1.01e6, 0.0, 1.0e6]);
        let (_, st, _) = ret(&k, [1e6, 1.03e6, 0.0, 1.0e6]);
        assert_eq!(st, PlasticState::Shear);
    }

    #[test]
    fn yielded_in_past_after_unloading() {
        let k = consts(30.0, 0.0, None);
        let mut s = [-80e3, -10e3, 0.0, -30e3];
        let mut pt = PointState::default();
        assert_eq!(
            update_stress(&k, &mut s, [0.0; 3], &mut pt),
            PlasticState::Shear
        );
        let st = update_stress(&k, &mut s, [1e-5, -1e-5, 0.0], &mut pt);
        assert_eq!(st, PlasticState::YieldedInPast);
        assert_eq!(st as u8, 3);
    }

    /// Tiny deterministic generator for the randomised check.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn random_trials_have_one_return_inside_the_surfaces() {
        let mut rng = Lcg(12345);
        let mut regions = [0usize; 4];
        let mut sizes = [0usize; 3];
        let mut kinds = [false; 64];
        for case in 0..4000 {
            let phi = if case % 10 == 0 {
                0.0
            } else {
                45.0 * rng.next()
            };
            let psi = phi * rng.next();
            let mut prm = params(phi, psi, None);
            prm.elastic.poisson = 0.45 * rng.next();
            if case % 3 != 0 {
                let max = if phi > 0.0 {
                    C / rad(phi).tan()
                } else {
                    3.0 * C
                };
                prm.tension_cutoff = Some(max * rng.next());
            }
            prm.validate().unwrap();
            let k = prm.constants();
            let trial: [f64; 4] = std::array::from_fn(|_| 1e5 * (rng.next() - 0.7));
            // Every active set that meets the Kuhn-Tucker conditions gives the same stress.
            let st = k.initial;
            let p = Principal::of(&trial);
            let tol = Tolerance::new(&st, p.s);
            let pl = planes(&st, &k.elastic);
            let cutoff = st.tension_cutoff.is_finite();
            let (fs, ft) = st.yield_functions_principal(p.s);
            let (s, state, _) = ret(&k, trial);
            regions[state as usize] += 1;
            if fs <= tol.stress && ft <= tol.stress {
                assert_eq!(s, trial);
                continue;
            }
            let first = return_map(&pl, p.s, cutoff, tol).expect("a return exists");
            let set = active_set(&k, p.s);
            sizes[set.len() - 1] += 1;
            kinds[set.iter().fold(0, |m, &j| m | 1 << j)] = true;
            for set in ACTIVE_SETS {
                if let Some(r) = try_active(&pl, set, p.s, cutoff, tol) {
                    for i in 0..3 {
                        assert_close(r.s[i], first.s[i], 1e-7 * 1e5, "unique return");
                    }
                }
            }
            let scale = 1e-10 * (1e5 + C);
            assert_ordered_inside(&k, &s, scale);
            let q = principal_stresses(&s);
            for i in 0..3 {
                assert_close(q[i], first.s[i], scale, "write-back");
            }
        }
        assert!(
            regions[..3].iter().all(|&n| n > 100),
            "coverage {regions:?}"
        );
        // Faces, edges (S13+S12, S13+S23, T3+T2), the shear-tension corner and vertices.
        assert!(sizes.iter().all(|&n| n > 20), "active-set sizes {sizes:?}");
        for set in [
            [S13, S13],
            [T3, T3],
            [S13, S12],
            [S13, S23],
            [S13, T3],
            [T3, T2],
        ] {
            assert!(
                kinds[(1 << set[0]) | (1 << set[1])],
                "set {set:?} never used"
            );
        }
    }
}
