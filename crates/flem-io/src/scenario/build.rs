//! [`Scenario::build_mesh`]: generating the mesh and checking the sets that are used.

use std::collections::BTreeMap;
use std::ops::Range;

use super::error::{ScenarioError, Src};
use super::spec::{MeshFileSpec, MonitorTarget, Scenario, SetRef, SetSpans, SetSpec};
use super::suggest::{did_you_mean, list};
use crate::mesh::{generate, read_gmsh, Mesh, MeshError, NodeSelector, Region, SetKind};

impl Scenario {
    /// Generates the mesh: meshes and joins the regions (or reads `[mesh] file` and assigns
    /// its materials), evaluates the user sets in file order, then checks that every set
    /// named by a boundary, load or initial condition exists and is not empty.
    ///
    /// # Errors
    /// A [`ScenarioError`] located at the region, set or referencing key at fault.
    pub fn build_mesh(&self) -> Result<Mesh, ScenarioError> {
        let src = Src::new(&self.path, &self.source_text);
        let mut mesh = match &self.mesh.file {
            Some(file) => read_mesh_file(&src, file)?,
            None => {
                let regions: Vec<Region> = self
                    .mesh
                    .regions
                    .iter()
                    .map(|r| Region {
                        name: r.name.clone(),
                        shape: r.shape.clone(),
                        divisions: r.divisions,
                        ratio: r.ratio,
                        material: r.material as u32,
                    })
                    .collect();
                generate(&regions).map_err(|e| self.region_error(&src, e))?
            }
        };
        for s in &self.mesh.node_sets {
            check_inputs(&src, &mesh.node_sets, SetKind::Node, s)?;
            let within = s.within.as_ref().map(|w| w.name.as_str());
            mesh.add_node_set(&s.name, &s.selector, within)
                .map_err(|e| set_error(&src, e, &s.spans))?;
        }
        for s in &self.mesh.edge_sets {
            check_inputs(&src, &mesh.edge_sets, SetKind::Edge, s)?;
            let within = s.within.as_ref().map(|w| w.name.as_str());
            mesh.add_edge_set(&s.name, &s.selector, within)
                .map_err(|e| set_error(&src, e, &s.spans))?;
        }
        for s in &self.mesh.element_sets {
            check_inputs(&src, &mesh.element_sets, SetKind::Element, s)?;
            let within = s.within.as_ref().map(|w| w.name.as_str());
            mesh.add_element_set(&s.name, &s.selector, within)
                .map_err(|e| set_error(&src, e, &s.spans))?;
        }
        self.check_references(&src, &mesh)?;
        self.check_joints(&src, &mesh)?;
        Ok(mesh)
    }

    /// The mesh point a monitor's `point = [x, y]` selects (as a node set `point`).
    ///
    /// # Errors
    /// No mesh point within half the smallest element edge; located at the `point` value.
    pub fn monitor_point(
        &self,
        mesh: &Mesh,
        name: &str,
        at: [f64; 2],
        span: &Range<usize>,
    ) -> Result<u32, ScenarioError> {
        let src = Src::new(&self.path, &self.source_text);
        match mesh.select_nodes(name, &NodeSelector::Point(at), None) {
            Ok(ids) => Ok(ids[0]),
            Err(e) => {
                let text = e.to_string();
                let reason = text
                    .split_once(": ")
                    .map_or(text.as_str(), |(_, rest)| rest);
                Err(src
                    .invalid(span.clone(), reason)
                    .with_help("check the coordinates against the extent of the mesh"))
            }
        }
    }

    fn region_error(&self, src: &Src<'_>, err: MeshError) -> ScenarioError {
        let index = |name: &str| self.mesh.regions.iter().position(|r| r.name == name);
        let region = match &err {
            MeshError::InvalidRegion { region, .. } | MeshError::InvalidElement { region, .. } => {
                index(region)
            }
            MeshError::HangingNode {
                point_region,
                edge_region,
                ..
            } => index(point_region).max(index(edge_region)),
            _ => None,
        };
        let span = self.mesh.regions[region.unwrap_or(0)].span.clone();
        src.error(span, err.to_string())
    }

    /// The side of the `[[mesh.split]]`s that element `e` is on at mesh point `p`: bit
    /// `i` set when split `i` covers `p` and `e` is in its element set. The corners at `p`
    /// of elements on the same side stay joined; each other side is its own point.
    pub(crate) fn split_side(&self, mesh: &Mesh, p: u32, e: u32) -> u64 {
        let mut side = 0;
        for (i, s) in self.mesh.splits.iter().enumerate() {
            if mesh.node_sets[&s.nodes.name].binary_search(&p).is_ok()
                && mesh.element_sets[&s.elements.name]
                    .binary_search(&e)
                    .is_ok()
            {
                side |= 1 << i;
            }
        }
        side
    }

    fn check_references(&self, src: &Src<'_>, mesh: &Mesh) -> Result<(), ScenarioError> {
        let at_point = PointElements::new(mesh);
        for s in &self.mesh.splits {
            let nodes = require(src, &mesh.node_sets, SetKind::Node, &s.nodes)?;
            let els = require(src, &mesh.element_sets, SetKind::Element, &s.elements)?;
            let splits_some = nodes.iter().any(|&p| {
                let inside = |e: &u32| els.binary_search(e).is_ok();
                let of = at_point.of(p);
                of.iter().any(inside) && !of.iter().all(inside)
            });
            if !splits_some {
                let ctx = src.at(&s.elements.span).context;
                return Err(src
                    .error(
                        s.elements.span.clone(),
                        format!(
                            "{ctx} splits nothing: at no point of node set `{}` do elements of \
                             `{}` meet elements outside it",
                            s.nodes.name, s.elements.name
                        ),
                    )
                    .with_help(
                        "choose points where the element set's boundary runs inside the mesh",
                    ));
            }
        }
        for b in &self.boundaries {
            let nodes = require(src, &mesh.node_sets, SetKind::Node, &b.nodes)?;
            if let Some(elements) = &b.elements {
                let els = require(src, &mesh.element_sets, SetKind::Element, elements)?;
                let touches = els.iter().any(|&e| {
                    mesh.elements[e as usize]
                        .iter()
                        .any(|p| nodes.binary_search(p).is_ok())
                });
                if !touches {
                    let ctx = src.at(&elements.span).context;
                    return Err(src
                        .error(
                            elements.span.clone(),
                            format!(
                                "no element of element set `{}` has a corner in node set `{}` \
                                 (in {ctx}), so the condition would act nowhere",
                                elements.name, b.nodes.name
                            ),
                        )
                        .with_help("choose elements that touch the node set"));
                }
                self.check_one_sided(src, mesh, &at_point, b, nodes, els)?;
            }
        }
        for p in &self.pressures {
            require(src, &mesh.edge_sets, SetKind::Edge, &p.edges)?;
        }
        for f in &self.nodal_forces {
            require(src, &mesh.node_sets, SetKind::Node, &f.nodes)?;
        }
        for s in &self.initial_stresses {
            require(src, &mesh.element_sets, SetKind::Element, &s.elements)?;
        }
        for v in &self.initial_velocities {
            require(src, &mesh.node_sets, SetKind::Node, &v.nodes)?;
        }
        for m in &self.monitors {
            match &m.target {
                MonitorTarget::Model => {}
                MonitorTarget::Nodes(set) => {
                    require(src, &mesh.node_sets, SetKind::Node, set)?;
                }
                MonitorTarget::Elements(set) => {
                    require(src, &mesh.element_sets, SetKind::Element, set)?;
                }
                MonitorTarget::Point { at, span } => {
                    self.monitor_point(mesh, &m.name, *at, span)?;
                }
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// A condition restricted to some elements' corners must not reach the corners of other
    /// elements: a condition moves a whole joined point, so corners it names that are joined
    /// to corners of elements outside the set would drag those along.
    fn check_one_sided(
        &self,
        src: &Src<'_>,
        mesh: &Mesh,
        at_point: &PointElements,
        b: &super::spec::BoundarySpec,
        nodes: &[u32],
        els: &[u32],
    ) -> Result<(), ScenarioError> {
        let Some(elements) = &b.elements else {
            return Ok(());
        };
        for &p in nodes {
            let of = at_point.of(p);
            let named = |e: &&u32| els.binary_search(e).is_ok();
            for &e in of.iter().filter(named) {
                let side = self.split_side(mesh, p, e);
                let Some(&other) = of
                    .iter()
                    .find(|&o| !named(&o) && self.split_side(mesh, p, *o) == side)
                else {
                    continue;
                };
                let [x, y] = mesh.points[p as usize];
                let ctx = src.at(&elements.span).context;
                return Err(src
                    .error(
                        elements.span.clone(),
                        format!(
                            "{ctx} acts on the corners of elements of `{}` only, but at point \
                             {p} ({x}, {y}) of node set `{}` element {e} (in the set) is joined \
                             to element {other} (not in it): the condition would move both",
                            elements.name, b.nodes.name
                        ),
                    )
                    .with_help(format!(
                        "detach the set's corners there first: [[mesh.split]] with nodes = \
                         \"{}\" (or a node set of those points) and elements = \"{}\"; or drop \
                         `elements` to act on the whole point",
                        b.nodes.name, elements.name
                    )));
            }
        }
        Ok(())
    }
}

/// The elements with a corner at each mesh point, in id order.
pub(crate) struct PointElements {
    start: Vec<u32>,
    elements: Vec<u32>,
}

impl PointElements {
    pub(crate) fn new(mesh: &Mesh) -> Self {
        let mut start = vec![0u32; mesh.points.len() + 1];
        for el in &mesh.elements {
            for &p in el {
                start[p as usize + 1] += 1;
            }
        }
        for p in 0..mesh.points.len() {
            start[p + 1] += start[p];
        }
        let mut fill = start.clone();
        let mut elements = vec![0; start[mesh.points.len()] as usize];
        for (e, el) in mesh.elements.iter().enumerate() {
            for &p in el {
                elements[fill[p as usize] as usize] = e as u32;
                fill[p as usize] += 1;
            }
        }
        PointElements { start, elements }
    }

    pub(crate) fn of(&self, p: u32) -> &[u32] {
        &self.elements[self.start[p as usize] as usize..self.start[p as usize + 1] as usize]
    }
}

/// The named set, which must exist and not be empty.
pub(super) fn require<'m, T>(
    src: &Src<'_>,
    sets: &'m BTreeMap<String, Vec<T>>,
    kind: SetKind,
    set: &SetRef,
) -> Result<&'m [T], ScenarioError> {
    let loc = src.at(&set.span);
    match sets.get(&set.name) {
        Some(ids) if !ids.is_empty() => Ok(ids),
        Some(_) => Err(src.error(
            set.span.clone(),
            format!(
                "{kind} set `{}` for `{}` in {} is empty",
                set.name, loc.leaf, loc.context
            ),
        )),
        None => Err(unknown_set(
            src,
            sets,
            kind,
            set,
            &loc.leaf,
            &loc.context,
            "",
        )),
    }
}

fn unknown_set<T>(
    src: &Src<'_>,
    sets: &BTreeMap<String, Vec<T>>,
    kind: SetKind,
    set: &SetRef,
    leaf: &str,
    context: &str,
    note: &str,
) -> ScenarioError {
    let names = || sets.keys().map(String::as_str);
    let err = src.error(
        set.span.clone(),
        format!(
            "unknown {kind} set `{}` for `{leaf}` in {context}{note}",
            set.name
        ),
    );
    let available = format!("available {kind} sets: {}", list(names(), 30));
    match did_you_mean(&set.name, names()) {
        Some(h) => err.with_help(format!("{h} ({available})")),
        None => err.with_help(available),
    }
}

/// The sets a user set is built from (its `union` entries and `within`) must exist.
fn check_inputs<T, Sel>(
    src: &Src<'_>,
    sets: &BTreeMap<String, Vec<T>>,
    kind: SetKind,
    spec: &SetSpec<Sel>,
) -> Result<(), ScenarioError> {
    let note = " (a set can only use automatic sets and sets defined above it)";
    for set in spec.union.iter().chain(spec.within.as_ref()) {
        if !sets.contains_key(&set.name) {
            let loc = src.at(&set.span);
            let leaf = loc.leaf.split('[').next().unwrap_or_default().to_string();
            return Err(unknown_set(src, sets, kind, set, &leaf, &loc.context, note));
        }
    }
    Ok(())
}

fn set_error(src: &Src<'_>, err: MeshError, spans: &SetSpans) -> ScenarioError {
    let (span, help): (Range<usize>, Option<&str>) = match &err {
        MeshError::DuplicateSet { .. } => (
            spans.name.clone(),
            Some("an automatic set of the mesh has this name; choose another"),
        ),
        MeshError::EmptySet { .. } | MeshError::PointTooFar { .. } => (
            spans.selector.clone(),
            Some("check the coordinates against the extent of the mesh"),
        ),
        _ => (spans.selector.clone(), None),
    };
    let err = src.error(span, err.to_string());
    match help {
        Some(h) => err.with_help(h),
        None => err,
    }
}

/// Reads `[mesh] file` and assigns the materials (`material`, then `[[mesh.surface]]`
/// in file order).
fn read_mesh_file(src: &Src<'_>, file: &MeshFileSpec) -> Result<Mesh, ScenarioError> {
    let gmsh = read_gmsh(&file.path).map_err(|e| {
        let err = src.error(
            file.span.clone(),
            format!("cannot use the mesh file: {}", e.headline()),
        );
        match e.help {
            Some(h) => err.with_help(h),
            None => err,
        }
    })?;
    let surfaces: Vec<String> = gmsh.surface_names().into_iter().map(String::from).collect();
    let element_tags = gmsh.element_tags;
    let mut mesh = gmsh.mesh;
    let mut material: Vec<Option<u32>> = vec![file.material.map(|m| m as u32); mesh.num_elements()];
    for s in &file.surfaces {
        let known = surfaces.contains(&s.name.name);
        let Some(elements) = mesh.element_sets.get(&s.name.name).filter(|_| known) else {
            let loc = src.at(&s.name.span);
            let names = list(surfaces.iter().map(String::as_str), 30);
            let err = src.error(
                s.name.span.clone(),
                format!(
                    "unknown physical surface `{}` for `{}` in {} (physical surfaces of {}: \
                     {names})",
                    s.name.name,
                    loc.leaf,
                    loc.context,
                    file.path.display()
                ),
            );
            return Err(
                match did_you_mean(&s.name.name, surfaces.iter().map(String::as_str)) {
                    Some(h) => err.with_help(h),
                    None => err.with_help("name a Physical Surface of the .geo file"),
                },
            );
        };
        for &e in elements {
            material[e as usize] = Some(s.material as u32);
        }
    }
    for (e, m) in material.iter().enumerate() {
        match m {
            Some(m) => mesh.element_material[e] = *m,
            None => {
                let region = &mesh.regions[mesh.element_region[e] as usize];
                return Err(src
                    .error(
                        file.table_span.clone(),
                        format!(
                            "element {} of {} (in `{region}`) has no material: [mesh] has no \
                             `material` and no [[mesh.surface]] covers it",
                            element_tags[e],
                            file.path.display()
                        ),
                    )
                    .with_help(
                        "add material = \"...\" to [mesh] for the elements no \
                         [[mesh.surface]] names",
                    ));
            }
        }
    }
    Ok(mesh)
}
