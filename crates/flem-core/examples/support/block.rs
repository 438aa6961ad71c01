//! The gravity block shared by the implicit bench and the implicit-vs-explicit example:
//! n x n elements of 1 m (modulus `young`, nu = 0.3, rho = 2000 kg/m^3), rollers on the
//! sides, fixed base, gravity on.

use flem_core::{DofKind, ElasticParams, Material, Model, NodeCondition, State};

/// The block and its state at rest.
pub fn block(n: usize, young: f64) -> (Model, State) {
    let mut points = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            points.push([i as f64, j as f64]);
        }
    }
    let p = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut quads = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            quads.push([p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    let material = Material::Elastic(ElasticParams {
        density: 2000.0,
        young,
        poisson: 0.3,
    });
    let mut model =
        Model::new(&points, &quads, vec![0; quads.len()], vec![material]).expect("valid block");
    model.gravity = [0.0, -9.81];
    let w = n as f64;
    let conditions = model
        .nodes
        .reference
        .iter()
        .enumerate()
        .filter(|(_, x)| x[1] == 0.0 || x[0] == 0.0 || x[0] == w)
        .map(|(en, x)| NodeCondition {
            node: en as u32,
            kind: [
                DofKind::Fixed,
                if x[1] == 0.0 {
                    DofKind::Fixed
                } else {
                    DofKind::Free
                },
            ],
            velocity: [0.0; 2],
            curve: None,
        })
        .collect();
    model
        .set_stage_loads(conditions, vec![], vec![])
        .expect("consistent conditions");
    let state = State::at_rest(&model);
    (model, state)
}
