//! The sweep tests' tiny scenario and helpers (tests/sweep.rs, and tests/slurm.rs which
//! runs the same sweeps on a real scheduler).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use super::scratch;

pub fn flem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_flem"));
    // A test run inside a SLURM job must not pick its case from the job.
    c.env_remove("SLURM_ARRAY_TASK_ID");
    c
}

/// A 2 x 2 elastic block under gravity, with a monitor, and the given `[sweep]`.
pub fn tiny(sweep: &str) -> String {
    format!(
        r#"title = "tiny sweep"
gravity = [0.0, -9.81]

[[mesh.region]]
name = "soil"
kind = "rectangle"
origin = [0.0, 0.0]
size = [1.0, 1.0]
divisions = [2, 2]
material = "soil"

[[material]]
name = "soil"
model = "elastic"
density = 2000.0
young = 1.0e7      # Pa
poisson = 0.3

[time]
dt = "auto"

[[boundary]]
nodes = "bottom"
fix = "xy"

[[stage]]
name = "gravity"
kind = "equilibrium"
max_steps = 40

[[monitor]]
name = "settle"
quantity = "displacement"
nodes = "top"
component = "y"

[output]
file = "tiny.h5"
every_steps = 20
{sweep}"#
    )
}

/// Three cases of Young's modulus; the third is invalid (negative).
pub const YOUNG: &str = r#"
[sweep]
[[sweep.parameter]]
key = "material.soil.young"
values = [1.0e7, 2.0e7, -1.0]
"#;

pub fn write_scenario(name: &str, text: &str) -> PathBuf {
    let dir = scratch(name);
    let path = dir.join("tiny.toml");
    std::fs::write(&path, text).unwrap();
    path
}

pub fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

pub fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

pub fn case_dir(scenario: &Path, i: usize) -> PathBuf {
    scenario
        .parent()
        .unwrap()
        .join(format!("tiny.sweep/case-{i:04}"))
}
