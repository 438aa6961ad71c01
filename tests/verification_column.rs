//! Elastic column under self-weight (issue: core verification tests 1 and 2).
//!
//! A laterally confined column (rollers on the sides, fixed base) is a 1D problem with a
//! closed form: `syy = -rho g depth`, `sxx = K0 syy` with `K0 = nu / (1 - nu)`, top
//! settlement `rho g H^2 / (2 M)` and, under suddenly applied gravity without damping,
//! a top motion of period `4 H / Vp` swinging to twice the static settlement.

mod common;
use common::*;
use flem::core::Par;

const G: f64 = 9.81;

#[test]
fn column_equilibrium_matches_closed_form() {
    let (h, nu) = (10.0, 0.3);
    let text = column_text(
        1.0,
        h,
        2,
        20,
        true,
        r#"
[[stage]]
name = "gravity"
kind = "equilibrium"
tolerance = 1e-6
max_steps = 100000
"#,
    );
    let (_, _, mut built) = build(&text);
    let outcomes = run_all(&mut built, Par::Rayon, |_, _, _| {});
    assert!(
        outcomes[0].converged,
        "equilibrium not reached: {:?}",
        outcomes[0]
    );
    let model = &built.model;
    let state = &built.state;
    let mut stress = Vec::new();
    state.element_stresses(model, &mut stress);
    let k0 = nu / (1.0 - nu);
    for (e, c) in reference_centroids(model).iter().enumerate() {
        let syy = -RHO_SOIL * G * (h - c[1]);
        assert!(
            rel(stress[e][1], syy) < 0.01,
            "element {e}: syy {} vs {syy}",
            stress[e][1]
        );
        assert!(
            rel(stress[e][0], k0 * syy) < 0.02,
            "element {e}: sxx {} vs {}",
            stress[e][0],
            k0 * syy
        );
    }
    let mut disp = Vec::new();
    state.element_node_displacements(model, &mut disp);
    let top = disp.iter().map(|d| d[1]).fold(f64::INFINITY, f64::min);
    let expected = -RHO_SOIL * G * h * h / (2.0 * M_SOIL);
    assert!(rel(top, expected) < 0.02, "settlement {top} vs {expected}");
}

#[test]
fn sudden_gravity_period_and_peak() {
    let h = 10.0;
    let vp = (M_SOIL / RHO_SOIL).sqrt();
    let period = 4.0 * h / vp;
    let stages = format!(
        r#"
[[stage]]
name = "drop"
kind = "dynamic"
duration = {}
"#,
        4.0 * period
    );
    let text = column_text(0.5, h, 2, 40, true, &stages);
    let (_, _, mut built) = build(&text);
    // Top displacement history (the top corner of the column).
    let top_node = (0..built.model.nodes.len())
        .find(|&en| built.model.nodes.reference[en] == [0.0, h])
        .expect("top-left element node");
    let mut history = Vec::new();
    run_all(&mut built, Par::Rayon, |model, state, _| {
        let g = model.nodes.group[top_node] as usize;
        history.push((state.time, state.motion[g].x[1] - h));
    });
    let static_settlement = RHO_SOIL * G * h * h / (2.0 * M_SOIL);
    // Peaks of the downward displacement: local minima of u_y.
    let mut peaks = Vec::new();
    for w in history.windows(3) {
        if w[1].1 < w[0].1 && w[1].1 <= w[2].1 && w[1].1 < -1.5 * static_settlement {
            peaks.push(w[1]);
        }
    }
    assert!(peaks.len() >= 3, "found {} peaks", peaks.len());
    let spacing: Vec<f64> = peaks.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let measured = spacing.iter().sum::<f64>() / spacing.len() as f64;
    assert!(
        rel(measured, period) < 0.02,
        "period {measured} vs 4H/Vp = {period}"
    );
    let peak = -peaks[0].1;
    assert!(
        rel(peak, 2.0 * static_settlement) < 0.03,
        "peak {peak} vs {}",
        2.0 * static_settlement
    );
}

/// Mass-proportional viscous damping `alpha_m` makes every mode decay as
/// `exp(-alpha_m t / 2)` (damping ratio `alpha_m / 2 omega` in each mode), so the swing
/// of the column about its static settlement shrinks by `exp(-alpha_m T / 2)` per period.
#[test]
fn viscous_damping_decays_the_swing_at_the_closed_form_rate() {
    let h = 10.0;
    let vp = (M_SOIL / RHO_SOIL).sqrt();
    let period = 4.0 * h / vp;
    let alpha = 2.0;
    let stages = format!(
        r#"
[[stage]]
name = "drop"
kind = "dynamic"
duration = {}
viscous_alpha = {alpha}
"#,
        4.0 * period
    );
    let text = column_text(0.5, h, 2, 40, true, &stages);
    let (_, _, mut built) = build(&text);
    let top_node = (0..built.model.nodes.len())
        .find(|&en| built.model.nodes.reference[en] == [0.0, h])
        .unwrap();
    let mut history = Vec::new();
    run_all(&mut built, Par::Rayon, |model, state, _| {
        let g = model.nodes.group[top_node] as usize;
        history.push((state.time, state.motion[g].x[1] - h));
    });
    let u_static = -RHO_SOIL * G * h * h / (2.0 * M_SOIL);
    // Largest swing below the static position within each period.
    let swing = |k: usize| {
        history
            .iter()
            .filter(|(t, _)| *t >= k as f64 * period && *t < (k + 1) as f64 * period)
            .map(|(_, u)| u_static - u)
            .fold(f64::MIN, f64::max)
    };
    let (a0, a2) = (swing(0), swing(2));
    let measured = a2 / a0;
    let expected = (-alpha * 2.0 * period / 2.0).exp();
    assert!(
        rel(measured, expected) < 0.03,
        "decay over two periods {measured} vs {expected}"
    );
}
