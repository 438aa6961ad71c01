//! Constitutive models. Stress is `[sxx, syy, sxy, szz]` in Pa, tension positive; strain
//! increments are `[dexx, deyy, dgxy]` (engineering shear `dgxy = 2 dexy`), plane strain
//! (`dezz = 0`, `szz` tracked).
//!
//! Models are an enum (not trait objects) so the element kernel dispatches with a match
//! on plain data; Mohr-Coulomb plugs in as a further variant.

pub use crate::elastic::MaterialConstants;
pub use crate::material_params::ElasticParams;
use crate::mohr_coulomb::{MohrCoulombConstants, MohrCoulombParams, PlasticState, PointState};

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
