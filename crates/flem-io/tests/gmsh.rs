//! Gmsh `.msh` 4.1 input: the shipped slope, the fixtures, and scenarios that use them.

// `ScenarioError` is large by design (it carries the source text); see the scenario module.
#![allow(clippy::result_large_err)]

use std::path::{Path, PathBuf};

use flem_io::mesh::{read_gmsh, Mesh};
use flem_io::model_build::build_model;
use flem_io::scenario::{Scenario, ScenarioError};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn slope_path() -> PathBuf {
    root().join("data/slope/slope.toml")
}

/// A scenario on a fixture mesh: `mesh` is the `[mesh]` body, `extra` more tables.
fn scenario_text(mesh: &str, extra: &str) -> String {
    format!(
        "gravity = [0.0, -9.81]\n\n[mesh]\n{mesh}\n\n\
         [[material]]\nname = \"soil\"\nmodel = \"elastic\"\ndensity = 2000.0\n\
         young = 1.0e7\npoisson = 0.3\n\n\
         [[material]]\nname = \"rock\"\nmodel = \"elastic\"\ndensity = 2500.0\n\
         young = 1.0e9\npoisson = 0.25\n\n\
         [[boundary]]\nnodes = \"bottom\"\nfix = \"xy\"\n\n{extra}\n\
         [[stage]]\nname = \"gravity\"\nkind = \"equilibrium\"\n"
    )
}

/// Parses `text` as if it were `tests/data/case.toml` and builds its mesh.
fn build(text: &str) -> Result<Mesh, ScenarioError> {
    Scenario::from_str(text, &fixture("case.toml"))?.build_mesh()
}

fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).expect(needle)].lines().count() + 1
}

#[test]
fn slope_mesh_has_the_physical_groups() {
    let g = read_gmsh(&root().join("data/slope/slope.msh")).unwrap();
    let m = &g.mesh;
    assert_eq!(m.num_elements(), 3 * 30 * 15);
    assert_eq!(m.num_points(), 31 * 16 * 3 - 2 * 16);
    assert!(g.reordered.is_empty());
    // 60 x 5 foundation, 20 x 10 / 2 wedge, 20 x 10 block.
    assert!((m.total_area() - 600.0).abs() < 1e-9, "{}", m.total_area());
    let coords = |set: &str| -> Vec<[f64; 2]> {
        m.node_sets[set]
            .iter()
            .map(|&p| m.points[p as usize])
            .collect()
    };
    let base = coords("base");
    assert_eq!(base.len(), 91);
    assert!(base.iter().all(|p| p[1].abs() < 1e-9));
    let left = coords("left");
    assert_eq!(left.len(), 16);
    assert!(left.iter().all(|p| p[0].abs() < 1e-9 && p[1] <= 5.0 + 1e-9));
    let right = coords("right");
    assert_eq!(right.len(), 16);
    assert!(right.iter().all(|p| (p[0] - 60.0).abs() < 1e-9));
    let face = coords("face");
    assert_eq!(face.len(), 31);
    assert!(face
        .iter()
        .all(|p| (p[1] - (5.0 + 0.5 * (p[0] - 20.0))).abs() < 1e-9));
    assert_eq!(m.edge_sets["face"].len(), 30);
    assert_eq!(coords("toe"), vec![[20.0, 5.0]]);
    assert_eq!(coords("crest_corner"), vec![[40.0, 15.0]]);
    assert_eq!(m.element_sets["soil"].len(), 1350);
    assert_eq!(m.regions, vec!["soil".to_string()]);
}

#[test]
fn slope_scenario_builds_into_a_model() {
    let scenario = Scenario::from_path(&slope_path()).unwrap();
    let mesh = scenario.build_mesh().unwrap();
    for e in 0..mesh.num_elements() as u32 {
        assert!(mesh.element_area(e) > 0.0, "element {e}");
    }
    let built = build_model(&scenario, &mesh).unwrap();
    assert_eq!(built.model.n_elements(), 1350);
    // 2000 kg/m^3 x 600 m^2.
    assert!((built.model.total_mass() - 1.2e6).abs() < 1e-3 * 1.2e6);
    assert!(built.dt > 0.0 && built.dt < built.critical_dt);
}

#[test]
fn binary_and_ascii_scenarios_give_the_same_mesh() {
    let ascii = build(&scenario_text(
        &format!("file = {:?}\nmaterial = \"soil\"", fixture("tiny.msh")),
        "",
    ))
    .unwrap();
    let binary = build(&scenario_text(
        "file = \"tiny_bin.msh\"\nmaterial = \"soil\"",
        "",
    ))
    .unwrap();
    assert_eq!(ascii.elements, binary.elements);
    assert_eq!(ascii.node_sets, binary.node_sets);
    assert_eq!(ascii.edge_sets, binary.edge_sets);
    assert_eq!(ascii.element_sets, binary.element_sets);
    for (p, q) in ascii.points.iter().zip(&binary.points) {
        assert!((p[0] - q[0]).abs() <= 1e-15 && (p[1] - q[1]).abs() <= 1e-15);
    }
}

#[test]
fn physical_groups_are_usable_sets() {
    let extra = "[[pressure]]\nedges = \"top\"\nvalue = 1.0e4\n\n\
                 [[nodal_force]]\nnodes = \"corner\"\nvalue = [1.0, 0.0]\n\n\
                 [[initial_stress]]\nelements = \"block\"\nvalue = [-1.0, -1.0, 0.0, -1.0]\n\n\
                 [[mesh.node_set]]\nname = \"walls\"\nunion = [\"sides\", \"bottom\"]\n";
    let text = scenario_text("file = \"tiny.msh\"\nmaterial = \"soil\"", extra);
    let s = Scenario::from_str(&text, &fixture("case.toml")).unwrap();
    let mesh = s.build_mesh().unwrap();
    assert_eq!(mesh.node_sets["walls"].len(), 4 + 6 - 2);
    let built = build_model(&s, &mesh).unwrap();
    assert_eq!(built.model.n_elements(), 6);
}

#[test]
fn materials_by_physical_surface() {
    let mesh = build(&scenario_text(
        "file = \"tiny.msh\"\n\n[[mesh.surface]]\nname = \"block\"\nmaterial = \"rock\"",
        "",
    ))
    .unwrap();
    assert!(mesh.element_material.iter().all(|&m| m == 1));
    let text = scenario_text(
        "file = \"tiny.msh\"\nmaterial = \"soil\"\n\n[[mesh.surface]]\nname = \"blok\"\n\
         material = \"rock\"",
        "",
    );
    let e = build(&text).unwrap_err();
    assert_eq!(e.line, line_of(&text, "name = \"blok\""));
    assert_eq!(e.key, "mesh.surface[0].name");
    assert!(e.message.contains("unknown physical surface `blok`"), "{e}");
    assert!(e.message.contains("physical surfaces of"), "{e}");
    assert_eq!(e.help.as_deref(), Some("did you mean `block`?"));
}

#[test]
fn missing_physical_group_is_located_and_lists_the_names() {
    let text = scenario_text(
        "file = \"tiny.msh\"\nmaterial = \"soil\"",
        "[[boundary]]\nnodes = \"lefty\"\nfix = \"x\"\n",
    );
    let e = build(&text).unwrap_err();
    assert_eq!(e.line, line_of(&text, "nodes = \"lefty\""));
    assert_eq!(e.column, 9);
    assert_eq!(e.key, "boundary[1].nodes");
    assert!(e.to_string().contains("case.toml:"), "{e}");
    assert!(e.message.contains("unknown node set `lefty`"), "{e}");
    let help = e.help.unwrap();
    for name in ["all", "boundary", "bottom", "corner", "sides", "top"] {
        assert!(help.contains(name), "{help}");
    }
}

#[test]
fn clockwise_gmsh_elements_are_reordered() {
    let g = read_gmsh(&fixture("tiny_cw.msh")).unwrap();
    assert_eq!(g.reordered.len(), 6);
    let m = &g.mesh;
    for e in 0..6 {
        assert!(m.element_area(e) > 0.0);
    }
    let ccw = read_gmsh(&fixture("tiny.msh")).unwrap();
    assert!((m.total_area() - ccw.mesh.total_area()).abs() < 1e-12);
    assert_eq!(m.node_sets["top"].len(), 4);
    assert_eq!(m.edge_sets["boundary"].len(), 10);
    // Edge sets follow the reordering: every `top` edge lies on y = 1.
    for &(e, k) in &m.edge_sets["top"] {
        let (a, b) = m.edge_points(e, k);
        assert!((m.points[a as usize][1] - 1.0).abs() < 1e-9);
        assert!((m.points[b as usize][1] - 1.0).abs() < 1e-9);
    }
}

#[test]
fn triangle_mesh_error_is_located_at_file() {
    let text = scenario_text("file = \"tiny_tri.msh\"\nmaterial = \"soil\"", "");
    let e = build(&text).unwrap_err();
    assert_eq!(e.line, line_of(&text, "file = "));
    assert_eq!(e.key, "mesh.file");
    assert!(e.message.contains("tiny_tri.msh: line "), "{e}");
    assert!(e.message.contains("3-node triangle (type 2)"), "{e}");
    assert!(e.help.as_deref().unwrap().contains("Mesh.RecombineAll = 1"));
}

#[test]
fn mesh_file_keys_are_checked() {
    let missing = build(&scenario_text(
        "file = \"nothing.msh\"\nmaterial = \"soil\"",
        "",
    ))
    .unwrap_err();
    assert!(
        missing.message.contains("cannot read the mesh file"),
        "{missing}"
    );
    assert_eq!(missing.key, "mesh.file");

    let no_material = build(&scenario_text("file = \"tiny.msh\"", "")).unwrap_err();
    assert!(
        no_material
            .message
            .contains("missing key `material` in [mesh]"),
        "{no_material}"
    );

    let text = scenario_text(
        "file = \"tiny.msh\"\nmaterial = \"soil\"\n\n[[mesh.region]]\nname = \"r\"\n\
         kind = \"rectangle\"\norigin = [0.0, 0.0]\nsize = [1.0, 1.0]\ndivisions = [1, 1]\n\
         material = \"soil\"",
        "",
    );
    let both = build(&text).unwrap_err();
    assert_eq!(both.line, line_of(&text, "file = "));
    assert!(both
        .message
        .contains("`file` and [[mesh.region]] are both given"));

    let text = scenario_text("file = \"tiny.msh\"\nmaterial = \"soil\"\nfiles = 1", "");
    let unknown = build(&text).unwrap_err();
    assert_eq!(unknown.line, line_of(&text, "files = 1"));
    assert!(
        unknown.message.contains("unknown key `files` in [mesh]"),
        "{unknown}"
    );

    let text = scenario_text(
        "material = \"soil\"\n\n[[mesh.region]]\nname = \"r\"\nkind = \"rectangle\"\n\
         origin = [0.0, 0.0]\nsize = [1.0, 1.0]\ndivisions = [1, 1]\nmaterial = \"soil\"",
        "",
    );
    let stray = build(&text).unwrap_err();
    assert!(
        stray
            .message
            .contains("`material` is not allowed in [mesh]"),
        "{stray}"
    );
}
