//! Issue 24: an implicit equilibrium stage writes its result. What a user reads, the last
//! frame of the output file (read back with the crate's reader, not the solver's vectors),
//! holds the solved state and matches the closed form: the column under self-weight and
//! a block under a uniform surface pressure (both laterally confined, 1D in y). A monitor
//! on the same point ends on the value of that frame.

mod common;
use common::{column_text, rel, scratch, stdout_of_success, M_SOIL, RHO_SOIL};

use std::path::Path;
use std::process::Command;

use flem::io::output::{Frame, H5Reader};
use flem::{run_scenario, RunOptions};

const G: f64 = 9.81;
const POISSON: f64 = 0.3;

/// The shipped column with its stage solved directly.
fn implicit_column() -> String {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/column/column.toml"
    ))
    .unwrap();
    assert!(text.contains("method = \"explicit\""));
    text.replace("method = \"explicit\"", "method = \"implicit\"")
}

/// Element-node reference positions and the last frame's displacements and stresses.
struct LastFrame {
    frame: Frame,
    reference: Vec<f64>,
    displacement: Vec<f64>,
    stress: Vec<f64>,
}

fn last_frame(path: &Path) -> LastFrame {
    let reader = H5Reader::open(path).unwrap();
    let frame = reader.frame(reader.frame_count() - 1).unwrap();
    let displacement = frame.f64_field("displacement").unwrap().to_vec();
    let stress = frame.f64_field("stress").unwrap().to_vec();
    LastFrame {
        reference: reader.mesh().unwrap().reference_position,
        frame,
        displacement,
        stress,
    }
}

impl LastFrame {
    /// The vertical displacement of the element nodes at height `y`, all of them.
    fn uy_at_height(&self, y: f64) -> Vec<f64> {
        (0..self.reference.len() / 2)
            .filter(|&n| self.reference[2 * n + 1] == y)
            .map(|n| self.displacement[2 * n + 1])
            .collect()
    }

    /// Reference centroid height of element `e` (element nodes `4e..4e+4`).
    fn centroid_y(&self, e: usize) -> f64 {
        (0..4)
            .map(|k| self.reference[2 * (4 * e + k) + 1])
            .sum::<f64>()
            / 4.0
    }
}

/// Column, 10 m of soil (E 100 MPa, nu 0.3, 2000 kg/m^3) under gravity: the top settles by
/// `rho g H^2 / (2 M)` = 7.29 mm, `syy = -rho g depth`, `sxx = nu / (1 - nu) syy`. The
/// direct solve of the 2 x 20 mesh is within 0.05% of the settlement (the explicit run
/// of `verification_column.rs` is held to 2%); 0.2% is asked. The frame before the solve
/// (all zeros) fails every check.
#[test]
fn implicit_column_last_frame_matches_closed_form() {
    let dir = scratch("issue_24_column");
    let scenario = dir.join("column.toml");
    std::fs::write(
        &scenario,
        implicit_column()
            + r#"
[[monitor]]
name = "top"
quantity = "displacement"
point = [0.0, 10.0]
component = "y"
"#,
    )
    .unwrap();
    let out = dir.join("column.h5");
    stdout_of_success(
        Command::new(env!("CARGO_BIN_EXE_flem"))
            .args(["run", "--quiet", "-o"])
            .arg(&out)
            .arg(&scenario),
    );
    let h = 10.0;
    let last = last_frame(&out);
    // The solve takes no step: the solved frame is still step 0, written after the
    // opening frame of the stage.
    assert_eq!(last.frame.step, 0);
    assert_eq!(last.frame.index, 1, "the opening frame and the solved one");
    let expected = -RHO_SOIL * G * h * h / (2.0 * M_SOIL);
    assert!((expected + 7.29e-3).abs() < 5e-6, "closed form {expected}");
    let top = last.uy_at_height(h);
    assert_eq!(
        top.len(),
        4,
        "the element nodes of the 3 top points of 2 elements"
    );
    for u in &top {
        assert!(rel(*u, expected) < 2e-3, "top settlement {u} vs {expected}");
    }
    let k0 = POISSON / (1.0 - POISSON);
    for e in 0..last.stress.len() / 4 {
        let syy = -RHO_SOIL * G * (h - last.centroid_y(e));
        let s = &last.stress[4 * e..4 * e + 4];
        assert!(rel(s[1], syy) < 0.01, "element {e}: syy {} vs {syy}", s[1]);
        assert!(
            rel(s[0], k0 * syy) < 0.02,
            "element {e}: sxx {} vs {}",
            s[0],
            k0 * syy
        );
    }
    // The monitor's last sample is the state of that frame (the top-left point).
    let reader = H5Reader::open(&out).unwrap();
    let samples = reader.series_f64("/history/top/value").unwrap();
    let steps = reader.series_f64("/history/top/step").unwrap();
    assert_eq!(steps, [0.0, 0.0], "the start and the solved state");
    let top_left = (0..last.reference.len() / 2)
        .find(|&n| last.reference[2 * n] == 0.0 && last.reference[2 * n + 1] == h)
        .unwrap();
    assert_eq!(
        samples.last().unwrap().to_bits(),
        last.displacement[2 * top_left + 1].to_bits()
    );
}

/// A 1 m x 2 m block without gravity under a pressure `p` = 100 kPa on its top, rollers on
/// the sides, fixed base: uniform `syy = -p`, `sxx = nu / (1 - nu) syy` and a settlement
/// `p H / M` (1.49 mm). The strain is 7e-4, so the finite-strain stress update of the
/// solve differs from the small-strain closed form by about that fraction of it; 0.2% is
/// asked of the settlement and the stresses.
#[test]
fn implicit_block_under_surface_pressure_matches_closed_form() {
    let (h, p) = (2.0, 1.0e5);
    // The test soil of `column_text`: E 100 MPa, nu 0.3.
    let text = column_text(
        1.0,
        h,
        3,
        6,
        false,
        &format!(
            r#"
[[pressure]]
edges = "top"
value = {p:?}

[[stage]]
name = "load"
kind = "equilibrium"
method = "implicit"

[output]
file = "block.h5"
"#
        ),
    );
    let dir = scratch("issue_24_block");
    let scenario = dir.join("block.toml");
    std::fs::write(&scenario, text).unwrap();
    let summary = run_scenario(&RunOptions {
        scenario,
        progress: false,
        ..RunOptions::default()
    })
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(summary.frames, 2);
    let last = last_frame(&dir.join("block.h5"));
    let settlement = -p * h / M_SOIL;
    for u in last.uy_at_height(h) {
        assert!(rel(u, settlement) < 2e-3, "settlement {u} vs {settlement}");
    }
    // Half way up, half the settlement (uniform strain).
    for u in last.uy_at_height(0.5 * h) {
        assert!(rel(u, 0.5 * settlement) < 2e-3, "mid-height {u}");
    }
    let sxx = -p * POISSON / (1.0 - POISSON);
    for (e, s) in last.stress.chunks_exact(4).enumerate() {
        assert!(rel(s[1], -p) < 2e-3, "element {e}: syy {}", s[1]);
        assert!(rel(s[0], sxx) < 2e-3, "element {e}: sxx {} vs {sxx}", s[0]);
    }
}
