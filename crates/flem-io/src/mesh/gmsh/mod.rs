//! Gmsh `.msh` version 4.1 input (ASCII and binary).
//!
//! [`read_gmsh`] / [`parse_gmsh`] turn a 2D mesh made by Gmsh into a [`Mesh`]:
//!
//! - **elements**: the 4-node quadrilaterals (type 3) of the surfaces, in file order. A
//!   recombined mesh is needed (`Mesh.RecombineAll = 1`); triangles, second-order and 3D
//!   elements are errors that name the element and say which Gmsh option fixes them.
//! - **points**: the nodes used by the quadrilaterals, in increasing node tag order
//!   ([`GmshMesh::node_tags`] maps back). The mesh must lie in the xy plane (z = 0).
//! - **orientation**: a quadrilateral whose nodes run clockwise (Gmsh writes them so on a
//!   surface whose normal points to -z) is reordered to counter-clockwise (corners
//!   `[a, d, c, b]`, the first corner kept) and listed in [`GmshMesh::reordered`]; this
//!   changes nothing physical. An element that is degenerate (a repeated node, zero area)
//!   or not convex is an error naming its element tag and entity.
//! - **named sets** from the physical groups, named by `$PhysicalNames` (a group without
//!   a name is called `point:<tag>`, `curve:<tag>` or `surface:<tag>`):
//!
//! | physical group | node set | edge set | element set |
//! |---|---|---|---|
//! | point (dim 0) | its node | | |
//! | curve (dim 1) | the nodes of its line elements | the quadrilateral edges along its line elements | |
//! | surface (dim 2) | | | its quadrilaterals |
//!
//!   plus the automatic sets of every mesh: node sets `all` and `boundary`, edge set
//!   `boundary`, element set `all` (a physical group may not reuse these names for the
//!   same kind of set). Groups of the same kind and name are united. An edge set of a
//!   curve inside the mesh holds the edges of the elements on both sides.
//! - **regions**: one per physical surface ([`Mesh::regions`]); an element in several
//!   physical surfaces belongs to the one with the smallest tag, an element in none to
//!   a region named after its entity, `surface:<entity tag>`. Materials are all 0: the
//!   scenario assigns them (`[mesh] material`, `[[mesh.surface]]`).
//!
//! # Why a reader of our own
//!
//! The `mshio` crate parses MSH 4.1 but ignores `$PhysicalNames`, which is exactly what
//! a scenario needs to name its boundaries, and it depends on `lexical-core` < 1.0, which
//! has a soundness advisory (RUSTSEC-2023-0086). The part of the format flem needs (four
//! sections, three element types) is small, so it is read here with no dependency,
//! treating every count and tag as untrusted: a corrupt or truncated file is an error,
//! never a panic or a huge allocation.

mod read;

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};

use super::check::element_fault;
use super::merge::boundary_edges;
use super::{bounding_box, polygon_area, ElementFault, Mesh};
use read::{entity_word, EntityKey};

/// Names of the automatic sets of a mesh read from a file (node sets `all` and
/// `boundary`, edge set `boundary`, element set `all`).
pub const GMSH_AUTOMATIC_SETS: [&str; 2] = ["all", "boundary"];

/// A mesh read from a `.msh` file, with what is needed to refer back to the file.
#[derive(Debug, Clone, PartialEq)]
pub struct GmshMesh {
    /// The mesh (materials all 0).
    pub mesh: Mesh,
    /// Gmsh node tag of each mesh point.
    pub node_tags: Vec<u64>,
    /// Gmsh element tag of each mesh element.
    pub element_tags: Vec<u64>,
    /// Tags of the elements whose clockwise node order was reversed.
    pub reordered: Vec<u64>,
    /// The physical groups: dimension, tag and set name, sorted by dimension and tag.
    pub physical_groups: Vec<PhysicalGroup>,
    /// Whether the file was binary.
    pub binary: bool,
}

/// A physical group of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhysicalGroup {
    /// 0 point, 1 curve, 2 surface.
    pub dim: i32,
    /// Physical tag.
    pub tag: i32,
    /// Name (from `$PhysicalNames`, or `curve:<tag>` etc.).
    pub name: String,
}

impl GmshMesh {
    /// Names of the physical surfaces (the element sets a scenario can give a material).
    pub fn surface_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self
            .physical_groups
            .iter()
            .filter(|g| g.dim == 2)
            .map(|g| g.name.as_str())
            .collect();
        names.dedup();
        names
    }
}

/// A problem with a `.msh` file: where it is, what is wrong and how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct GmshError {
    /// The mesh file.
    pub file: PathBuf,
    /// `line N` (ASCII) or `byte N` (binary) when the problem has a place in the file.
    pub location: Option<String>,
    /// What is wrong, naming element, node, entity and physical tags.
    pub message: String,
    /// How to fix it.
    pub help: Option<String>,
}

impl GmshError {
    fn new(file: &Path, message: impl Into<String>) -> Self {
        GmshError {
            file: file.to_path_buf(),
            location: None,
            message: message.into(),
            help: None,
        }
    }

    fn at(mut self, location: String) -> Self {
        self.location = Some(location);
        self
    }

    fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// `file[:location]: message`, without the help.
    pub fn headline(&self) -> String {
        match &self.location {
            Some(l) => format!("{}: {l}: {}", self.file.display(), self.message),
            None => format!("{}: {}", self.file.display(), self.message),
        }
    }
}

impl fmt::Display for GmshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.headline())?;
        if let Some(h) = &self.help {
            write!(f, "\n  help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for GmshError {}

/// Reads the `.msh` file at `path` (see the [module docs](self)).
///
/// # Errors
/// The file cannot be read, or any [`parse_gmsh`] error.
pub fn read_gmsh(path: &Path) -> Result<GmshMesh, GmshError> {
    let bytes = std::fs::read(path)
        .map_err(|e| GmshError::new(path, format!("cannot read the mesh file: {e}")))?;
    parse_gmsh(&bytes, path)
}

/// Parses the bytes of a `.msh` 4.1 file; `path` is used in messages.
///
/// # Errors
/// A [`GmshError`] for a version other than 4.1, a truncated or malformed file, an
/// element type other than quadrilaterals, lines and points, a node missing from
/// `$Nodes`, a degenerate or non-convex element, a node off the xy plane, or a physical
/// group whose name clashes with an automatic set.
pub fn parse_gmsh(bytes: &[u8], path: &Path) -> Result<GmshMesh, GmshError> {
    let raw = read::parse(bytes, path)?;
    let fail = |message: String| GmshError::new(path, message);
    for (has, section) in [
        (raw.has_entities, "$Entities"),
        (raw.has_nodes, "$Nodes"),
        (raw.has_elements, "$Elements"),
    ] {
        if !has {
            return Err(fail(format!("the file has no {section} section"))
                .help("export a complete mesh from Gmsh: gmsh -2 -format msh41 FILE.geo"));
        }
    }
    let mut coords: HashMap<u64, [f64; 3]> = HashMap::with_capacity(raw.nodes.len());
    for &(tag, x) in &raw.nodes {
        if coords.insert(tag, x).is_some() {
            return Err(fail(format!("node {tag} is defined twice in $Nodes")));
        }
    }
    let physical = |entity: &EntityKey| -> &[i32] {
        raw.entities.get(entity).map(Vec::as_slice).unwrap_or(&[])
    };

    // Quadrilaterals and the points they use.
    let quads: Vec<(&read::Block, usize)> = raw
        .blocks
        .iter()
        .filter(|b| b.kind == 3)
        .flat_map(|b| (0..b.tags.len()).map(move |i| (b, i)))
        .collect();
    if quads.is_empty() {
        return Err(
            fail("the file has no quadrilateral elements (type 3)".into()).help(
                "mesh the surfaces (gmsh -2) with Mesh.RecombineAll = 1; when physical groups are \
             defined Gmsh saves only their elements, so put the surfaces in a physical surface",
            ),
        );
    }
    if quads.len() > (u32::MAX / 4) as usize {
        return Err(fail(format!("{} elements are too many", quads.len())));
    }
    let mut used: Vec<u64> = Vec::with_capacity(quads.len() * 2);
    for &(b, i) in &quads {
        let nodes = &b.nodes[4 * i..4 * i + 4];
        for (k, &n) in nodes.iter().enumerate() {
            if !coords.contains_key(&n) {
                return Err(fail(format!(
                    "element {} (surface {}) refers to node {n}, which is not in $Nodes",
                    b.tags[i], b.entity.1
                )));
            }
            if nodes[..k].contains(&n) {
                return Err(fail(format!(
                    "element {} (surface {}) is degenerate: it uses node {n} twice (nodes {:?})",
                    b.tags[i], b.entity.1, nodes
                ))
                .help("remesh: a quadrilateral needs four distinct corners"));
            }
        }
        used.extend_from_slice(nodes);
    }
    used.sort_unstable();
    used.dedup();
    let point_of: HashMap<u64, u32> = used
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, i as u32))
        .collect();
    let points3: Vec<[f64; 3]> = used.iter().map(|t| coords[t]).collect();
    for (&tag, x) in used.iter().zip(&points3) {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(fail(format!(
                "node {tag} has a non-finite coordinate ({}, {}, {})",
                x[0], x[1], x[2]
            )));
        }
    }
    let points: Vec<[f64; 2]> = points3.iter().map(|x| [x[0], x[1]]).collect();
    let bb = bounding_box(&points);
    let extent = (bb[2] - bb[0]).hypot(bb[3] - bb[1]).max(f64::MIN_POSITIVE);
    if let Some((tag, x)) = used
        .iter()
        .zip(&points3)
        .find(|(_, x)| x[2].abs() > 1e-9 * extent)
    {
        return Err(fail(format!(
            "node {tag} has z = {} (at x = {}, y = {}): flem is two-dimensional and needs \
             a mesh in the xy plane (z = 0)",
            x[2], x[0], x[1]
        ))
        .help("draw the geometry in the xy plane"));
    }

    let mut elements = Vec::with_capacity(quads.len());
    let mut element_tags = Vec::with_capacity(quads.len());
    let mut reordered = Vec::new();
    for &(b, i) in &quads {
        let tag = b.tags[i];
        let n = &b.nodes[4 * i..4 * i + 4];
        let mut el = [0u32; 4];
        for k in 0..4 {
            el[k] = point_of[&n[k]];
        }
        let corners = el.map(|p| points[p as usize]);
        if polygon_area(&corners) < 0.0 {
            el = [el[0], el[3], el[2], el[1]];
            reordered.push(tag);
        }
        let corners = el.map(|p| points[p as usize]);
        if let Some(fault) = element_fault(&corners) {
            let what = match fault {
                ElementFault::NonConvex => "not convex",
                _ => "degenerate (zero area)",
            };
            let shown: Vec<String> = corners
                .iter()
                .map(|c| format!("({}, {})", c[0], c[1]))
                .collect();
            return Err(fail(format!(
                "element {tag} (surface {}) is {what}: nodes {:?} at {}",
                b.entity.1,
                n,
                shown.join(", ")
            ))
            .help(
                "remesh with better-shaped elements (check the transfinite corners and \
                   the recombination)",
            ));
        }
        elements.push(el);
        element_tags.push(tag);
    }

    // Physical groups: names, regions, sets.
    let mut groups: BTreeMap<EntityKey, String> = BTreeMap::new();
    for (&(dim, tag), name) in &raw.names {
        groups.insert((dim, tag), name.clone());
    }
    for (&(dim, _), tags) in &raw.entities {
        for &t in tags {
            groups
                .entry((dim, t))
                .or_insert_with(|| format!("{}:{t}", entity_word(dim)));
        }
    }
    let physical_groups: Vec<PhysicalGroup> = groups
        .iter()
        .filter(|((dim, _), _)| (0..=2).contains(dim))
        .map(|(&(dim, tag), name)| PhysicalGroup {
            dim,
            tag,
            name: name.clone(),
        })
        .collect();
    let mut node_sets: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    let mut edge_sets: BTreeMap<String, Vec<(u32, u8)>> = BTreeMap::new();
    let mut element_sets: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for g in &physical_groups {
        if GMSH_AUTOMATIC_SETS.contains(&g.name.as_str()) {
            return Err(fail(format!(
                "physical {} `{}` (tag {}) has the name of an automatic set of the mesh ({})",
                entity_word(g.dim),
                g.name,
                g.tag,
                GMSH_AUTOMATIC_SETS.join(", ")
            ))
            .help("rename the physical group in the .geo file"));
        }
        match g.dim {
            0 => node_sets.entry(g.name.clone()).or_default(),
            1 => {
                edge_sets.entry(g.name.clone()).or_default();
                node_sets.entry(g.name.clone()).or_default()
            }
            _ => element_sets.entry(g.name.clone()).or_default(),
        };
    }
    let name_of = |dim: i32, tag: i32| groups.get(&(dim, tag)).cloned().unwrap_or_default();

    let mut regions: Vec<String> = Vec::new();
    let mut element_region = Vec::with_capacity(quads.len());
    for (e, &(b, _)) in quads.iter().enumerate() {
        let tags = physical(&b.entity);
        let region = match tags.iter().min() {
            Some(&t) => name_of(2, t),
            None => format!("surface:{}", b.entity.1),
        };
        let r = match regions.iter().position(|n| *n == region) {
            Some(r) => r,
            None => {
                regions.push(region);
                regions.len() - 1
            }
        };
        element_region.push(r as u32);
        for &t in tags {
            if let Some(set) = element_sets.get_mut(&name_of(2, t)) {
                set.push(e as u32);
            }
        }
    }

    let mut edge_of: HashMap<(u32, u32), Vec<(u32, u8)>> = HashMap::new();
    for (e, el) in elements.iter().enumerate() {
        for k in 0..4u8 {
            let (a, b) = (el[k as usize], el[(k as usize + 1) % 4]);
            edge_of
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push((e as u32, k));
        }
    }
    let to_point = |node: u64, what: String| {
        point_of.get(&node).copied().ok_or_else(|| {
            fail(format!(
                "{what} has node {node}, which is not a corner of any quadrilateral"
            ))
            .help(
                "put only curves and points of the meshed surfaces in physical groups (and \
                 mesh those surfaces)",
            )
        })
    };
    let mut points_with_elements: Vec<i32> = Vec::new();
    for b in raw.blocks.iter().filter(|b| b.kind != 3) {
        let tags = physical(&b.entity);
        if tags.is_empty() {
            continue;
        }
        let dim = b.entity.0;
        let per = if b.kind == 1 { 2 } else { 1 };
        if b.kind == 15 {
            points_with_elements.push(b.entity.1);
        }
        for (i, &etag) in b.tags.iter().enumerate() {
            let n = &b.nodes[per * i..per * i + per];
            let what = || format!("element {etag} ({} {})", entity_word(dim), b.entity.1);
            let ids = n
                .iter()
                .map(|&node| to_point(node, what()))
                .collect::<Result<Vec<u32>, _>>()?;
            let edges = if b.kind == 1 {
                let key = (ids[0].min(ids[1]), ids[0].max(ids[1]));
                match edge_of.get(&key) {
                    Some(edges) => edges.clone(),
                    None => {
                        return Err(fail(format!(
                            "line {} on curve {} joins nodes {} and {}, which are not the \
                             ends of a quadrilateral edge",
                            etag, b.entity.1, n[0], n[1]
                        ))
                        .help("the curve's mesh must match the surface mesh (remesh)"));
                    }
                }
            } else {
                Vec::new()
            };
            for &t in tags {
                let name = name_of(dim, t);
                if dim <= 1 {
                    if let Some(set) = node_sets.get_mut(&name) {
                        set.extend_from_slice(&ids);
                    }
                }
                if dim == 1 {
                    if let Some(set) = edge_sets.get_mut(&name) {
                        set.extend_from_slice(&edges);
                    }
                }
            }
        }
    }
    // Physical points whose point elements were not saved: the nodes on the point.
    for (&(dim, tag), tags) in &raw.entities {
        if dim != 0 || tags.is_empty() || points_with_elements.contains(&tag) {
            continue;
        }
        for &node in raw.point_nodes.get(&tag).map(Vec::as_slice).unwrap_or(&[]) {
            let id = to_point(node, format!("point {tag}"))?;
            for &t in tags {
                if let Some(set) = node_sets.get_mut(&name_of(0, t)) {
                    set.push(id);
                }
            }
        }
    }
    for set in node_sets.values_mut().chain(element_sets.values_mut()) {
        set.sort_unstable();
        set.dedup();
    }
    for set in edge_sets.values_mut() {
        set.sort_unstable();
        set.dedup();
    }

    let n_el = elements.len();
    let mut mesh = Mesh {
        points,
        elements,
        element_material: vec![0; n_el],
        element_region,
        regions,
        node_sets,
        edge_sets,
        element_sets,
    };
    let boundary = boundary_edges(&mesh);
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
    mesh.edge_sets.insert("boundary".into(), boundary);
    mesh.element_sets
        .insert("all".into(), (0..n_el as u32).collect());
    Ok(GmshMesh {
        mesh,
        node_tags: used,
        element_tags,
        reordered,
        physical_groups,
        binary: raw.binary,
    })
}

#[cfg(test)]
mod tests;
