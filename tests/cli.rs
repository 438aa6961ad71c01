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
