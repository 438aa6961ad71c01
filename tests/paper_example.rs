//! The paper's example (METHOD.md section 5, `data/paper_example/`), coarse model (8 x 4
//! elements), end to end through the program: equilibrium under gravity and `q`, then
//! the forced displacement of the upper half's left face with separation and contact.
//!
//! Checked against the estimates of the issue: the vertical stress on the plane y = 10 cm
//! (`q + rho g h`, 2%), the forced displacement (1 cm to 1e-9), node `c` moving apart from
//! the lower element's corner it is detached from, the plane's junctions at failure, the
//! peak push near `(c + sigma_n tan(phi)) W` (20%), contact forces never pulling and
//! penetrations within the penalty range. The residual after the peak is *not* the
//! frictional `sigma_n tan(phi_j) W` in this model, and the coarse plane does not separate
//! (see the README of the example: the continuum yields through the upper half before a
//! joint forms), so those are reported, not asserted; a second test checks why the plane
//! does not separate (its corners on the yield surface, their eq. 4 mean inside the
//! trigger). The refined model (third test) separates points, which then move
//! individually.

mod common;

use common::{build, run_all, run_shipped};
use flem::core::separation::{corner_stress, group_stress};
use flem::core::Par;
use flem::io::output::H5Reader;

const Q: f64 = 25987.6;
const RHO: f64 = 2650.0;
const G: f64 = 9.80665;
const W: f64 = 0.4;

#[test]
fn paper_example_coarse_runs_and_matches_the_estimates() {
    let (out, log) = run_shipped(
        "data/paper_example/paper_example.toml",
        "paper_example",
        &[],
    );
    assert!(
        log.contains("stage `load`") && log.contains(": done"),
        "{log}"
    );

    let r = H5Reader::open(&out).unwrap();
    // End of stage 1: the last frame of stage 0. Mean syy of the two element rows next
    // to y = 10 cm (centroids at 7.5 and 12.5 cm): by equilibrium of the part above,
    // q + rho g h with h = 10 cm.
    let frames = r.frame_count();
    let mut end_load = None;
    for i in 0..frames {
        let f = r.frame(i).unwrap();
        if f.stage == 0 {
            end_load = Some(f);
        }
    }
    let f = end_load.expect("a frame of the load stage");
    let stress = f.field("stress").unwrap().data.to_f64_vec();
    let rows: Vec<f64> = stress
        .chunks(4)
        .enumerate()
        .filter(|(e, _)| (e / 8 == 1) || (e / 8 == 2))
        .map(|(_, s)| s[1])
        .collect();
    let syy = rows.iter().sum::<f64>() / rows.len() as f64;
    let sigma_n = Q + RHO * G * 0.1;
    println!("syy on the plane {syy} Pa, q + rho g h = {sigma_n} Pa");
    assert!(((-syy) - sigma_n).abs() < 0.02 * sigma_n);

    // The push-displacement curve.
    let push = r.series_f64("history/push/value").unwrap();
    let delta = r.series_f64("history/delta/value").unwrap();
    let last_delta = *delta.last().unwrap();
    assert!(
        (last_delta - 0.01).abs() < 1e-9,
        "delta at 1 s = {last_delta}"
    );
    let peak = push.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let residual = *push.last().unwrap();
    let phi = 30f64.to_radians();
    let peak_estimate = (9806.65 + sigma_n * phi.tan()) * W;
    let residual_estimate = sigma_n * phi.tan() * W;
    println!(
        "peak {peak} N/m ({:.3} of the estimate {peak_estimate}), residual {residual} N/m \
         ({:.3} of the frictional {residual_estimate})",
        peak / peak_estimate,
        residual / residual_estimate
    );
    assert!((peak / peak_estimate - 1.0).abs() < 0.2);

    // Node c (upper element's corner at (0, 10 cm), driven) and the lower element's corner
    // there (held in x) are detached from the start: they move individually.
    let last = r.frame(frames - 1).unwrap();
    let mesh = r.mesh().unwrap();
    let disp = last.field("displacement").unwrap().data.to_f64_vec();
    let at_c: Vec<usize> = (0..mesh.junction.len())
        .filter(|&en| {
            let p = &mesh.reference_position[2 * en..2 * en + 2];
            p[0].abs() < 1e-9 && (p[1] - 0.1).abs() < 1e-9
        })
        .collect();
    assert_eq!(at_c.len(), 2);
    let (upper, lower) = if at_c[0] / 4 >= 16 {
        (at_c[0], at_c[1])
    } else {
        (at_c[1], at_c[0])
    };
    println!(
        "c moved ({}, {}) m, the lower corner ({}, {}) m",
        disp[2 * upper],
        disp[2 * upper + 1],
        disp[2 * lower],
        disp[2 * lower + 1]
    );
    assert!((disp[2 * upper] - 0.01).abs() < 1e-9);
    assert!(disp[2 * lower].abs() < 1e-12);

    // The plane is at failure: the interior junctions of y = 10 cm away from the ends carry
    // over 90% of their Mohr-Coulomb strength (element-mean stresses of the four elements
    // around each, as the README's table); separation needs 99.9% of it at the corners.
    let stress = last.field("stress").unwrap().data.to_f64_vec();
    let (c, sin_phi, cos_phi) = (9806.65, phi.sin(), phi.cos());
    let strength_used = |jx: usize| {
        let mut m = [0.0; 4];
        for e in [8 + jx - 1, 8 + jx, 16 + jx - 1, 16 + jx] {
            for k in 0..4 {
                m[k] += 0.25 * stress[4 * e + k];
            }
        }
        let (sm, tm) = (
            0.5 * (m[0] + m[1]),
            (0.25 * (m[0] - m[1]).powi(2) + m[2] * m[2]).sqrt(),
        );
        tm / (c * cos_phi - sm * sin_phi)
    };
    let used: Vec<f64> = (2..=5).map(strength_used).collect();
    println!("strength used on the plane at x = 10..25 cm: {used:?}");
    assert!(used.iter().all(|&u| u > 0.9 && u < 1.0), "{used:?}");
    let n_sep = r.series_f64("separation/time").map_or(0, |t| t.len());
    println!("{n_sep} separations");

    // Contacts never pull; penetrations stay within what k_n allows for the largest
    // contact force (no tunnelling): y' <= f_n / k_n to round-off.
    for i in 0..frames {
        let f = r.frame(i).unwrap();
        let Some(fnorm) = f.field("contact_normal_force") else {
            continue;
        };
        let fnorm = fnorm.data.to_f64_vec();
        assert!(fnorm.iter().all(|&x| x >= 0.0));
        let max_f = fnorm.iter().copied().fold(0.0, f64::max);
        // Within the quarter of the depth limit (1.25 cm) that a contact may go deeper
        // than a conflicting one before it switches (the node-c corner, README).
        assert!(max_f / 1.614e6 < 0.004, "penetration {} m", max_f / 1.614e6);
    }
}

/// Mohr-Coulomb utilisation of a stress (tension positive; `szz` taken among the
/// principal stresses, as the separation trigger does): the radius of the largest Mohr
/// circle over the shear strength at its centre. 1 on the yield surface.
fn utilisation(s: [f64; 4]) -> f64 {
    let (c, phi) = (9806.65f64, 30f64.to_radians());
    let (m, r) = (
        0.5 * (s[0] + s[1]),
        (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt(),
    );
    let mut p = [m - r, m + r, s[3]];
    p.sort_by(f64::total_cmp);
    0.5 * (p[2] - p[0]) / (c * phi.cos() - 0.5 * (p[2] + p[0]) * phi.sin())
}

/// Why the coarse plane does not separate (README of the example, "Few separations"):
/// along y = 10 cm the corner stresses of the four elements at each junction lie on
/// their yield surface, or within 2% of it, while the point's stress by eq. (4), their
/// mean, stays inside it by more than the trigger's 1e-3. The mean of stress tensors of
/// different orientations on a convex criterion lies strictly inside it, so with
/// perfectly plastic elements (Table 1) eq. (4) cannot fire on a plane where the
/// elements on either side flow differently. Checked over every step of the push at the
/// interior junctions x = 15-30 cm: some corner reaches the surface (>= 0.995; the corner
/// stress is a blend of the element's sub-zones, each on its surface), the mean
/// comes within 2% of it (>= 0.98; so the plane is at failure, not far from it) and
/// never reaches the trigger (< 0.999), and no point separates.
#[test]
fn the_coarse_plane_is_at_failure_at_its_corners_but_inside_the_trigger_by_eq_4() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/paper_example/paper_example.toml"
    ))
    .unwrap();
    let (_, _, mut built) = build(&text);
    let model = &built.model;
    let n_groups = model.groups.len();
    let plane: Vec<usize> = (0..n_groups)
        .filter(|&g| {
            let m = model.groups.members_of(g);
            let p = model.nodes.reference[m[0] as usize];
            m.len() == 4 && (p[1] - 0.1).abs() < 1e-9 && p[0] > 0.14 && p[0] < 0.31
        })
        .collect();
    assert_eq!(plane.len(), 4, "junctions at x = 15, 20, 25, 30 cm");
    let (mut mean_max, mut corner_max) = (vec![0.0f64; 4], vec![0.0f64; 4]);
    run_all(&mut built, Par::Rayon, |model, state, info| {
        if info.stage != 1 {
            return;
        }
        assert_eq!(model.groups.len(), n_groups, "a point separated");
        for (k, &g) in plane.iter().enumerate() {
            mean_max[k] = mean_max[k].max(utilisation(group_stress(model, state, g)));
            for &en in model.groups.members_of(g) {
                let (e, c) = (en as usize / 4, en as usize % 4);
                corner_max[k] = corner_max[k].max(utilisation(corner_stress(model, state, e, c)));
            }
        }
    });
    println!("plane x = 15..30 cm, largest over the push: mean (eq. 4) {mean_max:?}, corner {corner_max:?}");
    assert!(corner_max.iter().all(|&u| u >= 0.995), "{corner_max:?}");
    assert!(mean_max.iter().all(|&u| u < 0.999), "{mean_max:?}");
    assert!(
        mean_max.iter().copied().fold(0.0, f64::max) >= 0.98,
        "{mean_max:?}"
    );
}

/// The refined model (32 x 16): points separate in the shear zone, and the element nodes
/// of a separated point then move individually (their displacements differ).
#[test]
fn paper_example_fine_separates_points_that_then_move_individually() {
    let (out, _) = run_shipped(
        "data/paper_example/paper_example_fine.toml",
        "paper_example_fine",
        &["--quiet"],
    );
    let r = H5Reader::open(&out).unwrap();
    let junctions = r.series("separation/junction").unwrap().data.to_f64_vec();
    println!("{} separations", junctions.len());
    assert!(!junctions.is_empty());
    let push = r.series_f64("history/push/value").unwrap();
    let peak = push.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sigma_n = Q + RHO * G * 0.1;
    let peak_estimate = (9806.65 + sigma_n * 30f64.to_radians().tan()) * W;
    println!("peak {peak} N/m = {} x estimate", peak / peak_estimate);
    assert!((peak / peak_estimate - 1.0).abs() < 0.2);
    // At t = 1 s, the element nodes of every separated point: the largest spread of their
    // displacements is well above round-off.
    let mesh = r.mesh().unwrap();
    let last = r.frame(r.frame_count() - 1).unwrap();
    let disp = last.field("displacement").unwrap().data.to_f64_vec();
    let mut spread = 0.0f64;
    for &j in &junctions {
        let members: Vec<usize> = (0..mesh.junction.len())
            .filter(|&en| mesh.junction[en] == j as u32)
            .collect();
        for &a in &members {
            for &b in &members {
                let d = (disp[2 * a] - disp[2 * b]).hypot(disp[2 * a + 1] - disp[2 * b + 1]);
                spread = spread.max(d);
            }
        }
    }
    println!("largest spread of a separated point's element nodes: {spread} m");
    assert!(spread > 1e-5, "{spread}");
}

/// The variant with the softening trigger (`paper_example_band.toml`, README "With the
/// softening trigger"): no band is asserted, but it runs to the end, its peak is the
/// plane's Coulomb estimate within 10% (measured 0.99), and the softening brings the push
/// at 1 cm down towards the frictional residual (measured 1.21 x; eq. 4's run: 1.68 x).
#[test]
fn paper_example_band_runs_and_softens_towards_the_residual() {
    let (out, log) = run_shipped(
        "data/paper_example/paper_example_band.toml",
        "paper_example_band",
        &[],
    );
    assert!(log.contains(": done"), "{log}");
    let r = H5Reader::open(&out).unwrap();
    let push = r.series_f64("history/push/value").unwrap();
    let sigma_n = Q + RHO * G * 0.1;
    let tan_phi = 30f64.to_radians().tan();
    let peak = push.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let end = *push.last().unwrap();
    let (peak_estimate, residual) = ((9806.65 + sigma_n * tan_phi) * W, sigma_n * tan_phi * W);
    println!(
        "peak {:.3} of the estimate, push at 1 cm {:.3} of the frictional residual",
        peak / peak_estimate,
        end / residual
    );
    assert!((peak / peak_estimate - 1.0).abs() < 0.1);
    assert!(end > residual && end < 1.4 * residual);
    let n_sep = r.series_f64("separation/time").map_or(0, |t| t.len());
    assert!(n_sep >= 1, "no joint opened");
}
