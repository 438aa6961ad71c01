use super::*;

fn column() -> Mesh {
    rectangle("soil", [0.0, 0.0], [1.0, 10.0], 2, 20).unwrap()
}

fn side_by_side(ny_right: u32) -> Result<Mesh, MeshError> {
    generate(&[
        Region {
            name: "a".into(),
            shape: Shape::Rectangle {
                origin: [0.0, 0.0],
                size: [1.0, 1.0],
            },
            divisions: [2, 2],
            ratio: [1.0, 1.0],
            material: 0,
        },
        Region {
            name: "b".into(),
            shape: Shape::Rectangle {
                origin: [1.0, 0.0],
                size: [1.0, 1.0],
            },
            divisions: [2, ny_right],
            ratio: [1.0, 1.0],
            material: 1,
        },
    ])
}

#[test]
fn rectangle_counts_areas_and_orientation() {
    let m = column();
    assert_eq!(m.num_points(), 3 * 21);
    assert_eq!(m.num_elements(), 40);
    for e in 0..40 {
        approx::assert_relative_eq!(m.element_area(e), 0.25, max_relative = 1e-12);
    }
    approx::assert_relative_eq!(m.total_area(), 10.0, max_relative = 1e-12);
    assert!(check_elements(&m).is_ok());
    assert_eq!(m.bounding_box(), [0.0, 0.0, 1.0, 10.0]);
    assert_eq!(m.regions, vec!["soil".to_string()]);
    assert!(m.element_material.iter().all(|&x| x == 0));
}

#[test]
fn rectangle_sets() {
    let m = column();
    assert_eq!(m.node_sets["left"].len(), 21);
    assert_eq!(m.node_sets["soil.left"], m.node_sets["left"]);
    assert_eq!(m.node_sets["bottom"], vec![0, 1, 2]);
    assert_eq!(m.node_sets["top"], vec![60, 61, 62]);
    assert_eq!(m.node_sets["all"].len(), 63);
    assert_eq!(m.node_sets["boundary"].len(), 2 * 21 + 2);
    assert_eq!(m.edge_sets["bottom"], vec![(0, 0), (1, 0)]);
    assert_eq!(m.edge_sets["top"], vec![(38, 2), (39, 2)]);
    assert!(m.edge_sets["left"]
        .iter()
        .all(|&(e, k)| e % 2 == 0 && k == 3));
    assert!(m.edge_sets["right"]
        .iter()
        .all(|&(e, k)| e % 2 == 1 && k == 1));
    assert_eq!(m.edge_sets["boundary"].len(), 44);
    assert_eq!(m.element_sets["all"].len(), 40);
    assert_eq!(m.element_sets["soil"], m.element_sets["all"]);
    // Every edge-set edge's end points are in the node set of the same name.
    for side in SIDE_NAMES {
        for &(e, k) in &m.edge_sets[side] {
            let (a, b) = m.edge_points(e, k);
            assert!(m.node_sets[side].binary_search(&a).is_ok());
            assert!(m.node_sets[side].binary_search(&b).is_ok());
        }
    }
}

#[test]
fn quad_trapezoid_area_is_exact() {
    let corners = [[0.0, 0.0], [4.0, 0.0], [3.0, 2.0], [1.0, 2.0]];
    let m = quad("slope", corners, 4, 3).unwrap();
    assert_eq!(m.num_elements(), 12);
    approx::assert_relative_eq!(m.total_area(), 6.0, max_relative = 1e-13);
    assert!((0..12).all(|e| m.element_area(e) > 0.0));
    // "right" is side corner 1 -> corner 2.
    let right: Vec<[f64; 2]> = m.node_sets["slope.right"]
        .iter()
        .map(|&p| m.points[p as usize])
        .collect();
    assert_eq!(right.len(), 4);
    for p in right {
        approx::assert_relative_eq!(p[0], 4.0 - 0.5 * p[1], epsilon = 1e-12);
    }
}

#[test]
fn two_regions_merge_shared_points() {
    let m = side_by_side(2).unwrap();
    assert_eq!(m.num_points(), 9 + 9 - 3);
    assert_eq!(m.num_elements(), 8);
    assert_eq!(m.regions, vec!["a".to_string(), "b".to_string()]);
    assert_eq!(m.element_material, vec![0, 0, 0, 0, 1, 1, 1, 1]);
    assert_eq!(m.element_region, vec![0, 0, 0, 0, 1, 1, 1, 1]);
    // Shared side: same points.
    assert_eq!(m.node_sets["a.right"], m.node_sets["b.left"]);
    // Prefixed sets only; no unprefixed sides with several regions.
    for name in ["a.left", "a.right", "a.top", "a.bottom", "b.left", "b.top"] {
        assert!(m.node_sets.contains_key(name), "{name}");
        assert!(m.edge_sets.contains_key(name), "{name}");
    }
    assert!(!m.node_sets.contains_key("left"));
    assert!(!m.edge_sets.contains_key("top"));
    assert_eq!(m.element_sets["b"], vec![4, 5, 6, 7]);
    assert_eq!(m.element_sets["all"].len(), 8);
    assert_eq!(m.node_sets["all"].len(), 15);
    // The interface stays in a.right but is not part of the global boundary.
    assert_eq!(m.edge_sets["a.right"].len(), 2);
    assert_eq!(m.edge_sets["boundary"].len(), 12);
    for edge in &m.edge_sets["a.right"] {
        assert!(m.edge_sets["boundary"].binary_search(edge).is_err());
    }
    approx::assert_relative_eq!(m.total_area(), 2.0, max_relative = 1e-12);
}

#[test]
fn hanging_node_is_an_error_naming_both_regions() {
    let err = side_by_side(3).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, MeshError::HangingNode { .. }), "{text}");
    assert!(text.contains("`a`") && text.contains("`b`"), "{text}");
    assert!(
        text.contains("(1, 0.5)") || text.contains("(1, 0.3333"),
        "{text}"
    );
}

#[test]
fn duplicate_region_names_are_rejected() {
    let r = Region {
        name: "a".into(),
        shape: Shape::Rectangle {
            origin: [0.0, 0.0],
            size: [1.0, 1.0],
        },
        divisions: [1, 1],
        ratio: [1.0, 1.0],
        material: 0,
    };
    let err = generate(&[r.clone(), r]).unwrap_err();
    assert!(err.to_string().contains("two regions"), "{err}");
}

#[test]
fn bad_regions_and_elements() {
    let cw = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
    let err = quad("cw", cw, 1, 1).unwrap_err();
    assert!(err.to_string().contains("counter-clockwise"), "{err}");
    let concave = [[0.0, 0.0], [4.0, 0.0], [1.0, 1.0], [0.0, 4.0]];
    let err = quad("dart", concave, 1, 1).unwrap_err();
    match &err {
        MeshError::InvalidElement { element, fault, .. } => {
            assert_eq!(*element, 0);
            assert_eq!(*fault, ElementFault::NonConvex);
        }
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("(1, 1)"), "{err}");
    let err = rectangle("z", [0.0, 0.0], [1.0, 1.0], 0, 2).unwrap_err();
    assert!(err.to_string().contains("at least 1"), "{err}");
    let err = rectangle("all", [0.0, 0.0], [1.0, 1.0], 1, 1).unwrap_err();
    assert!(err.to_string().contains("reserved"), "{err}");
}

#[test]
fn node_selection_box_point_union_within() {
    let mut m = column();
    let top = m
        .select_nodes("t", &NodeSelector::Box([0.0, 9.99, 1.0, 10.01]), None)
        .unwrap();
    assert_eq!(top, vec![60, 61, 62]);
    // Inclusive box drawn exactly on the points.
    let edge = m
        .select_nodes("t", &NodeSelector::Box([0.0, 10.0, 1.0, 10.0]), None)
        .unwrap();
    assert_eq!(edge, top);
    m.add_node_set("tip", &NodeSelector::Point([0.5, 10.0]), None)
        .unwrap();
    assert_eq!(m.node_sets["tip"], vec![61]);
    // Slightly off still finds it (tolerance: half the smallest edge = 0.25).
    let near = m
        .select_nodes("n", &NodeSelector::Point([0.6, 9.9]), None)
        .unwrap();
    assert_eq!(near, vec![61]);
    let err = m
        .select_nodes("far", &NodeSelector::Point([5.0, 5.0]), None)
        .unwrap_err();
    assert!(matches!(err, MeshError::PointTooFar { .. }), "{err}");
    assert!(err.to_string().contains("`far`"), "{err}");
    let sides = NodeSelector::Union(vec!["left".into(), "right".into()]);
    assert_eq!(m.select_nodes("lr", &sides, None).unwrap().len(), 42);
    let everything = NodeSelector::Box([-1.0, -1.0, 2.0, 11.0]);
    let left = m.select_nodes("w", &everything, Some("left")).unwrap();
    assert_eq!(left, m.node_sets["left"]);
    // Nearest point *of* the within set.
    let p = m
        .select_nodes("p", &NodeSelector::Point([0.2, 5.0]), Some("left"))
        .unwrap();
    assert_eq!(m.points[p[0] as usize], [0.0, 5.0]);
    let err = m
        .add_node_set("tip", &NodeSelector::Point([0.5, 10.0]), None)
        .unwrap_err();
    assert!(matches!(err, MeshError::DuplicateSet { .. }));
    let err = m
        .select_nodes("u", &NodeSelector::Union(vec!["nope".into()]), None)
        .unwrap_err();
    assert_eq!(err.to_string(), "unknown node set `nope`");
}

#[test]
fn edge_and_element_selection() {
    let mut m = column();
    m.add_edge_set("loaded", &EdgeSelector::Box([0.0, 9.99, 1.0, 10.01]), None)
        .unwrap();
    assert_eq!(m.edge_sets["loaded"], vec![(38, 2), (39, 2)]);
    // Interior edges are never selected by a box.
    let err = m
        .select_edges("mid", &EdgeSelector::Box([0.1, 4.0, 0.9, 6.0]), None)
        .unwrap_err();
    assert!(err.to_string().contains("mesh boundary"), "{err}");
    let u = EdgeSelector::Union(vec!["top".into(), "bottom".into(), "top".into()]);
    assert_eq!(m.select_edges("tb", &u, None).unwrap().len(), 4);
    m.add_element_set("upper", &ElementSelector::Box([0.0, 5.0, 1.0, 10.0]), None)
        .unwrap();
    assert_eq!(m.element_sets["upper"], (20..40).collect::<Vec<u32>>());
    let both = ElementSelector::Union(vec!["upper".into(), "soil".into()]);
    assert_eq!(m.select_elements("b", &both, None).unwrap().len(), 40);
    let left_upper = m
        .select_elements(
            "lu",
            &ElementSelector::Box([0.0, 0.0, 0.5, 10.0]),
            Some("upper"),
        )
        .unwrap();
    assert_eq!(left_upper.len(), 10);
}

#[test]
fn empty_set_error_names_set_and_bounding_box() {
    let m = column();
    let err = m
        .select_nodes("ghost", &NodeSelector::Box([5.0, 5.0, 6.0, 6.0]), None)
        .unwrap_err();
    let text = err.to_string();
    assert!(text.contains("node set `ghost` is empty"), "{text}");
    assert!(text.contains("[5, 5, 6, 6]"), "{text}");
    assert!(text.contains("x = 0 .. 1, y = 0 .. 10"), "{text}");
    let err = m
        .select_elements("e", &ElementSelector::Box([2.0, 0.0, 1.0, 1.0]), None)
        .unwrap_err();
    assert!(matches!(err, MeshError::InvalidBox { .. }), "{err}");
}
