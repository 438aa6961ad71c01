use std::path::Path;

use super::*;
use crate::mesh::NodeSelector;

const COLUMN: &str = include_str!("../../../../data/column/column.toml");

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_str(text, Path::new("column.toml"))
}

fn err(text: &str) -> ScenarioError {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// The column scenario with the first `from` replaced by `to`.
fn mutate(from: &str, to: &str) -> String {
    assert!(COLUMN.contains(from), "`{from}` not in column.toml");
    COLUMN.replacen(from, to, 1)
}

/// 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not found"));
    text[..at].matches('\n').count() + 1
}

fn assert_has(e: &ScenarioError, parts: &[&str]) {
    let text = e.to_string();
    for p in parts {
        assert!(text.contains(p), "expected `{p}` in:\n{text}");
    }
}

#[test]
fn column_example_parses() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/column/column.toml");
    let s = Scenario::from_path(&path).unwrap();
    assert_eq!(s.title.as_deref(), Some("Elastic column under self-weight"));
    assert_eq!(s.gravity, [0.0, -9.81]);
    assert_eq!(s.materials.len(), 1);
    assert_eq!(
        s.materials[0].model,
        MaterialModel::Elastic {
            young: 1.0e8,
            poisson: 0.3
        }
    );
    assert_eq!(s.materials[0].density, 2000.0);
    assert_eq!(s.mesh.regions[0].divisions, [2, 20]);
    assert_eq!(s.mesh.regions[0].material, 0);
    assert_eq!(s.time.dt, TimeStep::Auto { safety: 0.8 });
    assert_eq!(s.boundaries.len(), 3);
    assert_eq!(s.boundaries[0].fix, Components { x: true, y: false });
    assert_eq!(s.boundaries[2].fix, Components { x: true, y: true });
    assert_eq!(s.boundaries[2].stages, vec![0]);
    assert_eq!(s.stages.len(), 1);
    assert_eq!(
        s.stages[0].kind,
        StageKind::Equilibrium {
            method: EquilibriumMethod::Explicit,
            tolerance: 1e-6,
            max_steps: 200_000
        }
    );
    assert_eq!(s.stages[0].local_damping, DEFAULT_LOCAL_DAMPING_EQUILIBRIUM);
    assert_eq!(s.output.every, OutputInterval::Steps(2000));
    assert!(
        s.output.file.ends_with("data/column/column.h5"),
        "{:?}",
        s.output.file
    );
    let mesh = s.build_mesh().unwrap();
    assert_eq!(mesh.num_elements(), 40);
    assert_eq!(mesh.num_points(), 63);
}

#[test]
fn unknown_key() {
    let text = mutate("young = 1.0e8", "yung = 1.0e8");
    let e = err(&text);
    let line = line_of(&text, "yung");
    assert_eq!(
        e.to_string().lines().next().unwrap(),
        format!(
            "column.toml:{line}:1: unknown key `yung` in [[material]] \"soil\" (expected one \
             of: name, model, density, young, poisson, separation)"
        )
    );
    assert_eq!(e.line, line);
    assert_eq!(e.column, 1);
    assert_eq!(e.key, "material[0].yung");
    assert_eq!(e.help.as_deref(), Some("did you mean `young`?"));
    assert_eq!(&e.source[e.span.clone().unwrap()], "yung");
}

#[test]
fn wrong_type() {
    let text = mutate("density = 2000.0", "density = \"heavy\"");
    let e = err(&text);
    let line = line_of(&text, "\"heavy\"");
    assert_has(
        &e,
        &[
            &format!("column.toml:{line}:11: wrong type for `density` in [[material]] \"soil\""),
            "found string \"heavy\", expected a number",
        ],
    );
    assert_eq!(e.key, "material[0].density");
}

#[test]
fn region_refers_to_missing_material() {
    let text = mutate("material = \"soil\"", "material = \"rock\"");
    let e = err(&text);
    let line = line_of(&text, "\"rock\"");
    assert_has(
        &e,
        &[&format!(
            "column.toml:{line}:12: unknown material `rock` for `material` in [[mesh.region]] \
             \"soil\" (defined materials: soil)"
        )],
    );
    assert_eq!(e.key, "mesh.region[0].material");
}

#[test]
fn negative_dt() {
    let text = mutate("dt = \"auto\"", "dt = -1");
    let e = err(&text);
    let line = line_of(&text, "dt = -1");
    assert_has(
        &e,
        &[&format!(
            "column.toml:{line}:6: invalid `dt` in [time]: must be positive (seconds) or \"auto\", got -1"
        )],
    );
    assert_eq!(e.key, "time.dt");
}

#[test]
fn unknown_node_set_in_boundary() {
    let text = mutate("nodes = \"bottom\"", "nodes = \"botom\"");
    let s = parse(&text).unwrap();
    let e = s.build_mesh().unwrap_err();
    let line = line_of(&text, "\"botom\"");
    assert_has(
        &e,
        &[
            &format!(
                "column.toml:{line}:9: unknown node set `botom` for `nodes` in [[boundary]] #3"
            ),
            "did you mean `bottom`?",
        ],
    );
    assert_eq!(e.key, "boundary[2].nodes");
}

#[test]
fn poisson_one_half() {
    let text = mutate("poisson = 0.3", "poisson = 0.5");
    let e = err(&text);
    let line = line_of(&text, "poisson = 0.5");
    assert_has(
        &e,
        &[
            &format!("column.toml:{line}:11: invalid `poisson` in [[material]] \"soil\""),
            "less than 0.5, got 0.5",
            "incompressible",
        ],
    );
    assert_eq!(e.key, "material[0].poisson");
}

#[test]
fn dynamic_stage_without_duration() {
    let text = mutate(
        "kind = \"equilibrium\"\nmethod = \"explicit\"\ntolerance = 1e-6\nmax_steps = 200000",
        "kind = \"dynamic\"",
    );
    let e = err(&text);
    let line = line_of(&text, "kind = \"dynamic\"");
    assert_has(
        &e,
        &[&format!(
            "column.toml:{line}:8: missing key `duration` in [[stage]] \"gravity\": a dynamic \
             stage needs its duration"
        )],
    );
    assert_eq!(e.key, "stage[0].kind");
}

#[test]
fn duration_on_equilibrium_stage() {
    let text = mutate("tolerance = 1e-6", "tolerance = 1e-6\nduration = 1.0");
    let e = err(&text);
    let line = line_of(&text, "duration = 1.0");
    assert_has(
        &e,
        &[&format!(
            "column.toml:{line}:12: `duration` is not allowed in [[stage]] \"gravity\": it is \
             only for dynamic stages"
        )],
    );
    assert_eq!(e.key, "stage[0].duration");
}

#[test]
fn equilibrium_keys_on_dynamic_stage() {
    let text = mutate(
        "kind = \"equilibrium\"",
        "kind = \"dynamic\"\nduration = 1.0",
    );
    let e = err(&text);
    // `method` comes first in the checks? No: tolerance is checked first.
    assert_has(&e, &["`tolerance` is not allowed in [[stage]] \"gravity\""]);
}

#[test]
fn top_level_key_after_a_table_gets_a_hint() {
    let text = COLUMN.replacen("gravity = [0.0, -9.81]", "", 1) + "\ngravity = [0.0, -9.81]\n";
    let e = err(&text);
    assert_has(
        &e,
        &[
            "unknown key `gravity` in [output]",
            "move it above the first [table] header",
        ],
    );
}

#[test]
fn syntax_error_is_located() {
    let text = mutate("poisson = 0.3", "poisson = 0.3.1");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "poisson = 0.3.1"));
    assert!(e.to_string().starts_with("column.toml:"), "{e}");
}

#[test]
fn missing_required_key() {
    let text = mutate("divisions = [2, 20]\n", "");
    let e = err(&text);
    assert_has(
        &e,
        &[
            &format!("column.toml:{}:", line_of(&text, "[[mesh.region]]")),
            "missing key `divisions` in [[mesh.region]] \"soil\"",
        ],
    );
}

#[test]
fn unknown_enum_value() {
    let text = mutate("fix = \"xy\"", "fix = \"z\"");
    let e = err(&text);
    assert_has(
        &e,
        &[
            &format!("column.toml:{}:7:", line_of(&text, "\"z\"")),
            "invalid value `z` for `fix` in [[boundary]] #3 (expected one of: \"x\", \"y\", \"xy\")",
        ],
    );
}

#[test]
fn unknown_material_model() {
    let text = mutate("model = \"elastic\"", "model = \"elastik\"");
    let e = err(&text);
    assert_has(
        &e,
        &[
            "unknown material model `elastik` for `model` in [[material]] \"soil\"",
            "did you mean `elastic`?",
        ],
    );
}

#[test]
fn boundary_checks() {
    let overlap = mutate(
        "nodes = \"left\"\nfix = \"x\"",
        "nodes = \"left\"\nfix = \"x\"\nvelocity = [0.1, 0.0]\nvelocity_components = \"xy\"",
    );
    assert_has(
        &err(&overlap),
        &["invalid `velocity_components` in [[boundary]] #1: it overlaps `fix`"],
    );
    let no_comps = mutate(
        "nodes = \"left\"\nfix = \"x\"",
        "nodes = \"left\"\nvelocity = [0.1, 0.0]",
    );
    assert_has(&err(&no_comps), &["`velocity` needs `velocity_components`"]);
    let nothing = mutate("nodes = \"left\"\nfix = \"x\"", "nodes = \"left\"");
    assert_has(
        &err(&nothing),
        &["[[boundary]] #1 neither fixes nor prescribes anything"],
    );
    let bad_stage = mutate(
        "nodes = \"left\"\nfix = \"x\"",
        "nodes = \"left\"\nfix = \"x\"\nstages = [\"shear\"]",
    );
    let e = err(&bad_stage);
    assert_has(
        &e,
        &[
            &format!("column.toml:{}:", line_of(&bad_stage, "\"shear\"")),
            "unknown stage `shear` for `stages[0]` in [[boundary]] #1 (defined stages: gravity)",
        ],
    );
}

#[test]
fn damping_checks() {
    let ratio_only = mutate("tolerance = 1e-6", "tolerance = 1e-6\ndamping_ratio = 0.05");
    assert_has(
        &err(&ratio_only),
        &["invalid `damping_ratio`", "needs `damping_frequency`"],
    );
    let both = mutate(
        "tolerance = 1e-6",
        "tolerance = 1e-6\nviscous_alpha = 1.0\ndamping_ratio = 0.05\ndamping_frequency = 10.0",
    );
    assert_has(&err(&both), &["are both given in [[stage]] \"gravity\""]);
    let ok = mutate(
        "tolerance = 1e-6",
        "tolerance = 1e-6\ndamping_ratio = 0.05\ndamping_frequency = 10.0",
    );
    let s = parse(&ok).unwrap();
    approx::assert_relative_eq!(
        s.stages[0].viscous_alpha,
        4.0 * std::f64::consts::PI * 10.0 * 0.05
    );
}

#[test]
fn duplicate_names_and_missing_stage() {
    let dup = format!("{COLUMN}\n[[stage]]\nname = \"gravity\"\nkind = \"equilibrium\"\n");
    let e = err(&dup);
    assert_has(
        &e,
        &[
            "duplicate stage name `gravity` (first defined on line",
            &format!("column.toml:{}:", dup.matches('\n').count() - 1),
        ],
    );
    let no_stage = mutate("[[stage]]\nname = \"gravity\"\nkind = \"equilibrium\"\nmethod = \"explicit\"\ntolerance = 1e-6\nmax_steps = 200000\n", "");
    assert_has(&err(&no_stage), &["no [[stage]] defined"]);
}

#[test]
fn output_and_time_checks() {
    let both = mutate("every_steps = 2000", "every_steps = 2000\nevery_time = 0.1");
    assert_has(
        &err(&both),
        &["`every_steps` and `every_time` are both given"],
    );
    let fixed = mutate("dt = \"auto\"\nsafety = 0.8", "dt = 1e-4");
    assert_eq!(parse(&fixed).unwrap().time.dt, TimeStep::Fixed(1e-4));
    let fixed_safety = mutate("dt = \"auto\"", "dt = 1e-4");
    assert_has(
        &err(&fixed_safety),
        &["`safety` only applies to dt = \"auto\""],
    );
    let bad_dt = mutate("dt = \"auto\"", "dt = \"fast\"");
    assert_has(
        &err(&bad_dt),
        &[
            "invalid value for `dt` in [time]",
            "\"auto\" or a time step in seconds",
        ],
    );
}

const TWO_REGIONS: &str = r#"
title = "embankment"
gravity = [0.0, -9.81]

[mesh]
[[mesh.region]]
name = "base"
kind = "rectangle"
origin = [0.0, 0.0]
size = [4.0, 1.0]
divisions = [4, 2]
material = "rock"

[[mesh.region]]
name = "bank"
kind = "quad"
corners = [[0, 1], [4, 1], [3, 2], [1, 2]]
divisions = [4, 2]
material = "soil"

[[mesh.node_set]]
name = "crest_mid"
point = [2.0, 2.0]

[[mesh.node_set]]
name = "sides"
union = ["base.left", "base.right"]

[[mesh.node_set]]
name = "low_left"
box = [-1, -1, 1, 0.5]
within = "base.left"

[[mesh.edge_set]]
name = "crest"
box = [1.0, 1.99, 3.0, 2.01]

[[mesh.element_set]]
name = "upper"
box = [0, 1, 4, 2]

[[material]]
name = "rock"
model = "elastic"
density = 2500
young = 1e9
poisson = 0.25

[[material]]
name = "soil"
model = "elastic"
density = 1800.0
young = 2e7
poisson = 0.3

[[curve]]
name = "ramp"
points = [[0.0, 0.0], [1.0, 1.0]]

[[boundary]]
nodes = "base.bottom"
fix = "xy"

[[boundary]]
nodes = "sides"
fix = "x"

[[boundary]]
nodes = "crest_mid"
elements = "upper"
velocity = [0.0, -0.01]
velocity_components = "y"
curve = "ramp"
stages = ["load"]

[[pressure]]
edges = "crest"
value = 1e4
curve = "ramp"
stages = ["load"]

[[nodal_force]]
nodes = "crest_mid"
value = [0.0, -1000.0]

[[initial_stress]]
elements = "all"
value = [-1e4, -2e4, 0, -1e4]

[[initial_velocity]]
nodes = "all"
value = [0, 0]

[[stage]]
name = "gravity"
kind = "equilibrium"

[[stage]]
name = "load"
kind = "dynamic"
duration = 1.0
damping_ratio = 0.02
damping_frequency = 5.0
reset_displacement = true

[output]
every_time = 0.01
"#;

#[test]
fn two_region_scenario_with_user_sets() {
    let s = Scenario::from_str(TWO_REGIONS, Path::new("runs/bank.toml")).unwrap();
    assert_eq!(s.mesh.regions[1].material, 1);
    assert_eq!(s.output.file, Path::new("runs/bank.h5"));
    assert_eq!(s.output.every, OutputInterval::Time(0.01));
    assert_eq!(s.boundaries[2].stages, vec![1]);
    assert_eq!(s.boundaries[0].stages, vec![0, 1]);
    assert_eq!(s.boundaries[2].velocity.unwrap().curve, Some(0));
    assert_eq!(s.stages[1].local_damping, 0.0);
    assert_eq!(s.stages[1].kind, StageKind::Dynamic { duration: 1.0 });
    assert!(s.stages[1].reset_displacement);
    assert_eq!(
        s.mesh.node_sets[0].selector,
        NodeSelector::Point([2.0, 2.0])
    );
    let mesh = s.build_mesh().unwrap();
    assert_eq!(mesh.num_points(), 15 + 15 - 5);
    approx::assert_relative_eq!(mesh.total_area(), 4.0 + 3.0, max_relative = 1e-12);
    assert_eq!(
        mesh.points[mesh.node_sets["crest_mid"][0] as usize],
        [2.0, 2.0]
    );
    assert_eq!(mesh.node_sets["sides"].len(), 6);
    assert_eq!(mesh.node_sets["low_left"].len(), 2);
    assert_eq!(mesh.edge_sets["crest"].len(), 4);
    assert_eq!(mesh.element_sets["upper"], mesh.element_sets["bank"]);
    assert!(!mesh.node_sets.contains_key("left"));
}

#[test]
fn set_errors_point_at_the_selector() {
    let off = TWO_REGIONS.replace("box = [1.0, 1.99, 3.0, 2.01]", "box = [10, 10, 11, 11]");
    let e = Scenario::from_str(&off, Path::new("bank.toml"))
        .unwrap()
        .build_mesh()
        .unwrap_err();
    assert_has(
        &e,
        &[
            &format!("bank.toml:{}:7:", line_of(&off, "box = [10, 10")),
            "edge set `crest` is empty",
            "the mesh spans x = 0 .. 4, y = 0 .. 2",
        ],
    );
    let later = TWO_REGIONS.replace(
        "union = [\"base.left\", \"base.right\"]",
        "union = [\"base.left\", \"low_left\"]",
    );
    let e = Scenario::from_str(&later, Path::new("bank.toml"))
        .unwrap()
        .build_mesh()
        .unwrap_err();
    assert_has(
        &e,
        &[
            "unknown node set `low_left` for `union` in [[mesh.node_set]] \"sides\"",
            "sets defined above it",
        ],
    );
    let taken = TWO_REGIONS
        .replace("name = \"sides\"", "name = \"all\"")
        .replace("nodes = \"sides\"", "nodes = \"all\"");
    let e = Scenario::from_str(&taken, Path::new("bank.toml"))
        .unwrap()
        .build_mesh()
        .unwrap_err();
    assert_has(&e, &["node set `all` already exists", "automatic set"]);
}

#[test]
fn hanging_node_points_at_a_region() {
    let text = TWO_REGIONS.replace(
        "divisions = [4, 2]\nmaterial = \"soil\"",
        "divisions = [3, 2]\nmaterial = \"soil\"",
    );
    let e = Scenario::from_str(&text, Path::new("bank.toml"))
        .unwrap()
        .build_mesh()
        .unwrap_err();
    let line = text
        .match_indices("[[mesh.region]]")
        .nth(1)
        .map(|(i, _)| text[..i].matches('\n').count() + 1)
        .unwrap();
    assert_has(
        &e,
        &[
            &format!("bank.toml:{line}:1:"),
            "regions `",
            "do not conform",
        ],
    );
}

#[test]
fn region_kind_keys() {
    let text = mutate(
        "size = [1.0, 10.0]",
        "size = [1.0, 10.0]\ncorners = [[0,0],[1,0],[1,1],[0,1]]",
    );
    assert_has(
        &err(&text),
        &["`corners` is not allowed in [[mesh.region]] \"soil\""],
    );
    let text = mutate("kind = \"rectangle\"", "kind = \"quad\"");
    assert_has(
        &err(&text),
        &["`origin` is not allowed in [[mesh.region]] \"soil\""],
    );
    let cw = TWO_REGIONS.replace(
        "[[0, 1], [4, 1], [3, 2], [1, 2]]",
        "[[0, 1], [1, 2], [3, 2], [4, 1]]",
    );
    let e = Scenario::from_str(&cw, Path::new("bank.toml")).unwrap_err();
    assert_has(
        &e,
        &["invalid `corners` in [[mesh.region]] \"bank\": the corners are clockwise"],
    );
}

#[test]
fn unreadable_file() {
    let e = Scenario::from_path(Path::new("/nonexistent/x.toml")).unwrap_err();
    assert_eq!(e.line, 0);
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.toml: cannot read"),
        "{e}"
    );
}

/// The column scenario with its material made Mohr-Coulomb: `keys` (one per line) are
/// written after `poisson`, then `softening` (the body of [material.softening], if any).
fn mohr_coulomb(keys: &str, softening: Option<&str>) -> String {
    let mut extra = format!("poisson = 0.3\n{keys}");
    if let Some(body) = softening {
        extra.push_str(&format!("\n\n[material.softening]\n{body}"));
    }
    mutate("model = \"elastic\"", "model = \"mohr-coulomb\"").replacen("poisson = 0.3", &extra, 1)
}

const SAND: &str = "cohesion = 9806.65\nfriction = 30.0";

/// Asserts the error is at the value after `needle` (`key = `), with key path `key`.
fn assert_at(e: &ScenarioError, text: &str, needle: &str, key: &str) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not found"));
    let value = at + needle.find('=').unwrap() + 2;
    let (line, column) = super::error::line_column(text, value);
    assert_eq!((e.line, e.column), (line, column), "{e}");
    assert_eq!(e.key, key, "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("column.toml:{line}:{column}: ")),
        "{e}"
    );
}

#[test]
fn mohr_coulomb_parses_with_defaults() {
    let s = parse(&mohr_coulomb(SAND, None)).unwrap();
    let m = &s.materials[0];
    assert_eq!(m.density, 2000.0);
    let MaterialModel::MohrCoulomb {
        young,
        poisson,
        cohesion,
        friction,
        dilation,
        tension,
        softening,
    } = m.model
    else {
        panic!("{:?}", m.model)
    };
    assert_eq!((young, poisson, cohesion), (1.0e8, 0.3, 9806.65));
    assert!(
        (friction - std::f64::consts::FRAC_PI_6).abs() < 1e-15,
        "{friction}"
    );
    assert_eq!(dilation, 0.0);
    assert_eq!(tension, None);
    assert_eq!(softening, None);
    assert!(!m.model.is_linear_elastic());

    // Explicit dilation and tension (at the apex, as rounded in the file).
    let s = parse(&mohr_coulomb(
        "cohesion = 9806.65\nfriction = 30.0\ndilation = 30.0\ntension = 16985.6",
        None,
    ))
    .unwrap();
    let MaterialModel::MohrCoulomb {
        dilation, tension, ..
    } = s.materials[0].model
    else {
        panic!()
    };
    assert!((dilation - std::f64::consts::FRAC_PI_6).abs() < 1e-15);
    assert_eq!(tension, Some(16985.6));

    // Tresca: friction 0, no cut-off.
    let s = parse(&mohr_coulomb("cohesion = 1.0e4\nfriction = 0.0", None)).unwrap();
    assert!(matches!(
        s.materials[0].model,
        MaterialModel::MohrCoulomb {
            friction: 0.0,
            tension: None,
            ..
        }
    ));
}

#[test]
fn mohr_coulomb_softening_parses() {
    let text = mohr_coulomb(
        SAND,
        Some("cohesion = 0.0\nfriction = 25.0\ntension = 0.0\nplastic_strain = 0.01"),
    );
    let s = parse(&text).unwrap();
    let MaterialModel::MohrCoulomb {
        softening: Some(soft),
        ..
    } = s.materials[0].model
    else {
        panic!("{:?}", s.materials[0].model)
    };
    assert_eq!(soft.cohesion, 0.0);
    assert!((soft.friction - 25.0_f64.to_radians()).abs() < 1e-15);
    assert_eq!(soft.tension, Some(0.0));
    assert_eq!(soft.plastic_strain, 0.01);

    // Residual tension is optional.
    let text = mohr_coulomb(
        SAND,
        Some("cohesion = 0.0\nfriction = 25.0\nplastic_strain = 0.01"),
    );
    let s = parse(&text).unwrap();
    assert!(matches!(
        s.materials[0].model,
        MaterialModel::MohrCoulomb {
            softening: Some(SofteningSpec { tension: None, .. }),
            ..
        }
    ));
}

#[test]
fn mohr_coulomb_softening_unknown_key() {
    let text = mohr_coulomb(
        SAND,
        Some("cohesion = 0.0\nfriction = 25.0\nplastic_strian = 0.01"),
    );
    let e = err(&text);
    let line = line_of(&text, "plastic_strian");
    assert_eq!(
        e.to_string().lines().next().unwrap(),
        format!(
            "column.toml:{line}:1: unknown key `plastic_strian` in [material.softening] \
             (expected one of: cohesion, friction, tension, plastic_strain)"
        )
    );
    assert_eq!(e.key, "material[0].softening.plastic_strian");
    assert_eq!(e.help.as_deref(), Some("did you mean `plastic_strain`?"));

    // A missing required key of the softening table.
    let text = mohr_coulomb(SAND, Some("cohesion = 0.0\nfriction = 25.0"));
    assert_has(
        &err(&text),
        &["missing key `plastic_strain` in [material.softening]"],
    );
}

#[test]
fn mohr_coulomb_bad_values() {
    // Dilation above friction.
    let text = mohr_coulomb(&format!("{SAND}\ndilation = 40.0"), None);
    let e = err(&text);
    assert_at(&e, &text, "dilation = 40.0", "material[0].dilation");
    assert_has(
        &e,
        &[
            "invalid `dilation` in [[material]] \"soil\"",
            "dilation (40 deg) must not exceed friction (30 deg)",
        ],
    );

    // Negative dilation.
    let text = mohr_coulomb(&format!("{SAND}\ndilation = -1.0"), None);
    let e = err(&text);
    assert_at(&e, &text, "dilation = -1.0", "material[0].dilation");
    assert_has(&e, &["must be >= 0 deg, got -1 deg"]);

    // Tension above the apex c / tan(phi).
    let text = mohr_coulomb(&format!("{SAND}\ntension = 2.0e4"), None);
    let e = err(&text);
    assert_at(&e, &text, "tension = 2.0e4", "material[0].tension");
    assert_has(
        &e,
        &[
            "invalid `tension` in [[material]] \"soil\"",
            "tension (20000 Pa) must not exceed cohesion / tan(friction) = 16985.6 Pa",
            "(cohesion 9806.65 Pa, friction 30 deg)",
        ],
    );

    // Negative tension.
    let text = mohr_coulomb(&format!("{SAND}\ntension = -5.0"), None);
    let e = err(&text);
    assert_at(&e, &text, "tension = -5.0", "material[0].tension");
    assert_has(&e, &["must be >= 0 Pa, got -5"]);

    // Negative cohesion.
    let text = mohr_coulomb("cohesion = -1.0\nfriction = 30.0", None);
    let e = err(&text);
    assert_at(&e, &text, "cohesion = -1.0", "material[0].cohesion");
    assert_has(
        &e,
        &["invalid `cohesion` in [[material]] \"soil\": must be >= 0 Pa, got -1"],
    );

    // Friction at or above 90 deg, and negative.
    for bad in ["90.0", "120.0", "-5.0"] {
        let text = mohr_coulomb(&format!("cohesion = 1.0\nfriction = {bad}"), None);
        let e = err(&text);
        assert_at(
            &e,
            &text,
            &format!("friction = {bad}"),
            "material[0].friction",
        );
        let shown = bad.trim_end_matches(".0");
        assert_has(
            &e,
            &[&format!(
                "invalid `friction` in [[material]] \"soil\": must be at least 0 deg and less \
                 than 90 deg, got {shown} deg"
            )],
        );
    }

    // No strength at all.
    let text = mohr_coulomb("cohesion = 0.0\nfriction = 0.0", None);
    let e = err(&text);
    assert_at(&e, &text, "cohesion = 0.0", "material[0].cohesion");
    assert_has(&e, &["must be positive when friction is 0"]);

    // A missing required key.
    let text = mohr_coulomb("cohesion = 1.0", None);
    assert_has(
        &err(&text),
        &["missing key `friction` in [[material]] \"soil\""],
    );
}

#[test]
fn mohr_coulomb_bad_softening_values() {
    let soft = |body: &str| mohr_coulomb(SAND, Some(body));

    let text = soft("cohesion = -2.0\nfriction = 25.0\nplastic_strain = 0.01");
    let e = err(&text);
    assert_at(
        &e,
        &text,
        "cohesion = -2.0",
        "material[0].softening.cohesion",
    );
    assert_has(
        &e,
        &["invalid `cohesion` in [material.softening]: must be >= 0 Pa"],
    );

    let text = soft("cohesion = 0.0\nfriction = 95.0\nplastic_strain = 0.01");
    let e = err(&text);
    assert_at(
        &e,
        &text,
        "friction = 95.0",
        "material[0].softening.friction",
    );
    assert_has(&e, &["less than 90 deg, got 95 deg"]);

    let text = soft("cohesion = 100.0\nfriction = 25.0\ntension = 1.0e6\nplastic_strain = 0.01");
    let e = err(&text);
    assert_at(
        &e,
        &text,
        "tension = 1.0e6",
        "material[0].softening.tension",
    );
    assert_has(
        &e,
        &["tension (1000000 Pa) must not exceed cohesion / tan(friction) = 214.451 Pa"],
    );

    let text = soft("cohesion = 0.0\nfriction = 25.0\nplastic_strain = 0.0");
    let e = err(&text);
    assert_at(
        &e,
        &text,
        "plastic_strain = 0.0",
        "material[0].softening.plastic_strain",
    );
    assert_has(
        &e,
        &["invalid `plastic_strain` in [material.softening]: must be positive"],
    );

    // Tresca softening to frictional: one state without a cut-off.
    let text = mohr_coulomb(
        "cohesion = 1.0e4\nfriction = 0.0",
        Some("cohesion = 0.0\nfriction = 25.0\nplastic_strain = 0.01"),
    );
    let e = err(&text);
    assert_at(
        &e,
        &text,
        "friction = 25.0",
        "material[0].softening.friction",
    );
    assert_has(&e, &["one state has a tension cut-off and the other none"]);
}

#[test]
fn implicit_stage_refuses_mohr_coulomb() {
    let text =
        mohr_coulomb(SAND, None).replacen("method = \"explicit\"", "method = \"implicit\"", 1);
    let e = err(&text);
    assert_at(&e, &text, "method = \"implicit\"", "stage[0].method");
    let model_line = line_of(&text, "model = \"mohr-coulomb\"");
    assert_has(
        &e,
        &[
            "invalid `method` in [[stage]] \"gravity\": the implicit method needs linear elastic \
             materials",
            &format!("material `soil` is not (model = \"mohr-coulomb\" on line {model_line})"),
            "method = \"explicit\"",
        ],
    );
    // The same stage is fine with the elastic column.
    parse(&mutate("method = \"explicit\"", "method = \"implicit\"")).unwrap();
}

#[test]
fn mohr_coulomb_model_name_and_keys() {
    let text = mutate("model = \"elastic\"", "model = \"mohr-colomb\"");
    let e = err(&text);
    assert_has(
        &e,
        &[
            "unknown material model `mohr-colomb` for `model` in [[material]] \"soil\" \
             (expected one of: elastic, mohr-coulomb)",
            "did you mean `mohr-coulomb`?",
        ],
    );

    // A plasticity key in an elastic material says which model has it.
    let text = mutate("poisson = 0.3", "poisson = 0.3\nfriction = 30.0");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "friction = 30.0"));
    assert_has(
        &e,
        &[
            "unknown key `friction` in [[material]] \"soil\"",
            "`friction` is a key of model = \"mohr-coulomb\"",
        ],
    );

    // Keys of the elastic part are checked as for elastic materials.
    let text = mohr_coulomb(SAND, None).replacen("poisson = 0.3", "poisson = 0.5", 1);
    let e = err(&text);
    assert_at(&e, &text, "poisson = 0.5", "material[0].poisson");
}

mod fuzz {
    use proptest::prelude::*;

    use super::*;

    #[derive(Debug, Clone)]
    enum Edit {
        DeleteChar(usize),
        DuplicateChar(usize),
        ReplaceChar(usize, char),
        DeleteLine(usize),
        DuplicateLine(usize),
        SwapLines(usize, usize),
    }

    fn edit() -> impl Strategy<Value = Edit> {
        let chars = prop::sample::select(vec![
            '"', '\'', '[', ']', '{', '}', '=', ',', '.', '-', '#', '\n', ' ', '0', '5', 'e', 'x',
            'a', 'é',
        ]);
        prop_oneof![
            any::<usize>().prop_map(Edit::DeleteChar),
            any::<usize>().prop_map(Edit::DuplicateChar),
            (any::<usize>(), chars).prop_map(|(i, c)| Edit::ReplaceChar(i, c)),
            any::<usize>().prop_map(Edit::DeleteLine),
            any::<usize>().prop_map(Edit::DuplicateLine),
            (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        ]
    }

    fn apply(text: &str, edit: &Edit) -> String {
        let mut chars: Vec<char> = text.chars().collect();
        let mut lines: Vec<&str> = text.lines().collect();
        let n = chars.len().max(1);
        let m = lines.len().max(1);
        match *edit {
            Edit::DeleteChar(i) if !chars.is_empty() => {
                chars.remove(i % n);
            }
            Edit::DuplicateChar(i) if !chars.is_empty() => {
                let c = chars[i % n];
                chars.insert(i % n, c);
            }
            Edit::ReplaceChar(i, c) if !chars.is_empty() => chars[i % n] = c,
            Edit::DeleteLine(i) if !lines.is_empty() => {
                lines.remove(i % m);
                return lines.join("\n");
            }
            Edit::DuplicateLine(i) if !lines.is_empty() => {
                let l = lines[i % m];
                lines.insert(i % m, l);
                return lines.join("\n");
            }
            Edit::SwapLines(a, b) if !lines.is_empty() => {
                lines.swap(a % m, b % m);
                return lines.join("\n");
            }
            _ => {}
        }
        chars.into_iter().collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn mutated_column_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
            let mut text = COLUMN.to_string();
            for e in &edits {
                text = apply(&text, e);
            }
            match Scenario::from_str(&text, Path::new("column.toml")) {
                Ok(s) => {
                    let small = s.mesh.regions.iter().all(|r| {
                        (r.divisions[0] as u64) * (r.divisions[1] as u64) <= 100_000
                    });
                    if small {
                        let _ = s.build_mesh();
                    }
                }
                Err(e) => {
                    // Every error is located inside the text.
                    prop_assert!(e.line >= 1, "{}", e);
                    if let Some(span) = &e.span {
                        prop_assert!(span.start <= text.len(), "{}", e);
                    }
                    let _ = e.to_string();
                }
            }
        }
    }
}

/// `mohr_coulomb` with a `[material.separation]` table of `body` (placed after the
/// material's own keys, before the next table).
fn with_separation(body: &str) -> String {
    mohr_coulomb(&format!("{SAND}\n\n[material.separation]\n{body}"), None)
}

#[test]
fn separation_table_parses_with_defaults_and_degrees() {
    let s = parse(&mohr_coulomb(SAND, None)).unwrap();
    let sep = s.materials[0]
        .separation
        .expect("separation is on by default");
    assert_eq!(sep.mode, SeparationModeSpec::Full);
    assert!(sep.cohesion.is_none() && sep.friction.is_none() && sep.tension.is_none());

    let text =
        with_separation("mode = \"plane\"\nfriction = 20.0\ntension = 500.0\ntolerance = 0.01");
    let sep = parse(&text).unwrap().materials[0].separation.unwrap();
    assert_eq!(sep.mode, SeparationModeSpec::Plane);
    assert!((sep.friction.unwrap() - 20f64.to_radians()).abs() < 1e-15);
    assert_eq!(sep.tension, Some(500.0));
    assert_eq!(sep.tolerance, 0.01);

    let off = parse(&with_separation("enabled = false")).unwrap();
    assert!(off.materials[0].separation.is_none());
}

#[test]
fn bad_separation_values_are_located() {
    let text = with_separation("mode = \"halfway\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "halfway"), "{e}");
    assert_has(&e, &["mode"]);

    let text = with_separation("tolerance = -0.5");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "tolerance = -0.5"), "{e}");
    assert_has(&e, &["tolerance"]);

    let text = with_separation("strenght = 1.0");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "strenght"), "{e}");
    assert_has(&e, &["strenght"]);
}

/// `mohr_coulomb` with a `[material.softening]` and a `[material.separation]` of `body`.
fn softening_with_separation(body: &str) -> String {
    mohr_coulomb(
        &format!(
            "{SAND}\n\n[material.softening]\ncohesion = 0.0\nfriction = 25.0\n\
             plastic_strain = 0.02\n\n[material.separation]\n{body}"
        ),
        None,
    )
}

#[test]
fn the_softening_trigger_parses_with_its_default_strain() {
    let sep = parse(&softening_with_separation("trigger = \"softening\""))
        .unwrap()
        .materials[0]
        .separation
        .unwrap();
    assert_eq!(
        sep.trigger,
        SeparationTriggerSpec::Softening {
            critical_strain: None
        }
    );
    let text = softening_with_separation("trigger = \"softening\"\ncritical_strain = 0.01");
    let sep = parse(&text).unwrap().materials[0].separation.unwrap();
    assert_eq!(
        sep.trigger,
        SeparationTriggerSpec::Softening {
            critical_strain: Some(0.01)
        }
    );
    let sep = parse(&with_separation("trigger = \"stress\""))
        .unwrap()
        .materials[0]
        .separation
        .unwrap();
    assert_eq!(sep.trigger, SeparationTriggerSpec::Stress);
}

#[test]
fn bad_softening_trigger_keys_are_located() {
    // A softening trigger without [material.softening].
    let text = with_separation("trigger = \"softening\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "trigger"), "{e}");
    assert_has(&e, &["[material.softening]"]);
    // A negative or zero critical strain.
    for bad in ["-0.01", "0.0"] {
        let text =
            softening_with_separation(&format!("trigger = \"softening\"\ncritical_strain = {bad}"));
        let e = err(&text);
        assert_eq!(e.line, line_of(&text, "critical_strain"), "{e}");
        assert_has(&e, &["> 0"]);
    }
    // An unknown trigger name.
    let text = softening_with_separation("trigger = \"plastic\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "plastic\""), "{e}");
    assert_has(&e, &["unknown separation trigger", "softening"]);
    // A critical strain without the softening trigger.
    let text = softening_with_separation("critical_strain = 0.01");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "critical_strain"), "{e}");
    assert_has(&e, &["trigger = \"softening\""]);
    // An elastic material cannot soften.
    let text = elastic_with_separation("tension = 1.0e3\ntrigger = \"softening\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "trigger"), "{e}");
    assert_has(&e, &["Mohr-Coulomb"]);
}

/// The column scenario with `monitors` (`[[monitor]]` tables) appended.
fn with_monitors(monitors: &str) -> String {
    format!("{COLUMN}\n{monitors}")
}

#[test]
fn monitors_parse_with_defaults() {
    let text = with_monitors(
        r#"
[[monitor]]
name = "base_reaction"
quantity = "reaction"
nodes = "bottom"
component = "y"
csv = "base.csv"

[[monitor]]
name = "top-settlement"
quantity = "displacement"
point = [0.5, 10.0]
component = "magnitude"
reduce = "max"
every_steps = 50

[[monitor]]
name = "stress_soil"
quantity = "stress"
elements = "soil"
component = "mises"

[[monitor]]
name = "ke"
quantity = "kinetic_energy"
"#,
    );
    let s = parse(&text).unwrap();
    assert_eq!(s.monitors.len(), 4);
    let m = &s.monitors[0];
    assert_eq!(m.name, "base_reaction");
    assert_eq!(m.quantity, MonitorQuantity::Reaction);
    assert!(matches!(&m.target, MonitorTarget::Nodes(r) if r.name == "bottom"));
    assert_eq!(m.component, Some(MonitorComponent::Y));
    assert_eq!(m.reduce, MonitorReduce::Sum);
    assert_eq!(m.every_steps, DEFAULT_MONITOR_EVERY_STEPS);
    assert_eq!(m.csv.as_deref(), Some(Path::new("base.csv")));
    let m = &s.monitors[1];
    assert!(matches!(m.target, MonitorTarget::Point { at, .. } if at == [0.5, 10.0]));
    assert_eq!(m.reduce, MonitorReduce::Max);
    assert_eq!(m.every_steps, 50);
    assert_eq!(m.csv, None);
    let m = &s.monitors[2];
    assert!(matches!(&m.target, MonitorTarget::Elements(r) if r.name == "soil"));
    assert_eq!(m.component, Some(MonitorComponent::Mises));
    assert_eq!(m.reduce, MonitorReduce::Mean);
    let m = &s.monitors[3];
    assert_eq!(m.target, MonitorTarget::Model);
    assert_eq!(m.component, None);
    s.build_mesh().unwrap();
}

/// A `[[monitor]]` named "m" with the given keys (name excluded).
fn monitor(keys: &str) -> String {
    with_monitors(&format!("[[monitor]]\nname = \"m\"\n{keys}\n"))
}

#[test]
fn monitor_value_errors_are_located() {
    let text = monitor("quantity = \"displacment\"\nnodes = \"top\"\ncomponent = \"x\"");
    let e = err(&text);
    assert_at(
        &e,
        &text,
        "quantity = \"displacment\"",
        "monitor[0].quantity",
    );
    assert_has(
        &e,
        &[
            "invalid value `displacment` for `quantity` in [[monitor]] \"m\"",
            "\"kinetic_energy\"",
            "did you mean `displacement`?",
        ],
    );

    let text = monitor("quantity = \"reaction\"\nnodes = \"top\"\ncomponent = \"xx\"");
    let e = err(&text);
    assert_at(&e, &text, "component = \"xx\"", "monitor[0].component");
    assert_has(
        &e,
        &[
            "invalid `component` in [[monitor]] \"m\": `xx` is not a component of `reaction` \
             (expected one of: \"x\", \"y\", \"magnitude\")",
            "help: vector components",
        ],
    );

    let text = monitor("quantity = \"stress\"\nelements = \"soil\"\ncomponent = \"x\"");
    let e = err(&text);
    assert_at(&e, &text, "component = \"x\"", "monitor[0].component");
    assert_has(&e, &["`x` is not a component of `stress`", "mises"]);

    let text = monitor("quantity = \"velocity\"\nnodes = \"top\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "[[monitor]]"), "{e}");
    assert_has(
        &e,
        &[
            "missing key `component` in [[monitor]] \"m\": `velocity` needs one of",
            "help: add component = \"x\"",
        ],
    );

    let text = monitor("quantity = \"kinetic_energy\"\nnodes = \"top\"");
    let e = err(&text);
    assert_at(&e, &text, "nodes = \"top\"", "monitor[0].nodes");
    assert_has(
        &e,
        &["`nodes` is not allowed in [[monitor]] \"m\": `kinetic_energy` is a whole-model quantity"],
    );

    let text = monitor("quantity = \"contacts\"\nreduce = \"max\"");
    assert_at(&err(&text), &text, "reduce = \"max\"", "monitor[0].reduce");

    let text = monitor("quantity = \"stress\"\nnodes = \"top\"\ncomponent = \"yy\"");
    let e = err(&text);
    assert_at(&e, &text, "nodes = \"top\"", "monitor[0].nodes");
    assert_has(&e, &["`stress` is sampled on an element set or at a point"]);

    let text = monitor("quantity = \"displacement\"\ncomponent = \"y\"");
    let e = err(&text);
    assert_has(
        &e,
        &["missing target in [[monitor]] \"m\": `displacement` needs `nodes` (a node set) or `point`"],
    );

    let text = monitor(
        "quantity = \"displacement\"\nnodes = \"top\"\npoint = [0.0, 10.0]\ncomponent = \"y\"",
    );
    let e = err(&text);
    assert_at(&e, &text, "point = [0.0", "monitor[0].point");
    assert_has(&e, &["`nodes` and `point` are exclusive"]);

    let text = monitor("quantity = \"kinetic_energy\"\nevery_steps = 0");
    let e = err(&text);
    assert_at(&e, &text, "every_steps = 0", "monitor[0].every_steps");
    assert_has(&e, &["must be at least 1"]);

    let text = monitor("quantity = \"kinetic_energy\"\nreduse = \"sum\"");
    assert_has(
        &err(&text),
        &[
            "unknown key `reduse` in [[monitor]] \"m\"",
            "did you mean `reduce`?",
        ],
    );

    let text = with_monitors("[[monitor]]\nname = \"a.b\"\nquantity = \"kinetic_energy\"\n");
    let e = err(&text);
    assert_at(&e, &text, "name = \"a.b\"", "monitor[0].name");
    assert_has(&e, &["`a.b` cannot name a history"]);
}

#[test]
fn monitor_names_and_csv_files_are_unique() {
    let text = with_monitors(
        "[[monitor]]\nname = \"ke\"\nquantity = \"kinetic_energy\"\ncsv = \"h.csv\"\n\n\
         [[monitor]]\nname = \"ke\"\nquantity = \"separations\"\n",
    );
    let e = err(&text);
    let second = text.rfind("name = \"ke\"").unwrap();
    assert_eq!(e.line, text[..second].matches('\n').count() + 1, "{e}");
    assert_has(
        &e,
        &[
            &format!(
                "duplicate monitor name `ke` (first defined on line {})",
                line_of(&text, "name = \"ke\"")
            ),
            "give every monitor its own name",
        ],
    );
    let text = with_monitors(
        "[[monitor]]\nname = \"ke\"\nquantity = \"kinetic_energy\"\ncsv = \"h.csv\"\n\n\
         [[monitor]]\nname = \"n\"\nquantity = \"separations\"\ncsv = \"h.csv\"\n",
    );
    let e = err(&text);
    assert_eq!(e.key, "monitor[1].csv", "{e}");
    assert_has(&e, &["another monitor already writes `h.csv`"]);
}

#[test]
fn monitor_sets_and_points_are_checked_on_the_mesh() {
    let text = monitor("quantity = \"reaction\"\nnodes = \"botom\"\ncomponent = \"y\"");
    let e = parse(&text).unwrap().build_mesh().unwrap_err();
    assert_at(&e, &text, "nodes = \"botom\"", "monitor[0].nodes");
    assert_has(
        &e,
        &[
            "unknown node set `botom` for `nodes` in [[monitor]] \"m\"",
            "did you mean `bottom`?",
        ],
    );

    let text = monitor("quantity = \"stress\"\nelements = \"rock\"\ncomponent = \"mean\"");
    let e = parse(&text).unwrap().build_mesh().unwrap_err();
    assert_at(&e, &text, "elements = \"rock\"", "monitor[0].elements");
    assert_has(&e, &["unknown element set `rock`"]);

    let text = monitor("quantity = \"displacement\"\npoint = [5.0, 5.0]\ncomponent = \"x\"");
    let e = parse(&text).unwrap().build_mesh().unwrap_err();
    assert_at(&e, &text, "point = [5.0", "monitor[0].point");
    assert_has(
        &e,
        &["invalid `point` in [[monitor]] \"m\": no mesh point near (5, 5)"],
    );

    // A point on the mesh selects its nearest point.
    let text = monitor("quantity = \"stress\"\npoint = [0.52, 5.01]\ncomponent = \"yy\"");
    let s = parse(&text).unwrap();
    let mesh = s.build_mesh().unwrap();
    let MonitorTarget::Point { at, span } = &s.monitors[0].target else {
        panic!("{:?}", s.monitors[0].target)
    };
    let p = s.monitor_point(&mesh, "m", *at, span).unwrap();
    assert_eq!(mesh.points[p as usize], [0.5, 5.0]);
}

#[test]
fn output_checkpoint_every() {
    assert_eq!(parse(COLUMN).unwrap().output.checkpoint_every, None);
    let text = mutate(
        "every_steps = 2000",
        "every_steps = 2000\ncheckpoint_every = 500",
    );
    assert_eq!(parse(&text).unwrap().output.checkpoint_every, Some(500));
    let zero = mutate(
        "every_steps = 2000",
        "every_steps = 2000\ncheckpoint_every = 0",
    );
    let e = err(&zero);
    assert_at(&e, &zero, "checkpoint_every = 0", "output.checkpoint_every");
    assert_has(&e, &["must be at least 1"]);
    let negative = mutate(
        "every_steps = 2000",
        "every_steps = 2000\ncheckpoint_every = -3",
    );
    assert!(parse(&negative).is_err());
}

#[test]
fn output_corner_stress_is_off_unless_asked() {
    assert!(!parse(COLUMN).unwrap().output.corner_stress);
    let text = mutate("[output]", "[output]\ncorner_stress = true");
    assert!(parse(&text).unwrap().output.corner_stress);
    let e = err(&mutate("[output]", "[output]\ncorner_stress = \"yes\""));
    assert_has(&e, &["corner_stress"]);
}

/// The column's region replaced by `region` (the body of a `[[mesh.region]]`).
fn with_region(region: &str) -> String {
    mutate(
        "kind = \"rectangle\"\norigin = [0.0, 0.0]         # m\nsize = [1.0, 10.0]          # m\ndivisions = [2, 20]",
        region,
    )
}

#[test]
fn graded_and_curved_regions_parse_and_mesh() {
    let s = parse(&with_region(
        "kind = \"rectangle\"\norigin = [0.0, 0.0]\nsize = [1.0, 10.0]\ndivisions = [2, 20]\n\
         ratio = [1.0, 0.9]",
    ))
    .unwrap();
    assert_eq!(s.mesh.regions[0].ratio, [1.0, 0.9]);
    assert_eq!(parse(COLUMN).unwrap().mesh.regions[0].ratio, [1.0, 1.0]);

    let ring = with_region(
        "kind = \"ring-sector\"\ncenter = [0.0, 0.0]\nradii = [1.0, 3.0]\n\
         angles = [0.0, 90.0]\ndivisions = [4, 6]",
    )
    .replace("nodes = \"left\"", "nodes = \"soil.start\"")
    .replace("nodes = \"right\"", "nodes = \"soil.end\"")
    .replace("nodes = \"bottom\"", "nodes = \"soil.inner\"");
    let s = parse(&ring).unwrap();
    match s.mesh.regions[0].shape {
        crate::mesh::Shape::RingSector { radii, angles, .. } => {
            assert_eq!(radii, [1.0, 3.0]);
            approx::assert_relative_eq!(angles[1], std::f64::consts::FRAC_PI_2);
        }
        ref other => panic!("{other:?}"),
    }
    let mesh = s.build_mesh().unwrap();
    assert_eq!(mesh.num_elements(), 24);
    assert_eq!(mesh.node_sets["soil.outer"].len(), 7);

    let s = parse(&with_region(
        "kind = \"quad\"\ncorners = [[0.0, 0.0], [1.0, 0.0], [1.0, 10.0], [0.0, 10.0]]\n\
         arcs = [0.0, 0.0, 2.0, 0.0]\ndivisions = [2, 20]",
    ))
    .unwrap();
    assert!(matches!(
        s.mesh.regions[0].shape,
        crate::mesh::Shape::CurvedQuad { .. }
    ));
    // All-zero arcs are a plain quad.
    let s = parse(&with_region(
        "kind = \"quad\"\ncorners = [[0.0, 0.0], [1.0, 0.0], [1.0, 10.0], [0.0, 10.0]]\n\
         arcs = [0.0, 0.0, 0.0, 0.0]\ndivisions = [2, 20]",
    ))
    .unwrap();
    assert!(matches!(
        s.mesh.regions[0].shape,
        crate::mesh::Shape::Quad { .. }
    ));
}

#[test]
fn bad_grading_and_arcs_are_located_with_the_fix() {
    let text = with_region(
        "kind = \"rectangle\"\norigin = [0.0, 0.0]\nsize = [1.0, 10.0]\ndivisions = [2, 20]\n\
         ratio = [0.0, 1.0]",
    );
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "ratio = [0.0"));
    assert_has(
        &e,
        &[
            "column.toml",
            "ratio",
            "[[mesh.region]]",
            "positive",
            "help:",
            "uniform",
        ],
    );

    let text = with_region(
        "kind = \"quad\"\ncorners = [[0.0, 0.0], [1.0, 0.0], [1.0, 10.0], [0.0, 10.0]]\n\
         arcs = [0.0, 0.0, 0.4, 0.0]\ndivisions = [2, 20]",
    );
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "arcs ="));
    assert_has(
        &e,
        &[
            "column.toml",
            "arcs",
            "side 2",
            "cannot join",
            "at least half",
            "help:",
        ],
    );

    let ring = |radii: &str, angles: &str| {
        with_region(&format!(
            "kind = \"ring-sector\"\ncenter = [0.0, 0.0]\nradii = {radii}\nangles = {angles}\n\
             divisions = [4, 6]"
        ))
    };
    let text = ring("[3.0, 1.0]", "[0.0, 90.0]");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "radii ="));
    assert_has(&e, &["inner < outer", "help:"]);
    let text = ring("[1.0, 3.0]", "[90.0, 0.0]");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "angles ="));
    assert_has(&e, &["360 degrees", "help:"]);
    let e = err(&with_region(
        "kind = \"ring-sector\"\ncenter = [0.0, 0.0]\nradii = [1.0, 3.0]\ndivisions = [4, 6]",
    ));
    assert_has(&e, &["missing key `angles`", "ring-sector"]);
    let e = err(&with_region(
        "kind = \"rectangle\"\norigin = [0.0, 0.0]\nsize = [1.0, 10.0]\ndivisions = [2, 20]\n\
         radii = [1.0, 2.0]",
    ));
    assert_has(&e, &["`radii` is not allowed", "ring-sector"]);
}

/// The column scenario (elastic) with a `[material.separation]` table of `body` after
/// its material's keys.
fn elastic_with_separation(body: &str) -> String {
    mutate(
        "poisson = 0.3",
        &format!("poisson = 0.3\n\n[material.separation]\n{body}"),
    )
}

#[test]
fn elastic_separation_parses_and_reaches_the_model() {
    let column = parse(COLUMN).unwrap();
    assert!(column.materials[0].separation.is_none(), "off by default");

    let s = parse(&elastic_with_separation("tension = 2.0e6")).unwrap();
    let sep = s.materials[0].separation.unwrap();
    assert_eq!(
        (sep.cohesion, sep.friction, sep.tension),
        (None, None, Some(2.0e6))
    );
    let built = crate::model_build::build_model(&s, &s.build_mesh().unwrap()).unwrap();
    assert_eq!(built.model.separation[0].unwrap().tension, Some(2.0e6));
    assert_eq!(built.model.separation_role(0), (true, true));

    let text = elastic_with_separation("cohesion = 1.0e5\nfriction = 30.0\nmode = \"plane\"");
    let sep = parse(&text).unwrap().materials[0].separation.unwrap();
    assert_eq!(sep.cohesion, Some(1.0e5));
    assert!((sep.friction.unwrap() - 30f64.to_radians()).abs() < 1e-15);
    assert_eq!(sep.mode, SeparationModeSpec::Plane);

    let off = parse(&elastic_with_separation("enabled = false")).unwrap();
    assert!(off.materials[0].separation.is_none());
}

#[test]
fn elastic_separation_without_a_strength_is_located() {
    // No strength at all: at the table, naming it and the keys that fix it.
    let text = elastic_with_separation("mode = \"plane\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "[material.separation]"), "{e}");
    assert!(e.to_string().starts_with("column.toml:"), "{e}");
    assert_has(
        &e,
        &["separation", "no strength", "tension = ", "cohesion = "],
    );

    // A friction angle without a cohesion: at the friction.
    let text = elastic_with_separation("friction = 30.0\ntension = 1.0e4");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "friction = 30.0"), "{e}");
    assert_has(&e, &["friction", "needs a `cohesion`", "cohesion = 0.0"]);

    // The shared checks hold for elastic materials too.
    let text = elastic_with_separation("tension = -1.0");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "tension = -1.0"), "{e}");
    assert_has(&e, &["tension", ">= 0 Pa"]);
}

const FOS_STAGE: &str = "\n[[stage]]\nname = \"fos\"\nkind = \"fos\"\n";

/// The column with its soil Mohr-Coulomb and a `fos` stage (with `keys`) after the
/// equilibrium stage.
fn column_fos(keys: &str) -> String {
    let text = mutate(
        "model = \"elastic\"",
        "model = \"mohr-coulomb\"\ncohesion = 1.0e4\nfriction = 30.0\ndilation = 0.0",
    );
    text.replacen("\n[output]", &format!("{FOS_STAGE}{keys}\n[output]"), 1)
}

#[test]
fn fos_stage_takes_its_keys_and_defaults() {
    let s = parse(&column_fos("")).unwrap();
    let StageKind::Fos(f) = s.stages[1].kind else {
        panic!("not a fos stage: {:?}", s.stages[1].kind)
    };
    assert_eq!(
        f,
        FosSpec {
            displacement_rate: false,
            tolerance: 1e-3,
            width: 0.01,
            budget_crossings: 300.0,
            displacement_limit: 0.01,
            max_factor: 20.0,
        }
    );
    assert_eq!(s.stages[1].local_damping, 0.8);
    let keys = "criterion = \"displacement-rate\"\ntolerance = 1e-4\nwidth = 0.02\n\
                budget_crossings = 50.0\ndisplacement_limit = 0.05\nmax_factor = 5.0\n";
    let s = parse(&column_fos(keys)).unwrap();
    let StageKind::Fos(f) = s.stages[1].kind else {
        panic!("not a fos stage")
    };
    assert!(f.displacement_rate);
    assert_eq!(
        (
            f.tolerance,
            f.width,
            f.budget_crossings,
            f.displacement_limit,
            f.max_factor
        ),
        (1e-4, 0.02, 50.0, 0.05, 5.0)
    );
}

#[test]
fn fos_stage_errors_are_located() {
    // No Mohr-Coulomb material: nothing to reduce.
    let text = COLUMN.replacen("\n[output]", &format!("{FOS_STAGE}\n[output]"), 1);
    let e = err(&text);
    assert_has(&e, &["no material has model = \"mohr-coulomb\""]);
    assert_eq!(e.line, line_of(&text, "kind = \"fos\""));
    // A fos key in an equilibrium stage, an equilibrium key in a fos stage, a bad value.
    let e = err(&mutate(
        "max_steps = 200000",
        "max_steps = 200000\nwidth = 0.01",
    ));
    assert_has(&e, &["`width` is not allowed", "only for fos stages"]);
    let text = column_fos("max_steps = 10\n");
    let e = err(&text);
    assert_has(&e, &["`max_steps` is not allowed", "budget_crossings"]);
    assert_eq!(e.line, line_of(&text, "max_steps = 10"));
    let e = err(&column_fos("max_factor = 1.0\n"));
    assert_has(&e, &["max_factor", "must be in (1, inf)"]);
    let e = err(&column_fos("criterion = \"energy\"\n"));
    assert_has(&e, &["unbalanced-force", "displacement-rate"]);
}
