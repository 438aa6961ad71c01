//! Element validity: positive area and convexity.

use super::{polygon_area, ElementFault, Mesh, MeshError};

/// Relative tolerance for "zero" areas and corner cross products.
const ZERO_RELATIVE: f64 = 1e-12;

/// Checks every element: counter-clockwise (positive signed area) and strictly convex.
///
/// # Errors
/// [`MeshError::InvalidElement`] for the first bad element, with its id, region and corner
/// coordinates.
pub fn check_elements(mesh: &Mesh) -> Result<(), MeshError> {
    for (e, el) in mesh.elements.iter().enumerate() {
        let corners = el.map(|p| mesh.points[p as usize]);
        if let Some(fault) = element_fault(&corners) {
            let region = mesh
                .element_region
                .get(e)
                .and_then(|&r| mesh.regions.get(r as usize))
                .cloned()
                .unwrap_or_default();
            return Err(MeshError::InvalidElement {
                element: e as u32,
                region,
                corners,
                fault,
            });
        }
    }
    Ok(())
}

/// What is wrong with a quadrilateral, if anything.
pub(crate) fn element_fault(c: &[[f64; 2]; 4]) -> Option<ElementFault> {
    let edges: Vec<[f64; 2]> = (0..4)
        .map(|k| [c[(k + 1) % 4][0] - c[k][0], c[(k + 1) % 4][1] - c[k][1]])
        .collect();
    let lengths: Vec<f64> = edges.iter().map(|d| d[0].hypot(d[1])).collect();
    let scale = lengths.iter().cloned().fold(0.0, f64::max);
    if !scale.is_finite() || c.iter().flatten().any(|v| !v.is_finite()) {
        return Some(ElementFault::Degenerate);
    }
    let area = polygon_area(c);
    let tiny = ZERO_RELATIVE * scale * scale;
    if area.abs() <= tiny || lengths.iter().any(|&l| l <= ZERO_RELATIVE * scale) {
        return Some(ElementFault::Degenerate);
    }
    if area < 0.0 {
        return Some(ElementFault::Inverted);
    }
    for k in 0..4 {
        let a = edges[k];
        let b = edges[(k + 1) % 4];
        if a[0] * b[1] - a[1] * b[0] <= tiny {
            return Some(ElementFault::NonConvex);
        }
    }
    None
}
