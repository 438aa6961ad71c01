//! Rigid smooth strip footing on weightless Tresca soil (issue 3, test 3): the limit
//! pressure is Prandtl's `(2 + pi) c`. Half model (symmetry on the footing axis), the
//! footing driven down at a constant, slowly ramped velocity; the pressure is the
//! reaction of the driven nodes over the footing half-width.
//!
//! Mesh: 8 x 4 m (footing half-width b = 1 m), a fine 2b x 2b block of 32 x 32 elements
//! (6.25 cm) under the footing joined to coarser blocks, 2240 elements in all. Soil:
//! c = 10 kPa, phi = 0, E = 100 MPa, nu = 0.3 (separation off: this is the continuum
//! limit load). Measured: 1.034 (2 + pi) c at the collapse point (see `limit_pressure`).

mod common;
use common::*;
use flem::core::Par;

fn footing_pressure(nx: u32, ny: u32) -> (f64, Vec<(f64, f64)>) {
    let (w, h, b) = (8.0, 4.0, 1.0);
    // The fine block is 2b x 2b under the footing; the rest has elements 4x longer.
    let (fx, fy) = (2.0 * b, 2.0 * b);
    let (sx, hy) = (w - fx, h - fy);
    let (mx, my) = (
        (nx as f64 * sx / fx / 4.0).round() as u32,
        (ny as f64 * hy / fy / 4.0).round() as u32,
    );
    let text = format!(
        r#"
# Fine elements near the footing, coarser ones away from it; regions share their
# divisions along common sides, so the joined mesh conforms.
[[mesh.region]]
name = "near"
kind = "rectangle"
origin = [0.0, {hy}]
size = [{fx}, {fy}]
divisions = [{nx}, {ny}]
material = "clay"

[[mesh.region]]
name = "side"
kind = "rectangle"
origin = [{fx}, {hy}]
size = [{sx}, {fy}]
divisions = [{mx}, {ny}]
material = "clay"

[[mesh.region]]
name = "below"
kind = "rectangle"
origin = [0.0, 0.0]
size = [{fx}, {hy}]
divisions = [{nx}, {my}]
material = "clay"

[[mesh.region]]
name = "corner"
kind = "rectangle"
origin = [{fx}, 0.0]
size = [{sx}, {hy}]
divisions = [{mx}, {my}]
material = "clay"

[[material]]
name = "clay"
model = "mohr-coulomb"
density = 1000.0
young = 1.0e8
poisson = 0.3
cohesion = 1.0e4
friction = 0.0
[material.separation]
enabled = false

[[mesh.node_set]]
name = "footing"
box = [0.0, {h}, {b}, {h}]

[[mesh.node_set]]
name = "axis"
box = [0.0, 0.0, 0.0, {h}]

[[mesh.node_set]]
name = "far"
box = [{w}, 0.0, {w}, {h}]

[[mesh.node_set]]
name = "base"
box = [0.0, 0.0, {w}, 0.0]

[[boundary]]
nodes = "axis"
fix = "x"

[[boundary]]
nodes = "far"
fix = "x"

[[boundary]]
nodes = "base"
fix = "xy"

[[curve]]
name = "ramp"
points = [[0.0, 0.0], [1.0, 1.0]]

[[boundary]]
nodes = "footing"
velocity = [0.0, -0.01]
velocity_components = "y"
curve = "ramp"

[[stage]]
name = "push"
kind = "dynamic"
duration = 2.5
local_damping = 0.8
"#
    );
    let (_, mesh, mut built) = build(&text);
    let footing: Vec<u32> = mesh.node_sets["footing"].clone();
    // (settlement of the footing, pressure) every 50 steps.
    let mut curve = Vec::new();
    run_all(&mut built, Par::Rayon, |model, state, info| {
        if info.stage_step % 50 != 0 {
            return;
        }
        // Sum the reactions of the groups at the footing points, once per group.
        let mut total = 0.0;
        let mut settlement = 0.0;
        let mut seen = Vec::new();
        for en in 0..model.nodes.len() {
            if footing.binary_search(&model.nodes.junction[en]).is_ok() {
                let g = model.nodes.group[en];
                if !seen.contains(&g) {
                    seen.push(g);
                    total += state.reaction[g as usize][1];
                    settlement = model.nodes.reference[en][1] - state.motion[g as usize].x[1];
                }
            }
        }
        // The reaction is the force the footing exerts on the soil (downwards).
        curve.push((settlement, -total / b));
    });
    (limit_pressure(&curve), curve)
}

/// The collapse pressure of a displacement-controlled test: the pressure where the
/// tangent of the pressure-settlement curve first falls below 2% of its initial (elastic)
/// secant. Past that point a fixed mesh keeps gaining a little strength from the
/// footing's embedment (large-strain geometry), which the closed form leaves out.
fn limit_pressure(curve: &[(f64, f64)]) -> f64 {
    let p_max = curve.iter().map(|c| c.1).fold(0.0, f64::max);
    let elastic = curve
        .iter()
        .find(|c| c.1 > 0.3 * p_max)
        .expect("no elastic part");
    let k0 = elastic.1 / elastic.0;
    curve
        .windows(2)
        .find(|w| w[1].1 > 0.5 * p_max && (w[1].1 - w[0].1) < 0.02 * k0 * (w[1].0 - w[0].0))
        .map(|w| w[1].1)
        .expect("the curve never flattened: no collapse")
}

#[test]
fn prandtl_limit_pressure() {
    let c = 1.0e4;
    let expected = (2.0 + std::f64::consts::PI) * c;
    let (limit, curve) = footing_pressure(32, 32);
    let r = limit / expected;
    println!("limit pressure {limit:.1} Pa = {r:.4} x (2 + pi) c");
    assert!(
        (1.0..1.05).contains(&r),
        "limit pressure {limit:.1} Pa = {r:.4} x (2 + pi) c"
    );
    // And it is a collapse: over the last centimetre of settlement the pressure rises by
    // less than 2%.
    let (d_end, p_end) = *curve.last().unwrap();
    let (_, p_before) = *curve.iter().find(|c| c.0 > d_end - 0.01).unwrap();
    assert!(
        p_end < 1.02 * p_before,
        "still rising: {p_before:.1} -> {p_end:.1} Pa"
    );
}
