//! `[[mesh.split]]`: points detached before the run, and the check that a condition
//! restricted to some elements' corners does not reach corners joined to them.

use std::path::Path;

use flem_io::model_build::build_model;
use flem_io::scenario::Scenario;

/// A 2 x 2 block of 1 m elements; the left side's middle point (0, 1) is `mid_left`,
/// the upper row is `top`. `split` and `elements` are inserted as given.
fn scenario(split: &str, elements: &str) -> String {
    format!(
        r#"
gravity = [0.0, 0.0]

[[mesh.region]]
name = "block"
kind = "rectangle"
origin = [0.0, 0.0]
size = [2.0, 2.0]
divisions = [2, 2]
material = "rock"

[[mesh.element_set]]
name = "top"
box = [0.0, 1.0, 2.0, 2.0]

[[mesh.node_set]]
name = "mid_left"
point = [0.0, 1.0]
{split}
[[material]]
name = "rock"
model = "elastic"
density = 2000.0
young = 1.0e8
poisson = 0.25

[time]
dt = "auto"

[[boundary]]
nodes = "bottom"
fix = "xy"

[[boundary]]
nodes = "mid_left"
{elements}
velocity = [0.01, 0.0]
velocity_components = "x"

[[stage]]
name = "push"
kind = "dynamic"
duration = 0.01

[output]
file = "split.h5"
every_steps = 10
"#
    )
}

const SPLIT: &str = "\n[[mesh.split]]\nnodes = \"mid_left\"\nelements = \"top\"\n";

fn parse(text: &str) -> Scenario {
    Scenario::from_str(text, Path::new("split.toml")).unwrap()
}

#[test]
fn a_split_point_has_one_group_per_side_and_the_condition_drives_one() {
    let s = parse(&scenario(SPLIT, "elements = \"top\""));
    let mesh = s.build_mesh().unwrap();
    let built = build_model(&s, &mesh).unwrap();
    let model = &built.model;
    // 9 mesh points, one of them split in two.
    assert_eq!(model.n_junctions, 9);
    assert_eq!(model.groups.len(), 10);
    let p = mesh.node_sets["mid_left"][0];
    let at_p: Vec<usize> = (0..model.nodes.len())
        .filter(|&en| model.nodes.junction[en] == p)
        .collect();
    assert_eq!(
        at_p.len(),
        2,
        "the lower-left and upper-left elements' corners"
    );
    let top = &mesh.element_sets["top"];
    let (upper, lower): (Vec<usize>, Vec<usize>) = at_p
        .iter()
        .partition(|&&en| top.binary_search(&((en / 4) as u32)).is_ok());
    assert_eq!((upper.len(), lower.len()), (1, 1));
    let (gu, gl) = (model.nodes.group[upper[0]], model.nodes.group[lower[0]]);
    assert_ne!(gu, gl);
    assert_eq!(model.groups.members_of(gu as usize), &[upper[0] as u32]);
    assert_eq!(model.groups.members_of(gl as usize), &[lower[0] as u32]);
    // Every other point is whole: its corners share one group.
    for j in (0..9u32).filter(|&j| j != p) {
        let groups: Vec<u32> = (0..model.nodes.len())
            .filter(|&en| model.nodes.junction[en] == j)
            .map(|en| model.nodes.group[en])
            .collect();
        assert!(groups.iter().all(|&g| g == groups[0]), "point {j}");
    }
    // The masses follow the members: nothing lost.
    let total: f64 = model.groups.mass.iter().sum();
    assert!((total - 2000.0 * 4.0).abs() < 1e-9 * total);
    // The push acts on the upper corner only.
    let driven: Vec<u32> = built.stages[0]
        .conditions
        .iter()
        .filter(|c| c.velocity[0] != 0.0)
        .map(|c| c.node)
        .collect();
    assert_eq!(driven, vec![upper[0] as u32]);
}

#[test]
fn a_one_sided_condition_on_a_joined_point_is_refused_with_the_fix() {
    let text = scenario("", "elements = \"top\"");
    let s = parse(&text);
    let err = s.build_mesh().unwrap_err().to_string();
    let line = text[..text.find("elements = \"top\"").unwrap()]
        .matches('\n')
        .count()
        + 1;
    for part in [
        "split.toml",
        &format!(":{line}:"),
        "joined",
        "[[mesh.split]]",
        "nodes = \"mid_left\"",
        "elements = \"top\"",
    ] {
        assert!(err.contains(part), "`{part}` not in:\n{err}");
    }
    // Without `elements` the condition acts on the whole point: accepted.
    let s = parse(&scenario("", ""));
    let mesh = s.build_mesh().unwrap();
    build_model(&s, &mesh).unwrap();
}

#[test]
fn a_split_that_detaches_nothing_is_refused() {
    let split = "\n[[mesh.split]]\nnodes = \"mid_left\"\nelements = \"all\"\n";
    let s = parse(&scenario(split, ""));
    let err = s.build_mesh().unwrap_err().to_string();
    assert!(err.contains("splits nothing"), "{err}");
    let split = "\n[[mesh.split]]\nnodes = \"mid_left\"\nelements = \"nowhere\"\n";
    let s = parse(&scenario(split, ""));
    let err = s.build_mesh().unwrap_err().to_string();
    assert!(err.contains("unknown element set `nowhere`"), "{err}");
}
