//! Joining regions: merging coincident points, conformity check, global sets.

use std::collections::{BTreeMap, HashMap};

use super::{
    bounding_box, check_elements, distance, Mesh, MeshError, SetKind, GLOBAL_SET_NAMES, SIDE_NAMES,
};

/// Points of different parts closer than `MERGE_TOLERANCE` x (bounding-box diagonal of
/// the joined mesh) are merged into one point; the same distance decides whether a point
/// lies on an edge in the conformity check.
pub const MERGE_TOLERANCE: f64 = 1e-9;

/// Joins meshes (usually single regions from [`Region`](super::Region)) into one.
///
/// Points of a part that lie within the merge tolerance ([`MERGE_TOLERANCE`]) of a point
/// of an earlier part are merged with it. Sets of the parts are kept (ids renumbered);
/// the global sets ([`GLOBAL_SET_NAMES`]) are recomputed for the joined mesh. With a
/// single part this just adds the global sets and checks the elements.
///
/// # Errors
/// - [`MeshError::InvalidRegion`]: no parts, or two regions with the same name;
/// - [`MeshError::DuplicateSet`]: two parts define the same set name;
/// - [`MeshError::InvalidElement`]: a degenerate, inverted or non-convex element;
/// - [`MeshError::HangingNode`]: a point of one region lies inside a boundary edge of
///   another (the regions do not conform).
pub fn join(parts: Vec<Mesh>) -> Result<Mesh, MeshError> {
    if parts.is_empty() {
        return Err(MeshError::InvalidRegion {
            region: String::new(),
            message: "a mesh needs at least one region".into(),
        });
    }
    let all_points: Vec<[f64; 2]> = parts.iter().flat_map(|p| p.points.clone()).collect();
    let b = bounding_box(&all_points);
    let diag = (b[2] - b[0]).hypot(b[3] - b[1]);
    let tol = MERGE_TOLERANCE * diag;
    let single = parts.len() == 1;

    let mut out = Mesh::default();
    let mut grid = Grid::new(if diag > 0.0 {
        (diag * 1e-6).max(tol)
    } else {
        1.0
    });
    for mut part in parts {
        for sets in [&mut part.node_sets, &mut part.element_sets] {
            sets.retain(|k, _| !GLOBAL_SET_NAMES.contains(&k.as_str()));
        }
        part.edge_sets
            .retain(|k, _| !GLOBAL_SET_NAMES.contains(&k.as_str()));
        for name in &part.regions {
            if out.regions.contains(name) {
                return Err(MeshError::InvalidRegion {
                    region: name.clone(),
                    message: "two regions have this name".into(),
                });
            }
        }
        let first_new = out.points.len() as u32;
        let point_map: Vec<u32> = part
            .points
            .iter()
            .map(
                |&p| match grid.nearest_below(&out.points, p, tol, first_new) {
                    Some(id) => id,
                    None => {
                        let id = out.points.len() as u32;
                        out.points.push(p);
                        grid.insert(p, id);
                        id
                    }
                },
            )
            .collect();
        let el_offset = out.elements.len() as u32;
        let region_offset = out.regions.len() as u32;
        out.elements.extend(
            part.elements
                .iter()
                .map(|el| el.map(|p| point_map[p as usize])),
        );
        out.element_material.extend(&part.element_material);
        out.element_region
            .extend(part.element_region.iter().map(|r| r + region_offset));
        out.regions.extend(part.regions);
        for (name, ids) in part.node_sets {
            let mut ids: Vec<u32> = ids.iter().map(|&p| point_map[p as usize]).collect();
            ids.sort_unstable();
            ids.dedup();
            insert_new(&mut out.node_sets, SetKind::Node, name, ids)?;
        }
        for (name, edges) in part.edge_sets {
            let edges = edges.iter().map(|&(e, k)| (e + el_offset, k)).collect();
            insert_new(&mut out.edge_sets, SetKind::Edge, name, edges)?;
        }
        for (name, ids) in part.element_sets {
            let ids = ids.iter().map(|&e| e + el_offset).collect();
            insert_new(&mut out.element_sets, SetKind::Element, name, ids)?;
        }
    }
    check_elements(&out)?;
    if !single {
        check_conformity(&out, tol)?;
    }
    add_global_sets(&mut out);
    Ok(out)
}

fn insert_new<T>(
    sets: &mut BTreeMap<String, Vec<T>>,
    kind: SetKind,
    name: String,
    ids: Vec<T>,
) -> Result<(), MeshError> {
    if sets.contains_key(&name) {
        return Err(MeshError::DuplicateSet { kind, name });
    }
    sets.insert(name, ids);
    Ok(())
}

/// Edges `(element, k)` that belong to exactly one element, sorted.
pub(crate) fn boundary_edges(mesh: &Mesh) -> Vec<(u32, u8)> {
    let mut count: HashMap<(u32, u32), (u32, (u32, u8))> = HashMap::new();
    for e in 0..mesh.elements.len() as u32 {
        for k in 0..4u8 {
            let (a, b) = mesh.edge_points(e, k);
            let entry = count.entry((a.min(b), a.max(b))).or_insert((0, (e, k)));
            entry.0 += 1;
        }
    }
    let mut edges: Vec<(u32, u8)> = count
        .into_values()
        .filter(|&(n, _)| n == 1)
        .map(|(_, edge)| edge)
        .collect();
    edges.sort_unstable();
    edges
}

fn add_global_sets(mesh: &mut Mesh) {
    let boundary = boundary_edges(mesh);
    let mut boundary_nodes: Vec<u32> = boundary
        .iter()
        .flat_map(|&(e, k)| {
            let (a, b) = mesh.edge_points(e, k);
            [a, b]
        })
        .collect();
    boundary_nodes.sort_unstable();
    boundary_nodes.dedup();
    mesh.node_sets
        .insert("all".into(), (0..mesh.points.len() as u32).collect());
    mesh.node_sets.insert("boundary".into(), boundary_nodes);
    mesh.element_sets
        .insert("all".into(), (0..mesh.elements.len() as u32).collect());
    mesh.edge_sets.insert("boundary".into(), boundary);
    if let [region] = mesh.regions.as_slice() {
        for side in SIDE_NAMES {
            let prefixed = format!("{region}.{side}");
            if let Some(nodes) = mesh.node_sets.get(&prefixed).cloned() {
                mesh.node_sets.insert(side.into(), nodes);
            }
            if let Some(edges) = mesh.edge_sets.get(&prefixed).cloned() {
                mesh.edge_sets.insert(side.into(), edges);
            }
        }
    }
}

/// No point of one region may lie inside a boundary edge of another region.
fn check_conformity(mesh: &Mesh, tol: f64) -> Result<(), MeshError> {
    let n_regions = mesh.regions.len();
    let mut region_points: Vec<Vec<u32>> = vec![Vec::new(); n_regions];
    for (el, &r) in mesh.elements.iter().zip(&mesh.element_region) {
        region_points[r as usize].extend_from_slice(el);
    }
    for pts in &mut region_points {
        pts.sort_unstable();
        pts.dedup();
    }
    // Boundary edges (as point pairs) of each region, and the candidate points: every
    // point on a region side.
    let mut region_edges: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_regions];
    let mut candidates: Vec<u32> = Vec::new();
    let mut max_len: f64 = 0.0;
    for (r, name) in mesh.regions.iter().enumerate() {
        for side in SIDE_NAMES {
            let set = format!("{name}.{side}");
            if let Some(edges) = mesh.edge_sets.get(&set) {
                for &(e, k) in edges {
                    let (a, b) = mesh.edge_points(e, k);
                    max_len =
                        max_len.max(distance(mesh.points[a as usize], mesh.points[b as usize]));
                    region_edges[r].push((a, b));
                }
            }
            if let Some(nodes) = mesh.node_sets.get(&set) {
                candidates.extend_from_slice(nodes);
            }
        }
    }
    candidates.sort_unstable();
    candidates.dedup();
    if max_len <= 0.0 {
        return Ok(());
    }
    let mut grid = Grid::new(max_len);
    for &p in &candidates {
        grid.insert(mesh.points[p as usize], p);
    }
    for (r, edges) in region_edges.iter().enumerate() {
        for &(a, b) in edges {
            let (pa, pb) = (mesh.points[a as usize], mesh.points[b as usize]);
            let lo = [pa[0].min(pb[0]) - tol, pa[1].min(pb[1]) - tol];
            let hi = [pa[0].max(pb[0]) + tol, pa[1].max(pb[1]) + tol];
            for p in grid.in_box(lo, hi) {
                if p == a || p == b || region_points[r].binary_search(&p).is_ok() {
                    continue;
                }
                let q = mesh.points[p as usize];
                if inside_segment(q, pa, pb, tol) {
                    let owner = region_points
                        .iter()
                        .position(|pts| pts.binary_search(&p).is_ok())
                        .unwrap_or(r);
                    return Err(MeshError::HangingNode {
                        point: q,
                        point_region: mesh.regions[owner].clone(),
                        edge_region: mesh.regions[r].clone(),
                    });
                }
            }
        }
    }
    Ok(())
}

/// Whether `q` lies on segment `a`-`b` (within `tol`) but not at either end.
fn inside_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    if len2 == 0.0 {
        return false;
    }
    let t = ((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / len2;
    if t <= 0.0 || t >= 1.0 {
        return false;
    }
    let foot = [a[0] + t * d[0], a[1] + t * d[1]];
    distance(q, foot) <= tol && distance(q, a) > tol && distance(q, b) > tol
}

/// Uniform hash grid of point ids.
struct Grid {
    cell: f64,
    cells: HashMap<(i64, i64), Vec<u32>>,
}

impl Grid {
    fn new(cell: f64) -> Self {
        Grid {
            cell,
            cells: HashMap::new(),
        }
    }

    fn key(&self, p: [f64; 2]) -> (i64, i64) {
        (
            (p[0] / self.cell).floor() as i64,
            (p[1] / self.cell).floor() as i64,
        )
    }

    fn insert(&mut self, p: [f64; 2], id: u32) {
        let key = self.key(p);
        self.cells.entry(key).or_default().push(id);
    }

    /// Nearest stored point with id `< below` within `tol` of `p`.
    fn nearest_below(&self, points: &[[f64; 2]], p: [f64; 2], tol: f64, below: u32) -> Option<u32> {
        let (i, j) = self.key(p);
        let mut best: Option<(f64, u32)> = None;
        for di in -1..=1 {
            for dj in -1..=1 {
                for &id in self.cells.get(&(i + di, j + dj)).into_iter().flatten() {
                    let d = distance(points[id as usize], p);
                    if id < below && d <= tol && best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, id));
                    }
                }
            }
        }
        best.map(|(_, id)| id)
    }

    /// Ids in cells overlapping the box `lo`..`hi`.
    fn in_box(&self, lo: [f64; 2], hi: [f64; 2]) -> impl Iterator<Item = u32> + '_ {
        let (i0, j0) = self.key(lo);
        let (i1, j1) = self.key(hi);
        (i0..=i1)
            .flat_map(move |i| (j0..=j1).map(move |j| (i, j)))
            .flat_map(|key| self.cells.get(&key).into_iter().flatten().copied())
    }
}
