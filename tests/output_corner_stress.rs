//! `[output] corner_stress = true`: the stresses the separation test (METHOD.md eq. 4)
//! evaluates at each element corner, written per element node. On an elastic block
//! under a uniform pressure they equal the closed form at every corner, whatever the
//! shape of the elements; without the key the file has no such dataset.

use std::path::{Path, PathBuf};
use std::process::Command;

use flem::io::output::{Center, H5Reader};

/// Pressure on the top [Pa].
const P: f64 = 2.0e5;
const POISSON: f64 = 0.3;

/// A 2 m x 1 m block made of two quad regions split along a slanted line (so the
/// elements are trapezoids whose sub-triangles differ in area), on rollers at the base
/// with one point pinned, pressed by `P` on the top; `output` is the `[output]` body.
fn pressed_block(output: &str) -> String {
    let region = |name: &str, corners: &str| {
        format!(
            "[[mesh.region]]\nname = \"{name}\"\nkind = \"quad\"\ncorners = {corners}\n\
             divisions = [3, 4]\nmaterial = \"rock\"\n"
        )
    };
    let a = region("a", "[[0.0, 0.0], [1.2, 0.0], [0.8, 1.0], [0.0, 1.0]]");
    let b = region("b", "[[1.2, 0.0], [2.0, 0.0], [2.0, 1.0], [0.8, 1.0]]");
    format!(
        r#"
{a}
{b}
[[mesh.node_set]]
name = "pin"
point = [0.0, 0.0]

[[material]]
name = "rock"
model = "elastic"
density = 2000.0
young = 1.0e8
poisson = {POISSON}

[[boundary]]
nodes = "a.bottom"
fix = "y"

[[boundary]]
nodes = "b.bottom"
fix = "y"

[[boundary]]
nodes = "pin"
fix = "x"

[[pressure]]
edges = "a.top"
value = {P}

[[pressure]]
edges = "b.top"
value = {P}

[[stage]]
name = "press"
kind = "equilibrium"
method = "explicit"
tolerance = 1e-9
max_steps = 400000

[output]
{output}
"#
    )
}

fn run(dir: &Path, name: &str, text: &str) -> PathBuf {
    let scenario = dir.join(format!("{name}.toml"));
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join(format!("{name}.h5"));
    let o = Command::new(env!("CARGO_BIN_EXE_flem"))
        .args(["run", "--quiet", "-o"])
        .arg(&out)
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "flem run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn corner_stresses_of_a_uniformly_pressed_block_are_the_closed_form() {
    let dir = scratch("corner_stress");
    let out = run(&dir, "pressed", &pressed_block("corner_stress = true"));
    let reader = H5Reader::open(&out).unwrap();
    let last = reader.frame_count() - 1;
    let field = reader.frame_field(last, "corner_stress").unwrap();
    assert_eq!(field.center, Center::Node);
    let n_element_nodes = reader.mesh().unwrap().n_element_nodes();
    assert_eq!(field.shape, vec![n_element_nodes as u64, 4]);
    // Plane strain, uniaxial vertical compression: syy = -P, sxx = sxy = 0,
    // szz = nu (sxx + syy).
    let exact = [0.0, -P, 0.0, -POISSON * P];
    let values = field.data.as_f64().unwrap();
    let mut worst: f64 = 0.0;
    for corner in values.chunks_exact(4) {
        for (v, x) in corner.iter().zip(exact) {
            worst = worst.max((v - x).abs());
        }
    }
    // The explicit relaxation stops at an unbalanced ratio of 1e-9 with the stresses
    // (element means too) within about 2e-4 P of the closed form; a wrong component,
    // sign or scale would be off by a good part of P.
    assert!(worst < 1e-3 * P, "largest deviation {worst} Pa");
    // Corner 0 of element 0 is element node 0, and so on: the same rows as `position`.
    assert_eq!(
        reader.frame_field(last, "position").unwrap().rows(),
        field.rows()
    );
    let xdmf = std::fs::read_to_string(out.with_extension("xdmf")).unwrap();
    assert!(
        xdmf.contains(
            "<Attribute Name=\"corner_stress\" AttributeType=\"Vector\" Center=\"Node\">"
        ),
        "{xdmf}"
    );
}

#[test]
fn a_default_run_writes_no_corner_stresses() {
    let dir = scratch("corner_stress_default");
    let out = run(&dir, "plain", &pressed_block("every_steps = 1000"));
    let reader = H5Reader::open(&out).unwrap();
    for index in 0..reader.frame_count() {
        let names: Vec<String> = reader
            .frame_field_info(index)
            .unwrap()
            .into_iter()
            .map(|f| f.name)
            .collect();
        assert!(!names.iter().any(|n| n == "corner_stress"), "{names:?}");
        assert!(names.iter().any(|n| n == "stress"), "{names:?}");
    }
}
