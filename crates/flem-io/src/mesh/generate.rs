//! Structured generators: rectangles, mapped four-sided regions (straight or circular
//! sides) and ring sectors, with uniform or graded divisions.

use std::collections::BTreeMap;

use super::grading::{check_ratio, graded};
use super::shape::Mapping;
use super::{join, Mesh, MeshError, Shape, GLOBAL_SET_NAMES, SIDE_NAMES};

/// Points and edges `(element, k)` along one side of a region.
type Side = (Vec<u32>, Vec<(u32, u8)>);

/// One structured block of the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Name; prefixes the region's automatic sets (`<name>.left`, ...). Must be non-empty,
    /// without `.`, and not one of [`GLOBAL_SET_NAMES`].
    pub name: String,
    /// Geometry.
    pub shape: Shape,
    /// `[nx, ny]`: divisions along side 0 -> 1 and along side 1 -> 2, both >= 1.
    pub divisions: [u32; 2],
    /// `[rx, ry]`: growth of the element size from one division to the next along side
    /// 0 -> 1 and along side 1 -> 2 (FLAC's `ratio`); `[1.0, 1.0]` for uniform
    /// divisions. Positive.
    pub ratio: [f64; 2],
    /// Material index written to [`Mesh::element_material`].
    pub material: u32,
}

impl Region {
    /// Meshes this region alone (with the global sets of a single-region mesh).
    ///
    /// # Errors
    /// [`MeshError::InvalidRegion`] for a bad description, [`MeshError::InvalidElement`]
    /// if the mapping produces a bad element.
    pub fn mesh(&self) -> Result<Mesh, MeshError> {
        join(vec![self.part()?])
    }

    /// The region's mesh with only its own (prefixed) sets.
    pub(crate) fn part(&self) -> Result<Mesh, MeshError> {
        let mapping = self.validate()?;
        let [nx, ny] = self.divisions;
        let (xis, etas) = (graded(nx, self.ratio[0]), graded(ny, self.ratio[1]));
        let mut points = Vec::with_capacity(xis.len() * etas.len());
        for &eta in &etas {
            for &xi in &xis {
                points.push(mapping.point(xi, eta));
            }
        }
        let pid = |i: u32, j: u32| j * (nx + 1) + i;
        let eid = |i: u32, j: u32| j * nx + i;
        let mut elements = Vec::with_capacity(nx as usize * ny as usize);
        for j in 0..ny {
            for i in 0..nx {
                elements.push([pid(i, j), pid(i + 1, j), pid(i + 1, j + 1), pid(i, j + 1)]);
            }
        }
        // Per side k: (points along the side, edges (element, k) along the side).
        let sides: [Side; 4] = [
            (
                (0..=nx).map(|i| pid(i, 0)).collect(),
                (0..nx).map(|i| (eid(i, 0), 0)).collect(),
            ),
            (
                (0..=ny).map(|j| pid(nx, j)).collect(),
                (0..ny).map(|j| (eid(nx - 1, j), 1)).collect(),
            ),
            (
                (0..=nx).map(|i| pid(i, ny)).collect(),
                (0..nx).map(|i| (eid(i, ny - 1), 2)).collect(),
            ),
            (
                (0..=ny).map(|j| pid(0, j)).collect(),
                (0..ny).map(|j| (eid(0, j), 3)).collect(),
            ),
        ];
        let mut node_sets = BTreeMap::new();
        let mut edge_sets = BTreeMap::new();
        let aliases = self.shape.side_aliases();
        for (k, (mut nodes, mut edges)) in sides.into_iter().enumerate() {
            nodes.sort_unstable();
            edges.sort_unstable();
            if let Some(alias) = aliases {
                let set = format!("{}.{}", self.name, alias[k]);
                node_sets.insert(set.clone(), nodes.clone());
                edge_sets.insert(set, edges.clone());
            }
            let set = format!("{}.{}", self.name, SIDE_NAMES[k]);
            node_sets.insert(set.clone(), nodes);
            edge_sets.insert(set, edges);
        }
        let n_el = elements.len();
        let mut element_sets = BTreeMap::new();
        element_sets.insert(self.name.clone(), (0..n_el as u32).collect());
        Ok(Mesh {
            points,
            elements,
            element_material: vec![self.material; n_el],
            element_region: vec![0; n_el],
            regions: vec![self.name.clone()],
            node_sets,
            edge_sets,
            element_sets,
        })
    }

    /// Checks the description and returns the shape's map from the unit square.
    fn validate(&self) -> Result<Mapping, MeshError> {
        let fail = |message: String| {
            Err(MeshError::InvalidRegion {
                region: self.name.clone(),
                message,
            })
        };
        if self.name.is_empty() || self.name.contains('.') {
            return fail("a region name must be non-empty and must not contain `.`".into());
        }
        if GLOBAL_SET_NAMES.contains(&self.name.as_str()) {
            return fail(format!(
                "`{}` is reserved for a global set (reserved: {})",
                self.name,
                GLOBAL_SET_NAMES.join(", ")
            ));
        }
        let [nx, ny] = self.divisions;
        if nx == 0 || ny == 0 {
            return fail(format!("divisions must be at least 1, got [{nx}, {ny}]"));
        }
        for (d, n) in [nx, ny].into_iter().enumerate() {
            if let Err(why) = check_ratio(n, self.ratio[d]) {
                return fail(format!("ratio[{d}]: {why}"));
            }
        }
        let points = (nx as u64 + 1) * (ny as u64 + 1);
        if points > u32::MAX as u64 / 4 {
            return fail(format!("divisions [{nx}, {ny}] give too many points"));
        }
        if let Shape::Rectangle { size, .. } = self.shape {
            if !(size[0] > 0.0 && size[1] > 0.0) {
                return fail(format!(
                    "size must be positive, got [{}, {}]",
                    size[0], size[1]
                ));
            }
        }
        let mapping = match self.shape.mapping() {
            Ok(m) => m,
            Err(why) => return fail(why),
        };
        let corners = self.shape.corners();
        if corners.iter().flatten().any(|v| !v.is_finite()) {
            return fail("coordinates must be finite".into());
        }
        let area = self.shape.signed_area();
        if area <= 0.0 {
            return fail(format!(
                "corners have signed area {area} <= 0: list them counter-clockwise and \
                 make sure they are distinct"
            ));
        }
        Ok(mapping)
    }
}

/// Meshes a rectangle as a single-region mesh (material 0).
///
/// # Errors
/// See [`Region::mesh`].
pub fn rectangle(
    name: &str,
    origin: [f64; 2],
    size: [f64; 2],
    nx: u32,
    ny: u32,
) -> Result<Mesh, MeshError> {
    Region {
        name: name.to_owned(),
        shape: Shape::Rectangle { origin, size },
        divisions: [nx, ny],
        ratio: [1.0, 1.0],
        material: 0,
    }
    .mesh()
}

/// Meshes a four-sided region (corners counter-clockwise) as a single-region mesh
/// (material 0): `nx` divisions along corner 0 -> 1, `ny` along corner 1 -> 2.
///
/// # Errors
/// See [`Region::mesh`].
pub fn quad(name: &str, corners: [[f64; 2]; 4], nx: u32, ny: u32) -> Result<Mesh, MeshError> {
    Region {
        name: name.to_owned(),
        shape: Shape::Quad { corners },
        divisions: [nx, ny],
        ratio: [1.0, 1.0],
        material: 0,
    }
    .mesh()
}

/// Meshes every region and joins them (see [`join`]).
///
/// # Errors
/// Bad regions or elements, duplicate region names, non-conforming regions.
pub fn generate(regions: &[Region]) -> Result<Mesh, MeshError> {
    let parts = regions
        .iter()
        .map(Region::part)
        .collect::<Result<Vec<_>, _>>()?;
    join(parts)
}
