//! Patch test, rigid rotation and energy conservation (core verification tests 4-6).

mod common;
use common::*;
use flem::core::model::{DofKind, NodeCondition};
use flem::core::step::strain_energy;
use flem::core::{ElasticParams, Material, Model, Par, Solver, State, StepParams};

fn soil() -> Material {
    Material::Elastic(ElasticParams {
        density: 2000.0,
        young: 1e8,
        poisson: 0.3,
    })
}

/// An `n x n` grid on the unit square with interior points moved by a fixed pseudo-random
/// amount (up to 30% of the spacing), so no element is a parallelogram.
fn distorted_grid(n: usize) -> (Vec<[f64; 2]>, Vec<[u32; 4]>) {
    let h = 1.0 / n as f64;
    let mut seed = 12345u64;
    let mut rand = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as f64 / (1u64 << 31) as f64) - 0.5
    };
    let mut points = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let interior = i > 0 && i < n && j > 0 && j < n;
            let (dx, dy) = if interior {
                (0.6 * h * rand(), 0.6 * h * rand())
            } else {
                (0.0, 0.0)
            };
            points.push([i as f64 * h + dx, j as f64 * h + dy]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut elements = Vec::new();
    for j in 0..n {
        for i in 0..n {
            elements.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (points, elements)
}

#[test]
fn patch_test_linear_field_gives_uniform_stress_and_no_interior_force() {
    let (points, elements) = distorted_grid(5);
    let mut model = Model::new(&points, &elements, vec![0; elements.len()], vec![soil()]).unwrap();
    // Every element node moves with the linear field v = L X for one step.
    let l = [[2e-3, -1e-3], [3e-3, -0.5e-3]];
    let conditions = (0..model.nodes.len())
        .map(|en| {
            let x = model.nodes.reference[en];
            NodeCondition {
                node: en as u32,
                kind: [DofKind::Velocity; 2],
                velocity: [
                    l[0][0] * x[0] + l[0][1] * x[1],
                    l[1][0] * x[0] + l[1][1] * x[1],
                ],
                curve: None,
            }
        })
        .collect();
    model.set_stage_loads(conditions, vec![], vec![]).unwrap();
    let mut state = State::at_rest(&model);
    let mut solver = Solver::new(&model, Par::Seq);
    solver.prepare(&model, &mut state).unwrap();
    let params = StepParams {
        dt: 1.0,
        local_damping: 0.0,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    solver.step(&model, &mut state, &params).unwrap();
    // Expected: the gradient of v on the mid-step configuration, G = L (I + L/2)^-1.
    let a = [
        [1.0 + 0.5 * l[0][0], 0.5 * l[0][1]],
        [0.5 * l[1][0], 1.0 + 0.5 * l[1][1]],
    ];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let inv = [
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ];
    let g = [
        [
            l[0][0] * inv[0][0] + l[0][1] * inv[1][0],
            l[0][0] * inv[0][1] + l[0][1] * inv[1][1],
        ],
        [
            l[1][0] * inv[0][0] + l[1][1] * inv[1][0],
            l[1][0] * inv[0][1] + l[1][1] * inv[1][1],
        ],
    ];
    let c = soil().kernel_constants();
    let expected = c.elastic_increment([g[0][0], g[1][1], g[0][1] + g[1][0]]);
    // The spin of the step rotates the fresh increment only to second order; it was zero
    // before the step, so the stress is the increment itself.
    let scale = expected.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for e in 0..model.n_elements() {
        for t in 0..4 {
            for k in 0..4 {
                let s = state.stress[e][t][k];
                assert!(
                    (s - expected[k]).abs() < 1e-10 * scale,
                    "element {e} triangle {t} component {k}: {s} vs {}",
                    expected[k]
                );
            }
        }
    }
    // Uniform stress is in equilibrium: the element forces cancel at every interior point.
    let fmax = state
        .force
        .iter()
        .fold(0.0f64, |m, f| m.max(f[0].abs()).max(f[1].abs()));
    for g in 0..model.groups.len() {
        let members = model.groups.members_of(g);
        if members.len() == 4 {
            let sum = members.iter().fold([0.0, 0.0], |s, &en| {
                let f = state.force[en as usize];
                [s[0] + f[0], s[1] + f[1]]
            });
            assert!(
                sum[0].abs().max(sum[1].abs()) < 1e-10 * fmax,
                "interior point {g}: {sum:?}"
            );
        }
    }
}

/// Drives every node of a unit block through a rigid rotation by 90 degrees in `n` steps
/// (positions exact on the circle, velocities the chords) and returns the element stresses.
fn rotate_block(initial: [f64; 4], n: usize) -> Vec<[[f64; 4]; 4]> {
    let (points, elements) = distorted_grid(3);
    let model = Model::new(&points, &elements, vec![0; elements.len()], vec![soil()]).unwrap();
    let mut state = State::at_rest(&model);
    for s in &mut state.stress {
        *s = [initial; 4];
    }
    let mut solver = Solver::new(&model, Par::Seq);
    let dt = 1e-3;
    let reference: Vec<[f64; 2]> = state.motion.iter().map(|m| m.x).collect();
    let centre = [0.5, 0.5];
    for k in 1..=n {
        let angle = std::f64::consts::FRAC_PI_2 * k as f64 / n as f64;
        let (c, s) = (angle.cos(), angle.sin());
        for (m, x0) in state.motion.iter_mut().zip(&reference) {
            let (dx, dy) = (x0[0] - centre[0], x0[1] - centre[1]);
            let x = [centre[0] + c * dx - s * dy, centre[1] + s * dx + c * dy];
            m.v = [(x[0] - m.x[0]) / dt, (x[1] - m.x[1]) / dt];
            m.x = x;
        }
        solver.update_elements(&model, &mut state, dt).unwrap();
    }
    state.stress
}

#[test]
fn rigid_rotation_rotates_stress_and_creates_none() {
    let e = 1e8;
    let s0 = 1e5;
    for stress in rotate_block([s0, 0.0, 0.0, 0.0], 50) {
        for t in stress {
            assert!(rel(t[1], s0) < 0.005, "syy {} should be {s0}", t[1]);
            assert!(t[0].abs() < 0.005 * s0 && t[2].abs() < 0.005 * s0, "{t:?}");
        }
    }
    for stress in rotate_block([0.0; 4], 50) {
        for t in stress {
            for v in t {
                assert!(v.abs() < 1e-6 * e, "rigid rotation created stress {v}");
            }
        }
    }
}

#[test]
fn undamped_vibration_conserves_energy() {
    // A block on a fixed base, given a shear velocity profile, vibrates freely.
    let (h, vs) = (4.0, (1e8 / (2.0 * 1.3) / RHO_SOIL).sqrt());
    let period = 4.0 * h / vs;
    let text = format!(
        r#"
[[mesh.region]]
name = "block"
kind = "rectangle"
origin = [0.0, 0.0]
size = [2.0, {h}]
divisions = [4, 8]
material = "soil"

[[material]]
name = "soil"
model = "elastic"
density = 2000.0
young = 1.0e8
poisson = 0.3

[time]
dt = "auto"
safety = 0.8

[[boundary]]
nodes = "bottom"
fix = "xy"

[[stage]]
name = "vibrate"
kind = "dynamic"
duration = {dur}
"#,
        dur = 10.0 * period
    );
    let (_, _, mut built) = build(&text);
    // A smooth initial velocity: the shape of the fundamental shear mode, u_x ~ sin(pi y / 2H).
    for m in &mut built.state.motion {
        m.v = [0.05 * (std::f64::consts::FRAC_PI_2 * m.x[1] / h).sin(), 0.0];
    }
    // Central difference conserves E_n = 1/2 v_{n-1/2} M v_{n+1/2} + U(x_n) exactly for a
    // linear system: pair each strain energy with the velocities on either side of it.
    let mut energies = Vec::new();
    let mut previous: Option<(Vec<[f64; 2]>, f64)> = Some((
        built.state.motion.iter().map(|m| m.v).collect(),
        strain_energy(&built.model, &built.state),
    ));
    run_all(&mut built, Par::Rayon, |model, state, _| {
        let (v_before, u_n) = previous.take().unwrap();
        let kinetic: f64 = model
            .groups
            .mass
            .iter()
            .zip(&v_before)
            .zip(&state.motion)
            .map(|((m, a), b)| 0.5 * m * (a[0] * b.v[0] + a[1] * b.v[1]))
            .sum();
        energies.push(kinetic + u_n);
        previous = Some((
            state.motion.iter().map(|m| m.v).collect(),
            strain_energy(model, state),
        ));
    });
    let e0 = energies[0];
    let worst = energies.iter().map(|e| rel(*e, e0)).fold(0.0, f64::max);
    assert!(
        worst < 0.01,
        "total energy drifted by {:.3}%",
        100.0 * worst
    );
    assert!(energies.len() > 100);
}
