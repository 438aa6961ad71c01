//! The shipped Gmsh slope (`data/slope/`) runs through the program and ends in
//! equilibrium with the self-weight stress: at the foot of the right side, under the
//! 15 m of soil of the crest, `syy` is close to `-rho g d` of the deepest element.

mod common;

use common::run_shipped;

#[test]
fn shipped_slope_runs_to_equilibrium() {
    let (out, _) = run_shipped("data/slope/slope.toml", "shipped_slope", &["--quiet"]);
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
