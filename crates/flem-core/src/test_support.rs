//! Helpers shared by the unit tests of several modules.

use crate::material::{ElasticParams, Material};
use crate::mohr_coulomb::{MohrCoulombParams, Softening};

/// A small deterministic generator (xorshift64*), uniform in [0, 1).
pub(crate) fn uniform(state: &mut u64) -> f64 {
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
}

/// The mesh points and counter-clockwise elements of an `nx x ny` grid of unit squares,
/// each point moved by `shift(i, j)`.
pub(crate) fn grid(
    nx: u32,
    ny: u32,
    shift: impl Fn(u32, u32) -> [f64; 2],
) -> (Vec<[f64; 2]>, Vec<[u32; 4]>) {
    let mut points = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let [dx, dy] = shift(i, j);
            points.push([i as f64 + dx, j as f64 + dy]);
        }
    }
    let mut elements = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let p = j * (nx + 1) + i;
            elements.push([p, p + 1, p + nx + 2, p + nx + 1]);
        }
    }
    (points, elements)
}

/// A Mohr-Coulomb material of the unit tests: E = 1e8, nu = 0.3, phi = 30 degrees, no
/// dilation.
pub(crate) fn mohr_coulomb(
    cohesion: f64,
    tension_cutoff: Option<f64>,
    softening: Option<Softening>,
) -> Material {
    Material::MohrCoulomb(MohrCoulombParams {
        elastic: ElasticParams {
            density: 2000.0,
            young: 1e8,
            poisson: 0.3,
        },
        cohesion,
        friction_angle: 30f64.to_radians(),
        dilation_angle: 0.0,
        tension_cutoff,
        softening,
    })
}
