//! Edge-to-node contact, issue tests 4 and 6: the rebound of a block with a damped
//! contact, and the two halves of a separated bar pushed back together.

mod common;
use common::*;
use flem::core::stage::NullObserver;
use flem::core::{run_stage, Model, Par, Solver, State};
use flem::io::model_build::BuiltModel;

/// Runs every stage with a fresh solver and returns it (its contact stage holds the
/// last step's contacts).
fn run_stages(built: &mut BuiltModel) -> Solver {
    let mut solver = Solver::new(&built.model, Par::Rayon);
    for (i, plan) in built.stages.clone().iter().enumerate() {
        run_stage(
            i,
            plan,
            &mut built.model,
            &mut built.state,
            &mut solver,
            &mut NullObserver,
            None,
        )
        .unwrap_or_else(|e| panic!("stage {i}: {e}"));
    }
    solver
}

/// Mean velocity (momentum / mass) of the groups of the elements whose reference
/// centroid satisfies `pick`.
fn mean_velocity(model: &Model, state: &State, pick: impl Fn([f64; 2]) -> bool) -> [f64; 2] {
    let cents = reference_centroids(model);
    let (mut p, mut m) = ([0.0; 2], 0.0);
    for g in 0..model.groups.len() {
        let first = model.groups.members_of(g)[0] as usize;
        if !pick(cents[first / 4]) {
            continue;
        }
        let mg = model.groups.mass[g];
        p[0] += mg * state.motion[g].v[0];
        p[1] += mg * state.motion[g].v[1];
        m += mg;
    }
    [p[0] / m, p[1] / m]
}

/// Coefficient of restitution of a mass `mass` on `n` parallel contacts of stiffness `k`
/// and dashpot `c` whose total force is clipped at zero: `m x'' = -n max(0, k x + c x')`
/// integrated (RK4, 1e5 steps per natural period) from `x = 0, x' = 1` until the contact
/// opens (`x < 0`). Unclipped, this is `exp(-pi zeta / sqrt(1 - zeta^2))`.
fn clipped_restitution(mass: f64, n: f64, k: f64, c: f64) -> f64 {
    let w = (n * k / mass).sqrt();
    let h = 2.0 * std::f64::consts::PI / w * 1e-5;
    let acc = |x: f64, v: f64| -n * (k * x + c * v).max(0.0) / mass;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    loop {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x < 0.0 {
            return -v;
        }
    }
}

/// Test 4: a stiff 1 x 1 m block (one element) falls at 0.1 m/s onto a fixed base; its
/// two bottom element nodes touch the base's top edge. Each contact's dashpot is
/// `c = 2 zeta sqrt(k_n m_eff)` with `m_eff` the reduced mass of the node (M/4) and the
/// edge's interpolated mass (the base nodes', 2000 kg/m): for the block as a whole (mass
/// M on 2 springs) that is a damping ratio `zeta sqrt(2 m_eff / M)`. The total normal
/// force (spring plus dashpot) is clipped at zero, so the rebound is compared with the
/// clipped spring-dashpot value (integrated here), within 3%; the unclipped
/// `exp(-pi zeta / sqrt(1 - zeta^2))` is printed beside it.
#[test]
fn damped_rebound_matches_the_spring_dashpot_restitution() {
    let (k, zeta, v0): (f64, f64, f64) = (1.0e7, 0.3, 0.1);
    let text = format!(
        r#"
[[mesh.region]]
name = "base"
kind = "rectangle"
origin = [0.0, 0.0]
size = [4.0, 1.0]
divisions = [1, 1]
material = "rock"

[[mesh.region]]
name = "block"
kind = "rectangle"
origin = [1.5, 1.0001]
size = [1.0, 1.0]
divisions = [1, 1]
material = "rock"

[[mesh.node_set]]
name = "block_nodes"
box = [1.4, 1.00005, 2.6, 2.1]

[[material]]
name = "rock"
model = "elastic"
density = 2000.0
young = 1.0e11
poisson = 0.25

[contact]
normal_stiffness = {k}
shear_stiffness = {k}
friction = 30.0
damping_ratio = {zeta}

[[boundary]]
nodes = "base.bottom"
fix = "xy"

[[boundary]]
nodes = "base.top"
fix = "xy"

[[initial_velocity]]
nodes = "block_nodes"
value = [0.0, -{v0}]

[[stage]]
name = "drop"
kind = "dynamic"
duration = 0.1
"#
    );
    let (_, _, mut built) = build(&text);
    let solver = run_stages(&mut built);
    assert!(
        solver.contact().unwrap().contacts().is_empty(),
        "the block has not left the base"
    );
    let v = mean_velocity(&built.model, &built.state, |c| c[1] > 1.0);
    let e = v[1] / v0;
    let (mass, m_node, m_edge): (f64, f64, f64) = (2000.0, 500.0, 2000.0);
    let m_eff = m_node * m_edge / (m_node + m_edge);
    let c = 2.0 * zeta * (k * m_eff).sqrt();
    let zeta_block = zeta * (2.0 * m_eff / mass).sqrt();
    let expected = clipped_restitution(mass, 2.0, k, c);
    let unclipped = (-std::f64::consts::PI * zeta_block / (1.0 - zeta_block.powi(2)).sqrt()).exp();
    println!(
        "rebound e = {e} (clipped spring-dashpot {expected}, unclipped formula {unclipped}, \
         block damping ratio {zeta_block})"
    );
    assert!(rel(e, expected) < 0.03, "e = {e} vs {expected}");
    assert!(v[0].abs() < 1e-9, "sideways velocity {}", v[0]);
}

/// Test 6: the tension bar of the separation tests (10 x 1 m, weaker junction at x = 5)
/// pulled until it separates, then pushed back: the halves touch, carry the compression
/// through contact (the same axial stress on both sides) and interpenetrate only as much
/// as the penalty gives, `F / (n k_n)`.
#[test]
fn separated_halves_pushed_back_carry_compression_through_contact() {
    let k_n = 1.0e9;
    let material = |name: &str, extra: &str| {
        format!(
            "[[material]]\nname = \"{name}\"\nmodel = \"mohr-coulomb\"\ndensity = 2000.0\n\
             young = 1.0e8\npoisson = 0.3\ncohesion = 1.0e5\nfriction = 30.0\ntension = 1.0e4\n{extra}\n"
        )
    };
    let region = |name: &str, x0: f64, w: f64, n: u32, mat: &str| {
        format!(
            "[[mesh.region]]\nname = \"{name}\"\nkind = \"rectangle\"\norigin = [{x0}, 0.0]\n\
             size = [{w}, 1.0]\ndivisions = [{n}, 1]\nmaterial = \"{mat}\"\n\n"
        )
    };
    let mut t = region("a", 0.0, 4.0, 4, "strong");
    t += &region("weak", 4.0, 2.0, 2, "weak");
    t += &region("b", 6.0, 4.0, 4, "strong");
    t += &material("strong", "");
    t += &material("weak", "[material.separation]\ntension = 9900.0");
    t += &format!(
        r#"
[contact]
normal_stiffness = {k_n}
shear_stiffness = {k_n}
friction = 30.0

[[curve]]
name = "ramp"
points = [[0.0, 0.0], [0.5, 1.0], [100.0, 1.0]]

[[boundary]]
nodes = "a.left"
velocity = [-2.0e-4, 0.0]
velocity_components = "x"
curve = "ramp"
stages = ["pull"]

[[boundary]]
nodes = "b.right"
velocity = [2.0e-4, 0.0]
velocity_components = "x"
curve = "ramp"
stages = ["pull"]

[[boundary]]
nodes = "a.left"
velocity = [4.0e-4, 0.0]
velocity_components = "x"
stages = ["push"]

[[boundary]]
nodes = "b.right"
velocity = [-4.0e-4, 0.0]
velocity_components = "x"
stages = ["push"]

[[stage]]
name = "pull"
kind = "dynamic"
duration = 3.0
local_damping = 0.8

[[stage]]
name = "push"
kind = "dynamic"
duration = 4.0
local_damping = 0.8
"#
    );
    let (_, _, mut built) = build(&t);
    let solver = run_stages(&mut built);
    let (model, state) = (&built.model, &built.state);
    assert!(
        model.groups.len() > model.n_junctions,
        "the bar never separated"
    );
    let mut s = Vec::new();
    state.element_stresses(model, &mut s);
    let left = s[..5].iter().map(|v| v[0]).sum::<f64>() / 5.0;
    let right = s[5..].iter().map(|v| v[0]).sum::<f64>() / 5.0;
    let contacts = solver.contact().unwrap().contacts();
    let n = contacts.len() as f64;
    let max_pen = contacts.iter().map(|r| r.penetration).fold(0.0, f64::max);
    let total_fn: f64 = contacts.iter().map(|r| r.normal_force).sum();
    println!(
        "mean sxx left {left} Pa, right {right} Pa; {n} contacts, normal forces {total_fn} N/m, \
         largest penetration {max_pen:e} m (F/(n k_n) = {:e})",
        -left / (n * k_n)
    );
    assert!(n >= 2.0, "the halves do not touch");
    assert!(left < -1.0e3, "no compression carried: {left} Pa");
    assert!(rel(left, right) < 0.05, "left {left} vs right {right}");
    // The contacts carry the axial force (1 m high bar): sum of normal forces = |sxx|.
    assert!(rel(total_fn, -left) < 0.05, "contact forces {total_fn} N/m");
    assert!(
        max_pen > 0.0 && max_pen < 2.0 * (-left) / (n * k_n),
        "penetration {max_pen:e}"
    );
}

/// Separation and contact together give the same bits with 1 and 2 threads: the pulled
/// plate of the separation tests (1600 elements), with contact on, first pulled apart
/// then pushed back together so that the cracks close.
#[test]
fn separation_with_contact_is_deterministic_across_threads() {
    // The plate's own pull acts in the first stage only.
    let plate = pulled_plate([40.0, 10.0], [80, 20])
        .replace(
            "velocity_components = \"x\"\n",
            "velocity_components = \"x\"\nstages = [\"pull\"]\n",
        )
        .replace(
            "velocity_components = \"xy\"\n",
            "velocity_components = \"xy\"\nstages = [\"pull\"]\n",
        );
    let text = format!(
        r#"{plate}
[contact]
normal_stiffness = 1.0e8
shear_stiffness = 1.0e8
friction = 30.0

[[boundary]]
nodes = "left"
velocity = [0.1, 0.0]
velocity_components = "x"
stages = ["push"]

[[boundary]]
nodes = "right"
velocity = [-0.1, -0.02]
velocity_components = "xy"
stages = ["push"]

[[stage]]
name = "pull"
kind = "dynamic"
duration = 0.15

[[stage]]
name = "push"
kind = "dynamic"
duration = 0.15
"#
    );
    let run = |par: Par, threads: usize| {
        let (_, _, mut built) = build(&text);
        let mut contacts = 0usize;
        on_pool(threads, || {
            run_all(&mut built, par, |_, _, info| contacts += info.contacts);
        });
        let (model, state) = (&built.model, &built.state);
        let bits = state_bits(model, state);
        (bits, contacts, model.groups.len() - model.n_junctions)
    };
    let (seq, c_seq, s_seq) = run(Par::Seq, 1);
    let (two, c_two, s_two) = run(Par::Rayon, 2);
    println!("{c_seq} contact-steps, {s_seq} groups added by separation");
    assert!(
        c_seq > 1000 && s_seq > 10,
        "the test exercises neither contact nor separation"
    );
    assert_eq!((c_seq, s_seq), (c_two, s_two));
    let first = seq.iter().zip(&two).position(|(a, b)| a != b);
    assert!(
        first.is_none(),
        "1 and 2 threads differ first at value {first:?}"
    );
}
