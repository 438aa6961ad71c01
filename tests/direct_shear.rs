//! Direct shear with the softening trigger of separation (`data/direct_shear/`): a band of
//! Mohr-Coulomb elements that soften to their residual friction along the plane between
//! the two frames becomes a sliding joint, on the 8 x 4 mesh and on the 4x finer one.
//!
//! Checked against the Coulomb estimates on the plane y = 10 cm, with
//! `sigma_n = q + rho g h` (the pressure and the weight of the upper half):
//! - by a push of 5 mm at least 80% of the plane's interior points have separated, and no
//!   point separates more than one element row away from the plane (over the whole push);
//! - the push peaks at `(c + sigma_n tan(phi)) W` within 10% (with the associated flow of
//!   the sample, the horizontal plane of a simple-shear band is its Mohr-Coulomb plane)
//!   and ends at the frictional `sigma_n tan(phi_j) W` within 10% (the mean over the last
//!   2 mm of the push, once the joint slides);
//! - the two meshes agree on the peak and the residual within 10% (the softening strain
//!   of each is scaled with its element size, `plastic_strain = 2 mm / h`).
//!
//! With eq. 4 instead (the second test) the same band does not become the joint: by
//! 5 mm at most one point of the plane has separated, and points separate at the base
//! and the top, two rows away (the mean of the corners' stresses stays inside the yield
//! surface along the band, `data/paper_example/README.md`).

mod common;

use common::run_shipped;
use flem::io::output::H5Reader;

const Q: f64 = 3.0e4;
const RHO: f64 = 2000.0;
const G: f64 = 9.80665;
const W: f64 = 0.4;
const C: f64 = 1.0e4;

fn sigma_n() -> f64 {
    Q + RHO * G * 0.1
}

/// What one run gives: the peak push, the residual push, the fraction of the interior
/// points of y = 10 cm separated by a push of 5 mm, and the largest distance from the
/// plane of a separated point [m].
struct Shear {
    peak: f64,
    residual: f64,
    plane_fraction: f64,
    farthest: f64,
}

fn shear(scenario: &str, name: &str, nx: usize) -> Shear {
    let (out, log) = run_shipped(scenario, name, &[]);
    assert!(log.contains(": done"), "{log}");
    let r = H5Reader::open(&out).unwrap();
    let mesh = r.mesh().unwrap();
    let time = r.series_f64("history/delta/time").unwrap();
    let delta = r.series_f64("history/delta/value").unwrap();
    let push = r.series_f64("history/push/value").unwrap();
    // The push stage starts where the displacement is reset: the last sample at 0.
    let start = time
        .iter()
        .zip(&delta)
        .rposition(|(_, &d)| d == 0.0)
        .unwrap();
    let (time, delta, push) = (&time[start..], &delta[start..], &push[start..]);
    let last = *delta.last().unwrap();
    assert!(last >= 0.01 - 1e-6, "push of {last} m");
    let peak = push.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tail: Vec<f64> = push
        .iter()
        .zip(delta)
        .filter(|(_, &d)| d >= 0.008)
        .map(|(&p, _)| p)
        .collect();
    let residual = tail.iter().sum::<f64>() / tail.len() as f64;

    // Separation events: the point (its reference position) and the push then.
    let at_time = |t: f64| {
        let i = time.partition_point(|&s| s < t).min(time.len() - 1);
        delta[i]
    };
    let mut x_of = vec![[0.0; 2]; mesh.junction.iter().max().map_or(0, |&j| j as usize + 1)];
    for (en, &j) in mesh.junction.iter().enumerate() {
        x_of[j as usize] = [
            mesh.reference_position[2 * en],
            mesh.reference_position[2 * en + 1],
        ];
    }
    let ev_time = r.series_f64("separation/time").unwrap_or_default();
    let ev_junction = r.series_f64("separation/junction").unwrap_or_default();
    let mut on_plane = std::collections::BTreeSet::new();
    let mut farthest = 0.0f64;
    for (&t, &j) in ev_time.iter().zip(&ev_junction) {
        let x = x_of[j as usize];
        farthest = farthest.max((x[1] - 0.1).abs());
        let interior = x[0] > 1e-9 && x[0] < W - 1e-9;
        if (x[1] - 0.1).abs() < 1e-9 && interior && at_time(t) <= 0.005 {
            on_plane.insert(j as u32);
        }
    }
    let plane_fraction = on_plane.len() as f64 / (nx - 1) as f64;
    let s = Shear {
        peak,
        residual,
        plane_fraction,
        farthest,
    };
    println!(
        "{name}: peak {:.0} N/m, residual {:.0} N/m, {} separations, {:.0}% of the plane by \
         5 mm, farthest {:.4} m from it",
        s.peak,
        s.residual,
        ev_time.len(),
        100.0 * s.plane_fraction,
        s.farthest
    );
    s
}

#[test]
fn the_softening_band_becomes_a_joint_on_both_meshes() {
    let phi = 30f64.to_radians();
    let peak_estimate = (C + sigma_n() * phi.tan()) * W;
    let residual_estimate = sigma_n() * phi.tan() * W;
    let coarse = shear("data/direct_shear/direct_shear.toml", "direct_shear", 8);
    let fine = shear(
        "data/direct_shear/direct_shear_fine.toml",
        "direct_shear_fine",
        32,
    );
    for (s, h, name) in [(&coarse, 0.05, "coarse"), (&fine, 0.0125, "fine")] {
        println!(
            "{name}: peak {:.3} of (c + sigma_n tan phi) W = {peak_estimate:.0} N/m, \
             residual {:.3} of sigma_n tan phi_j W = {residual_estimate:.0} N/m",
            s.peak / peak_estimate,
            s.residual / residual_estimate
        );
        assert!(s.plane_fraction >= 0.8, "{name}: {}", s.plane_fraction);
        assert!(
            s.farthest <= h + 1e-9,
            "{name}: a point {} m away",
            s.farthest
        );
        assert!((s.peak / peak_estimate - 1.0).abs() < 0.1, "{name} peak");
        assert!(
            (s.residual / residual_estimate - 1.0).abs() < 0.1,
            "{name} residual"
        );
    }
    println!(
        "fine / coarse: peak {:.3}, residual {:.3}",
        fine.peak / coarse.peak,
        fine.residual / coarse.residual
    );
    assert!((fine.peak / coarse.peak - 1.0).abs() < 0.1);
    assert!((fine.residual / coarse.residual - 1.0).abs() < 0.1);
}

#[test]
fn with_eq_4_the_band_does_not_become_the_joint() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/direct_shear/direct_shear.toml"
    ))
    .unwrap();
    let stress = text.replace("trigger = \"softening\"", "trigger = \"stress\"");
    assert_ne!(stress, text);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("direct_shear_eq4");
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("direct_shear_eq4.toml");
    std::fs::write(&scenario, stress).unwrap();
    let s = shear(scenario.to_str().unwrap(), "direct_shear_eq4_run", 8);
    assert!(s.plane_fraction <= 1.0 / 7.0 + 1e-9, "{}", s.plane_fraction);
    assert!(s.farthest > 0.05 + 1e-9, "farthest {} m", s.farthest);
}
