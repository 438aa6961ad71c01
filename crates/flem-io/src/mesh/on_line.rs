//! The element edges along a straight segment: where a joint given by its end points
//! runs through a generated mesh.

use super::Mesh;

/// Why a segment is not a curve of element edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineFault {
    /// No element edge lies on it.
    NoEdges,
    /// It runs through the inside of `element` (not along its edges).
    Crosses {
        /// The first element crossed, in id order.
        element: u32,
    },
}

/// The element faces `(element, local edge)` lying on the segment `a`-`b` (both ends of
/// the edge within a millionth of the shortest element edge of it), sorted. A segment
/// that passes through the inside of an element over more than that tolerance is a
/// [`LineFault::Crosses`]: its edges would not follow the joint there.
pub fn edges_on_segment(mesh: &Mesh, [a, b]: [[f64; 2]; 2]) -> Result<Vec<(u32, u8)>, LineFault> {
    let tol = 1e-6 * mesh.min_edge_length();
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len = ex.hypot(ey);
    let (c, s) = (ex / len, ey / len);
    // (along, normal) of a point in the segment's frame.
    let frame = |p: [f64; 2]| {
        let (dx, dy) = (p[0] - a[0], p[1] - a[1]);
        (c * dx + s * dy, c * dy - s * dx)
    };
    let on = |(t, d): (f64, f64)| d.abs() <= tol && t >= -tol && t <= len + tol;
    let mut faces = Vec::new();
    for (e, corners) in mesh.elements.iter().enumerate() {
        let q = corners.map(|p| frame(mesh.points[p as usize]));
        for k in 0..4 {
            if on(q[k]) && on(q[(k + 1) % 4]) {
                faces.push((e as u32, k as u8));
            }
        }
        if crosses(&q, len, tol) {
            return Err(LineFault::Crosses { element: e as u32 });
        }
    }
    if faces.is_empty() {
        return Err(LineFault::NoEdges);
    }
    Ok(faces)
}

/// Whether the segment `[0, len]` along the x' axis passes through the inside of the
/// convex element with corners `q` (in the segment's frame) over more than `tol`: the
/// element has corners strictly on both sides of the line and its chord on the line
/// overlaps the segment.
fn crosses(q: &[(f64, f64); 4], len: f64, tol: f64) -> bool {
    let above = q.iter().any(|&(_, d)| d > tol);
    let below = q.iter().any(|&(_, d)| d < -tol);
    if !(above && below) {
        return false;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..4 {
        let ((ta, da), (tb, db)) = (q[k], q[(k + 1) % 4]);
        let t = if da.abs() <= tol {
            ta
        } else if (da > tol && db < -tol) || (da < -tol && db > tol) {
            ta + (tb - ta) * da / (da - db)
        } else {
            continue;
        };
        lo = lo.min(t);
        hi = hi.max(t);
    }
    hi.min(len) - lo.max(0.0) > tol
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::rectangle;

    #[test]
    fn a_mesh_line_gives_the_edges_of_both_sides() {
        // 4 x 2 elements of 1 m; the line y = 1 from x = 1 to 3 (extended a little past
        // the mesh would be the same) runs along two edges of each row.
        let m = rectangle("r", [0.0, 0.0], [4.0, 2.0], 4, 2).unwrap();
        let faces = edges_on_segment(&m, [[1.0, 1.0], [3.0, 1.0]]).unwrap();
        // Row 0 (elements 0..4) has its top edge (2) there, row 1 its bottom edge (0).
        assert_eq!(faces, vec![(1, 2), (2, 2), (5, 0), (6, 0)]);
        // Beyond the mesh is fine: only the edges on the segment count.
        let all = edges_on_segment(&m, [[-1.0, 1.0], [9.0, 1.0]]).unwrap();
        assert_eq!(all.len(), 8);
    }

    #[test]
    fn a_line_through_elements_or_beside_the_mesh_is_a_fault() {
        let m = rectangle("r", [0.0, 0.0], [4.0, 2.0], 4, 2).unwrap();
        // Half-way up a row: through element 0's inside.
        assert_eq!(
            edges_on_segment(&m, [[0.0, 0.5], [4.0, 0.5]]),
            Err(LineFault::Crosses { element: 0 })
        );
        // A diagonal through corners still crosses the insides.
        assert_eq!(
            edges_on_segment(&m, [[0.0, 0.0], [2.0, 2.0]]),
            Err(LineFault::Crosses { element: 0 })
        );
        assert_eq!(
            edges_on_segment(&m, [[0.0, 5.0], [4.0, 5.0]]),
            Err(LineFault::NoEdges)
        );
        // Along the outer boundary: edges, no crossing.
        assert_eq!(
            edges_on_segment(&m, [[0.0, 0.0], [4.0, 0.0]])
                .unwrap()
                .len(),
            4
        );
    }
}
