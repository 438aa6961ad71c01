//! Mohr-Coulomb elements (issue: separation and plasticity, test 2): plane-strain
//! compression of a block between smooth platens reaches the peak axial stress
//! `2 c cos(phi) / (1 - sin(phi))` unconfined and `p N_phi + 2 c sqrt(N_phi)` under a
//! confining pressure `p`.

mod common;
use common::*;
use flem::core::Par;

/// Compresses a 1 x 1 m block of 2 x 2 elements at a slow platen velocity and returns
/// `(limit, peak)`: the axial compression (mean `-syy` over the elements) on the plastic
/// plateau (mean over the last 30% of the test) and its largest value. The material is
/// perfectly plastic, so the plateau is the strength; the peak exceeds it only by the
/// dynamic transient of the start.
fn axial_stress(confining: f64) -> (f64, f64) {
    let pressure = if confining > 0.0 {
        format!("[[pressure]]\nedges = \"left\"\nvalue = {confining}\n\n[[pressure]]\nedges = \"right\"\nvalue = {confining}\n\n[[pressure]]\nedges = \"top\"\nvalue = {confining}\nstages = [\"confine\"]\n")
    } else {
        String::new()
    };
    let text = format!(
        r#"
[[mesh.region]]
name = "sample"
kind = "rectangle"
origin = [0.0, 0.0]
size = [1.0, 1.0]
divisions = [2, 2]
material = "sand"

[[material]]
name = "sand"
model = "mohr-coulomb"
density = 2000.0
young = 1.0e8
poisson = 0.3
cohesion = 1.0e4
friction = 30.0

# The element strength is what this test measures: no node separation.
[material.separation]
enabled = false

[[mesh.node_set]]
name = "pin"
point = [0.0, 0.0]

[[boundary]]
nodes = "bottom"
fix = "y"

[[boundary]]
nodes = "pin"
fix = "x"

# The platen speeds up gently: a sudden start would send a stress wave of rho Vp v
# through the sample on top of the quasi-static stress.
[[curve]]
name = "ramp"
points = [[0.0, 0.0], [0.3, 1.0]]

[[boundary]]
nodes = "top"
velocity = [0.0, -0.005]
velocity_components = "y"
curve = "ramp"
stages = ["compress"]

{pressure}

[[stage]]
name = "confine"
kind = "equilibrium"
tolerance = 1e-7

[[stage]]
name = "compress"
kind = "dynamic"
duration = 1.0
local_damping = 0.8
"#
    );
    let (_, _, mut built) = build(&text);
    let mut peak: f64 = 0.0;
    let mut plateau = Vec::new();
    let t_end = 1.0;
    run_all(&mut built, Par::Rayon, |model, state, _| {
        let mut s = 0.0;
        for e in 0..model.n_elements() {
            s -= flem::core::element::mean_stress(&state.corners(model, e), &state.stress[e])[1];
        }
        let s = s / model.n_elements() as f64;
        peak = peak.max(s);
        if state.time > 0.7 * t_end {
            plateau.push(s);
        }
    });
    assert!(
        built.state.plastic.iter().flatten().any(|&p| p == 1),
        "the sample never yielded in shear"
    );
    (plateau.iter().sum::<f64>() / plateau.len() as f64, peak)
}

#[test]
fn unconfined_plane_strain_peak() {
    let (c, phi) = (1.0e4, 30f64.to_radians());
    let expected = 2.0 * c * phi.cos() / (1.0 - phi.sin());
    let (limit, peak) = axial_stress(0.0);
    assert!(
        rel(limit, expected) < 0.02,
        "limit {limit} Pa vs 2c cos(phi)/(1 - sin(phi)) = {expected} Pa"
    );
    assert!(peak < 1.05 * expected, "transient peak {peak} Pa");
}

#[test]
fn confined_plane_strain_peak() {
    let (c, phi, p) = (1.0e4, 30f64.to_radians(), 5.0e4);
    let n_phi = (1.0 + phi.sin()) / (1.0 - phi.sin());
    let expected = p * n_phi + 2.0 * c * n_phi.sqrt();
    let (limit, peak) = axial_stress(p);
    assert!(
        rel(limit, expected) < 0.02,
        "limit {limit} Pa vs p N_phi + 2c sqrt(N_phi) = {expected} Pa"
    );
    assert!(peak < 1.05 * expected, "transient peak {peak} Pa");
}
