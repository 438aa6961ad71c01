//! (a) Broad plus narrow phase find exactly the touching pairs of an all-pairs check, before
//! and after motion (within the skin, without a rebuild; beyond it, with one); (b) the
//! contact forces sum to zero.

mod common;

use common::*;
use flem_contact::{ContactConfig, Par};
use proptest::prelude::*;

const DEPTH: f64 = 0.3;
const MARGIN: f64 = 0.05;
const TOL: f64 = 1e-9;

/// A few quads of random size, position, rotation and corner jitter (convex, CCW), often
/// overlapping; with `patch`, elements 0 and 1 share a joined edge.
fn mesh_strategy() -> impl Strategy<Value = Mesh> {
    let quad = (
        0.0..2.0f64,
        0.0..2.0f64,
        0.25..0.6f64,
        0.0..std::f64::consts::TAU,
        prop::array::uniform8(-0.1..0.1f64),
    );
    (prop::collection::vec(quad, 2..6), any::<bool>()).prop_map(|(quads, patch)| {
        let mut m = Mesh::default();
        for (cx, cy, h, th, jit) in quads {
            let (c, s) = (th.cos(), th.sin());
            let mut corners = [[0.0; 2]; 4];
            for (k, (u, v)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .into_iter()
                .enumerate()
            {
                let (u, v) = (h * (u + jit[2 * k]), h * (v + jit[2 * k + 1]));
                corners[k] = [cx + c * u - s * v, cy + s * u + c * v];
            }
            m.quad(corners);
        }
        if patch {
            // Element 1 becomes the right neighbour of element 0, joined along 0's edge 1.
            let (a1, a2) = (m.x[m.node(0, 1) as usize], m.x[m.node(0, 2) as usize]);
            let d = [
                a1[0] - m.x[m.node(0, 0) as usize][0],
                a1[1] - m.x[m.node(0, 0) as usize][1],
            ];
            let b = [
                [a1[0], a1[1]],
                [a1[0] + d[0], a1[1] + d[1]],
                [a2[0] + d[0], a2[1] + d[1]],
                a2,
            ];
            for k in 0..4 {
                let n = m.node(1, k) as usize;
                m.x[n] = b[k];
            }
            let (e0, e1) = (m.node(0, 1), m.node(1, 0));
            m.join(e0, e1);
            let (e0, e1) = (m.node(0, 2), m.node(1, 3));
            m.join(e0, e1);
        }
        m
    })
}

fn config(rebuild_interval: u32) -> ContactConfig {
    let mut c = ContactConfig::uniform(MARGIN, DEPTH, params(1e6, 4e5, 30.0, 0.0)).unwrap();
    c.rebuild_interval = rebuild_interval;
    c
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn pairs_match_brute_force(
        mut mesh in mesh_strategy(),
        small in prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 24),
        big in prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 24),
        rebuild_interval in 1u32..3,
    ) {
        let mut sys = mesh.system(config(rebuild_interval));
        let n = mesh.n();
        let zero = vec![[0.0; 2]; n];
        let mut force = vec![[0.0; 2]; n];
        // du = 0: forces keep their sign, so contact == touching (no pull-offs); history is
        // cleared before each check so the face choice is the geometric one.
        let st = sys.compute(&mesh.x, &zero, &mesh.mass, &mesh.group, 1e-4, &mut force, Par::Rayon).unwrap();
        prop_assert!(st.refreshed);
        prop_assert_eq!(contact_set(&sys), brute_force_touching(&mesh, DEPTH, TOL));

        // Within half the skin (each coordinate < margin / (2 sqrt 2)): the old list is kept.
        let r = 0.99 * MARGIN / (2.0 * 2f64.sqrt());
        for k in 0..n {
            mesh.x[k][0] += r * small[k % 24].0;
            mesh.x[k][1] += r * small[k % 24].1;
        }
        sys.clear_history();
        let st = sys.compute(&mesh.x, &zero, &mesh.mass, &mesh.group, 1e-4, &mut force, Par::Rayon).unwrap();
        prop_assert!(!st.refreshed);
        prop_assert_eq!(contact_set(&sys), brute_force_touching(&mesh, DEPTH, TOL));

        // Beyond it: the list is refreshed (refit or rebuild) and still exact.
        for k in 0..n {
            mesh.x[k][0] += 0.1 * big[k % 24].0;
            mesh.x[k][1] += 0.1 * big[k % 24].1;
        }
        mesh.x[0][0] += MARGIN; // at least one node beyond the skin
        sys.clear_history();
        let st = sys.compute(&mesh.x, &zero, &mesh.mass, &mesh.group, 1e-4, &mut force, Par::Rayon).unwrap();
        prop_assert!(st.refreshed);
        prop_assert_eq!(contact_set(&sys), brute_force_touching(&mesh, DEPTH, TOL));
    }

    #[test]
    fn contact_forces_sum_to_zero(
        mut mesh in mesh_strategy(),
        dus in prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 24),
        damping in 0.0..0.5f64,
    ) {
        let mut c = config(1);
        c = ContactConfig::uniform(
            c.margin(),
            c.depth_limit(),
            params(1e6, 4e5, 25.0, 1e3).with_damping(damping),
        ).unwrap();
        let mut sys = mesh.system(c);
        let n = mesh.n();
        let mut du = vec![[0.0; 2]; n];
        let mut force = vec![[0.0; 2]; n];
        sys.compute(&mesh.x, &du, &mesh.mass, &mesh.group, 1e-4, &mut force, Par::Rayon).unwrap();
        for step in 0..3 {
            for k in 0..n {
                du[k] = [0.01 * dus[(k + step) % 24].0, 0.01 * dus[(k + 7 * step) % 24].1];
                mesh.x[k][0] += du[k][0];
                mesh.x[k][1] += du[k][1];
            }
            force.iter_mut().for_each(|f| *f = [0.0; 2]);
            sys.compute(&mesh.x, &du, &mesh.mass, &mesh.group, 1e-4, &mut force, Par::Rayon).unwrap();
            let (sum, mag) = force_balance(&force);
            prop_assert!(sum[0].abs() <= 1e-12 * mag && sum[1].abs() <= 1e-12 * mag,
                "sum {:?} vs magnitude {}", sum, mag);
        }
    }
}
