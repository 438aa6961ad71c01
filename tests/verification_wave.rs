//! P-wave in a laterally confined column (core verification test 3).
//!
//! The top of a long, initially stress-free column is driven downwards at `v0` from
//! t = 0. A compression front travels down at `Vp = sqrt(M / rho)` and behind it the
//! vertical stress jumps by `rho Vp v0` (momentum balance across the front).

mod common;
use common::*;
use flem::core::Par;

#[test]
fn p_wave_arrival_and_stress_jump() {
    let (h, v0) = (60.0, 0.01);
    let vp = (M_SOIL / RHO_SOIL).sqrt();
    let stages = format!(
        r#"
[[mesh.node_set]]
name = "top_line"
box = [-1.0, {h}, 2.0, {h}]

[[boundary]]
nodes = "top_line"
velocity = [0.0, -{v0}]
velocity_components = "y"

[[stage]]
name = "wave"
kind = "dynamic"
duration = {dur}
"#,
        dur = 0.8 * h / vp
    );
    let text = column_text(0.25, h, 1, 240, false, &stages);
    let (_, _, mut built) = build(&text);
    // Gauge: the element whose centroid is at depth L.
    let depth = 30.0;
    let centroids = reference_centroids(&built.model);
    let gauge = (0..centroids.len())
        .min_by(|&a, &b| {
            (centroids[a][1] - (h - depth))
                .abs()
                .total_cmp(&(centroids[b][1] - (h - depth)).abs())
        })
        .unwrap();
    let gauge_depth = h - centroids[gauge][1];
    let mut history = Vec::new();
    run_all(&mut built, Par::Rayon, |model, state, _| {
        let s =
            flem::core::element::mean_stress(&state.corners(model, gauge), &state.stress[gauge]);
        history.push((state.time, s[1]));
    });
    let jump = RHO_SOIL * vp * v0;
    // Arrival: first time the gauge carries half the jump.
    let arrival = history
        .iter()
        .find(|(_, s)| -s >= 0.5 * jump)
        .expect("front never arrived")
        .0;
    let expected = gauge_depth / vp;
    assert!(
        rel(arrival, expected) < 0.02,
        "arrival {arrival} s vs L/Vp = {expected} s"
    );
    // Plateau behind the front (before the reflection from the base comes back).
    let plateau: Vec<f64> = history
        .iter()
        .filter(|(t, _)| *t > expected + 0.15 * h / vp && *t < 0.8 * h / vp)
        .map(|(_, s)| -s)
        .collect();
    assert!(plateau.len() > 10);
    let mean = plateau.iter().sum::<f64>() / plateau.len() as f64;
    assert!(
        rel(mean, jump) < 0.03,
        "stress jump {mean} Pa vs rho Vp v0 = {jump} Pa"
    );
}
