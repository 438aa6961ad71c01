//! The materials' parameters as the user gives them, with their checks (the errors name
//! the bad value and its admissible range). A leaf module (it imports nothing of the
//! crate): the constitutive models ([`crate::material`], [`crate::mohr_coulomb`]) build
//! their constants from these types.

/// Linear elastic, isotropic parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticParams {
    /// Mass density [kg/m^3].
    pub density: f64,
    /// Young's modulus [Pa].
    pub young: f64,
    /// Poisson's ratio [-], in (-1, 0.5).
    pub poisson: f64,
}

impl ElasticParams {
    /// Checks the values; the message names the bad value and the admissible range.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.density > 0.0 && self.density.is_finite()) {
            return Err(format!("density must be > 0 kg/m^3 (got {})", self.density));
        }
        if !(self.young > 0.0 && self.young.is_finite()) {
            return Err(format!("young must be > 0 Pa (got {})", self.young));
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(format!(
                "poisson must lie in (-1, 0.5) (got {})",
                self.poisson
            ));
        }
        Ok(())
    }

    /// Shear modulus `G = E / (2 (1 + nu))` [Pa].
    pub fn shear_modulus(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }

    /// Bulk modulus `K = E / (3 (1 - 2 nu))` [Pa].
    pub fn bulk_modulus(&self) -> f64 {
        self.young / (3.0 * (1.0 - 2.0 * self.poisson))
    }

    /// Lamé's first parameter `lambda = K - 2G/3` [Pa].
    pub fn lame_lambda(&self) -> f64 {
        self.bulk_modulus() - 2.0 / 3.0 * self.shear_modulus()
    }

    /// Constrained (P-wave) modulus `M = K + 4G/3 = E (1-nu) / ((1+nu)(1-2nu))` [Pa].
    pub fn p_wave_modulus(&self) -> f64 {
        self.bulk_modulus() + 4.0 / 3.0 * self.shear_modulus()
    }

    /// Plane-strain P-wave speed `sqrt(M / rho)` [m/s].
    pub fn p_wave_speed(&self) -> f64 {
        (self.p_wave_modulus() / self.density).sqrt()
    }
}

/// Linear softening (or hardening) of the strength with the plastic shear strain `kappa`:
/// each property goes linearly from its initial value at `kappa = 0` to its residual
/// value at `kappa = plastic_strain_residual`, and stays there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Softening {
    /// Residual cohesion [Pa], `>= 0`.
    pub cohesion_residual: f64,
    /// Residual friction angle [rad], in `[0, pi/2)`.
    pub friction_angle_residual: f64,
    /// Residual tension cut-off [Pa]; `None`: `cohesion_residual / tan(friction_angle_residual)`
    /// (no cut-off when that angle is 0, which needs the initial cut-off absent too).
    pub tension_cutoff_residual: Option<f64>,
    /// Plastic shear strain [-] at which the residual values are reached, `> 0`.
    pub plastic_strain_residual: f64,
}

/// Mohr-Coulomb parameters as the user gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MohrCoulombParams {
    /// Elastic part (density [kg/m^3], Young's modulus [Pa], Poisson's ratio [-]).
    pub elastic: ElasticParams,
    /// Cohesion `c` [Pa], `>= 0` (`> 0` when `phi = 0`).
    pub cohesion: f64,
    /// Friction angle `phi` [rad], in `[0, pi/2)`.
    pub friction_angle: f64,
    /// Dilation angle `psi` [rad], in `[0, phi]` (`psi = phi`: associated flow).
    pub dilation_angle: f64,
    /// Tension cut-off `sigma_t` [Pa], in `[0, c / tan(phi)]`. `None`: the maximum
    /// `c / tan(phi)` (the apex of the Mohr-Coulomb pyramid); for `phi = 0` (Tresca)
    /// `None` means no cut-off at all.
    pub tension_cutoff: Option<f64>,
    /// Optional linear softening; `None`: perfectly plastic.
    pub softening: Option<Softening>,
}

/// Angle in degrees for messages, without trailing zeros ("30", "27.5").
fn deg(x: f64) -> String {
    let s = format!("{:.3}", x.to_degrees());
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The largest admissible cut-off `c / tan(phi)` [Pa] (infinite for `phi = 0`).
pub(crate) fn max_cutoff(c: f64, phi: f64) -> f64 {
    if phi > 0.0 {
        c / phi.tan()
    } else {
        f64::INFINITY
    }
}

/// Checks one strength set (initial or residual); `tag` is "" or "_residual".
fn check_strength(c: f64, phi: f64, t: Option<f64>, tag: &str) -> Result<(), String> {
    if !(c >= 0.0 && c.is_finite()) {
        return Err(format!("cohesion{tag} must be >= 0 Pa (got {c})"));
    }
    if !(0.0..std::f64::consts::FRAC_PI_2).contains(&phi) {
        return Err(format!(
            "friction_angle{tag} phi must lie in [0, 90) deg (got {} deg)",
            deg(phi)
        ));
    }
    if phi == 0.0 && c <= 0.0 {
        return Err(format!(
            "cohesion{tag} must be > 0 Pa when phi = 0 (no strength at all)"
        ));
    }
    if let Some(t) = t {
        let max = max_cutoff(c, phi);
        if !(t >= 0.0 && t.is_finite()) {
            return Err(format!("tension_cutoff{tag} must be >= 0 Pa (got {t})"));
        }
        if t > max * (1.0 + 1e-12) {
            return Err(format!(
                "tension_cutoff{tag} ({t} Pa) must not exceed c / tan(phi) = {max} Pa"
            ));
        }
    }
    Ok(())
}

impl MohrCoulombParams {
    /// Checks the values; the message names the bad value and the admissible range.
    pub fn validate(&self) -> Result<(), String> {
        self.elastic.validate()?;
        let (c, phi, psi) = (self.cohesion, self.friction_angle, self.dilation_angle);
        check_strength(c, phi, self.tension_cutoff, "")?;
        if !(psi >= 0.0) {
            return Err(format!(
                "dilation_angle psi must be >= 0 (got {} deg)",
                deg(psi)
            ));
        }
        if psi > phi {
            return Err(format!(
                "dilation_angle: psi ({} deg) must not exceed phi ({} deg)",
                deg(psi),
                deg(phi)
            ));
        }
        if let Some(s) = &self.softening {
            let (cr, phir) = (s.cohesion_residual, s.friction_angle_residual);
            check_strength(cr, phir, s.tension_cutoff_residual, "_residual")?;
            if !(s.plastic_strain_residual > 0.0 && s.plastic_strain_residual.is_finite()) {
                return Err(format!(
                    "plastic_strain_residual must be > 0 (got {})",
                    s.plastic_strain_residual
                ));
            }
            let t0 = self.tension_cutoff.unwrap_or(max_cutoff(c, phi));
            let t1 = s.tension_cutoff_residual.unwrap_or(max_cutoff(cr, phir));
            if t0.is_finite() != t1.is_finite() {
                return Err(
                    "tension_cutoff and tension_cutoff_residual must both be finite \
                            or both absent (give them explicitly when a friction angle is 0)"
                        .to_string(),
                );
            }
        }
        Ok(())
    }
}
