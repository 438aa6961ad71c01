//! `Model` (what is fixed in time: mesh, materials, masses, node grouping, conditions and
//! loads of the current stage) and `State` (what changes every step).
//!
//! Storage is structure-of-arrays: every column of a `*Set` has one row per entity and
//! one length governs all of them. Element `e` owns element nodes `4e..4e+4`
//! (counter-clockwise). A node group is either an intact junction (all element nodes at
//! one mesh point) or a separated element node; array lengths never change when the
//! grouping does, so output shapes stay fixed.

use bytemuck::{Pod, Zeroable};

use crate::curve::TimeCurve;
use crate::element::{lumped_masses, triangle_geometry, Stress};
use crate::error::{CoreError, Result};
use crate::material::{Material, MaterialConstants, MaterialKernel};
use crate::mohr_coulomb::PointState;
use crate::separation_params::SeparationParams;

/// One row per element node (`4 * n_elements` rows).
#[derive(Debug, Clone, Default)]
pub struct ElementNodeSet {
    /// Reference position [m]: displacement = position - reference.
    pub reference: Vec<[f64; 2]>,
    /// Lumped mass [kg per m of thickness].
    pub mass: Vec<f64>,
    /// Mesh point (initial junction) the element node was created at.
    pub junction: Vec<u32>,
    /// Node group the element node belongs to now.
    pub group: Vec<u32>,
}

impl ElementNodeSet {
    /// Number of element nodes.
    pub fn len(&self) -> usize {
        self.mass.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.mass.is_empty()
    }
}

/// What a degree of freedom of a node group does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum DofKind {
    /// Moves under the forces.
    #[default]
    Free = 0,
    /// Held at zero velocity.
    Fixed = 1,
    /// Moves at a prescribed velocity (times a curve).
    Velocity = 2,
}

/// The condition of both degrees of freedom of a node group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DofCondition {
    /// x and y.
    pub kind: [DofKind; 2],
    /// Prescribed velocity [m/s] (for `DofKind::Velocity`).
    pub velocity: [f64; 2],
    /// Curve multiplying the velocity.
    pub curve: [Option<u32>; 2],
}

/// A condition given on one element node (a junction's condition is one per member). It
/// acts on the node group that holds the element node, so after a separation only the
/// part that holds the node stays driven (the paper's node `c`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeCondition {
    /// Element node.
    pub node: u32,
    /// What x and y do.
    pub kind: [DofKind; 2],
    /// Prescribed velocity [m/s].
    pub velocity: [f64; 2],
    /// Multiplier curve.
    pub curve: Option<u32>,
}

/// A force applied at an element node [N per m of thickness] (one per mesh point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodalForce {
    /// Element node.
    pub node: u32,
    /// Force [N/m].
    pub force: [f64; 2],
    /// Multiplier curve.
    pub curve: Option<u32>,
}

/// A uniform pressure on one element edge (edge `k` runs from corner `k` to `k+1`),
/// positive pushing into the element, following the deforming edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgePressure {
    /// Element.
    pub element: u32,
    /// Local edge 0..4.
    pub edge: u8,
    /// Pressure [Pa].
    pub pressure: f64,
    /// Multiplier curve.
    pub curve: Option<u32>,
}

/// Node groups: one row per group; members in compressed rows, sorted, so every gather
/// sums in the same order whatever the thread count.
#[derive(Debug, Clone, Default)]
pub struct GroupSet {
    /// `members[start[g]..start[g+1]]` are the element nodes of group `g`.
    pub start: Vec<u32>,
    /// Element node ids.
    pub members: Vec<u32>,
    /// Group mass [kg/m] (sum of the members', eq. 1).
    pub mass: Vec<f64>,
    /// Conditions.
    pub dof: Vec<DofCondition>,
}

impl GroupSet {
    /// Number of groups.
    pub fn len(&self) -> usize {
        self.mass.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.mass.is_empty()
    }
    /// Members of group `g`.
    pub fn members_of(&self, g: usize) -> &[u32] {
        &self.members[self.start[g] as usize..self.start[g + 1] as usize]
    }
}

/// Position and half-step velocity of a node group. One record so that an element reads
/// each of its corners with one cache line.
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
#[repr(C)]
pub struct Motion {
    /// Position [m].
    pub x: [f64; 2],
    /// Velocity [m/s] at the last half step.
    pub v: [f64; 2],
}

/// Everything that does not change from step to step.
#[derive(Debug, Clone)]
pub struct Model {
    /// Material of each element (index into `materials`).
    pub element_material: Vec<u32>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Per material, its elastic constants (stiffness, time step, energy).
    pub constants: Vec<MaterialConstants>,
    /// Per material, the stress update the element kernel runs.
    pub kernels: Vec<MaterialKernel>,
    /// Per material, its separation criterion (`None`: never separates). Defaults to
    /// the element's own strength for Mohr-Coulomb materials, `None` for elastic ones.
    pub separation: Vec<Option<SeparationParams>>,
    /// Element nodes.
    pub nodes: ElementNodeSet,
    /// Node groups.
    pub groups: GroupSet,
    /// Number of mesh points.
    pub n_junctions: usize,
    /// Per mesh point, the number of element nodes created there (a point whose group
    /// holds fewer has separated).
    pub junction_size: Vec<u32>,
    /// Per mesh point, whether it lies on the boundary of the mesh (on an element edge
    /// that no other element shares).
    pub on_boundary: Vec<bool>,
    /// Gravity [m/s^2].
    pub gravity: [f64; 2],
    /// Time curves.
    pub curves: Vec<TimeCurve>,
    /// Conditions of the current stage.
    pub conditions: Vec<NodeCondition>,
    /// Nodal forces of the current stage.
    pub nodal_forces: Vec<NodalForce>,
    /// Pressures of the current stage.
    pub pressures: Vec<EdgePressure>,
    /// Edge-to-node contact between separated parts and separate bodies (METHOD.md
    /// section 4); `None` switches it off.
    pub contact: Option<flem_contact::ContactConfig>,
}

/// Everything that changes every step.
#[derive(Debug, Clone)]
pub struct State {
    /// One per node group.
    pub motion: Vec<Motion>,
    /// Sub-triangle stresses, one row per element.
    pub stress: Vec<[Stress; 4]>,
    /// Sub-triangle internal variables of plastic models (untouched for elastic ones).
    pub points: Vec<[PointState; 4]>,
    /// Sub-triangle plastic state of the last step (`PlasticState as u8`).
    pub plastic: Vec<[u8; 4]>,
    /// Force on each element node at the current time (element + external loads) [N/m].
    pub force: Vec<[f64; 2]>,
    /// Reaction of the conditions on each group at the last step [N/m].
    pub reaction: Vec<[f64; 2]>,
    /// Time [s].
    pub time: f64,
    /// Steps taken since the start of the run.
    pub step: u64,
}

impl Model {
    /// Whether the elements of material `m` can separate, and whether they are checked
    /// where they never yielded. A Mohr-Coulomb material with a criterion separates, and
    /// is checked everywhere when the criterion gives bond values of its own (which may
    /// be weaker than the element). An elastic material separates only on given bond
    /// values (it has no strength of its own) and never yields, so it is always checked.
    #[inline]
    pub fn separation_role(&self, m: usize) -> (bool, bool) {
        match (self.separation.get(m).copied().flatten(), &self.kernels[m]) {
            (Some(p), MaterialKernel::MohrCoulomb(_)) => (true, p.is_explicit()),
            (Some(p), MaterialKernel::Elastic(_))
                if p.cohesion.is_some() || p.tension.is_some() =>
            {
                (true, true)
            }
            _ => (false, false),
        }
    }

    /// Builds a model from mesh points, quads (point ids, counter-clockwise) and their
    /// materials. Every mesh point starts as one intact junction.
    pub fn new(
        points: &[[f64; 2]],
        elements: &[[u32; 4]],
        element_material: Vec<u32>,
        materials: Vec<Material>,
    ) -> Result<Self> {
        if element_material.len() != elements.len() {
            return Err(CoreError::InvalidModel(format!(
                "{} elements but {} material ids",
                elements.len(),
                element_material.len()
            )));
        }
        for (i, m) in materials.iter().enumerate() {
            m.validate()
                .map_err(|e| CoreError::InvalidModel(format!("material {i}: {e}")))?;
        }
        let n_en = 4 * elements.len();
        let mut nodes = ElementNodeSet {
            reference: Vec::with_capacity(n_en),
            mass: Vec::with_capacity(n_en),
            junction: Vec::with_capacity(n_en),
            group: Vec::with_capacity(n_en),
        };
        for (e, corners) in elements.iter().enumerate() {
            let mat = element_material[e] as usize;
            let material = materials.get(mat).ok_or_else(|| {
                CoreError::InvalidModel(format!(
                    "element {e} uses material {mat}, which does not exist"
                ))
            })?;
            let mut x = [[0.0; 2]; 4];
            for (k, &p) in corners.iter().enumerate() {
                x[k] = *points.get(p as usize).ok_or_else(|| {
                    CoreError::InvalidModel(format!(
                        "element {e} refers to mesh point {p}, which does not exist"
                    ))
                })?;
            }
            let g = triangle_geometry(&x);
            if let Some(t) = (0..4).find(|&t| !(g.area2[t] > 0.0)) {
                return Err(CoreError::InvalidModel(format!(
                    "element {e} is inverted, degenerate or not convex (sub-triangle {t} has area {:.3e} m^2; corners {x:?}); \
                     corners must be counter-clockwise",
                    0.5 * g.area2[t]
                )));
            }
            let m = lumped_masses(&x, material.elastic().density);
            for k in 0..4 {
                nodes.reference.push(x[k]);
                nodes.mass.push(m[k]);
                nodes.junction.push(corners[k]);
            }
        }
        nodes.group = nodes.junction.clone();
        let constants = materials.iter().map(|m| m.kernel_constants()).collect();
        let kernels = materials.iter().map(|m| m.kernel()).collect();
        let separation = materials
            .iter()
            .map(|m| match m {
                Material::MohrCoulomb(_) => Some(SeparationParams::default()),
                Material::Elastic(_) => None,
            })
            .collect();
        let mut junction_size = vec![0u32; points.len()];
        for &j in &nodes.junction {
            junction_size[j as usize] += 1;
        }
        let on_boundary = boundary_points(elements, points.len());
        let mut model = Model {
            element_material,
            materials,
            constants,
            kernels,
            separation,
            nodes,
            groups: GroupSet::default(),
            n_junctions: points.len(),
            junction_size,
            on_boundary,
            gravity: [0.0, 0.0],
            curves: Vec::new(),
            conditions: Vec::new(),
            nodal_forces: Vec::new(),
            pressures: Vec::new(),
            contact: None,
        };
        model.rebuild_groups()?;
        Ok(model)
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.element_material.len()
    }

    /// Rebuilds the group rows (members, masses, conditions) from `nodes.group`. Group ids
    /// must be dense (`0..n_groups`, each used). Called at setup and after a separation,
    /// between steps only.
    pub fn rebuild_groups(&mut self) -> Result<()> {
        let n_groups = self
            .nodes
            .group
            .iter()
            .map(|&g| g as usize + 1)
            .max()
            .unwrap_or(0);
        let mut count = vec![0u32; n_groups + 1];
        for &g in &self.nodes.group {
            count[g as usize + 1] += 1;
        }
        if let Some(g) = (0..n_groups).find(|&g| count[g + 1] == 0) {
            // A mesh point used by no element: the mesh generator should not make one.
            return Err(CoreError::InvalidModel(format!(
                "mesh point {g} belongs to no element; remove unused points from the mesh"
            )));
        }
        for g in 0..n_groups {
            count[g + 1] += count[g];
        }
        let start = count;
        let mut fill = start.clone();
        let mut members = vec![0u32; self.nodes.len()];
        // Element nodes are visited in id order, so members come out sorted.
        for (en, &g) in self.nodes.group.iter().enumerate() {
            members[fill[g as usize] as usize] = en as u32;
            fill[g as usize] += 1;
        }
        let mass = (0..n_groups)
            .map(|g| {
                members[start[g] as usize..start[g + 1] as usize]
                    .iter()
                    .map(|&en| self.nodes.mass[en as usize])
                    .sum()
            })
            .collect();
        self.groups = GroupSet {
            start,
            members,
            mass,
            dof: vec![DofCondition::default(); n_groups],
        };
        self.apply_conditions()
    }

    /// Sets the conditions and loads of a stage and maps the conditions onto the groups.
    pub fn set_stage_loads(
        &mut self,
        conditions: Vec<NodeCondition>,
        nodal_forces: Vec<NodalForce>,
        pressures: Vec<EdgePressure>,
    ) -> Result<()> {
        self.conditions = conditions;
        self.nodal_forces = nodal_forces;
        self.pressures = pressures;
        self.apply_conditions()
    }

    /// Maps the element-node conditions onto the groups that hold those nodes. A fixed
    /// condition given twice is fine; anything else given twice on one degree of freedom
    /// is a conflict.
    fn apply_conditions(&mut self) -> Result<()> {
        for d in &mut self.groups.dof {
            *d = DofCondition::default();
        }
        for c in &self.conditions {
            let g = self.nodes.group[c.node as usize] as usize;
            for d in 0..2 {
                if c.kind[d] == DofKind::Free {
                    continue;
                }
                let dof = &mut self.groups.dof[g];
                let describe = |kind: DofKind, v: f64, curve: Option<u32>| match kind {
                    DofKind::Fixed => "fixed".to_string(),
                    _ => format!("velocity {v} m/s (curve {curve:?})"),
                };
                let same = dof.kind[d] == c.kind[d]
                    && (c.kind[d] == DofKind::Fixed
                        || (dof.velocity[d] == c.velocity[d] && dof.curve[d] == c.curve));
                if dof.kind[d] != DofKind::Free && !same {
                    return Err(CoreError::ConflictingConstraint {
                        junction: self.nodes.junction[c.node as usize],
                        component: if d == 0 { "x" } else { "y" },
                        first: describe(dof.kind[d], dof.velocity[d], dof.curve[d]),
                        second: describe(c.kind[d], c.velocity[d], c.curve),
                    });
                }
                dof.kind[d] = c.kind[d];
                dof.velocity[d] = c.velocity[d];
                dof.curve[d] = c.curve;
            }
        }
        Ok(())
    }

    /// Corner positions of element `e` in the reference configuration.
    pub fn reference_corners(&self, e: usize) -> [[f64; 2]; 4] {
        let r = &self.nodes.reference[4 * e..4 * e + 4];
        [r[0], r[1], r[2], r[3]]
    }

    /// Total mass [kg per m of thickness].
    pub fn total_mass(&self) -> f64 {
        self.nodes.mass.iter().sum()
    }
}

impl State {
    /// The state at rest in the reference configuration, stress free.
    pub fn at_rest(model: &Model) -> Self {
        let n_groups = model.groups.len();
        let mut motion = vec![Motion::default(); n_groups];
        for g in 0..n_groups {
            let first = model.groups.members_of(g)[0] as usize;
            motion[g].x = model.nodes.reference[first];
        }
        State {
            motion,
            stress: vec![[[0.0; 4]; 4]; model.n_elements()],
            points: vec![[PointState::default(); 4]; model.n_elements()],
            plastic: vec![[0; 4]; model.n_elements()],
            force: vec![[0.0; 2]; model.nodes.len()],
            reaction: vec![[0.0; 2]; n_groups],
            time: 0.0,
            step: 0,
        }
    }

    /// Corner positions of element `e` now.
    #[inline(always)]
    pub fn corners(&self, model: &Model, e: usize) -> [[f64; 2]; 4] {
        let g = &model.nodes.group[4 * e..4 * e + 4];
        [
            self.motion[g[0] as usize].x,
            self.motion[g[1] as usize].x,
            self.motion[g[2] as usize].x,
            self.motion[g[3] as usize].x,
        ]
    }

    /// Position of every element node (for output and contact).
    pub fn element_node_positions(&self, model: &Model, out: &mut Vec<[f64; 2]>) {
        out.clear();
        out.extend(model.nodes.group.iter().map(|&g| self.motion[g as usize].x));
    }

    /// Displacement of every element node from its reference position.
    pub fn element_node_displacements(&self, model: &Model, out: &mut Vec<[f64; 2]>) {
        out.clear();
        out.extend(
            model
                .nodes
                .group
                .iter()
                .zip(&model.nodes.reference)
                .map(|(&g, r)| {
                    let x = self.motion[g as usize].x;
                    [x[0] - r[0], x[1] - r[1]]
                }),
        );
    }

    /// Velocity of every element node.
    pub fn element_node_velocities(&self, model: &Model, out: &mut Vec<[f64; 2]>) {
        out.clear();
        out.extend(model.nodes.group.iter().map(|&g| self.motion[g as usize].v));
    }

    /// Area-weighted element stresses `[sxx, syy, sxy, szz]`.
    pub fn element_stresses(&self, model: &Model, out: &mut Vec<[f64; 4]>) {
        out.clear();
        out.extend(
            (0..model.n_elements())
                .map(|e| crate::element::mean_stress(&self.corners(model, e), &self.stress[e])),
        );
    }

    /// Makes the current positions the reference (displacements zero), keeping stresses.
    pub fn reset_displacement(&self, model: &mut Model) {
        for (en, &g) in model.nodes.group.iter().enumerate() {
            model.nodes.reference[en] = self.motion[g as usize].x;
        }
    }

    /// Sets every velocity to zero.
    pub fn reset_velocity(&mut self) {
        for m in &mut self.motion {
            m.v = [0.0, 0.0];
        }
    }
}

/// Per mesh point, whether it lies on an element edge that no other element shares.
fn boundary_points(elements: &[[u32; 4]], n_points: usize) -> Vec<bool> {
    let mut edges: Vec<(u32, u32)> = elements
        .iter()
        .flat_map(|c| (0..4).map(move |k| (c[k].min(c[(k + 1) % 4]), c[k].max(c[(k + 1) % 4]))))
        .collect();
    edges.sort_unstable();
    let mut on = vec![false; n_points];
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        if j - i == 1 {
            on[edges[i].0 as usize] = true;
            on[edges[i].1 as usize] = true;
        }
        i = j;
    }
    on
}
