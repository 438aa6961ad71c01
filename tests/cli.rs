//! The `flem` program end to end: the shipped example runs and its output reads back
//! exactly (core verification test 9), and bad input gives a clear error naming the
//! file, line and key (test 8).

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Command;

use flem::core::Par;
use flem::io::output::H5Reader;

fn flem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flem"))
}

/// A fresh folder under the target directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn column_scenario() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/column/column.toml"
    ))
    .unwrap()
}

#[test]
fn shipped_column_runs_and_reads_back_exactly() {
    let dir = scratch("column_run");
    let out = dir.join("column.h5");
    let status = flem()
        .args([
            "run",
            concat!(env!("CARGO_MANIFEST_DIR"), "/data/column/column.toml"),
            "--quiet",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(
        status.status.success(),
        "flem run failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    assert!(
        stdout.contains("stage `gravity`") && stdout.contains("done"),
        "{stdout}"
    );
    assert!(
        dir.join("column.xdmf").exists(),
        "no XDMF beside the HDF5 file"
    );

    // The same scenario in-process gives the state the file must hold, bit for bit.
    let (_, _, mut built) = build(&column_scenario());
    run_all(&mut built, Par::Rayon, |_, _, _| {});
    let reader = H5Reader::open(&out).unwrap();
    assert_eq!(reader.header().format, "flem");
    let mesh = reader.mesh().unwrap();
    assert_eq!(mesh.n_elements(), built.model.n_elements());
    let last = reader.frame_count() - 1;
    let frame = reader.frame(last).unwrap();
    assert_eq!(frame.step, built.state.step);
    let mut expected = Vec::new();
    built
        .state
        .element_node_positions(&built.model, &mut expected);
    let position = frame.f64_field("position").unwrap();
    assert_eq!(position.len(), 2 * expected.len());
    for (a, b) in position.iter().zip(expected.as_flattened()) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    let mut stress = Vec::new();
    built.state.element_stresses(&built.model, &mut stress);
    for (a, b) in frame
        .f64_field("stress")
        .unwrap()
        .iter()
        .zip(stress.as_flattened())
    {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    let times = reader.frame_times().unwrap();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(*times.last().unwrap(), built.state.time);
}

#[test]
fn check_reports_the_model() {
    let out = flem()
        .args([
            "check",
            concat!(env!("CARGO_MANIFEST_DIR"), "/data/column/column.toml"),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(text.contains("40 elements"), "{text}");
    assert!(text.contains("critical time step"), "{text}");
    assert!(text.contains("total mass: 2.000000e4"), "{text}");
}

/// `flem check` says per material whether its points separate (on by default for
/// Mohr-Coulomb: the shipped slope) and how to turn it off.
#[test]
fn check_says_which_materials_separate() {
    let out = flem()
        .args([
            "check",
            concat!(env!("CARGO_MANIFEST_DIR"), "/data/slope/slope.toml"),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        text.contains("points separate where the averaged nodal stress reaches c = 2.000000e4 Pa"),
        "{text}"
    );
    assert!(text.contains("enabled = false"), "{text}");
}

/// Runs `flem check` on `text` and returns stderr (asserting failure).
fn check_error(name: &str, text: &str) -> String {
    let dir = scratch(name);
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = flem().arg("check").arg(&path).output().unwrap();
    assert!(!out.status.success(), "{name}: a bad scenario was accepted");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The line (1-based) of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn unknown_key_names_file_line_and_key() {
    let text = column_scenario().replace("young = 1.0e8", "yung = 1.0e8");
    let err = check_error("unknown_key", &text);
    let line = line_of(&text, "yung");
    assert!(err.contains(&format!("bad.toml:{line}:")), "{err}");
    assert!(err.contains("yung"), "{err}");
}

#[test]
fn wrong_type_is_reported() {
    let text = column_scenario().replace("density = 2000.0", "density = \"heavy\"");
    let err = check_error("wrong_type", &text);
    assert!(
        err.contains(&format!("bad.toml:{}:", line_of(&text, "heavy"))),
        "{err}"
    );
    assert!(err.contains("density"), "{err}");
}

#[test]
fn missing_material_is_reported() {
    let text = column_scenario().replace("material = \"soil\"", "material = \"rock\"");
    let err = check_error("missing_material", &text);
    assert!(err.contains("rock"), "{err}");
    assert!(
        err.contains(&format!("bad.toml:{}:", line_of(&text, "\"rock\""))),
        "{err}"
    );
}

#[test]
fn time_step_above_critical_prints_both() {
    let text = column_scenario().replace("dt = \"auto\"\nsafety = 0.8", "dt = 0.01");
    let err = check_error("dt_above_critical", &text);
    assert!(err.contains("dt = 1.000000e-2"), "{err}");
    assert!(err.contains("critical time step 1.6"), "{err}");
}

#[test]
fn empty_node_set_is_reported() {
    let text = column_scenario().replace(
        "[[boundary]]                # fixed base",
        "[[mesh.node_set]]\nname = \"nowhere\"\nbox = [50.0, 50.0, 60.0, 60.0]\n\n[[boundary]]\nnodes = \"nowhere\"\nfix = \"x\"\n\n[[boundary]]",
    );
    let err = check_error("empty_set", &text);
    assert!(err.contains("nowhere"), "{err}");
    assert!(err.contains("empty") || err.contains("no point"), "{err}");
}

#[test]
fn inverted_element_stops_the_run_and_keeps_the_frames() {
    // The top-right corner of a single element is driven down through the element: it
    // turns inside out in the dynamic stage.
    let dir = scratch("inverted");
    let path = dir.join("crush.toml");
    std::fs::write(
        &path,
        r#"
[[mesh.region]]
name = "block"
kind = "rectangle"
origin = [0.0, 0.0]
size = [1.0, 1.0]
divisions = [1, 1]
material = "soil"

[[material]]
name = "soil"
model = "elastic"
density = 2000.0
young = 1.0e8
poisson = 0.3

[[mesh.node_set]]
name = "corner"
point = [1.0, 1.0]

[[boundary]]
nodes = "bottom"
fix = "xy"

[[boundary]]
nodes = "corner"
velocity = [-30.0, -30.0]
velocity_components = "xy"

[[stage]]
name = "crush"
kind = "dynamic"
duration = 0.2

[output]
every_steps = 1
"#,
    )
    .unwrap();
    let out = flem()
        .arg("run")
        .arg(&path)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run should have stopped");
    assert!(err.contains("element 0 inverted at step"), "{err}");
    assert!(err.contains("t = "), "{err}");
    // Every frame written before the fault reads back.
    let reader = H5Reader::open(&dir.join("crush.h5")).unwrap();
    let n = reader.frame_count();
    assert!(n >= 2, "only {n} frames");
    for i in 0..n {
        let frame = reader.frame(i).unwrap();
        assert!(frame
            .f64_field("position")
            .unwrap()
            .iter()
            .all(|v| v.is_finite()));
    }
    assert!(err.contains(&format!("({n} frames)")), "{err}");
}

/// `flem run --timings` ends its summary with the table of where the time went: every
/// stage of the step by name, seconds and a share, the shares summing to 100% (each is
/// rounded to 0.1%, so the sum is within 0.05% per row); without the flag, no table.
#[test]
fn timings_flag_prints_the_stages_and_their_shares() {
    let dir = scratch("timings");
    let run = |extra: &[&str]| {
        stdout_of_success(
            flem()
                .args(["run", "--quiet", "-o"])
                .arg(dir.join("column.h5"))
                .arg(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/data/column/column.toml"
                ))
                .args(extra),
        )
    };
    let stdout = run(&["--timings"]);
    let table: Vec<&str> = stdout
        .lines()
        .skip_while(|l| !l.starts_with("where the time went"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .collect();
    let names = [
        "element pass",
        "gather and integration",
        "external loads",
        "contact",
        "separation check",
        "implicit solve",
        "output",
        "other",
    ];
    assert_eq!(table.len(), names.len(), "{stdout}");
    let mut shares = 0.0;
    for (line, name) in table.iter().zip(names) {
        assert!(line.trim_start().starts_with(name), "{line} is not {name}");
        let share: f64 = line
            .trim_end()
            .strip_suffix('%')
            .and_then(|l| l.split_whitespace().last())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no share in {line}"));
        assert!(line.contains(" s "), "no seconds in {line}");
        shares += share;
    }
    assert!(
        (shares - 100.0).abs() <= 0.05 * names.len() as f64,
        "{shares}%: {stdout}"
    );
    assert!(!run(&[]).contains("where the time went"));
    let help = flem().args(["run", "--help"]).output().unwrap();
    assert!(String::from_utf8_lossy(&help.stdout).contains("--timings"));
}
