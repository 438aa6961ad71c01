//! The element faces of each `[[mesh.joint]]`, and the checks that need the mesh: the
//! curve exists, lies on element edges, runs inside the mesh, and `[contact]` is on.

use super::build::require;
use super::error::{ScenarioError, Src};
use super::spec::{JointPath, JointSpec, Scenario};
use crate::mesh::{edges_on_segment, LineFault, Mesh, SetKind};

impl Scenario {
    /// The faces `(element, local edge)` of joint `j`, sorted (both sides of the joint).
    ///
    /// # Errors
    /// Located at the joint: an unknown or empty edge set, a `line` that lies on no
    /// element edge or runs through an element's inside.
    pub(crate) fn joint_faces(
        &self,
        src: &Src<'_>,
        mesh: &Mesh,
        j: &JointSpec,
    ) -> Result<Vec<(u32, u8)>, ScenarioError> {
        let faces = match &j.path {
            JointPath::Curve(set) => require(src, &mesh.edge_sets, SetKind::Edge, set)?.to_vec(),
            JointPath::Line { ends, span } => edges_on_segment(mesh, *ends).map_err(|f| {
                let (msg, help) = match f {
                    LineFault::NoEdges => (
                        format!(
                            "the line of [[mesh.joint]] `{}` lies on no element edge",
                            j.name
                        ),
                        "check the end points against the mesh (the joint must run along a \
                         line of element edges)"
                            .to_string(),
                    ),
                    LineFault::Crosses { element } => (
                        format!(
                            "the line of [[mesh.joint]] `{}` runs through the inside of \
                             element {element}, not along element edges",
                            j.name
                        ),
                        "make the mesh follow the joint: put a side of the [[mesh.region]]s \
                         along it (two regions meeting on the joint), or give curve = the \
                         name of a Gmsh physical curve on it"
                            .to_string(),
                    ),
                };
                src.error(span.clone(), msg).with_help(help)
            })?,
        };
        Ok(with_twins(mesh, &faces))
    }

    /// The faces of every joint, in file order (see [`Self::joint_faces`]).
    pub(crate) fn all_joint_faces(
        &self,
        mesh: &Mesh,
    ) -> Result<Vec<Vec<(u32, u8)>>, ScenarioError> {
        let src = Src::new(&self.path, &self.source_text);
        let joints = &self.mesh.joints;
        joints
            .iter()
            .map(|j| self.joint_faces(&src, mesh, j))
            .collect()
    }

    /// Checks every joint: its faces exist, some lie inside the mesh (a joint on the
    /// outer boundary only would split nothing), and `[contact]` is on.
    pub(super) fn check_joints(&self, src: &Src<'_>, mesh: &Mesh) -> Result<(), ScenarioError> {
        if self.mesh.joints.is_empty() {
            return Ok(());
        }
        let interior = interior_faces(mesh);
        for j in &self.mesh.joints {
            if self.contact.is_none() {
                return Err(src
                    .error(
                        j.span.clone(),
                        format!("[[mesh.joint]] `{}` needs contact, which is off", j.name),
                    )
                    .with_help("add a [contact] section (its two sides touch through it)"));
            }
            let faces = self.joint_faces(src, mesh, j)?;
            if !faces.iter().any(|f| interior.binary_search(f).is_ok()) {
                return Err(src
                    .error(
                        j.span.clone(),
                        format!(
                            "[[mesh.joint]] `{}` lies on the outer boundary of the mesh only, \
                             so it splits nothing",
                            j.name
                        ),
                    )
                    .with_help("choose a curve that runs inside the mesh"));
            }
        }
        Ok(())
    }
}

/// Every face `(element, local edge)` keyed by its mesh edge (the two point ids, the
/// smaller first), sorted by key: the faces of one mesh edge are neighbours.
fn faces_by_edge(mesh: &Mesh) -> Vec<((u32, u32), (u32, u8))> {
    let mut keyed = Vec::with_capacity(4 * mesh.elements.len());
    for (e, c) in mesh.elements.iter().enumerate() {
        for k in 0..4 {
            let (p, q) = (c[k], c[(k + 1) % 4]);
            keyed.push(((p.min(q), p.max(q)), (e as u32, k as u8)));
        }
    }
    keyed.sort_unstable();
    keyed
}

/// The faces of the mesh edges that `keep` accepts the faces of, sorted.
fn faces_of_edges(
    mesh: &Mesh,
    keep: impl Fn(&[((u32, u32), (u32, u8))]) -> bool,
) -> Vec<(u32, u8)> {
    let mut out: Vec<(u32, u8)> = faces_by_edge(mesh)
        .chunk_by(|a, b| a.0 == b.0)
        .filter(|run| keep(run))
        .flat_map(|run| run.iter().map(|r| r.1))
        .collect();
    out.sort_unstable();
    out
}

/// The faces that another element shares (an edge between the same two mesh points).
fn interior_faces(mesh: &Mesh) -> Vec<(u32, u8)> {
    faces_of_edges(mesh, |run| run.len() > 1)
}

/// `faces` with the faces of the other side of each mesh edge added, sorted: an edge set
/// of one side (a region's side) makes the same joint as a Gmsh curve, which has both.
fn with_twins(mesh: &Mesh, faces: &[(u32, u8)]) -> Vec<(u32, u8)> {
    let mut wanted = faces.to_vec();
    wanted.sort_unstable();
    faces_of_edges(mesh, |run| {
        run.iter().any(|r| wanted.binary_search(&r.1).is_ok())
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::scenario::{Scenario, ScenarioError};

    /// Two 4 x 1 blocks of 1 m elements, one on the other, with a joint along y = 1
    /// (`joint` the joint's keys; the edge set `low.top` is the lower block's side only).
    fn scenario(joint: &str, contact: bool) -> String {
        format!(
            r#"
[[mesh.region]]
name = "low"
kind = "rectangle"
origin = [0.0, 0.0]
size = [4.0, 1.0]
divisions = [4, 1]
material = "rock"

[[mesh.region]]
name = "high"
kind = "rectangle"
origin = [0.0, 1.0]
size = [4.0, 1.0]
divisions = [4, 1]
material = "rock"

[[mesh.joint]]
name = "bedding"
{joint}

[[material]]
name = "rock"
model = "elastic"
density = 2500.0
young = 1.0e10
poisson = 0.25

{contact}

[[stage]]
name = "s"
kind = "equilibrium"
"#,
            contact = if contact { "[contact]" } else { "" }
        )
    }

    fn mesh_error(text: &str) -> ScenarioError {
        match Scenario::from_str(text, Path::new("j.toml")) {
            Err(e) => e,
            Ok(s) => s.build_mesh().expect_err("a bad joint"),
        }
    }

    fn assert_has(e: &ScenarioError, parts: &[&str]) {
        let text = format!("{e}\n{}", e.help.as_deref().unwrap_or(""));
        for p in parts {
            assert!(text.contains(p), "expected `{p}` in:\n{text}");
        }
    }

    #[test]
    fn a_curve_or_a_line_gives_the_faces_of_both_sides() {
        for joint in ["curve = \"low.top\"", "line = [[0.0, 1.0], [4.0, 1.0]]"] {
            let s = Scenario::from_str(&scenario(joint, true), Path::new("j.toml")).unwrap();
            let mesh = s.build_mesh().unwrap();
            let faces = s.all_joint_faces(&mesh).unwrap();
            assert_eq!(faces.len(), 1);
            assert_eq!(faces[0].len(), 8, "{joint}");
        }
    }

    #[test]
    fn bad_joints_are_located_errors_with_the_fix() {
        let e = mesh_error(&scenario("curve = \"low.tpo\"", true));
        assert_has(&e, &["j.toml:", "unknown edge set `low.tpo`", "low.top"]);
        let e = mesh_error(&scenario("line = [[0.0, 0.5], [4.0, 0.5]]", true));
        assert_has(
            &e,
            &[
                "`bedding` runs through the inside of element 0",
                "[[mesh.region]]",
            ],
        );
        let e = mesh_error(&scenario("line = [[0.0, 5.0], [4.0, 5.0]]", true));
        assert_has(&e, &["`bedding` lies on no element edge"]);
        let e = mesh_error(&scenario("line = [[0.0, 0.0], [4.0, 0.0]]", true));
        assert_has(&e, &["outer boundary of the mesh only"]);
        let e = mesh_error(&scenario("curve = \"low.top\"", false));
        assert_has(&e, &["needs contact", "add a [contact] section"]);
        let e = mesh_error(&scenario("", true));
        assert_has(&e, &["neither `curve` nor `line`"]);
        let e = mesh_error(&scenario(
            "curve = \"low.top\"\nline = [[0.0, 1.0], [4.0, 1.0]]",
            true,
        ));
        assert_has(&e, &["both `curve` and `line`"]);
        let e = mesh_error(&scenario(
            "curve = \"low.top\"\nnormal_stiffness = -1.0",
            true,
        ));
        assert_has(&e, &["j.toml:", "normal_stiffness"]);
        assert_eq!(e.key, "mesh.joint[0].normal_stiffness", "{e}");
        let e = mesh_error(&scenario("curve = \"low.top\"\nfriction = 95.0", true));
        assert_eq!(e.key, "mesh.joint[0].friction", "{e}");
        let e = mesh_error(&scenario("curve = \"low.top\"\ncohesion = -5.0", true));
        assert_eq!(e.key, "mesh.joint[0].cohesion", "{e}");
    }
}
