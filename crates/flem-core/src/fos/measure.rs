//! What a trial measures between steps: the nodal unbalanced-force ratio of the
//! convergence criterion, the largest displacement since the trial started and the
//! largest speed. Sequential passes over the node groups; each result is a maximum, which
//! does not depend on the order, so they are the same for any thread count.

use crate::model::{DofKind, Model, State};

/// The largest, over node groups with a free degree of freedom, of the group's unbalanced
/// force (gravity plus the forces of its element nodes, free components only) over its
/// gravity force `m |g|` (Dawson, Roth & Drescher 1999). Infinite without gravity.
pub fn nodal_unbalanced_ratio(model: &Model, state: &State) -> f64 {
    let g = model.gravity;
    let g_norm = (g[0] * g[0] + g[1] * g[1]).sqrt();
    let mut worst: f64 = 0.0;
    for (group, dof) in model.groups.dof.iter().enumerate() {
        if !dof.kind.contains(&DofKind::Free) {
            continue;
        }
        let mass = model.groups.mass[group];
        let mut f = [mass * g[0], mass * g[1]];
        for &en in model.groups.members_of(group) {
            let fe = state.force[en as usize];
            f[0] += fe[0];
            f[1] += fe[1];
        }
        let mut u2 = 0.0;
        for d in 0..2 {
            if dof.kind[d] == DofKind::Free {
                u2 += f[d] * f[d];
            }
        }
        let weight = mass * g_norm;
        let r = if weight > 0.0 {
            u2.sqrt() / weight
        } else {
            f64::INFINITY
        };
        worst = worst.max(r);
    }
    worst
}

/// The largest displacement of a node group from its position in `base` [m] (the same
/// grouping: no separation during a trial).
pub fn largest_displacement(state: &State, base: &State) -> f64 {
    state
        .motion
        .iter()
        .zip(&base.motion)
        .map(|(m, b)| ((m.x[0] - b.x[0]).powi(2) + (m.x[1] - b.x[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// The largest node group speed [m/s].
pub fn largest_speed(state: &State) -> f64 {
    state
        .motion
        .iter()
        .map(|m| (m.v[0] * m.v[0] + m.v[1] * m.v[1]).sqrt())
        .fold(0.0, f64::max)
}

/// The size of the model: the larger side of the bounding box of its reference
/// positions [m].
pub fn model_size(model: &Model) -> f64 {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for x in &model.nodes.reference {
        for d in 0..2 {
            lo[d] = lo[d].min(x[d]);
            hi[d] = hi[d].max(x[d]);
        }
    }
    (hi[0] - lo[0]).max(hi[1] - lo[1]).max(0.0)
}

/// The largest plane-strain P-wave speed of the model's materials [m/s].
pub fn largest_wave_speed(model: &Model) -> f64 {
    model
        .materials
        .iter()
        .map(|m| m.elastic().p_wave_speed())
        .fold(0.0, f64::max)
}
