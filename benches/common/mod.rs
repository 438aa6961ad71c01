//! Models shared by the root benches (`step`, `contact_against_elements`); each bench uses
//! a part of them.
#![allow(dead_code)]

use flem::core::model::{DofKind, NodeCondition};
use flem::core::mohr_coulomb::MohrCoulombParams;
use flem::core::{
    critical_time_step, ElasticParams, Material, Model, Par, Solver, State, StepParams,
};

/// The same rectangle of a Mohr-Coulomb material (separation on by default).
pub fn mohr_coulomb_model(n: u32) -> (Model, State, f64) {
    model_of(n, mohr_coulomb(1e4))
}

/// A Mohr-Coulomb material of cohesion `c` (E = 1e8, phi = 30 degrees, perfectly plastic).
pub fn mohr_coulomb(c: f64) -> Material {
    Material::MohrCoulomb(MohrCoulombParams {
        elastic: ElasticParams {
            density: 2000.0,
            young: 1e8,
            poisson: 0.3,
        },
        cohesion: c,
        friction_angle: 30f64.to_radians(),
        dilation_angle: 0.0,
        tension_cutoff: None,
        softening: None,
    })
}

pub fn model_of(n: u32, mat: Material) -> (Model, State, f64) {
    model_of_materials(n, vec![mat], |_| 0)
}

/// The rectangle with element `e` of material `material_of(e)`.
pub fn model_of_materials(
    n: u32,
    materials: Vec<Material>,
    material_of: impl Fn(usize) -> u32,
) -> (Model, State, f64) {
    let mesh = flem::io::mesh::rectangle("bench", [0.0, 0.0], [n as f64, n as f64], n, n).unwrap();
    let ids = (0..mesh.elements.len()).map(material_of).collect();
    let mut model = Model::new(&mesh.points, &mesh.elements, ids, materials).unwrap();
    model.gravity = [0.0, -9.81];
    let base = (0..model.nodes.len())
        .filter(|&en| model.nodes.reference[en][1] == 0.0)
        .map(|en| NodeCondition {
            node: en as u32,
            kind: [DofKind::Fixed; 2],
            velocity: [0.0; 2],
            curve: None,
        })
        .collect();
    model.set_stage_loads(base, vec![], vec![]).unwrap();
    let state = State::at_rest(&model);
    let (dt, _) = critical_time_step(&model, &state, Par::Rayon);
    (model, state, 0.8 * dt)
}

/// The Mohr-Coulomb rectangle with every node driven in pure shear along axes at
/// 11.25 degrees to the mesh (no gravity), so that every sub-triangle reaches the yield
/// surface within about a hundred steps and then yields at every step (perfect
/// plasticity). The bond is given 1.02 times the element's cohesion: every group is
/// evaluated (given bond values are checked everywhere), each within 2 % of its bond, so
/// none is cleared by the check's bound without the square root (the inclined axes make
/// that bound its loosest) and none separates, however long the bench runs.
pub fn sheared_model(n: u32) -> (Model, State, f64) {
    let (mut model, state, dt) = mohr_coulomb_model(n);
    for p in model.separation.iter_mut().flatten() {
        p.cohesion = Some(1.02e4);
    }
    drive_in_shear(&mut model, dt);
    (model, state, dt)
}

/// Drives every node of `model` in the pure shear of [`sheared_model`], without gravity.
pub fn drive_in_shear(model: &mut Model, dt: f64) {
    model.gravity = [0.0, 0.0];
    // Yield (tau = c cos(phi) = 8.7 kPa at E = 1e8) needs a shear strain of about 2e-4:
    // 2e-6 per step reaches it in about a hundred steps. Velocity gradient
    // r [[cos 2a, sin 2a], [sin 2a, -cos 2a]]: pure shear, principal axes at a.
    let rate = 2e-6 / dt;
    let (s2, c2) = (2.0 * 11.25f64.to_radians()).sin_cos();
    let conditions = (0..model.nodes.len())
        .map(|en| {
            let [x, y] = model.nodes.reference[en];
            NodeCondition {
                node: en as u32,
                kind: [DofKind::Velocity; 2],
                velocity: [rate * (c2 * x + s2 * y), rate * (s2 * x - c2 * y)],
                curve: None,
            }
        })
        .collect();
    model.set_stage_loads(conditions, vec![], vec![]).unwrap();
}

/// Sub-triangles yielding in shear (plastic state 1).
pub fn yielding_in_shear(state: &State) -> usize {
    state.plastic.iter().flatten().filter(|&&p| p == 1).count()
}

/// Steps until at least `count` sub-triangles yield in shear.
pub fn step_until_yielding(
    model: &Model,
    state: &mut State,
    solver: &mut Solver,
    params: &StepParams,
    count: usize,
) {
    while yielding_in_shear(state) < count {
        solver.step(model, state, params).unwrap();
    }
}
