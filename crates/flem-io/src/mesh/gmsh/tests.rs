use std::path::Path;

use proptest::prelude::*;

use super::*;

/// The tiny fixture (3 x 2 quads on a 2 m x 1 m rectangle), made by Gmsh.
const TINY: &[u8] = include_bytes!("../../../tests/data/tiny.msh");
const TINY_BIN: &[u8] = include_bytes!("../../../tests/data/tiny_bin.msh");
const TINY_TRI: &[u8] = include_bytes!("../../../tests/data/tiny_tri.msh");

fn parse(text: &str) -> Result<GmshMesh, GmshError> {
    parse_gmsh(text.as_bytes(), Path::new("hand.msh"))
}

/// A hand-written two-element mesh (unit squares side by side) with the given element
/// node lists, a physical curve "left" (x = 0) and a physical surface "body".
fn two_quads(e1: &str, e2: &str) -> String {
    format!(
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n\
         $PhysicalNames\n2\n1 1 \"left\"\n2 2 \"body\"\n$EndPhysicalNames\n\
         $Entities\n0 1 1 0\n\
         1 0 0 0 0 1 0 1 1 0\n\
         1 0 0 0 2 1 0 1 2 0\n$EndEntities\n\
         $Nodes\n1 6 1 6\n2 1 0 6\n1\n2\n3\n4\n5\n6\n\
         0 0 0\n1 0 0\n2 0 0\n0 1 0\n1 1 0\n2 1 0\n$EndNodes\n\
         $Elements\n2 3 1 3\n1 1 1 1\n1 4 1\n2 1 3 2\n2 {e1}\n3 {e2}\n$EndElements\n"
    )
}

#[test]
fn tiny_ascii_has_the_physical_groups() {
    let g = parse_gmsh(TINY, Path::new("tiny.msh")).unwrap();
    let m = &g.mesh;
    assert!(!g.binary);
    assert_eq!(m.num_elements(), 6);
    assert_eq!(m.num_points(), 12);
    assert!(g.reordered.is_empty());
    assert!((m.total_area() - 2.0).abs() < 1e-12);
    assert_eq!(m.element_sets["block"].len(), 6);
    assert_eq!(m.regions, vec!["block".to_string()]);
    let y_of = |set: &str| -> Vec<f64> {
        m.node_sets[set]
            .iter()
            .map(|&p| m.points[p as usize][1])
            .collect()
    };
    assert_eq!(m.node_sets["bottom"].len(), 4);
    assert!(y_of("bottom").iter().all(|y| y.abs() < 1e-9));
    assert_eq!(m.node_sets["top"].len(), 4);
    assert!(y_of("top").iter().all(|y| (y - 1.0).abs() < 1e-9));
    assert_eq!(m.node_sets["sides"].len(), 6);
    assert_eq!(m.edge_sets["bottom"].len(), 3);
    assert_eq!(m.edge_sets["sides"].len(), 4);
    let corner = &m.node_sets["corner"];
    assert_eq!(corner.len(), 1);
    assert_eq!(m.points[corner[0] as usize], [2.0, 1.0]);
    assert_eq!(m.node_sets["boundary"].len(), 10);
    assert_eq!(m.edge_sets["boundary"].len(), 10);
    // Edge sets hold element edges whose ends are on the curve.
    for &(e, k) in &m.edge_sets["top"] {
        let (a, b) = m.edge_points(e, k);
        assert!(y_of("top").contains(&m.points[a as usize][1]));
        assert!((m.points[b as usize][1] - 1.0).abs() < 1e-9);
    }
}

#[test]
fn ascii_and_binary_give_the_same_mesh() {
    let a = parse_gmsh(TINY, Path::new("tiny.msh")).unwrap();
    let b = parse_gmsh(TINY_BIN, Path::new("tiny_bin.msh")).unwrap();
    assert!(b.binary);
    assert_eq!(a.mesh.elements, b.mesh.elements);
    assert_eq!(a.mesh.node_sets, b.mesh.node_sets);
    assert_eq!(a.mesh.edge_sets, b.mesh.edge_sets);
    assert_eq!(a.mesh.element_sets, b.mesh.element_sets);
    assert_eq!(a.node_tags, b.node_tags);
    assert_eq!(a.element_tags, b.element_tags);
    assert_eq!(a.physical_groups, b.physical_groups);
    // ASCII coordinates are printed with 16 significant digits: equal to 1e-15.
    for (p, q) in a.mesh.points.iter().zip(&b.mesh.points) {
        assert!((p[0] - q[0]).abs() <= 1e-15 && (p[1] - q[1]).abs() <= 1e-15);
    }
}

#[test]
fn triangles_are_refused_with_the_fix() {
    let e = parse_gmsh(TINY_TRI, Path::new("tiny_tri.msh")).unwrap_err();
    let s = e.to_string();
    assert!(s.starts_with("tiny_tri.msh: line "), "{s}");
    assert!(s.contains("3-node triangle (type 2)"), "{s}");
    assert!(s.contains("on surface 1"), "{s}");
    assert!(s.contains("element "), "{s}");
    assert!(s.contains("Mesh.RecombineAll = 1"), "{s}");
}

#[test]
fn hand_written_mesh_reads() {
    let g = parse(&two_quads("1 2 5 4", "2 3 6 5")).unwrap();
    assert_eq!(g.mesh.elements, vec![[0, 1, 4, 3], [1, 2, 5, 4]]);
    assert_eq!(g.mesh.node_sets["left"], vec![0, 3]);
    assert_eq!(g.mesh.edge_sets["left"], vec![(0, 3)]);
    assert_eq!(g.mesh.element_sets["body"], vec![0, 1]);
}

#[test]
fn clockwise_elements_are_reordered() {
    let g = parse(&two_quads("1 4 5 2", "2 3 6 5")).unwrap();
    assert_eq!(g.reordered, vec![2]);
    assert_eq!(g.mesh.elements[0], [0, 1, 4, 3]);
    assert!(g.mesh.element_area(0) > 0.0);
}

#[test]
fn degenerate_elements_are_named() {
    let e = parse(&two_quads("1 2 5 4", "2 3 3 5")).unwrap_err();
    assert!(
        e.message.contains("element 3 (surface 1) is degenerate"),
        "{e}"
    );
    assert!(e.message.contains("node 3 twice"), "{e}");
    // Four distinct nodes on a line: zero area.
    let text = two_quads("1 2 5 4", "1 2 3 6").replace("2 1 0\n$EndNodes", "3 0 0\n$EndNodes");
    let e = parse(&text).unwrap_err();
    assert!(
        e.message
            .contains("element 3 (surface 1) is degenerate (zero area)"),
        "{e}"
    );
    // A dart (re-entrant corner at node 5).
    let text = two_quads("1 2 5 4", "2 3 6 5").replace("0 1 0\n1 1 0\n", "0 1 0\n0.2 0.2 0\n");
    let e = parse(&text).unwrap_err();
    assert!(
        e.message.contains("element 2 (surface 1) is not convex"),
        "{e}"
    );
}

#[test]
fn version_and_structure_errors() {
    let text = two_quads("1 2 5 4", "2 3 6 5");
    let e = parse(&text.replace("4.1 0 8", "2.2 0 8")).unwrap_err();
    assert!(
        e.to_string()
            .contains("hand.msh: line 2: MSH format version 2.2"),
        "{e}"
    );
    assert!(e.help.as_deref().unwrap().contains("-format msh41"));
    let e = parse(&text.replace("4.1 0 8", "4.0 0 8")).unwrap_err();
    assert!(e.message.contains("version 4.0"), "{e}");
    let e = parse("hello").unwrap_err();
    assert!(
        e.message.contains("does not start with `$MeshFormat`"),
        "{e}"
    );
    let cut = &text[..text.find("$EndNodes").unwrap() - 4];
    let e = parse(cut).unwrap_err();
    assert!(
        e.message.contains("ends inside `$Nodes`: it is truncated"),
        "{e}"
    );
    let e = parse(&text.replace("1 4 1\n", "1 4 9\n")).unwrap_err();
    assert!(e.message.contains("node 9, which is not a corner"), "{e}");
    let e = parse(&text.replace("\"body\"", "\"all\"")).unwrap_err();
    assert!(e.message.contains("physical surface `all` (tag 2)"), "{e}");
    let e = parse(&text.replace("0 1 0\n1 1 0\n", "0 1 3\n1 1 0\n")).unwrap_err();
    assert!(e.message.contains("node 4 has z = 3"), "{e}");
}

#[test]
fn binary_truncations_are_errors() {
    for n in (0..TINY_BIN.len()).step_by(7) {
        assert!(
            parse_gmsh(&TINY_BIN[..n], Path::new("t.msh")).is_err(),
            "{n}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]
    #[test]
    fn mutated_files_never_panic(
        binary in any::<bool>(),
        edits in prop::collection::vec((any::<usize>(), any::<u8>(), 0u8..4), 1..6),
        cut in any::<usize>(),
    ) {
        let mut bytes = if binary { TINY_BIN.to_vec() } else { TINY.to_vec() };
        for &(at, value, op) in &edits {
            let i = at % bytes.len().max(1);
            match op {
                0 if !bytes.is_empty() => bytes[i] = value,
                1 if !bytes.is_empty() => { bytes.remove(i); }
                2 => bytes.insert(i.min(bytes.len()), value),
                // A digit, so that counts and tags change but still parse.
                _ if !bytes.is_empty() => bytes[i] = b'0' + value % 10,
                _ => {}
            }
        }
        if cut % 3 == 0 {
            let n = cut % (bytes.len() + 1);
            bytes.truncate(n);
        }
        match parse_gmsh(&bytes, Path::new("m.msh")) {
            Ok(g) => {
                prop_assert!(g.mesh.elements.iter().all(|el| el.iter().all(|&p| (p as usize) < g.mesh.points.len())));
                for e in 0..g.mesh.num_elements() as u32 {
                    prop_assert!(g.mesh.element_area(e) > 0.0);
                }
            }
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
}
