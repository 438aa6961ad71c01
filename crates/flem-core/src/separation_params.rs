//! The separation criterion of a material as the user gives it ([`SeparationParams`]) and
//! how a failed point splits ([`SeparationMode`]); what the values mean is in
//! [`crate::separation`]. A leaf module (it imports nothing of the crate), so that the
//! model can hold these values without depending on the check that reads them.

/// Default relative tolerance of the trigger.
pub const DEFAULT_TOLERANCE: f64 = 1e-3;

/// How a failed point splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeparationMode {
    /// Every element node becomes independent (the paper).
    #[default]
    Full,
    /// Two groups, split along the failure plane.
    Plane,
}

/// What makes a point fail in shear (the tension cut-off is always eq. 4's, on the
/// averaged nodal stress).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SeparationTrigger {
    /// Eq. 4: the averaged nodal stress reaches the Mohr-Coulomb criterion (the paper).
    #[default]
    Stress,
    /// Completed softening: an element corner at the point has reached this plastic
    /// shear strain [-] (by default the softening's residual strain, where only friction
    /// is left), see [`crate::separation`], "Softening trigger".
    Softening {
        /// Plastic shear strain of a corner at which its point separates, > 0.
        critical_strain: f64,
    },
}

/// The separation criterion of a material (see [`crate::separation`], "Criterion").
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
    /// What decides a shear failure.
    pub trigger: SeparationTrigger,
}

impl Default for SeparationParams {
    fn default() -> Self {
        SeparationParams {
            cohesion: None,
            friction: None,
            tension: None,
            tolerance: DEFAULT_TOLERANCE,
            mode: SeparationMode::Full,
            trigger: SeparationTrigger::Stress,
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
        if let SeparationTrigger::Softening { critical_strain } = self.trigger {
            if !(critical_strain > 0.0 && critical_strain.is_finite()) {
                return Err(format!(
                    "separation critical_strain must be > 0 (got {critical_strain})"
                ));
            }
        }
        Ok(())
    }

    /// Checks that the values give an elastic material a strength to separate at: a
    /// `cohesion` (with an optional `friction` and `tension`), or a `tension` alone (a
    /// tension cut-off with no shear failure). An elastic element has no strength of its
    /// own to fall back on, and a friction angle without a cohesion would make every
    /// tensile point fail (a cohesionless bond), which is rarely what was meant; write
    /// `cohesion = 0` for that.
    pub fn validate_elastic(&self) -> std::result::Result<(), String> {
        self.validate()?;
        if matches!(self.trigger, SeparationTrigger::Softening { .. }) {
            return Err("the softening trigger needs a Mohr-Coulomb material with \
                 [material.softening] (an elastic element never yields)"
                .to_string());
        }
        match (self.cohesion, self.friction, self.tension) {
            (None, None, None) => Err("an elastic material's separation needs a strength: \
                 give `tension` (a tension cut-off), or `cohesion` (with an optional \
                 `friction` and `tension`)"
                .to_string()),
            (None, Some(_), _) => Err("an elastic material's separation friction needs a \
                 `cohesion` (write `cohesion = 0` for a cohesionless bond)"
                .to_string()),
            _ => Ok(()),
        }
    }

    /// Whether any strength value is given (then the criterion may be weaker than the
    /// element's and is evaluated even where the elements never yielded).
    pub fn is_explicit(&self) -> bool {
        self.cohesion.is_some() || self.friction.is_some() || self.tension.is_some()
    }
}
