//! Edge-to-node contact (issue: contact, tests 1-4 and 6; test 5, the broad phase
//! against an all-pairs search, is the proptest of flem-contact).
//!
//! Separate bodies are regions placed a small gap apart (`GAP`): points of different
//! regions closer than the merge tolerance are joined, farther ones are not.

mod common;
use common::*;
use flem::core::{Model, Par, Solver, State, StepParams};

/// Gap between bodies that start in contact [m] (well above the merge tolerance, well
/// below the penetrations of interest... except where stated).
const GAP: f64 = 1.0e-4;
const RHO: f64 = 2000.0;
const G: f64 = 9.81;

/// Elements whose reference centroid is above `y` (the upper body).
fn elements_above(model: &Model, y: f64) -> Vec<bool> {
    reference_centroids(model)
        .iter()
        .map(|c| c[1] > y)
        .collect()
}

/// Total contact force on the elements flagged in `upper` [N/m]: a record's force acts
/// on its node `p` (`-(f_n n + f_s t)`) and the opposite on its edge.
fn contact_force_on(solver: &Solver, upper: &[bool]) -> [f64; 2] {
    let mut f = [0.0; 2];
    for r in solver.contact().expect("contact stage").contacts() {
        let t = [r.normal[1], -r.normal[0]];
        let on_p = [
            -(r.normal_force * r.normal[0] + r.shear_force * t[0]),
            -(r.normal_force * r.normal[1] + r.shear_force * t[1]),
        ];
        let node_up = upper[r.node as usize / 4];
        let edge_up = upper[r.element as usize];
        for d in 0..2 {
            if node_up {
                f[d] += on_p[d];
            }
            if edge_up {
                f[d] -= on_p[d];
            }
        }
    }
    f
}

/// Mass-weighted mean velocity and position of the groups of the flagged elements.
fn body_motion(model: &Model, state: &State, upper: &[bool]) -> ([f64; 2], [f64; 2], f64) {
    let (mut p, mut x, mut m) = ([0.0; 2], [0.0; 2], 0.0);
    for g in 0..model.groups.len() {
        let first = model.groups.members_of(g)[0] as usize;
        if !upper[first / 4] {
            continue;
        }
        let mg = model.groups.mass[g];
        let mo = &state.motion[g];
        for d in 0..2 {
            p[d] += mg * mo.v[d];
            x[d] += mg * mo.x[d];
        }
        m += mg;
    }
    ([p[0] / m, p[1] / m], [x[0] / m, x[1] / m], m)
}

fn elastic(name: &str, young: f64) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nmodel = \"elastic\"\ndensity = {RHO}\n\
         young = {young}\npoisson = 0.25\n\n"
    )
}

fn region(name: &str, origin: [f64; 2], size: [f64; 2], div: [u32; 2], mat: &str) -> String {
    format!(
        "[[mesh.region]]\nname = \"{name}\"\nkind = \"rectangle\"\norigin = [{}, {}]\n\
         size = [{}, {}]\ndivisions = [{}, {}]\nmaterial = \"{mat}\"\n\n",
        origin[0], origin[1], size[0], size[1], div[0], div[1]
    )
}

/// A 1 x 1 m block of 2 x 2 elements on a 4 x 1 m base of 8 x 2 (base points every
/// 0.5 m, block points offset by 0.25 m, so nodes of both bodies sit on edges of the
/// other), gravity `g (sin theta, -cos theta)`.
fn block_on_base(theta_deg: f64, friction_deg: f64, k_n: f64, stages: &str) -> String {
    let th = theta_deg.to_radians();
    let mut t = format!("gravity = [{}, {}]\n\n", G * th.sin(), -G * th.cos());
    t += &region("base", [0.0, 0.0], [4.0, 1.0], [8, 2], "base");
    t += &region("block", [1.25, 1.0 + GAP], [1.0, 1.0], [2, 2], "block");
    t += &format!(
        "[[mesh.node_set]]\nname = \"block_nodes\"\nbox = [1.2, {}, 2.3, 2.1]\n\n",
        1.0 + 0.5 * GAP
    );
    t += &elastic("base", 1.0e9);
    t += &elastic("block", 1.0e9);
    t += &format!(
        "[contact]\nnormal_stiffness = {k_n}\nshear_stiffness = {k_n}\nfriction = {friction_deg}\n\n\
         [[boundary]]\nnodes = \"base.bottom\"\nfix = \"xy\"\n\n{stages}"
    );
    t
}

/// Test 1: a block resting on a base under gravity carries its weight through contact
/// (0.5%), with the penetration `W / (n k_n)` over its `n` contacts, and does not drift
/// over 10^5 steps.
#[test]
fn block_rests_on_base_with_its_weight_in_contact() {
    let k_n = 1.0e8;
    let stages = "[[stage]]\nname = \"settle\"\nkind = \"equilibrium\"\ntolerance = 1e-8\n\
                  max_steps = 200000\n";
    let (_, _, mut built) = build(&block_on_base(0.0, 30.0, k_n, stages));
    let upper = elements_above(&built.model, 1.0);
    let mut solver = Solver::new(&built.model, Par::Rayon);
    let plan = built.stages[0].clone();
    flem::core::run_stage(
        0,
        &plan,
        &mut built.model,
        &mut built.state,
        &mut solver,
        &mut flem::core::stage::NullObserver,
        None,
    )
    .expect("settle");
    let weight = RHO * G * 1.0;
    let f = contact_force_on(&solver, &upper);
    let contacts = solver.contact().unwrap().contacts();
    let n = contacts.len() as f64;
    let mean_pen = contacts.iter().map(|r| r.penetration).sum::<f64>() / n;
    println!(
        "{n} contacts, force on block {f:?} N/m (weight {weight}), mean penetration {mean_pen:e} m \
         (W/(n k_n) = {:e})",
        weight / (n * k_n)
    );
    // Contacts are per element node: the 3 points of the block's base (4 element nodes:
    // the middle point has two) on base edges, and the 2 base points under the block (2
    // element nodes each) on the block's edges. A surface point so carries in proportion
    // to its tributary length.
    assert_eq!(n, 8.0);
    assert!(
        rel(f[1], weight) < 0.005,
        "contact force {} vs weight {weight}",
        f[1]
    );
    assert!(
        f[0].abs() < 1e-6 * weight,
        "horizontal contact force {}",
        f[0]
    );
    assert!(
        rel(mean_pen, weight / (n * k_n)) < 0.02,
        "penetration {mean_pen:e}"
    );
    assert!(contacts.iter().all(|r| r.normal_force >= 0.0));

    // 10^5 undamped steps from equilibrium: the block stays where it is.
    let (_, x0, _) = body_motion(&built.model, &built.state, &upper);
    let params = StepParams {
        dt: built.dt,
        local_damping: 0.0,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    let mut worst: f64 = 0.0;
    for step in 0..100_000 {
        solver
            .step(&built.model, &mut built.state, &params)
            .unwrap();
        if step % 100 == 0 {
            let (_, x, _) = body_motion(&built.model, &built.state, &upper);
            worst = worst.max((x[0] - x0[0]).abs()).max((x[1] - x0[1]).abs());
        }
    }
    println!("largest drift of the block over 1e5 steps: {worst:e} m");
    assert!(
        worst < 0.05 * mean_pen,
        "block drifted {worst:e} m (penetration {mean_pen:e} m)"
    );
}

/// Test 2: on an incline (tilted gravity) the block slides with
/// `a = g (sin(theta) - mu cos(theta))` when `tan(theta) > mu`, and sticks when
/// `tan(theta) < mu`. Stage 1 settles it with its x held; stage 2 lets it go.
fn incline(theta_deg: f64, friction_deg: f64) -> (f64, f64, f64) {
    let stages = "[[boundary]]\nnodes = \"block_nodes\"\nfix = \"x\"\nstages = [\"settle\"]\n\n\
                  [[stage]]\nname = \"settle\"\nkind = \"equilibrium\"\ntolerance = 1e-8\n\
                  max_steps = 200000\n\n\
                  [[stage]]\nname = \"slide\"\nkind = \"dynamic\"\nduration = 0.5\n";
    let (_, _, mut built) = build(&block_on_base(theta_deg, friction_deg, 1.0e8, stages));
    let upper = elements_above(&built.model, 1.0);
    let mut history = Vec::new();
    let mut x_start = None;
    run_all(&mut built, Par::Rayon, |model, state, info| {
        if info.stage == 1 {
            let (v, x, _) = body_motion(model, state, &upper);
            x_start.get_or_insert(x[0]);
            history.push((state.time, v[0], x[0]));
        }
    });
    let t0 = history[0].0;
    // Least-squares slope of v(t) over the last 80% of the stage.
    let pts: Vec<(f64, f64)> = history
        .iter()
        .filter(|h| h.0 - t0 > 0.1)
        .map(|h| (h.0, h.1))
        .collect();
    let n = pts.len() as f64;
    let (mt, mv) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let a = pts.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    let moved = history.last().unwrap().2 - x_start.unwrap();
    // Largest excursion over the second half of the stage, from its start.
    let half = &history[history.len() / 2..];
    let late = half
        .iter()
        .map(|h| (h.2 - half[0].2).abs())
        .fold(0.0, f64::max);
    (a, moved, late)
}

#[test]
fn block_slides_down_a_steep_incline_at_the_coulomb_rate() {
    let (theta, phi) = (30f64.to_radians(), 20f64.to_radians());
    let expected = G * (theta.sin() - phi.tan() * theta.cos());
    let (a, moved, _) = incline(30.0, 20.0);
    println!(
        "incline 30 deg, mu = tan 20 deg: a = {a} m/s^2 (expected {expected}), moved {moved} m"
    );
    assert!(rel(a, expected) < 0.01, "a = {a} vs {expected}");
}

#[test]
fn block_sticks_on_a_gentle_incline() {
    let (a, moved, late) = incline(15.0, 20.0);
    // Sliding freely it would move g sin(15) t^2 / 2 = 0.32 m. On release the block
    // settles by about 1e-4 m: the elastic shear of the contacts (W sin(15) / (8 k_s) =
    // 6e-6 m) plus a partial slip of the lightly loaded uphill nodes (the friction at the
    // base tilts the normal-force distribution); then it only vibrates, without creep.
    println!(
        "incline 15 deg, mu = tan 20 deg: a = {a} m/s^2, moved {moved} m, \
         excursion over the second half {late} m"
    );
    assert!(moved.abs() < 1.0e-3, "block moved {moved} m");
    assert!(late < 3.0e-5, "block creeps: {late} m over the second half");
}

/// Test 3: two elastic blocks, one moving at 1 m/s, collide: the total momentum is
/// conserved to 1e-9 (relative), the contact never pulls, momentum is transferred, and no
/// kinetic energy is gained. `velocity` is block a's initial velocity: head-on (`vy = 0`,
/// the faces' points line up exactly and meet vertex on vertex) or oblique.
fn colliding_blocks(velocity: [f64; 2]) {
    let mut t = region("a", [0.0, 0.0], [1.0, 1.0], [2, 2], "rock");
    t += &region("b", [1.0 + GAP, 0.0], [1.0, 1.0], [2, 2], "rock");
    t += "[[mesh.node_set]]\nname = \"a_nodes\"\nbox = [-0.1, -0.1, 1.00001, 1.1]\n\n";
    t += &elastic("rock", 1.0e8);
    t += "[contact]\nnormal_stiffness = 1.0e8\nshear_stiffness = 1.0e8\nfriction = 30.0\n\n";
    t += &format!(
        "[[initial_velocity]]\nnodes = \"a_nodes\"\nvalue = [{}, {}]\n\n",
        velocity[0], velocity[1]
    );
    t += "\
          [[stage]]\nname = \"crash\"\nkind = \"dynamic\"\nduration = 0.1\n";
    let (_, _, built) = build(&t);
    let (model, mut state) = (built.model, built.state);
    let upper: Vec<bool> = reference_centroids(&model)
        .iter()
        .map(|c| c[0] > 1.0)
        .collect();
    let momentum = |state: &State| {
        let mut p = [0.0; 2];
        for (g, mo) in state.motion.iter().enumerate() {
            for d in 0..2 {
                p[d] += model.groups.mass[g] * mo.v[d];
            }
        }
        p
    };
    let p0 = momentum(&state);
    let p0_norm = p0[0].hypot(p0[1]);
    let mut solver = Solver::new(&model, Par::Rayon);
    solver.prepare(&model, &mut state).unwrap();
    let params = StepParams {
        dt: built.dt,
        local_damping: 0.0,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    let kinetic = |state: &State| flem::core::step::kinetic_energy(&model, state);
    let e0 = kinetic(&state);
    let (mut worst, mut touched, mut min_fn) = (0.0f64, 0usize, f64::INFINITY);
    let steps = (0.1 / built.dt).ceil() as usize;
    for _ in 0..steps {
        solver.step(&model, &mut state, &params).unwrap();
        let p = momentum(&state);
        worst = worst.max((p[0] - p0[0]).hypot(p[1] - p0[1]) / p0_norm);
        let contacts = solver.contact().unwrap().contacts();
        touched += contacts.len();
        for r in contacts {
            min_fn = min_fn.min(r.normal_force);
        }
    }
    let (vb, _, _) = body_motion(&model, &state, &upper);
    let e1 = kinetic(&state);
    println!(
        "v0 {velocity:?}: {steps} steps, {touched} contact-steps, momentum error {worst:e}, smallest normal force \
         {min_fn:e}, block b velocity {vb:?}, kinetic energy {e1} J/m of {e0}"
    );
    // Apart again, the blocks keep part of the energy as vibration: the kinetic energy
    // cannot exceed what there was (an unstable contact step would pump it up).
    assert!(
        solver.contact().unwrap().contacts().is_empty(),
        "still in contact"
    );
    assert!(e1 <= e0 * (1.0 + 1e-6), "kinetic energy grew: {e1} > {e0}");
    assert!(touched > 0, "the blocks never touched");
    assert!(worst < 1e-9, "momentum error {worst:e}");
    assert!(min_fn >= 0.0, "a contact pulled: {min_fn}");
    assert!(
        vb[0] > 0.5 && vb[0] < 1.0,
        "block b did not pick up the momentum: {vb:?}"
    );
}

#[test]
fn colliding_blocks_conserve_momentum_and_never_pull() {
    colliding_blocks([1.0, 0.2]);
}

/// Head-on: the struck face points meet vertex on vertex and the faces dent and bulge at
/// them (a node there must be pushed through one edge only, and never slip into the gap of
/// a dented vertex unseen).
#[test]
fn colliding_blocks_head_on_conserve_energy_and_never_pull() {
    colliding_blocks([1.0, 0.0]);
}
