//! The shipped Gmsh slope (`data/slope/`) runs through the program and ends in
//! equilibrium with the self-weight stress: at the foot of the right side, under the
//! 15 m of soil of the crest, `syy` is close to `-rho g d` of the deepest element.

use std::path::Path;
use std::process::Command;

#[test]
fn shipped_slope_runs_to_equilibrium() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("shipped_slope");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("slope.h5");
    let run = Command::new(env!("CARGO_BIN_EXE_flem"))
        .args([
            "run",
            concat!(env!("CARGO_MANIFEST_DIR"), "/data/slope/slope.toml"),
        ])
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let reader = flem::io::output::H5Reader::open(&out).unwrap();
    let last = reader.frame(reader.frame_count() - 1).unwrap();
    let stress = last.field("stress").unwrap().data.to_f64_vec();
    let syy_min = stress.chunks(4).map(|s| s[1]).fold(f64::INFINITY, f64::min);
    // The crest stands 15 m above the base (10 m slope on a 5 m layer); the deepest
    // element centres lie a little above the base.
    let full = -2000.0 * 9.81 * 15.0;
    println!("lowest syy {syy_min} Pa, rho g H = {full} Pa");
    assert!(
        syy_min < 0.9 * full && syy_min > 1.05 * full,
        "lowest syy {syy_min} Pa vs {full} Pa"
    );
}
