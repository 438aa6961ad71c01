//! The force law branch by branch: incremental normal force, no tension, Coulomb limit,
//! sliding over a vertex (handover, no double count), damping, history restore,
//! exposed edges, thread-count determinism.

mod common;

use common::*;
use flem_contact::{ContactConfig, ContactRecord, ContactStats, ContactSystem, HistoryEntry, Par};

const K_N: f64 = 1.614e6;
const K_S: f64 = 4.03e5;

fn cfg(friction_deg: f64, cohesion: f64) -> ContactConfig {
    ContactConfig::uniform(0.01, 0.1, params(K_N, K_S, friction_deg, cohesion)).unwrap()
}

fn step(
    sys: &mut ContactSystem,
    mesh: &Mesh,
    du: &[[f64; 2]],
    force: &mut Vec<[f64; 2]>,
) -> ContactStats {
    force.clear();
    force.resize(mesh.n(), [0.0; 2]);
    sys.compute(
        &mesh.x,
        du,
        &mesh.mass,
        &mesh.group,
        1e-4,
        force,
        Par::Rayon,
    )
    .unwrap()
}

/// A unit square (element 0) and a half-width square (element 1) above it, its bottom at
/// `y_bottom`: contact is between element 1's two bottom nodes and element 0's top edge.
fn two_blocks(y_bottom: f64) -> Mesh {
    let mut m = Mesh::default();
    m.rect(0.0, 0.0, 1.0, 1.0);
    m.rect(0.25, y_bottom, 0.75, y_bottom + 0.5);
    m
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn normal_force_is_k_n_times_penetration_when_pushed_at_constant_rate() {
    let v_dt = 1e-4;
    // Starts half a step outside: the first detection happens mid-step.
    let mut mesh = two_blocks(1.0 + 0.5 * v_dt);
    let mut sys = mesh.system(cfg(30.0, 0.0));
    let mut force = Vec::new();
    let mut du = vec![[0.0; 2]; mesh.n()];
    let top = 1u32;
    for n in 1..=50 {
        mesh.translate(top, [0.0, -v_dt], &mut du);
        let st = step(&mut sys, &mesh, &du, &mut force);
        assert_eq!(st.contacts, 2, "step {n}");
        for r in sys.contacts() {
            let pen = 1.0 - mesh.x[r.node as usize][1];
            assert!(close(r.penetration, pen, 1e-9));
            assert!(
                close(r.normal_force, K_N * pen, 1e-9),
                "step {n}: {} vs {}",
                r.normal_force,
                K_N * pen
            );
            assert!(r.shear_force.abs() < 1e-9 * r.normal_force);
        }
        // Each bottom node of the top block is pushed up by k_n * penetration.
        for k in [0, 1] {
            let p = mesh.node(top, k) as usize;
            assert!(close(force[p][1], K_N * (1.0 - mesh.x[p][1]), 1e-9));
        }
    }
}

#[test]
fn a_pull_gives_zero_force_and_drops_the_history() {
    let delta = 1e-3;
    // Geometric separation: pushed in, then lifted clear.
    let mut mesh = two_blocks(1.0 - delta);
    let mut sys = mesh.system(cfg(30.0, 0.0));
    let mut force = Vec::new();
    let mut du = vec![[0.0; 2]; mesh.n()];
    assert_eq!(step(&mut sys, &mesh, &du, &mut force).contacts, 2);
    assert_eq!(sys.history().len(), 2);
    mesh.translate(1, [0.0, 1.5 * delta], &mut du);
    let st = step(&mut sys, &mesh, &du, &mut force);
    assert_eq!(st.contacts, 0);
    assert!(force.iter().all(|f| *f == [0.0; 2]));
    assert!(sys.history().is_empty());

    // A pull while still overlapping: the incremental spring force goes negative before
    // the geometry opens (history restored smaller than k_n * y'), so the contact breaks.
    let mut mesh = two_blocks(1.0 - delta);
    let mut sys = mesh.system(cfg(30.0, 0.0));
    let mut du = vec![[0.0; 2]; mesh.n()];
    let hist: Vec<HistoryEntry> = [0, 1]
        .iter()
        .map(|&k| HistoryEntry {
            node: mesh.node(1, k),
            element: 0,
            local: 2,
            normal_force: 0.3 * K_N * delta,
            shear_force: 0.0,
        })
        .collect();
    sys.set_history(&hist);
    assert_eq!(sys.history(), hist);
    mesh.translate(1, [0.0, 0.5 * delta], &mut du);
    let st = step(&mut sys, &mesh, &du, &mut force);
    assert_eq!((st.contacts, st.broken), (0, 2));
    assert!(force.iter().all(|f| *f == [0.0; 2]));
    assert!(sys.history().is_empty());
    // Next step with no motion: still overlapping, so it is a new contact from k_n * y'.
    let st = step(&mut sys, &mesh, &vec![[0.0; 2]; mesh.n()], &mut force);
    assert_eq!(st.contacts, 2);
    assert!(close(
        sys.contacts()[0].normal_force,
        0.5 * K_N * delta,
        1e-9
    ));
}

#[test]
fn shear_force_is_capped_by_coulomb_with_cohesion() {
    let delta = 1e-3;
    let (phi, c) = (30.0f64, 2.0e3);
    let mut mesh = two_blocks(1.0 - delta);
    let mut sys = mesh.system(cfg(phi, c));
    let mut force = Vec::new();
    let mut du = vec![[0.0; 2]; mesh.n()];
    step(&mut sys, &mesh, &du, &mut force);
    let f_n = K_N * delta;
    // Tributary length of a bottom node of the 0.5 x 0.5 block: half of two 0.5 edges.
    let l = 0.5;
    let cap = f_n * phi.to_radians().tan() + c * l;

    // Small shear: elastic, f_s = k_s du_s, not sliding. Element 0's top edge runs from
    // (1, 1) to (0, 1): moving +x is du_s < 0.
    let s = 0.1 * cap / K_S;
    mesh.translate(1, [s, 0.0], &mut du);
    let st = step(&mut sys, &mesh, &du, &mut force);
    assert_eq!((st.contacts, st.sliding), (2, 0));
    for r in sys.contacts() {
        assert!(close(r.shear_force, -K_S * s, 1e-9));
        assert!(close(r.normal_force, f_n, 1e-9));
        assert!(!r.sliding);
    }
    // Large shear: at the cap, sliding, the force on p resisting the motion.
    mesh.translate(1, [10.0 * cap / K_S, 0.0], &mut du);
    let st = step(&mut sys, &mesh, &du, &mut force);
    assert_eq!((st.contacts, st.sliding), (2, 2));
    for r in sys.contacts() {
        assert!(close(r.shear_force, -cap, 1e-12));
        assert!(r.sliding);
        assert!(close(force[r.node as usize][0], -cap, 1e-12));
    }
    // The capped value is the history: moving back by a little unloads elastically.
    mesh.translate(1, [-0.5 * cap / K_S, 0.0], &mut du);
    let st = step(&mut sys, &mesh, &du, &mut force);
    assert_eq!(st.sliding, 0);
    for r in sys.contacts() {
        assert!(close(r.shear_force, -0.5 * cap, 1e-9));
    }
}

/// Two unit squares side by side (joined, or only touching at coincident nodes) and a
/// small diamond whose bottom vertex `p` is pressed `delta` into their top edges, then
/// slid across the shared vertex at x = 1.
fn slide_over_vertex(joined: bool, dx: f64) {
    let delta = 1e-3;
    let mut m = Mesh::default();
    let a = m.rect(0.0, 0.0, 1.0, 1.0);
    let b = m.rect(1.0, 0.0, 2.0, 1.0);
    if joined {
        let (a1, b0) = (m.node(a, 1), m.node(b, 0));
        m.join(a1, b0);
        let (a2, b3) = (m.node(a, 2), m.node(b, 3));
        m.join(a2, b3);
    }
    let yb = 1.0 - delta;
    let d = m.quad([[0.5, yb], [0.7, yb + 0.2], [0.5, yb + 0.4], [0.3, yb + 0.2]]);
    let p = m.node(d, 0);
    let (phi, c) = (30.0f64, 0.0);
    let mut sys = m.system(cfg(phi, c));
    let mut force = Vec::new();
    let mut du = vec![[0.0; 2]; m.n()];
    let f_n = K_N * delta;
    let cap = f_n * phi.to_radians().tan();
    let steps = (1.0 / dx).round() as usize;
    let mut handovers = 0;
    let mut on_b = false;
    for n in 0..=steps {
        if n > 0 {
            m.translate(d, [dx, 0.0], &mut du);
        }
        let st = step(&mut sys, &m, &du, &mut force);
        handovers += st.handovers;
        let mine: Vec<_> = sys.contacts().iter().filter(|r| r.node == p).collect();
        assert_eq!(
            mine.len(),
            1,
            "step {n} at x = {}: {mine:?}",
            m.x[p as usize][0]
        );
        let r = mine[0];
        assert!(
            close(r.normal_force, f_n, 1e-12),
            "step {n}: {}",
            r.normal_force
        );
        // Shear builds up elastically to the cap, then slides; it carries over the vertex.
        let f_s = -(K_S * n as f64 * dx).min(cap);
        assert!(close(r.shear_force, f_s, 1e-9), "step {n}: {r:?} vs {f_s}");
        assert_eq!(r.sliding, K_S * n as f64 * dx > cap, "step {n}");
        // The edge in contact is A's top edge up to and at the vertex, B's after it.
        let x_p = m.x[p as usize][0];
        let expect = if x_p <= 1.0 { a } else { b };
        assert_eq!(r.element, expect, "step {n} at x = {x_p}");
        on_b |= r.element == b;
        // Force on p: exactly k_n delta up (the other contacts near the vertex, of the
        // squares' corner nodes against the diamond, act on p as an edge node; subtract
        // them via the records).
        let mut fy = force[p as usize][1];
        let mut fx = force[p as usize][0];
        for o in sys.contacts().iter().filter(|r| r.node != p) {
            let e = sys.exposed_edges()[o.edge as usize];
            if e.i == p || e.j == p {
                // Recompute that pair's share on p from its record.
                let t = [o.normal[1], -o.normal[0]];
                let fo = [
                    o.shear_force * t[0] + o.normal_force * o.normal[0],
                    o.shear_force * t[1] + o.normal_force * o.normal[1],
                ];
                let (xi, xj) = (m.x[e.i as usize], m.x[e.j as usize]);
                let w = ((o.point[0] - xi[0]) * (xj[0] - xi[0])
                    + (o.point[1] - xi[1]) * (xj[1] - xi[1]))
                    / ((xj[0] - xi[0]).powi(2) + (xj[1] - xi[1]).powi(2));
                let share = if e.j == p { w } else { 1.0 - w };
                fx -= share * fo[0];
                fy -= share * fo[1];
            }
        }
        assert!(close(fy, f_n, 1e-9), "step {n}: fy {fy} vs {f_n}");
        assert!(close(fx, f_s, 1e-9), "step {n}: fx {fx}");
    }
    assert!(on_b);
    assert!(handovers >= 1);
}

#[test]
fn sliding_over_a_joined_vertex_keeps_the_force() {
    slide_over_vertex(true, 1.0 / 16.0); // lands exactly on the vertex at step 8
    slide_over_vertex(true, 1.0 / 1024.0); // small steps, mostly within the skin
}

#[test]
fn sliding_over_a_coincident_separated_vertex_keeps_the_force() {
    slide_over_vertex(false, 1.0 / 16.0);
    slide_over_vertex(false, 1.0 / 1024.0);
}

#[test]
fn a_node_exactly_at_a_vertex_touches_one_edge_only() {
    for joined in [true, false] {
        let delta = 1e-3;
        let mut m = Mesh::default();
        let a = m.rect(0.0, 0.0, 1.0, 1.0);
        let b = m.rect(1.0, 0.0, 2.0, 1.0);
        if joined {
            let (a1, b0) = (m.node(a, 1), m.node(b, 0));
            m.join(a1, b0);
            let (a2, b3) = (m.node(a, 2), m.node(b, 3));
            m.join(a2, b3);
        }
        let yb = 1.0 - delta;
        let d = m.quad([[1.0, yb], [1.2, yb + 0.2], [1.0, yb + 0.4], [0.8, yb + 0.2]]);
        let p = m.node(d, 0);
        let mut sys = m.system(cfg(30.0, 0.0));
        let mut force = Vec::new();
        step(&mut sys, &m, &vec![[0.0; 2]; m.n()], &mut force);
        let mine: Vec<_> = sys.contacts().iter().filter(|r| r.node == p).collect();
        assert_eq!(mine.len(), 1, "joined = {joined}: {mine:?}");
        assert!(close(mine[0].normal_force, K_N * delta, 1e-12));
    }
}

/// The two blocks with law `p`, the top one pushed down by `v_dt` a step for three steps
/// of duration `dt`, from just touching.
struct Pressed {
    mesh: Mesh,
    sys: ContactSystem,
    du: Vec<[f64; 2]>,
    force: Vec<[f64; 2]>,
}

fn pressed(p: flem_contact::ContactParams, v_dt: f64, dt: f64) -> Pressed {
    let mut mesh = two_blocks(1.0);
    let mut sys = mesh.system(ContactConfig::uniform(0.01, 0.1, p).unwrap());
    let mut du = vec![[0.0; 2]; mesh.n()];
    let mut force = vec![[0.0; 2]; mesh.n()];
    for _ in 0..3 {
        mesh.translate(1, [0.0, -v_dt], &mut du);
        sys.compute(
            &mesh.x,
            &du,
            &mesh.mass,
            &mesh.group,
            dt,
            &mut force,
            Par::Rayon,
        )
        .unwrap();
    }
    Pressed {
        mesh,
        sys,
        du,
        force,
    }
}

#[test]
fn dashpot_adds_to_the_spring_but_not_to_the_history() {
    let v_dt = 1e-4;
    let dt = 1e-4;
    let zeta = 0.2;
    let Pressed {
        mut mesh,
        mut sys,
        mut du,
        mut force,
    } = pressed(params(K_N, K_S, 30.0, 0.0).with_damping(zeta), v_dt, dt);
    // Unit masses everywhere: m_eff = 1/2.
    let c_n = 2.0 * zeta * (K_N * 0.5f64).sqrt();
    for r in sys.contacts() {
        assert!(close(
            r.normal_force,
            K_N * 3.0 * v_dt + c_n * v_dt / dt,
            1e-9
        ));
    }
    for h in sys.history() {
        assert!(close(h.normal_force, K_N * 3.0 * v_dt, 1e-9));
    }
    // Opening fast: spring still compressed, dashpot would pull: applied force clipped at 0,
    // contact kept.
    mesh.translate(1, [0.0, 0.5 * v_dt], &mut du);
    let st = sys
        .compute(
            &mesh.x,
            &du,
            &mesh.mass,
            &mesh.group,
            1e-7,
            &mut force,
            Par::Rayon,
        )
        .unwrap();
    assert_eq!((st.contacts, st.broken), (2, 0));
    assert!(sys.contacts().iter().all(|r| r.normal_force == 0.0));
    assert!(sys
        .history()
        .iter()
        .all(|h| close(h.normal_force, K_N * 2.5 * v_dt, 1e-9)));
}

/// A step without a duration (`dt` = 0) has no dashpot: with damping, a contact moving
/// in carries the spring force alone, finite, as an undamped law gives it.
#[test]
fn a_step_without_a_duration_has_no_dashpot() {
    let v_dt = 1e-4;
    let damped = params(K_N, K_S, 30.0, 0.0).with_damping(0.2);
    let undamped = params(K_N, K_S, 30.0, 0.0);
    let normal_forces = |p, dt: f64| -> Vec<f64> {
        let Pressed { sys, force, .. } = pressed(p, v_dt, dt);
        assert!(force.iter().flatten().all(|f| f.is_finite()));
        sys.contacts().iter().map(|r| r.normal_force).collect()
    };
    let (damped_still, spring) = (normal_forces(damped, 0.0), normal_forces(undamped, 0.0));
    assert_eq!(damped_still.len(), 2);
    assert_eq!(damped_still, spring);
    assert!(spring.iter().all(|&f| close(f, K_N * 3.0 * v_dt, 1e-9)));
    // With a duration the same motion is damped (the dashpot adds `c_n v`).
    let damped_moving = normal_forces(damped, 1e-4);
    assert!(damped_moving.iter().all(|&f| f > 1.5 * K_N * 3.0 * v_dt));
}

#[test]
fn history_survives_restore_and_topology_update() {
    let delta = 1e-3;
    let mut mesh = two_blocks(1.0 - delta);
    let mut sys = mesh.system(cfg(30.0, 1e3));
    let mut force = Vec::new();
    let mut du = vec![[0.0; 2]; mesh.n()];
    step(&mut sys, &mesh, &du, &mut force);
    mesh.translate(1, [1e-4, -1e-4], &mut du);
    step(&mut sys, &mesh, &du, &mut force);
    let reference = force.clone();
    let h = sys.history();
    assert_eq!(h.len(), 2);

    let zero = vec![[0.0; 2]; mesh.n()];
    let mut again = Vec::new();
    // Restart: a new system with the saved history, no motion: same forces.
    let mut restarted = mesh.system(cfg(30.0, 1e3));
    restarted.set_history(&h);
    step(&mut restarted, &mesh, &zero, &mut again);
    assert_eq!(again, reference);
    // Same topology again (a separation elsewhere would do this): history kept.
    sys.update_topology(&mesh.elements, &mesh.material, &mesh.group, &mesh.x)
        .unwrap();
    assert_eq!(sys.history(), h);
    step(&mut sys, &mesh, &zero, &mut again);
    assert_eq!(again, reference);
    sys.clear_history();
    assert!(sys.history().is_empty());
}

#[test]
fn exposed_edges_of_a_patch_before_and_after_separation() {
    // 2x2 unit patch in element-node storage, mesh points on a 3x3 grid.
    let mut m = Mesh::default();
    let mut point = Vec::new();
    for ey in 0..2 {
        for ex in 0..2 {
            m.rect(ex as f64, ey as f64, ex as f64 + 1.0, ey as f64 + 1.0);
            for (dx, dy) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                point.push((ey + dy) * 3 + ex + dx);
            }
        }
    }
    m.group = point.clone();
    let sys = m.system(cfg(30.0, 0.0));
    assert_eq!(sys.exposed_edges().len(), 8);
    assert_eq!(sys.candidate_nodes().len(), 12);
    // Full separation of the centre point (4): its element nodes get their own groups.
    let mut sys = sys;
    for (n, g) in m.group.iter_mut().enumerate() {
        if *g == 4 {
            *g = 100 + n as u32;
        }
    }
    sys.update_topology(&m.elements, &m.material, &m.group, &m.x)
        .unwrap();
    assert_eq!(sys.exposed_edges().len(), 16);
    let centre: Vec<u32> = (0..16).filter(|&n| point[n as usize] == 4).collect();
    let interior = sys
        .exposed_edges()
        .iter()
        .filter(|e| centre.contains(&e.i) || centre.contains(&e.j))
        .count();
    assert_eq!(interior, 8);
    for c in centre {
        assert!(sys.candidate_nodes().contains(&c));
    }
    // The separated faces touch exactly (y' = 0), but nodes joined at the outer ends
    // exclude each other; only the separated centre nodes may see the opposite faces.
    let mut force = vec![[0.0; 2]; 16];
    let st = sys
        .compute(
            &m.x,
            &vec![[0.0; 2]; 16],
            &m.mass,
            &m.group,
            1e-4,
            &mut force,
            Par::Rayon,
        )
        .unwrap();
    assert!(force.iter().all(|f| *f == [0.0; 2]), "{st:?}");
}

/// A grid of separated, slightly compressed, jittered elements (every element its own
/// group), big enough for the parallel paths.
fn compressed_grid(nx: usize, ny: usize) -> Mesh {
    let mut m = Mesh::default();
    let h = 1.0;
    let pitch = 0.99 * h;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for j in 0..ny {
        for i in 0..nx {
            let (x0, y0) = (i as f64 * pitch, j as f64 * pitch);
            let mut c = [[x0, y0], [x0 + h, y0], [x0 + h, y0 + h], [x0, y0 + h]];
            for p in c.iter_mut() {
                p[0] += 0.004 * rnd();
                p[1] += 0.004 * rnd();
            }
            m.quad(c);
        }
    }
    m
}

/// `mesh` with its element nodes renumbered by a fixed pseudo-random permutation (node
/// `a` becomes `perm[a]`; junction ids follow): no locality left in the numbering.
fn renumbered_at_random(mesh: &Mesh) -> Mesh {
    let n = mesh.n();
    let mut perm: Vec<u32> = (0..n as u32).collect();
    let mut seed = 99u64;
    for k in (1..n).rev() {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        perm.swap(k, (seed >> 33) as usize % (k + 1));
    }
    let mut m = Mesh {
        elements: mesh
            .elements
            .iter()
            .map(|el| el.map(|a| perm[a as usize]))
            .collect(),
        material: mesh.material.clone(),
        x: vec![[0.0; 2]; n],
        group: vec![0; n],
        mass: vec![0.0; n],
    };
    for a in 0..n {
        let b = perm[a] as usize;
        m.x[b] = mesh.x[a];
        m.group[b] = perm[mesh.group[a] as usize];
        m.mass[b] = mesh.mass[a];
    }
    m
}

/// The forces and contact records of six steps of `mesh` (every node moving) on
/// `threads` threads, as bits, and the chunk colours of the system.
fn six_steps(mesh: &Mesh, threads: usize, par: Par) -> (Vec<[u64; 2]>, Vec<ContactRecord>, usize) {
    let n = mesh.n();
    let c =
        ContactConfig::uniform(0.01, 0.1, params(K_N, K_S, 20.0, 1e3).with_damping(0.1)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut m = mesh.clone();
    pool.install(|| {
        let mut sys = m.system(c);
        let mut du = vec![[0.0; 2]; n];
        let mut force = vec![[0.0; 2]; n];
        let (mut all, mut records) = (Vec::new(), Vec::new());
        for s in 0..6 {
            for k in 0..n {
                du[k] = [
                    1e-3 * ((k * 7 + s) % 5) as f64 - 2e-3,
                    1e-3 * ((k * 3 + s) % 5) as f64 - 2e-3,
                ];
                m.x[k][0] += du[k][0];
                m.x[k][1] += du[k][1];
            }
            force.iter_mut().for_each(|f| *f = [0.0; 2]);
            let st = sys
                .compute(&m.x, &du, &m.mass, &m.group, 1e-4, &mut force, par)
                .unwrap();
            assert!(st.candidate_pairs > 4096 && st.contacts > 1000, "{st:?}");
            all.extend(force.iter().map(|f| [f[0].to_bits(), f[1].to_bits()]));
            // The records too: made from the pairs (their history) and a note per
            // contact, on every path.
            records.extend(sys.contacts().iter().copied());
        }
        (all, records, sys.chunk_colours())
    })
}

#[test]
fn results_are_bitwise_identical_for_any_thread_count() {
    // 64 x 64: about 100 chunks of pairs, numbered row by row: a few colours of chunks,
    // each colour's chunks adding their forces in parallel.
    let mesh = compressed_grid(64, 64);
    let seq = six_steps(&mesh, 1, Par::Seq);
    assert!((2..=8).contains(&seq.2), "colours: {}", seq.2);
    assert!(seq.1.iter().any(|r| r.sliding) && seq.1.iter().any(|r| !r.sliding));
    for threads in [1, 2, 4] {
        assert!(
            six_steps(&mesh, threads, Par::Rayon) == seq,
            "{threads} threads"
        );
    }
    // Numbered at random, the chunks colour badly: on several threads the narrow phase
    // runs in waves, beside the sequential scatter of the wave before (more than one
    // wave on two threads as well).
    let shuffled = renumbered_at_random(&mesh);
    let seq_shuffled = six_steps(&shuffled, 1, Par::Seq);
    assert_eq!(seq_shuffled.2, 0, "a randomly numbered mesh colours badly");
    for threads in [1, 2, 4] {
        assert!(
            six_steps(&shuffled, threads, Par::Rayon) == seq_shuffled,
            "{threads} threads, shuffled"
        );
    }
}

/// A node that entered an element at a corner through one face and is then driven along
/// the other face (the paper's node `c`, pushed into the lower element's side just below
/// its top corner) stays on the face it entered through only until it is deeper through
/// it than through the other by a quarter of the depth limit; it is then pushed out
/// through the nearer face. With plain history first its penetration grew with its
/// travel (1 cm deep in the paper's example).
#[test]
fn a_node_driven_away_from_the_corner_it_entered_at_moves_to_the_nearer_face() {
    let depth = 1e-3;
    let depth_limit = 0.1; // `cfg`
    let allowance = 0.25 * depth_limit;
    let dx = 1e-4;
    let mut m = Mesh::default();
    let a = m.rect(0.0, 0.0, 1.0, 1.0);
    // A diamond whose bottom vertex `p` is just inside `a`'s top-left corner, entered
    // through the left face: nearer it (1e-5) than the top face (1e-3).
    let (px, py) = (1e-5, 1.0 - depth);
    let d = m.quad([
        [px, py],
        [px + 0.2, py + 0.2],
        [px, py + 0.4],
        [px - 0.2, py + 0.2],
    ]);
    let p = m.node(d, 0);
    let mut sys = m.system(cfg(0.0, 0.0));
    let mut force = Vec::new();
    let mut du = vec![[0.0; 2]; m.n()];
    step(&mut sys, &m, &du, &mut force);
    let of_p = |sys: &ContactSystem| -> Vec<_> {
        sys.contacts()
            .iter()
            .filter(|r| r.node == p)
            .copied()
            .collect()
    };
    let first = of_p(&sys);
    assert_eq!(first.len(), 1, "{first:?}");
    assert_eq!(
        (first[0].element, first[0].local),
        (a, 3),
        "left face first"
    );
    let mut switched_at = None;
    // Driven right along the top face at constant depth, to x = 0.05.
    for s in 1..=500 {
        du.iter_mut().for_each(|v| *v = [0.0; 2]);
        m.translate(d, [dx, 0.0], &mut du);
        step(&mut sys, &m, &du, &mut force);
        let c = of_p(&sys);
        assert_eq!(c.len(), 1, "step {s}: {c:?}");
        let x = m.x[p as usize][0];
        match (c[0].local, switched_at) {
            (3, None) => {
                // The left face, incrementally: k_n times the depth through it.
                assert!(close(c[0].normal_force, K_N * x, 1e-9), "step {s}");
                assert!(
                    x <= depth + allowance + dx,
                    "step {s}: still on the left at {x}"
                );
            }
            (2, _) => {
                switched_at.get_or_insert(x);
                // The top face: k_n times its depth, pushed straight up.
                assert!(close(c[0].normal_force, K_N * depth, 1e-9), "step {s}");
                assert!(close(force[p as usize][1], K_N * depth, 1e-9));
                assert!(force[p as usize][0].abs() < 1e-9 * K_N * depth);
            }
            other => panic!("step {s} at x = {x}: {other:?} {c:?}"),
        }
    }
    let x = switched_at.expect("moved to the top face");
    assert!(
        x > depth + allowance - dx && x <= depth + allowance + dx,
        "at {x}"
    );
}
