//! Results do not depend on the thread count (core verification test 7): the same
//! scenario run sequentially, on a 1-thread pool and on a 2-thread pool gives bitwise
//! identical positions, velocities and stresses.

mod common;
use common::*;
use flem::core::{Par, State};

/// The slope with its first stage settled by `method` (explicit or implicit).
fn run_with(par: Par, threads: usize, method: &str) -> State {
    // Large enough for many element and group chunks; loads of every kind.
    let text = r#"
gravity = [0.0, -9.81]

[[mesh.region]]
name = "slope"
kind = "quad"
corners = [[0.0, 0.0], [40.0, 0.0], [40.0, 10.0], [0.0, 20.0]]
divisions = [60, 30]
material = "soil"

[[material]]
name = "soil"
model = "elastic"
density = 2000.0
young = 5.0e7
poisson = 0.3

[[mesh.node_set]]
name = "toe"
point = [40.0, 10.0]

[[boundary]]
nodes = "left"
fix = "x"

[[boundary]]
nodes = "right"
fix = "x"

[[boundary]]
nodes = "bottom"
fix = "xy"

[[pressure]]
edges = "top"
value = 2.0e4

[[nodal_force]]
nodes = "toe"
value = [-1.0e4, 0.0]

[[stage]]
name = "settle"
kind = "equilibrium"
method = "METHOD"
max_steps = 300

[[stage]]
name = "shake"
kind = "dynamic"
duration = 0.05
viscous_alpha = 2.0
"#
    .replace("METHOD", method);
    let (_, _, mut built) = build(&text);
    on_pool(threads, || run_all(&mut built, par, |_, _, _| {}));
    built.state
}

fn bits(state: &State) -> Vec<u64> {
    let mut out = Vec::new();
    for m in &state.motion {
        out.extend(m.x.iter().chain(&m.v).map(|v| v.to_bits()));
    }
    for s in &state.stress {
        out.extend(s.iter().flatten().map(|v| v.to_bits()));
    }
    out.extend(state.force.iter().flatten().map(|v| v.to_bits()));
    out
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    same_bits_for_any_thread_count("explicit");
}

/// The implicit start's element passes (assembly, stress update) follow the run's `Par`.
#[test]
fn implicit_start_gives_identical_bits_for_any_thread_count() {
    same_bits_for_any_thread_count("implicit");
}

fn same_bits_for_any_thread_count(method: &str) {
    let seq = bits(&run_with(Par::Seq, 1, method));
    let one = bits(&run_with(Par::Rayon, 1, method));
    let two = bits(&run_with(Par::Rayon, 2, method));
    assert_eq!(seq.len(), two.len());
    assert!(seq == one, "sequential and 1-thread runs differ");
    let first = seq.iter().zip(&two).position(|(a, b)| a != b);
    assert!(
        first.is_none(),
        "1 and 2 threads differ first at value {first:?}"
    );
}

/// The direct shear of `data/direct_shear/` (8 x 4, softening trigger, contact along
/// the joint): the same bits, groups included, sequentially and on 1 and 2 threads.
#[test]
fn direct_shear_with_the_softening_trigger_gives_identical_bits() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/direct_shear/direct_shear.toml"
    ))
    .unwrap();
    let run = |par: Par, threads: usize| {
        let (_, _, mut built) = build(&text);
        on_pool(threads, || run_all(&mut built, par, |_, _, _| {}));
        let separated = built.model.groups.len() - built.model.n_junctions;
        (state_bits(&built.model, &built.state), separated)
    };
    let (seq, separated) = run(Par::Seq, 1);
    assert!(
        separated >= 7,
        "{separated} new groups: the joint did not open"
    );
    assert!(
        seq == run(Par::Rayon, 1).0,
        "sequential and 1-thread runs differ"
    );
    assert!(seq == run(Par::Rayon, 2).0, "1 and 2 threads differ");
}
