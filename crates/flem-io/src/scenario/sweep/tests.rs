//! Reading `[sweep]`, expanding its cases and the located errors.

use std::path::{Path, PathBuf};

use super::*;

const BASE: &str = r#"
title = "tiny"
gravity = [0.0, -9.81]

[[mesh.region]]
name = "soil"
kind = "rectangle"
origin = [0.0, 0.0]
size = [1.0, 1.0]
divisions = [1, 1]
material = "soil"

[[material]]
name = "soil"
model = "mohr-coulomb"
density = 2000.0
young = 1.0e7      # Pa
poisson = 0.3
cohesion = 1.0e4
friction = 30.0

[[boundary]]
nodes = "bottom"
fix = "xy"

[[stage]]
name = "gravity"
kind = "equilibrium"
max_steps = 20

[output]
file = "tiny.h5"
"#;

fn sweep(extra: &str) -> Result<Option<Sweep>, ScenarioError> {
    Sweep::from_str(&format!("{BASE}{extra}"), Path::new("dir/tiny.toml"))
}

fn texts(case: &SweepCase) -> Vec<String> {
    case.values.iter().map(|v| v.text.clone()).collect()
}

#[test]
fn no_sweep_table_is_none_and_the_base_still_validates() {
    assert!(sweep("").unwrap().is_none());
    let text = format!("{BASE}\n[sweep]\n[[sweep.parameter]]\nkey = \"time\"\nvalues = [1]\n");
    // The base scenario with a [sweep] is a scenario like any other.
    let text = text.replace("key = \"time\"", "key = \"material.soil.cohesion\"");
    Scenario::from_str(&text, Path::new("tiny.toml")).unwrap();
}

#[test]
fn product_expands_with_the_first_parameter_slowest() {
    let s = sweep(
        r#"
[sweep]
[[sweep.parameter]]
key = "material.soil.cohesion"
values = [5.0e3, 1.0e4, 2.0e4]
[[sweep.parameter]]
key = "material.soil.friction"
values = [25.0, 35.0]
"#,
    )
    .unwrap()
    .unwrap();
    assert_eq!(s.mode, SweepMode::Product);
    assert_eq!(s.len(), 6);
    let cases = s.cases();
    assert_eq!(texts(&cases[0]), ["5.0e3", "25.0"]);
    assert_eq!(texts(&cases[1]), ["5.0e3", "35.0"]);
    assert_eq!(texts(&cases[5]), ["2.0e4", "35.0"]);
    assert_eq!(cases[2].values[0].value, toml::Value::Float(1.0e4));
    assert_eq!(cases[3].folder, PathBuf::from("dir/tiny.sweep/case-0003"));
    assert!(s.case(6).is_none());
}

#[test]
fn zip_pairs_the_lists_and_addresses_stages_tables_and_array_entries() {
    let s = sweep(
        r#"
[sweep]
mode = "zip"
folder = "runs"
[[sweep.parameter]]
key = "stage.gravity.max_steps"
values = [10, 30]
[[sweep.parameter]]
key = "gravity.1"
values = [-9.81, -5.0]
[[sweep.parameter]]
key = "boundary.0.fix"
values = ["xy", "y"]
"#,
    )
    .unwrap()
    .unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(texts(&s.cases()[1]), ["30", "-5.0", "\"y\""]);
    assert_eq!(s.case_folder(1), PathBuf::from("dir/runs/case-0001"));
    let (text, scenario) = s.case_scenario(1).unwrap();
    assert!(!text.contains("[sweep]"), "{text}");
    assert!(text.contains("max_steps = 30"), "{text}");
    assert!(text.contains("gravity = [0.0, -5.0]"), "{text}");
    // Comments of the scenario stay; the output goes into the case's folder.
    assert!(text.contains("young = 1.0e7      # Pa"), "{text}");
    assert_eq!(
        scenario.output.file,
        PathBuf::from("dir/runs/case-0001/tiny.h5")
    );
    assert_eq!(scenario.gravity, [0.0, -5.0]);
}

#[test]
fn a_relative_mesh_file_is_found_from_the_case_folder() {
    let text = r#"
[mesh]
file = "slope.msh"
[[material]]
name = "soil"
model = "elastic"
density = 2000.0
young = 1.0e7
poisson = 0.3
[[stage]]
name = "gravity"
kind = "equilibrium"
[sweep]
[[sweep.parameter]]
key = "material.soil.young"
values = [1.0e7]
"#;
    let s = Sweep::from_str(text, Path::new("dir/slope.toml"))
        .unwrap()
        .unwrap();
    assert!(
        s.case_text(0).contains("file = \"../../slope.msh\""),
        "{}",
        s.case_text(0)
    );
}

#[test]
fn an_unknown_key_names_the_key_and_the_line_of_the_sweep_entry() {
    let e =
        sweep("\n[sweep]\n[[sweep.parameter]]\nkey = \"material.sand.cohesion\"\nvalues = [1.0]\n")
            .unwrap_err();
    assert!(e.message.contains("`material.sand.cohesion`"), "{e}");
    assert!(
        e.message.contains("no `sand`") && e.message.contains("soil"),
        "{e}"
    );
    let line = BASE.lines().count() + 4;
    assert_eq!(
        (e.file.clone(), e.line),
        (PathBuf::from("dir/tiny.toml"), line),
        "{e}"
    );
    // A key the scenario does not write (here a default) is refused too.
    let e =
        sweep("\n[sweep]\n[[sweep.parameter]]\nkey = \"material.soil.dilation\"\nvalues = [1.0]\n")
            .unwrap_err();
    assert!(e.message.contains("no `dilation`"), "{e}");
}

#[test]
fn bad_mode_unknown_sweep_keys_and_empty_values_are_located() {
    let p = "[[sweep.parameter]]\nkey = \"material.soil.cohesion\"\nvalues = [1.0]\n";
    let e = sweep(&format!("\n[sweep]\nmode = \"cartesian\"\n{p}")).unwrap_err();
    assert!(
        e.message.contains("\"cartesian\"") && e.message.contains("\"zip\""),
        "{e}"
    );
    assert_eq!(e.line, BASE.lines().count() + 3, "{e}");
    let e = sweep(&format!("\n[sweep]\nmodes = \"zip\"\n{p}")).unwrap_err();
    assert!(e.message.contains("unknown key `modes` in [sweep]"), "{e}");
    let e =
        sweep("\n[sweep]\n[[sweep.parameter]]\nkey = \"material.soil.cohesion\"\nvalues = []\n")
            .unwrap_err();
    assert!(
        e.message.contains("`values`") && e.message.contains("empty"),
        "{e}"
    );
    let e = sweep("\n[sweep]\nmode = \"zip\"\n").unwrap_err();
    assert!(e.message.contains("[[sweep.parameter]]"), "{e}");
}

#[test]
fn zip_of_unequal_lengths_names_both_keys() {
    let e = sweep(
        r#"
[sweep]
mode = "zip"
[[sweep.parameter]]
key = "material.soil.cohesion"
values = [1.0, 2.0, 3.0]
[[sweep.parameter]]
key = "material.soil.friction"
values = [20.0, 30.0]
"#,
    )
    .unwrap_err();
    assert!(
        e.message.contains("`material.soil.friction` has 2")
            && e.message.contains("`material.soil.cohesion` has 3"),
        "{e}"
    );
    assert_eq!(e.line, BASE.lines().count() + 9, "{e}");
}

#[test]
fn a_case_whose_value_fails_validation_names_the_case_and_the_key() {
    let s = sweep(
        "\n[sweep]\n[[sweep.parameter]]\nkey = \"material.soil.cohesion\"\nvalues = [1.0e4, -5.0]\n",
    )
    .unwrap()
    .unwrap();
    assert!(s.case_scenario(0).is_ok());
    let e = s.case_scenario(1).unwrap_err();
    assert!(
        e.message
            .starts_with("sweep case 1 (material.soil.cohesion = -5.0):"),
        "{e}"
    );
    assert!(e.key.contains("cohesion"), "{}", e.key);
    assert_eq!(
        e.file,
        PathBuf::from("dir/tiny.sweep/case-0001/scenario.toml")
    );
    // A value of the wrong type is the same kind of error.
    let s = sweep(
        "\n[sweep]\n[[sweep.parameter]]\nkey = \"material.soil.friction\"\nvalues = [\"steep\"]\n",
    )
    .unwrap()
    .unwrap();
    let e = s.case_scenario(0).unwrap_err();
    assert!(
        e.message
            .starts_with("sweep case 0 (material.soil.friction = \"steep\"):"),
        "{e}"
    );
    assert!(s.case_scenario(7).is_err());
}
