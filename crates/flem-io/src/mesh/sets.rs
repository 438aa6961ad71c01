//! User-defined sets: selection by box, nearest point, union and intersection.

use std::collections::BTreeMap;

use super::merge::boundary_edges;
use super::{distance, Mesh, MeshError, SetKind};

/// Boxes are inclusive, grown on every side by `BOX_TOLERANCE` x (mesh bounding-box
/// diagonal), so a box drawn exactly on a row of points selects it.
pub const BOX_TOLERANCE: f64 = 1e-6;

/// How to select a node set.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeSelector {
    /// Points inside `[xmin, ymin, xmax, ymax]` (inclusive, see [`BOX_TOLERANCE`]).
    Box([f64; 4]),
    /// The single point nearest to `[x, y]`; it must be closer than half the smallest
    /// element edge of the mesh.
    Point([f64; 2]),
    /// Union of existing node sets.
    Union(Vec<String>),
}

/// How to select an edge set.
#[derive(Debug, Clone, PartialEq)]
pub enum EdgeSelector {
    /// Edges of the global boundary with both end points inside `[xmin, ymin, xmax, ymax]`.
    Box([f64; 4]),
    /// Union of existing edge sets.
    Union(Vec<String>),
}

/// How to select an element set.
#[derive(Debug, Clone, PartialEq)]
pub enum ElementSelector {
    /// Elements whose centroid is inside `[xmin, ymin, xmax, ymax]`.
    Box([f64; 4]),
    /// Union of existing element sets.
    Union(Vec<String>),
}

impl Mesh {
    /// Evaluates a node selection, optionally intersected with the existing node set
    /// `within` (for [`NodeSelector::Point`]: the nearest point *of* that set).
    ///
    /// # Errors
    /// Unknown sets, an invalid box, a point off the mesh, or an empty result (the
    /// message names `name` and gives the mesh bounding box).
    pub fn select_nodes(
        &self,
        name: &str,
        selector: &NodeSelector,
        within: Option<&str>,
    ) -> Result<Vec<u32>, MeshError> {
        let kind = SetKind::Node;
        let within = lookup_within(&self.node_sets, kind, within)?;
        let keep = |p: &u32| within.is_none_or(|w| w.binary_search(p).is_ok());
        let (ids, what) = match selector {
            NodeSelector::Box(b) => {
                let inside = self.box_test(kind, name, b)?;
                let ids: Vec<u32> = (0..self.points.len() as u32)
                    .filter(|&p| inside(self.points[p as usize]) && keep(&p))
                    .collect();
                (
                    ids,
                    format!("the box {} contains no mesh point", fmt_box(b)),
                )
            }
            NodeSelector::Point(q) => {
                let nearest = (0..self.points.len() as u32)
                    .filter(keep)
                    .map(|p| (distance(self.points[p as usize], *q), p))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let Some((d, p)) = nearest else {
                    return Err(self.empty(kind, name, "there is no point to choose from"));
                };
                let tolerance = 0.5 * self.min_edge_length();
                if d.is_nan() || d > tolerance {
                    return Err(MeshError::PointTooFar {
                        name: name.to_owned(),
                        point: *q,
                        nearest: self.points[p as usize],
                        distance: d,
                        tolerance,
                        bbox: self.bounding_box(),
                    });
                }
                (vec![p], String::new())
            }
            NodeSelector::Union(names) => {
                let ids = union(&self.node_sets, kind, names)?
                    .into_iter()
                    .filter(keep)
                    .collect();
                (ids, format!("the union of {} is empty", fmt_names(names)))
            }
        };
        self.non_empty(kind, name, ids, what, within.is_some())
    }

    /// Evaluates an edge selection, optionally intersected with the edge set `within`.
    ///
    /// # Errors
    /// As [`Mesh::select_nodes`].
    pub fn select_edges(
        &self,
        name: &str,
        selector: &EdgeSelector,
        within: Option<&str>,
    ) -> Result<Vec<(u32, u8)>, MeshError> {
        let kind = SetKind::Edge;
        let within = lookup_within(&self.edge_sets, kind, within)?;
        let keep = |edge: &(u32, u8)| within.is_none_or(|w| w.binary_search(edge).is_ok());
        let (ids, what) = match selector {
            EdgeSelector::Box(b) => {
                let inside = self.box_test(kind, name, b)?;
                let computed;
                let boundary = match self.edge_sets.get("boundary") {
                    Some(edges) => edges,
                    None => {
                        computed = boundary_edges(self);
                        &computed
                    }
                };
                let ids: Vec<(u32, u8)> = boundary
                    .iter()
                    .copied()
                    .filter(|&(e, k)| {
                        let (p, q) = self.edge_points(e, k);
                        inside(self.points[p as usize]) && inside(self.points[q as usize])
                    })
                    .filter(keep)
                    .collect();
                let what = format!(
                    "no edge of the mesh boundary has both end points in the box {}",
                    fmt_box(b)
                );
                (ids, what)
            }
            EdgeSelector::Union(names) => {
                let ids = union(&self.edge_sets, kind, names)?
                    .into_iter()
                    .filter(keep)
                    .collect();
                (ids, format!("the union of {} is empty", fmt_names(names)))
            }
        };
        self.non_empty(kind, name, ids, what, within.is_some())
    }

    /// Evaluates an element selection, optionally intersected with the element set
    /// `within`.
    ///
    /// # Errors
    /// As [`Mesh::select_nodes`].
    pub fn select_elements(
        &self,
        name: &str,
        selector: &ElementSelector,
        within: Option<&str>,
    ) -> Result<Vec<u32>, MeshError> {
        let kind = SetKind::Element;
        let within = lookup_within(&self.element_sets, kind, within)?;
        let keep = |e: &u32| within.is_none_or(|w| w.binary_search(e).is_ok());
        let (ids, what) = match selector {
            ElementSelector::Box(b) => {
                let inside = self.box_test(kind, name, b)?;
                let ids: Vec<u32> = (0..self.elements.len() as u32)
                    .filter(|&e| inside(self.element_centroid(e)) && keep(&e))
                    .collect();
                let what = format!("no element centroid lies in the box {}", fmt_box(b));
                (ids, what)
            }
            ElementSelector::Union(names) => {
                let ids = union(&self.element_sets, kind, names)?
                    .into_iter()
                    .filter(keep)
                    .collect();
                (ids, format!("the union of {} is empty", fmt_names(names)))
            }
        };
        self.non_empty(kind, name, ids, what, within.is_some())
    }

    /// Selects ([`Mesh::select_nodes`]) and stores a new node set.
    ///
    /// # Errors
    /// [`MeshError::DuplicateSet`] if the name is taken, or any selection error.
    pub fn add_node_set(
        &mut self,
        name: &str,
        selector: &NodeSelector,
        within: Option<&str>,
    ) -> Result<(), MeshError> {
        check_free(&self.node_sets, SetKind::Node, name)?;
        let ids = self.select_nodes(name, selector, within)?;
        self.node_sets.insert(name.to_owned(), ids);
        Ok(())
    }

    /// Selects ([`Mesh::select_edges`]) and stores a new edge set.
    ///
    /// # Errors
    /// [`MeshError::DuplicateSet`] if the name is taken, or any selection error.
    pub fn add_edge_set(
        &mut self,
        name: &str,
        selector: &EdgeSelector,
        within: Option<&str>,
    ) -> Result<(), MeshError> {
        check_free(&self.edge_sets, SetKind::Edge, name)?;
        let ids = self.select_edges(name, selector, within)?;
        self.edge_sets.insert(name.to_owned(), ids);
        Ok(())
    }

    /// Selects ([`Mesh::select_elements`]) and stores a new element set.
    ///
    /// # Errors
    /// [`MeshError::DuplicateSet`] if the name is taken, or any selection error.
    pub fn add_element_set(
        &mut self,
        name: &str,
        selector: &ElementSelector,
        within: Option<&str>,
    ) -> Result<(), MeshError> {
        check_free(&self.element_sets, SetKind::Element, name)?;
        let ids = self.select_elements(name, selector, within)?;
        self.element_sets.insert(name.to_owned(), ids);
        Ok(())
    }

    /// An inclusion test for box `b` (validated), grown by the box tolerance.
    fn box_test(
        &self,
        kind: SetKind,
        name: &str,
        b: &[f64; 4],
    ) -> Result<impl Fn([f64; 2]) -> bool, MeshError> {
        if b.iter().any(|v| !v.is_finite()) || b[0] > b[2] || b[1] > b[3] {
            return Err(MeshError::InvalidBox {
                kind,
                name: name.to_owned(),
                bbox: *b,
            });
        }
        let t = BOX_TOLERANCE * self.diagonal();
        let b = [b[0] - t, b[1] - t, b[2] + t, b[3] + t];
        Ok(move |p: [f64; 2]| p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3])
    }

    fn empty(&self, kind: SetKind, name: &str, reason: &str) -> MeshError {
        MeshError::EmptySet {
            kind,
            name: name.to_owned(),
            reason: reason.to_owned(),
            bbox: self.bounding_box(),
        }
    }

    fn non_empty<T>(
        &self,
        kind: SetKind,
        name: &str,
        ids: Vec<T>,
        what: String,
        within: bool,
    ) -> Result<Vec<T>, MeshError> {
        if ids.is_empty() {
            let reason = if within {
                format!("{what} (after intersecting with `within`)")
            } else {
                what
            };
            return Err(self.empty(kind, name, &reason));
        }
        Ok(ids)
    }
}

fn lookup_within<'a, T>(
    sets: &'a BTreeMap<String, Vec<T>>,
    kind: SetKind,
    within: Option<&str>,
) -> Result<Option<&'a [T]>, MeshError> {
    within
        .map(|w| {
            sets.get(w)
                .map(Vec::as_slice)
                .ok_or_else(|| MeshError::UnknownSet {
                    kind,
                    name: w.to_owned(),
                })
        })
        .transpose()
}

fn union<T: Ord + Copy>(
    sets: &BTreeMap<String, Vec<T>>,
    kind: SetKind,
    names: &[String],
) -> Result<Vec<T>, MeshError> {
    let mut ids = Vec::new();
    for n in names {
        let set = sets.get(n).ok_or_else(|| MeshError::UnknownSet {
            kind,
            name: n.clone(),
        })?;
        ids.extend_from_slice(set);
    }
    ids.sort_unstable();
    ids.dedup();
    Ok(ids)
}

fn check_free<T>(
    sets: &BTreeMap<String, Vec<T>>,
    kind: SetKind,
    name: &str,
) -> Result<(), MeshError> {
    if sets.contains_key(name) {
        return Err(MeshError::DuplicateSet {
            kind,
            name: name.to_owned(),
        });
    }
    Ok(())
}

fn fmt_box(b: &[f64; 4]) -> String {
    format!("[{}, {}, {}, {}]", b[0], b[1], b[2], b[3])
}

fn fmt_names(names: &[String]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    format!("[{}]", quoted.join(", "))
}
