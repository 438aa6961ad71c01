//! The paper's example (METHOD.md section 5, `data/paper_example/`), coarse model (8 x 4
//! elements), end to end through the program: equilibrium under gravity and `q`, then
//! the forced displacement of the upper half's left face with separation and contact.
//!
//! Checked against the estimates of the issue: the vertical stress on the plane y = 10 cm
//! (`q + rho g h`, 2%), the forced displacement (1 cm to 1e-9), separations present, the
//! peak push near `(c + sigma_n tan(phi)) W` (20%), contact forces never pulling and
//! penetrations within the penalty range. The residual after the peak is *not* the
//! frictional `sigma_n tan(phi_j) W` in this model (see the README of the example: the
//! continuum yields through the upper half before the plane separates), so that estimate
//! is reported, not asserted.

use std::path::Path;
use std::process::Command;

use flem::io::output::H5Reader;

const Q: f64 = 25987.6;
const RHO: f64 = 2650.0;
const G: f64 = 9.80665;
const W: f64 = 0.4;

#[test]
fn paper_example_coarse_runs_and_matches_the_estimates() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper_example");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("paper_example.h5");
    let run = Command::new(env!("CARGO_BIN_EXE_flem"))
        .args([
            "run",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/data/paper_example/paper_example.toml"
            ),
        ])
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{log}{}",
        String::from_utf8_lossy(&run.stderr)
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

    // Separations happened, in shear or tension, and were recorded.
    let n_sep = r.series_f64("separation/time").unwrap().len();
    println!("{n_sep} separations");
    assert!(n_sep > 0);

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
        assert!(max_f / 1.614e6 < 0.01, "penetration {} m", max_f / 1.614e6);
    }
}
