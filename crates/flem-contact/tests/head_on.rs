//! Head-on collision of two blocks of 2 x 2 elements whose struck faces have their points
//! at the same heights (face points meet vertex on vertex), integrated here with lumped
//! masses and explicit steps on plain slices.
//!
//! The struck face of a real (elastic) block dents and bulges at its middle point, so the
//! vertex there turns reflex or convex by a little; the node of the other block that hits
//! it must then be pushed through one edge only (not both: a convex vertex), and must not
//! be missed (the gap between the two edges' strips at a reflex vertex) and caught later,
//! deep, at `f_n = k_n y'`. Three models:
//! - rigid blocks (forces summed per block), faces straight;
//! - rigid blocks with block b's middle face point set in or out by a little (a dented or
//!   bulging vertex, held fixed);
//! - mass-spring blocks (a point mass per mesh point, springs along element edges and
//!   diagonals), whose faces dent and bulge by themselves in the impact.

mod common;

use common::*;
use flem_contact::{ContactConfig, ContactSystem, Par};

const H: f64 = 0.5;
const GAP: f64 = 1e-4;
const K_N: f64 = 1e8;
const RHO: f64 = 2000.0;
const DT: f64 = 1e-5;

/// Two 2 x 2 blocks of `H` elements, a at the origin, b `GAP` to its right; junctions per
/// mesh point within a block (none across). Returns the mesh, the mesh point of each
/// element node and the number of mesh points (a's first).
fn blocks() -> (Mesh, Vec<usize>, usize) {
    let mut m = Mesh::default();
    let mut point = Vec::new();
    for (b, x0) in [(0usize, 0.0), (1, 2.0 * H + GAP)] {
        for ey in 0..2 {
            for ex in 0..2 {
                let (x, y) = (x0 + ex as f64 * H, ey as f64 * H);
                let e = m.rect(x, y, x + H, y + H);
                for (k, (dx, dy)) in [(0, 0), (1, 0), (1, 1), (0, 1)].into_iter().enumerate() {
                    let p = 9 * b + 3 * (ey + dy) + ex + dx;
                    point.push(p);
                    let n = m.node(e, k) as usize;
                    m.mass[n] = 0.25 * RHO * H * H;
                }
            }
        }
    }
    // Junctions: the first element node of each mesh point.
    let mut first = [u32::MAX; 18];
    for (n, &p) in point.iter().enumerate() {
        if first[p] == u32::MAX {
            first[p] = n as u32;
        }
        m.group[n] = first[p];
    }
    (m, point, 18)
}

fn system(m: &Mesh) -> ContactSystem {
    let cfg = ContactConfig::uniform(0.1 * H, 0.25 * H, params(K_N, K_N, 30.0, 0.0)).unwrap();
    m.system(cfg)
}

/// What a run saw.
#[derive(Debug, Default)]
struct Outcome {
    e0: f64,
    e_end: f64,
    momentum_error: f64,
    contact_steps: usize,
    min_normal_force: f64,
    /// Largest number of contacts of one node in one step.
    max_per_node: usize,
    /// Steps in which a node of one block lay inside an element of the other, deeper than
    /// twice what its largest contact force allows, with no contact.
    missed: usize,
    in_contact_at_end: bool,
    v_b: [f64; 2],
}

/// Whether `q` lies strictly inside the convex CCW quad `c` by more than `d`.
fn inside_by(q: [f64; 2], c: [[f64; 2]; 4], d: f64) -> bool {
    (0..4).all(|k| {
        let (a, b) = (c[k], c[(k + 1) % 4]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        (ex * (q[1] - a[1]) - ey * (q[0] - a[0])) / ex.hypot(ey) > d
    })
}

fn segment_distance(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let t = (((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
    (q[0] - a[0] - t * ex).hypot(q[1] - a[1] - t * ey)
}

/// `rigid`: each block moves as one body; else the mass-spring model with spring constant
/// `k_spring` (edges and diagonals). `dent`: block b's middle face point moved by this in
/// x (positive: into b) before the start.
fn run(rigid: bool, dent: f64, k_spring: f64, steps: usize) -> Outcome {
    let (mut m, point, n_pts) = blocks();
    let a_mid = 9 + 3; // block b's middle point of its left face
    for (n, &p) in point.iter().enumerate() {
        if p == a_mid {
            m.x[n][0] += dent;
        }
    }
    let n = m.n();
    let mut sys = system(&m);
    // Point state.
    let mut xp = vec![[0.0; 2]; n_pts];
    let mut mp = vec![0.0; n_pts];
    for (k, &p) in point.iter().enumerate() {
        xp[p] = m.x[k];
        mp[p] += m.mass[k];
    }
    let mut vp: Vec<[f64; 2]> = (0..n_pts)
        .map(|p| if p < 9 { [1.0, 0.0] } else { [0.0; 2] })
        .collect();
    // Springs (point a, point b, rest length).
    let mut springs = Vec::new();
    for el in &m.elements {
        let c: Vec<usize> = el.iter().map(|&k| point[k as usize]).collect();
        for (a, b) in [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)] {
            let (pa, pb) = (xp[c[a]], xp[c[b]]);
            springs.push((c[a], c[b], (pb[0] - pa[0]).hypot(pb[1] - pa[1])));
        }
    }
    let energy = |xp: &[[f64; 2]], vp: &[[f64; 2]]| {
        let mut e = 0.0;
        for p in 0..n_pts {
            e += 0.5 * mp[p] * (vp[p][0].powi(2) + vp[p][1].powi(2));
        }
        if !rigid {
            for &(a, b, l0) in &springs {
                let l = (xp[b][0] - xp[a][0]).hypot(xp[b][1] - xp[a][1]);
                e += 0.5 * k_spring * (l - l0).powi(2);
            }
        }
        e
    };
    let momentum = |vp: &[[f64; 2]]| {
        let mut s = [0.0; 2];
        for p in 0..n_pts {
            s[0] += mp[p] * vp[p][0];
            s[1] += mp[p] * vp[p][1];
        }
        s
    };
    let p0 = momentum(&vp);
    let mut out = Outcome {
        e0: energy(&xp, &vp),
        min_normal_force: f64::INFINITY,
        ..Outcome::default()
    };
    let mut du = vec![[0.0; 2]; n];
    let mut force = vec![[0.0; 2]; n];
    let mut fp = vec![[0.0; 2]; n_pts];
    for _ in 0..steps {
        // Point forces: contact (last step) plus springs at the current positions.
        fp.iter_mut().for_each(|f| *f = [0.0; 2]);
        for (k, &p) in point.iter().enumerate() {
            fp[p][0] += force[k][0];
            fp[p][1] += force[k][1];
        }
        if !rigid {
            for &(a, b, l0) in &springs {
                let (dx, dy) = (xp[b][0] - xp[a][0], xp[b][1] - xp[a][1]);
                let l = dx.hypot(dy);
                let f = k_spring * (l - l0) / l;
                fp[a][0] += f * dx;
                fp[a][1] += f * dy;
                fp[b][0] -= f * dx;
                fp[b][1] -= f * dy;
            }
        }
        if rigid {
            for body in [0..9, 9..18] {
                let (mut f, mut mb) = ([0.0; 2], 0.0);
                for p in body.clone() {
                    f[0] += fp[p][0];
                    f[1] += fp[p][1];
                    mb += mp[p];
                }
                for p in body {
                    vp[p][0] += f[0] / mb * DT;
                    vp[p][1] += f[1] / mb * DT;
                }
            }
        } else {
            for p in 0..n_pts {
                vp[p][0] += fp[p][0] / mp[p] * DT;
                vp[p][1] += fp[p][1] / mp[p] * DT;
            }
        }
        for p in 0..n_pts {
            xp[p][0] += vp[p][0] * DT;
            xp[p][1] += vp[p][1] * DT;
        }
        for (k, &p) in point.iter().enumerate() {
            m.x[k] = xp[p];
            du[k] = [vp[p][0] * DT, vp[p][1] * DT];
        }
        force.iter_mut().for_each(|f| *f = [0.0; 2]);
        sys.compute(&m.x, &du, &m.mass, &m.group, DT, &mut force, Par::Rayon)
            .unwrap();

        let pm = momentum(&vp);
        out.momentum_error = out
            .momentum_error
            .max((pm[0] - p0[0]).hypot(pm[1] - p0[1]) / p0[0]);
        let recs = sys.contacts();
        out.contact_steps += !recs.is_empty() as usize;
        let mut per_node = vec![0usize; n];
        for r in recs {
            out.min_normal_force = out.min_normal_force.min(r.normal_force);
            per_node[r.node as usize] += 1;
        }
        out.max_per_node = out
            .max_per_node
            .max(per_node.iter().copied().max().unwrap());
        // Missed contacts: a face node inside the other block, farther than 1e-5 m from
        // its surface (the whole impact's penetrations are ~1e-3 m, so that is a node
        // going in unresisted), with no contact.
        for k in 0..n {
            if per_node[k] > 0 || sys.surface().candidate_index(k as u32).is_none() {
                continue;
            }
            let own = k / 16;
            let q = m.x[k];
            let inside =
                m.elements.iter().enumerate().any(|(e, el)| {
                    e / 4 != own && inside_by(q, el.map(|c| m.x[c as usize]), -1e-12)
                });
            let depth = sys
                .exposed_edges()
                .iter()
                .filter(|e| e.element as usize / 4 != own)
                .map(|e| segment_distance(q, m.x[e.i as usize], m.x[e.j as usize]))
                .fold(f64::INFINITY, f64::min);
            if inside && depth > 1e-5 {
                out.missed += 1;
            }
        }
    }
    out.e_end = energy(&xp, &vp);
    out.in_contact_at_end = sys.contact_count() > 0;
    let (mut pb, mut mb) = ([0.0; 2], 0.0);
    for p in 9..18 {
        pb[0] += mp[p] * vp[p][0];
        pb[1] += mp[p] * vp[p][1];
        mb += mp[p];
    }
    out.v_b = [pb[0] / mb, pb[1] / mb];
    out
}

fn check(name: &str, o: &Outcome, energy_tol: f64) {
    println!("{name}: {o:?}");
    assert!(o.contact_steps > 0, "{name}: never touched");
    assert!(!o.in_contact_at_end, "{name}: still in contact");
    assert!(
        o.momentum_error < 1e-12,
        "{name}: momentum {:e}",
        o.momentum_error
    );
    assert!(o.min_normal_force >= 0.0, "{name}: a contact pulled");
    assert!(
        o.max_per_node <= 1,
        "{name}: a node pushed by {} edges",
        o.max_per_node
    );
    assert_eq!(o.missed, 0, "{name}: penetrating nodes without contact");
    assert!(
        o.e_end <= o.e0 * (1.0 + energy_tol),
        "{name}: energy grew {} -> {}",
        o.e0,
        o.e_end
    );
    assert!(
        o.v_b[0] > 0.5,
        "{name}: b did not pick up the momentum: {:?}",
        o.v_b
    );
}

#[test]
fn rigid_blocks_head_on() {
    // About 5 ms of contact; 15 ms in all.
    let o = run(true, 0.0, 0.0, 1500);
    check("rigid, straight faces", &o, 1e-4);
}

#[test]
fn rigid_blocks_head_on_on_a_dented_or_bulging_vertex() {
    for dent in [1e-4, 1e-6, -1e-6, -1e-4] {
        let o = run(true, dent, 0.0, 1500);
        check(&format!("rigid, b's vertex set in by {dent:e}"), &o, 1e-4);
    }
}

#[test]
fn mass_spring_blocks_head_on() {
    // Springs of 1e8 N/m; the faces dent and bulge, the blocks vibrate after parting. The
    // energy is measured with the leapfrog velocities, so it is only good to the
    // discretisation error of the vibration (a fraction of a percent here).
    let o = run(false, 0.0, 1e8, 3000);
    check("mass-spring", &o, 1e-3);
}
