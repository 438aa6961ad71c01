//! Graded and curved blocks against exact geometry: ring-sector areas and arc lengths
//! (converging as h^2, the polygon's chords cutting the arcs), points exactly on the
//! arcs, element sizes following the ratio, and the errors for bad blocks.

use std::f64::consts::PI;

use super::*;

fn region(name: &str, shape: Shape, divisions: [u32; 2], ratio: [f64; 2]) -> Region {
    Region {
        name: name.into(),
        shape,
        divisions,
        ratio,
        material: 0,
    }
}

/// A ring sector about (0.3, -0.2), radii 1 and 3, from 10 to 100 degrees.
fn sector(n: u32) -> Mesh {
    let shape = Shape::RingSector {
        center: [0.3, -0.2],
        radii: [1.0, 3.0],
        angles: [10f64.to_radians(), 100f64.to_radians()],
    };
    region("ring", shape, [n, n], [1.0, 1.0]).mesh().unwrap()
}

const SWEEP: f64 = PI / 2.0;

/// Sum of the lengths of the edges of an edge set.
fn set_length(m: &Mesh, set: &str) -> f64 {
    m.edge_sets[set]
        .iter()
        .map(|&(e, k)| {
            let (a, b) = m.edge_points(e, k);
            distance(m.points[a as usize], m.points[b as usize])
        })
        .sum()
}

fn radius_of(m: &Mesh, p: u32) -> f64 {
    distance(m.points[p as usize], [0.3, -0.2])
}

#[test]
fn ring_sector_points_lie_on_the_arcs_and_sets_are_named() {
    let m = sector(6);
    assert!(check_elements(&m).is_ok());
    for (set, r) in [("ring.inner", 1.0), ("ring.outer", 3.0)] {
        let nodes = &m.node_sets[set];
        assert_eq!(nodes.len(), 7, "{set}");
        for &p in nodes {
            // Up to the rounding of one sine, cosine and product.
            assert!(
                (radius_of(&m, p) - r).abs() <= 4.0 * f64::EPSILON * r,
                "{set}: point {p} at radius {}",
                radius_of(&m, p)
            );
        }
    }
    // The named sides are the generic ones under another name.
    for (alias, side) in [
        ("start", "bottom"),
        ("outer", "right"),
        ("end", "top"),
        ("inner", "left"),
    ] {
        assert_eq!(
            m.node_sets[&format!("ring.{alias}")],
            m.node_sets[&format!("ring.{side}")]
        );
        assert_eq!(
            m.edge_sets[&format!("ring.{alias}")],
            m.edge_sets[&format!("ring.{side}")]
        );
    }
    // The straight sides are radial: at the start and end angles.
    for (set, angle) in [("ring.start", 10f64), ("ring.end", 100f64)] {
        for &p in &m.node_sets[set] {
            let [x, y] = m.points[p as usize];
            let a = (y + 0.2).atan2(x - 0.3).to_degrees();
            assert!((a - angle).abs() < 1e-12, "{set}: {a}");
        }
    }
}

#[test]
fn ring_sector_area_and_arc_lengths_converge_as_h_squared() {
    let exact_area = 0.5 * SWEEP * (3.0f64.powi(2) - 1.0);
    let exact_outer = 3.0 * SWEEP;
    let exact_inner = 1.0 * SWEEP;
    let errors = |n: u32| {
        let m = sector(n);
        [
            exact_area - m.total_area(),
            exact_outer - set_length(&m, "ring.outer"),
            exact_inner - set_length(&m, "ring.inner"),
        ]
    };
    let (e8, e16, e32) = (errors(8), errors(16), errors(32));
    for q in 0..3 {
        // Chords lie inside the arcs: the mesh is short of the exact values.
        assert!(e8[q] > 0.0 && e16[q] > 0.0 && e32[q] > 0.0);
        // Chord error of an arc of angle t: r (t - 2 sin(t/2)) ~ r t^3 / 24 per edge,
        // n edges of t = sweep / n: O(n^-2). Halving h divides the error by 4.
        for (coarse, fine) in [(e8[q], e16[q]), (e16[q], e32[q])] {
            let ratio = coarse / fine;
            assert!((3.9..4.1).contains(&ratio), "quantity {q}: ratio {ratio}");
        }
    }
    // And the arc length error is the closed form of the chords exactly.
    let t = SWEEP / 16.0;
    let chords = 16.0 * 3.0 * 2.0 * (0.5 * t).sin();
    approx::assert_relative_eq!(
        set_length(&sector(16), "ring.outer"),
        chords,
        max_relative = 1e-14
    );
}

#[test]
fn graded_rectangle_element_sizes_follow_the_ratio() {
    let shape = Shape::Rectangle {
        origin: [1.0, 2.0],
        size: [10.0, 3.0],
    };
    let m = region("soil", shape, [8, 5], [1.2, 0.5]).mesh().unwrap();
    assert!(check_elements(&m).is_ok());
    // Element (i, j) is number j * 8 + i; its corners 0 -> 1 span x, 1 -> 2 span y.
    let width = |i: u32| {
        let c = m.element_corners(i);
        c[1][0] - c[0][0]
    };
    let height = |j: u32| {
        let c = m.element_corners(j * 8);
        c[2][1] - c[1][1]
    };
    for i in 1..8 {
        approx::assert_relative_eq!(width(i) / width(i - 1), 1.2, max_relative = 1e-12);
    }
    for j in 1..5 {
        approx::assert_relative_eq!(height(j) / height(j - 1), 0.5, max_relative = 1e-12);
    }
    // The first width from the geometric series: w0 (1.2^8 - 1) / 0.2 = 10.
    approx::assert_relative_eq!(
        width(0),
        10.0 * 0.2 / (1.2f64.powi(8) - 1.0),
        max_relative = 1e-12
    );
    approx::assert_relative_eq!(m.total_area(), 30.0, max_relative = 1e-12);
    assert_eq!(m.bounding_box(), [1.0, 2.0, 11.0, 5.0]);
}

#[test]
fn graded_ring_sector_grows_outwards() {
    let shape = Shape::RingSector {
        center: [0.0, 0.0],
        radii: [1.0, 4.0],
        angles: [0.0, SWEEP],
    };
    let m = region("ring", shape, [6, 4], [1.3, 1.0]).mesh().unwrap();
    // Along the start side (y = 0): radial sizes grow by 1.3.
    let mut xs: Vec<f64> = m.node_sets["ring.start"]
        .iter()
        .map(|&p| m.points[p as usize][0])
        .collect();
    xs.sort_by(f64::total_cmp);
    assert_eq!((xs[0], xs[6]), (1.0, 4.0));
    for i in 2..7 {
        let ratio = (xs[i] - xs[i - 1]) / (xs[i - 1] - xs[i - 2]);
        approx::assert_relative_eq!(ratio, 1.3, max_relative = 1e-12);
    }
}

/// The unit-width block under an outward arc of radius `r` on its top side.
fn capped(n: u32, r: f64) -> Mesh {
    let shape = Shape::CurvedQuad {
        corners: [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]],
        radii: [0.0, 0.0, r, 0.0],
    };
    region("cap", shape, [2 * n, n], [1.0, 1.0]).mesh().unwrap()
}

#[test]
fn a_curved_side_holds_its_points_on_the_arc_and_the_area_converges() {
    let r = 1.5;
    // The circle through (2, 1) and (0, 1) with its centre below the chord.
    let rise = (r * r - 1.0f64).sqrt();
    let center = [1.0, 1.0 - rise];
    let half = (1.0 / r).asin();
    let segment = r * r * half - rise; // circular segment over the chord
    let exact = 2.0 + segment;
    let error = |n: u32| {
        let m = capped(n, r);
        assert!(check_elements(&m).is_ok());
        for &p in &m.node_sets["cap.top"] {
            let d = distance(m.points[p as usize], center);
            assert!((d - r).abs() <= 8.0 * f64::EPSILON, "point {p}: {d}");
        }
        // The straight sides stay straight.
        for &p in &m.node_sets["cap.left"] {
            assert_eq!(m.points[p as usize][0], 0.0);
        }
        exact - m.total_area()
    };
    let (e4, e8, e16) = (error(4), error(8), error(16));
    for (coarse, fine) in [(e4, e8), (e8, e16)] {
        let ratio = coarse / fine;
        assert!((3.9..4.1).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn ring_sectors_join_along_a_shared_arc_and_a_shared_radius() {
    let sector = |name: &str, radii: [f64; 2], angles: [f64; 2]| {
        region(
            name,
            Shape::RingSector {
                center: [0.0, 0.0],
                radii,
                angles: angles.map(f64::to_radians),
            },
            [4, 6],
            [1.0, 1.0],
        )
    };
    let m = generate(&[
        sector("a", [1.0, 2.0], [0.0, 90.0]),
        sector("b", [2.0, 3.0], [0.0, 90.0]),
        sector("c", [1.0, 2.0], [90.0, 180.0]),
    ])
    .unwrap();
    // 3 blocks of 5 x 7 points; a-b share 7, a-c share 5.
    assert_eq!(m.num_points(), 3 * 35 - 7 - 5);
    assert_eq!(m.node_sets["a.outer"], m.node_sets["b.inner"]);
}

/// The error text of meshing a 4 x 4 block `name` of `shape` graded by `ratio`.
fn refused(name: &str, shape: Shape, ratio: [f64; 2]) -> String {
    region(name, shape, [4, 4], ratio)
        .mesh()
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_blocks_are_refused_with_the_region_and_the_fix() {
    let rect = Shape::Rectangle {
        origin: [0.0, 0.0],
        size: [1.0, 1.0],
    };
    let short = Shape::CurvedQuad {
        corners: [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]],
        radii: [0.9, 0.0, 0.0, 0.0],
    };
    let ring = |radii: [f64; 2], angles: [f64; 2]| Shape::RingSector {
        center: [0.0, 0.0],
        radii,
        angles,
    };
    let cases = [
        ("soil", rect, [0.0, 1.0], &["ratio[0]", "positive"][..]),
        ("cap", short, [1.0, 1.0], &["side 0", "at least half"]),
        (
            "ring",
            ring([2.0, 1.0], [0.0, 1.0]),
            [1.0, 1.0],
            &["inner < outer"],
        ),
        (
            "ring",
            ring([1.0, 2.0], [0.0, 2.0 * PI]),
            [1.0, 1.0],
            &["360"],
        ),
    ];
    for (name, shape, ratio, parts) in cases {
        let e = refused(name, shape, ratio);
        assert!(e.contains(name), "{e}");
        for part in parts {
            assert!(e.contains(part), "`{part}` not in: {e}");
        }
    }
}
