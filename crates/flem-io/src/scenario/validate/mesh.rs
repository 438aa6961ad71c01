//! Checks of `[mesh]`: regions and user sets.

use std::path::{Path, PathBuf};

use super::{line_column, set_ref, Checker, Names, Result};
use crate::mesh::{EdgeSelector, ElementSelector, NodeSelector};
use crate::scenario::schema::{
    EdgeSetTable, ElementSetTable, Fixed, MeshTable, NodeSetTable, SplitTable, S,
};
use crate::scenario::spec::{
    EdgeSetSpec, ElementSetSpec, MeshFileSpec, MeshSpec, NodeSetSpec, SetRef, SetSpans, SetSpec,
    SplitSpec, SurfaceSpec, MAX_SPLITS,
};

impl Checker<'_> {
    pub(super) fn mesh(&self, mesh: &S<MeshTable>, materials: &Names) -> Result<MeshSpec> {
        let m = mesh.get_ref();
        let file = self.mesh_file(mesh, materials)?;
        if m.region.is_empty() && file.is_none() {
            return Err(self
                .src
                .error(mesh.span(), "the mesh has no region")
                .with_help(
                    "add a [[mesh.region]] section, or read a Gmsh mesh: file = \"mesh.msh\" \
                     in [mesh]",
                ));
        }
        self.names(m.region.iter().map(|r| &r.get_ref().name), "region")?;
        let regions = m
            .region
            .iter()
            .map(|r| self.region(r, materials))
            .collect::<Result<Vec<_>>>()?;
        self.names(m.node_set.iter().map(|s| &s.get_ref().name), "node set")?;
        self.names(m.edge_set.iter().map(|s| &s.get_ref().name), "edge set")?;
        self.names(
            m.element_set.iter().map(|s| &s.get_ref().name),
            "element set",
        )?;
        Ok(MeshSpec {
            regions,
            file,
            node_sets: m
                .node_set
                .iter()
                .map(|s| self.node_set(s))
                .collect::<Result<_>>()?,
            edge_sets: m
                .edge_set
                .iter()
                .map(|s| self.edge_set(s))
                .collect::<Result<_>>()?,
            element_sets: m
                .element_set
                .iter()
                .map(|s| self.element_set(s))
                .collect::<Result<_>>()?,
            splits: self.splits(&m.split)?,
            joints: self.joints(&m.joint)?,
        })
    }

    /// `[[mesh.split]]`: at most [`MAX_SPLITS`] (each point's sides are told apart by a
    /// bit per split).
    fn splits(&self, splits: &[S<SplitTable>]) -> Result<Vec<SplitSpec>> {
        if let Some(s) = splits.get(MAX_SPLITS) {
            return Err(self
                .src
                .error(
                    s.span(),
                    format!("more than {MAX_SPLITS} [[mesh.split]] sections"),
                )
                .with_help("unite the node sets of splits with the same element set"));
        }
        Ok(splits
            .iter()
            .map(|s| {
                let s = s.get_ref();
                SplitSpec {
                    nodes: set_ref(&s.nodes),
                    elements: set_ref(&s.elements),
                }
            })
            .collect())
    }

    /// `file`, `material` and `[[mesh.surface]]`: a mesh read from a Gmsh file.
    fn mesh_file(&self, mesh: &S<MeshTable>, materials: &Names) -> Result<Option<MeshFileSpec>> {
        let m = mesh.get_ref();
        let Some(file) = &m.file else {
            let why = "it is only for a mesh read from a file (`file = \"mesh.msh\"`)";
            let help = "give each [[mesh.region]] its own material";
            self.reject(&m.material, "material", why, help)?;
            if let Some(s) = m.surface.first() {
                let span = s.get_ref().name.span();
                let ctx = self.src.at(&span).context;
                return Err(self
                    .src
                    .error(
                        span,
                        format!("{ctx} is only for a mesh read from a file: {why}"),
                    )
                    .with_help(help));
            }
            return Ok(None);
        };
        if let Some(r) = m.region.first() {
            return Err(self
                .src
                .error(
                    file.span(),
                    "`file` and [[mesh.region]] are both given in [mesh]: a mesh is either \
                     read from a file or generated from regions",
                )
                .with_help(format!(
                    "remove `file`, or the [[mesh.region]] sections (the first is on line {})",
                    line_column(self.src.text, r.span().start).0
                )));
        }
        if file.get_ref().trim().is_empty() {
            return Err(self.src.invalid(file.span(), "the file name is empty"));
        }
        let path = PathBuf::from(file.get_ref());
        let path = if path.is_absolute() {
            path
        } else {
            let base = self.src.path.parent().map(Path::to_path_buf);
            base.unwrap_or_default().join(path)
        };
        self.names(m.surface.iter().map(|s| &s.get_ref().name), "surface")?;
        let surfaces = m
            .surface
            .iter()
            .map(|s| {
                let s = s.get_ref();
                Ok(SurfaceSpec {
                    name: set_ref(&s.name),
                    material: self.lookup(&s.material, materials)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let material = match &m.material {
            Some(name) => Some(self.lookup(name, materials)?),
            None if surfaces.is_empty() => {
                return Err(self
                    .src
                    .error(
                        file.span(),
                        "missing key `material` in [mesh]: the elements of the mesh file need \
                         a material",
                    )
                    .with_help(format!(
                        "add material = \"{}\" to [mesh] (or a [[mesh.surface]] per physical \
                         surface)",
                        materials.order.first().map_or("...", String::as_str)
                    )));
            }
            None => None,
        };
        Ok(Some(MeshFileSpec {
            path,
            span: file.span(),
            material,
            table_span: mesh.span(),
            surfaces,
        }))
    }

    fn bbox(&self, b: &S<Fixed<f64, 4>>) -> Result<[f64; 4]> {
        let v = self.finite_array(b)?;
        if v[0] > v[2] || v[1] > v[3] {
            return Err(self
                .src
                .invalid(
                    b.span(),
                    format!(
                        "expected [xmin, ymin, xmax, ymax], got [{}, {}, {}, {}]",
                        v[0], v[1], v[2], v[3]
                    ),
                )
                .with_help("xmin must not exceed xmax, nor ymin ymax"));
        }
        Ok(v)
    }

    fn union(&self, u: &S<Vec<S<String>>>) -> Result<(Vec<String>, Vec<SetRef>)> {
        if u.get_ref().is_empty() {
            return Err(self.src.invalid(u.span(), "the list of sets is empty"));
        }
        Ok((
            u.get_ref().iter().map(|s| s.get_ref().clone()).collect(),
            u.get_ref().iter().map(set_ref).collect(),
        ))
    }

    /// Exactly one selector key: returns the index of the one given.
    fn one_selector(
        &self,
        table_span: std::ops::Range<usize>,
        given: &[(&str, Option<std::ops::Range<usize>>)],
    ) -> Result<usize> {
        let present: Vec<usize> = (0..given.len()).filter(|&i| given[i].1.is_some()).collect();
        let keys: Vec<String> = given.iter().map(|(k, _)| format!("`{k}`")).collect();
        match present.as_slice() {
            [one] => Ok(*one),
            [] => {
                let ctx = self.src.at(&table_span).context;
                Err(self.src.error(
                    table_span,
                    format!("{ctx} needs exactly one of {}", keys.join(", ")),
                ))
            }
            [first, second, ..] => {
                let span = given[*second].1.clone().unwrap_or(table_span);
                let ctx = self.src.at(&span).context;
                Err(self.src.error(
                    span,
                    format!(
                        "`{}` and `{}` are both given in {ctx}: a set takes exactly one of {}",
                        given[*first].0,
                        given[*second].0,
                        keys.join(", ")
                    ),
                ))
            }
        }
    }

    fn node_set(&self, t: &S<NodeSetTable>) -> Result<NodeSetSpec> {
        let s = t.get_ref();
        let which = self.one_selector(
            t.span(),
            &[
                ("box", s.bbox.as_ref().map(|b| b.span())),
                ("point", s.point.as_ref().map(|b| b.span())),
                ("union", s.union.as_ref().map(|b| b.span())),
            ],
        )?;
        let (selector, span, union) = match (which, &s.bbox, &s.point, &s.union) {
            (0, Some(b), _, _) => (NodeSelector::Box(self.bbox(b)?), b.span(), Vec::new()),
            (1, _, Some(p), _) => (
                NodeSelector::Point(self.finite_array(p)?),
                p.span(),
                Vec::new(),
            ),
            (_, _, _, Some(u)) => {
                let (names, spans) = self.union(u)?;
                (NodeSelector::Union(names), u.span(), spans)
            }
            _ => unreachable!("one_selector returned a present key"),
        };
        Ok(user_set(&s.name, selector, span, union, &s.within))
    }

    fn edge_set(&self, t: &S<EdgeSetTable>) -> Result<EdgeSetSpec> {
        let s = t.get_ref();
        let which = self.one_selector(
            t.span(),
            &[
                ("box", s.bbox.as_ref().map(|b| b.span())),
                ("union", s.union.as_ref().map(|b| b.span())),
            ],
        )?;
        let (selector, span, union) = match (which, &s.bbox, &s.union) {
            (0, Some(b), _) => (EdgeSelector::Box(self.bbox(b)?), b.span(), Vec::new()),
            (_, _, Some(u)) => {
                let (names, spans) = self.union(u)?;
                (EdgeSelector::Union(names), u.span(), spans)
            }
            _ => unreachable!("one_selector returned a present key"),
        };
        Ok(user_set(&s.name, selector, span, union, &s.within))
    }

    fn element_set(&self, t: &S<ElementSetTable>) -> Result<ElementSetSpec> {
        let s = t.get_ref();
        let which = self.one_selector(
            t.span(),
            &[
                ("box", s.bbox.as_ref().map(|b| b.span())),
                ("union", s.union.as_ref().map(|b| b.span())),
            ],
        )?;
        let (selector, span, union) = match (which, &s.bbox, &s.union) {
            (0, Some(b), _) => (ElementSelector::Box(self.bbox(b)?), b.span(), Vec::new()),
            (_, _, Some(u)) => {
                let (names, spans) = self.union(u)?;
                (ElementSelector::Union(names), u.span(), spans)
            }
            _ => unreachable!("one_selector returned a present key"),
        };
        Ok(user_set(&s.name, selector, span, union, &s.within))
    }
}

fn user_set<Sel>(
    name: &S<String>,
    selector: Sel,
    selector_span: std::ops::Range<usize>,
    union: Vec<SetRef>,
    within: &Option<S<String>>,
) -> SetSpec<Sel> {
    SetSpec {
        name: name.get_ref().clone(),
        selector,
        within: within.as_ref().map(set_ref),
        union,
        spans: SetSpans {
            name: name.span(),
            selector: selector_span,
        },
    }
}
