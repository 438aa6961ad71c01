//! Constitutive models. Stress is `[sxx, syy, sxy, szz]` in Pa, tension positive; strain
//! increments are `[dexx, deyy, dgxy]` (engineering shear `dgxy = 2 dexy`), plane strain
//! (`dezz = 0`, `szz` tracked).
//!
//! Models are an enum (not trait objects) so the element kernel dispatches with a match
//! on plain data; Mohr-Coulomb plugs in as a further variant.

use crate::mohr_coulomb::{MohrCoulombConstants, MohrCoulombParams, PlasticState, PointState};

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

/// A material of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Material {
    /// Linear elastic.
    Elastic(ElasticParams),
    /// Elasto-plastic Mohr-Coulomb with tension cut-off (see [`crate::mohr_coulomb`]).
    MohrCoulomb(MohrCoulombParams),
}

impl Material {
    /// The elastic part (every model has one: it sets the wave speed and the time step).
    pub fn elastic(&self) -> &ElasticParams {
        match self {
            Material::Elastic(e) => e,
            Material::MohrCoulomb(m) => &m.elastic,
        }
    }

    /// Whether the model is linear elastic (the implicit solve accepts only those).
    pub fn is_linear_elastic(&self) -> bool {
        matches!(self, Material::Elastic(_))
    }

    /// Checks the parameters; the message names the bad value.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            Material::Elastic(e) => e.validate(),
            Material::MohrCoulomb(m) => m.validate(),
        }
    }

    /// The elastic constants (stiffness, time step, energy).
    pub fn kernel_constants(&self) -> MaterialConstants {
        let e = self.elastic();
        MaterialConstants {
            lambda: e.lame_lambda(),
            shear: e.shear_modulus(),
        }
    }

    /// What the stress update of the element kernel reads.
    pub fn kernel(&self) -> MaterialKernel {
        match self {
            Material::Elastic(_) => MaterialKernel::Elastic(self.kernel_constants()),
            Material::MohrCoulomb(m) => MaterialKernel::MohrCoulomb(m.constants()),
        }
    }
}

/// The stress update of one material, dispatched by a match in the element kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MaterialKernel {
    /// Linear elastic.
    Elastic(MaterialConstants),
    /// Mohr-Coulomb.
    MohrCoulomb(MohrCoulombConstants),
}

impl MaterialKernel {
    /// Adds the stress increment of the strain increment `de` to `stress` (already
    /// rotated), with the plastic correction where the model has one. The point state is
    /// touched only by plastic models, so elastic elements do not move it through memory.
    #[inline(always)]
    pub fn update(
        &self,
        stress: &mut [f64; 4],
        de: [f64; 3],
        point: &mut PointState,
    ) -> PlasticState {
        match self {
            MaterialKernel::Elastic(c) => {
                let ds = c.elastic_increment(de);
                for (s, d) in stress.iter_mut().zip(ds) {
                    *s += d;
                }
                PlasticState::Elastic
            }
            MaterialKernel::MohrCoulomb(m) => {
                crate::mohr_coulomb::update_stress(m, stress, de, point)
            }
        }
    }
}

/// Constants read by the stress update in the hot loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialConstants {
    /// Lamé lambda [Pa].
    pub lambda: f64,
    /// Shear modulus G [Pa].
    pub shear: f64,
}

impl MaterialConstants {
    /// Elastic stress increment for a plane-strain strain increment `[dexx, deyy, dgxy]`.
    #[inline(always)]
    pub fn elastic_increment(&self, de: [f64; 3]) -> [f64; 4] {
        let l = self.lambda;
        let g2 = 2.0 * self.shear;
        let tr = de[0] + de[1];
        [
            l * tr + g2 * de[0],
            l * tr + g2 * de[1],
            self.shear * de[2],
            l * tr,
        ]
    }

    /// Elastic strain-energy density `1/2 sigma : C^-1 : sigma` [J/m^3] of a stress
    /// `[sxx, syy, sxy, szz]` (3D compliance, so `szz` counts).
    pub fn strain_energy_density(&self, s: [f64; 4]) -> f64 {
        let g = self.shear;
        let k = self.lambda + 2.0 / 3.0 * g;
        let mean = (s[0] + s[1] + s[3]) / 3.0;
        let (dx, dy, dz) = (s[0] - mean, s[1] - mean, s[3] - mean);
        let j2 = 0.5 * (dx * dx + dy * dy + dz * dz) + s[2] * s[2];
        0.5 * mean * mean / k + j2 / (2.0 * g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moduli_are_consistent() {
        let e = ElasticParams {
            density: 2000.0,
            young: 1e8,
            poisson: 0.3,
        };
        let m = e.young * (1.0 - e.poisson) / ((1.0 + e.poisson) * (1.0 - 2.0 * e.poisson));
        assert!((e.p_wave_modulus() - m).abs() < 1e-6 * m);
        let c = Material::Elastic(e).kernel_constants();
        // Uniaxial strain: dsxx = M de, dsyy = dszz = lambda de.
        let ds = c.elastic_increment([1e-3, 0.0, 0.0]);
        assert!((ds[0] - m * 1e-3).abs() < 1e-6);
        assert!((ds[1] - c.lambda * 1e-3).abs() < 1e-6);
        // Energy of that state equals 1/2 sigma_xx eps_xx.
        let w = c.strain_energy_density(ds);
        assert!((w - 0.5 * ds[0] * 1e-3).abs() < 1e-9 * w);
    }

    #[test]
    fn rejects_bad_poisson() {
        let e = ElasticParams {
            density: 1.0,
            young: 1.0,
            poisson: 0.5,
        };
        assert!(e.validate().unwrap_err().contains("poisson"));
    }
}
