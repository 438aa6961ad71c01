//! The generated models that speed is measured on: an `n x n` square of unit elements on
//! a fixed base, in the states that `flem bench` and the criterion benches of `benches/`
//! time (elastic, Mohr-Coulomb at rest, Mohr-Coulomb with every sub-triangle yielding,
//! fully separated with contact). One builder for both, so that the figures of the two
//! measure the same model.

use flem_contact::{ContactConfig, ContactParams};
use flem_core::model::{DofKind, NodeCondition};
use flem_core::mohr_coulomb::MohrCoulombParams;
use flem_core::timestep::with_contact;
use flem_core::{
    contact_critical_dt, critical_time_step, ElasticParams, Material, Model, Par, Solver, State,
    StepParams,
};

/// The elastic constants of every bench material: rock-like soil, E = 100 MPa.
pub const BENCH_ELASTIC: ElasticParams = ElasticParams {
    density: 2000.0,
    young: 1e8,
    poisson: 0.3,
};

/// The linear elastic material of the benches.
pub fn elastic() -> Material {
    Material::Elastic(BENCH_ELASTIC)
}

/// A Mohr-Coulomb material of cohesion `c` [Pa] (E = 1e8, phi = 30 degrees, perfectly
/// plastic, no dilation).
pub fn mohr_coulomb(c: f64) -> Material {
    Material::MohrCoulomb(MohrCoulombParams {
        elastic: BENCH_ELASTIC,
        cohesion: c,
        friction_angle: 30f64.to_radians(),
        dilation_angle: 0.0,
        tension_cutoff: None,
        softening: None,
    })
}

/// The gravity-loaded square of `n x n` unit elements of `mat` on a fixed base, at rest,
/// and 0.8 of its critical time step.
pub fn model_of(n: u32, mat: Material) -> (Model, State, f64) {
    model_of_materials(n, vec![mat], |_| 0)
}

/// The rectangle with element `e` of material `material_of(e)`.
pub fn model_of_materials(
    n: u32,
    materials: Vec<Material>,
    material_of: impl Fn(usize) -> u32,
) -> (Model, State, f64) {
    // A square of unit quads with valid materials cannot fail to mesh or build.
    let mesh = flem_io::mesh::rectangle("bench", [0.0, 0.0], [n as f64, n as f64], n, n)
        .expect("a square of unit elements meshes");
    let ids = (0..mesh.elements.len()).map(material_of).collect();
    let mut model =
        Model::new(&mesh.points, &mesh.elements, ids, materials).expect("the bench model builds");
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
    model
        .set_stage_loads(base, vec![], vec![])
        .expect("one fixed base has no conflicts");
    let state = State::at_rest(&model);
    let (dt, _) = critical_time_step(&model, &state, Par::Rayon);
    (model, state, 0.8 * dt)
}

/// The same square of a Mohr-Coulomb material, c = 10 kPa (separation on by default).
pub fn mohr_coulomb_model(n: u32) -> (Model, State, f64) {
    model_of(n, mohr_coulomb(1e4))
}

/// The Mohr-Coulomb square with every node driven in pure shear along axes at 11.25
/// degrees to the mesh (no gravity), so that every sub-triangle reaches the yield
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
    model
        .set_stage_loads(conditions, vec![], vec![])
        .expect("one velocity per node has no conflicts");
}

/// The Mohr-Coulomb square under gravity with every mesh point separated (each element
/// node its own group: a mesh that has come apart everywhere) and edge-to-node contact
/// between all of them (k_n = 0.1 E', k_s = k_n / 2.6, 30 degrees, no cohesion, a normal
/// damping ratio of 0.1; margin 0.02 m, depth limit 0.25 m). The elements press on those
/// below them through contact alone, so about two contacts act at every element node.
/// Nothing is left to separate: the separation check is off. Time step 0.8 of the
/// critical step of an element node held by its element and a contact spring at once.
pub fn separated_model(n: u32) -> (Model, State, f64) {
    let (mut model, _, _) = mohr_coulomb_model(n);
    model.separation = vec![None; model.materials.len()];
    model.nodes.group = (0..model.nodes.len() as u32).collect();
    // Every element node its own group: the base condition now holds each base node.
    model
        .rebuild_groups()
        .expect("every element node its own group is a valid grouping");
    let params = ContactParams::from_elastic(BENCH_ELASTIC.young, BENCH_ELASTIC.poisson, 0.1)
        .with_strength(30f64.to_radians(), 0.0)
        .with_damping(0.1);
    model.contact =
        Some(ContactConfig::uniform(0.02, 0.25, params).expect("the bench contact law is valid"));
    let state = State::at_rest(&model);
    let (element, _) = critical_time_step(&model, &state, Par::Rayon);
    let contact = contact_critical_dt(&model).expect("the model has contact");
    (model, state, 0.8 * with_contact(element, contact))
}

/// Sub-triangles yielding in shear (plastic state 1).
pub fn yielding_in_shear(state: &State) -> usize {
    state.plastic.iter().flatten().filter(|&&p| p == 1).count()
}

/// Steps until at least `count` sub-triangles yield in shear.
///
/// # Errors
/// A numerical fault of a step.
pub fn step_until_yielding(
    model: &Model,
    state: &mut State,
    solver: &mut Solver,
    params: &StepParams,
    count: usize,
) -> flem_core::Result<()> {
    while yielding_in_shear(state) < count {
        solver.step(model, state, params)?;
    }
    Ok(())
}
