//! The linear elastic law's constants, read by every constitutive model's stress update
//! (plane strain, tension positive). A leaf module.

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
