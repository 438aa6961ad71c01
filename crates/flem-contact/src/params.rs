//! Contact law parameters per material pair, and the configuration of the contact system.

use crate::ContactError;

/// Contact law parameters of one (node material, edge material) pair, per unit thickness
/// (plane strain: forces are N per metre of thickness).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness `k_n` [N/m per m of thickness = Pa]: normal force per unit thickness
    /// per metre of penetration.
    pub normal_stiffness: f64,
    /// Shear stiffness `k_s` [N/m per m = Pa].
    pub shear_stiffness: f64,
    /// Joint friction angle `phi_j` [rad].
    pub friction: f64,
    /// Joint cohesion `c_j` [Pa]; times the node's tributary length it bounds the shear
    /// force [N/m] together with friction.
    pub cohesion: f64,
    /// Normal damping ratio `zeta` [-] of the contact dashpot `c = 2 zeta sqrt(k_n m_eff)`;
    /// 0 switches it off.
    pub damping_ratio: f64,
}

impl ContactParams {
    /// Default rule for the stiffnesses from the elastic constants of the touching material.
    ///
    /// A penalty contact spreads a pressure `p = alpha E' / h * penetration` (with
    /// `E' = E / (1 - nu^2)` the plane-strain modulus and `h` the element size) over the
    /// node's tributary length, which is also about `h`: the nodal stiffness per unit
    /// thickness is `k_n = alpha E'`, independent of the mesh size. `alpha` (`scale`) is
    /// a dimensionless penalty factor; `k_s = k_n / (2 (1 + nu))` keeps the ratio `G / E`.
    /// Friction, cohesion and damping start at zero.
    ///
    /// The paper's Table 1 (`k_n = 1.614e6`, `k_s = 4.03e5` N/m per m for E = 9.80665 MPa,
    /// nu = 0.3) is `scale` = 0.1498 for `k_n` but `k_s = k_n / 4`: pass such values
    /// explicitly when they are known.
    pub fn from_elastic(young: f64, poisson: f64, scale: f64) -> Self {
        let k_n = scale * young / (1.0 - poisson * poisson);
        ContactParams {
            normal_stiffness: k_n,
            shear_stiffness: k_n / (2.0 * (1.0 + poisson)),
            friction: 0.0,
            cohesion: 0.0,
            damping_ratio: 0.0,
        }
    }

    /// The same stiffnesses with joint strength `friction` [rad] and `cohesion` [Pa].
    pub fn with_strength(self, friction: f64, cohesion: f64) -> Self {
        ContactParams {
            friction,
            cohesion,
            ..self
        }
    }

    /// The same parameters with normal damping ratio `zeta`.
    pub fn with_damping(self, zeta: f64) -> Self {
        ContactParams {
            damping_ratio: zeta,
            ..self
        }
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), ContactError> {
        let checks: [(&'static str, f64, bool, &'static str); 5] = [
            (
                "normal_stiffness",
                self.normal_stiffness,
                self.normal_stiffness > 0.0 && self.normal_stiffness.is_finite(),
                "must be positive and finite",
            ),
            (
                "shear_stiffness",
                self.shear_stiffness,
                self.shear_stiffness >= 0.0 && self.shear_stiffness.is_finite(),
                "must be non-negative and finite",
            ),
            (
                "friction",
                self.friction,
                self.friction >= 0.0 && self.friction < std::f64::consts::FRAC_PI_2,
                "must be in [0, pi/2) radians",
            ),
            (
                "cohesion",
                self.cohesion,
                self.cohesion >= 0.0 && self.cohesion.is_finite(),
                "must be non-negative and finite",
            ),
            (
                "damping_ratio",
                self.damping_ratio,
                self.damping_ratio >= 0.0 && self.damping_ratio.is_finite(),
                "must be non-negative and finite",
            ),
        ];
        for (name, value, ok, reason) in checks {
            if !ok {
                return Err(ContactError::InvalidParameter {
                    name,
                    value,
                    reason,
                });
            }
        }
        Ok(())
    }

    /// The larger of the two contact stiffnesses [Pa].
    pub fn max_stiffness(&self) -> f64 {
        self.normal_stiffness.max(self.shear_stiffness)
    }

    /// Stable time step [s] of the explicit central-difference scheme for a contact spring
    /// between nodes of lumped mass at least `mass_min` [kg per m of thickness].
    ///
    /// Two masses `m` on a spring `k` vibrate at `omega^2 = k / m_red` with the reduced
    /// mass `m_red = m / 2` in the worst (equal-mass) case, so
    /// `dt_crit = 2 / omega = sqrt(2 m / k)`; with damping ratio `zeta` the bound shrinks
    /// by `sqrt(1 + zeta^2) - zeta`. `k` is [`Self::joint_stiffness`]: along a closed
    /// joint every node is both a contact node and the end of the facing side's edges, so
    /// its own springs and those of the node facing it load the same mass. The solver
    /// combines this with its element bound and applies its safety factor.
    pub fn critical_dt(&self, mass_min: f64) -> f64 {
        let z = self.damping_ratio;
        (2.0 * mass_min / self.joint_stiffness()).sqrt() * ((1.0 + z * z).sqrt() - z)
    }

    /// The stiffness [Pa] a node of a closed joint feels: `2 (k_n + k_s)`, the normal and
    /// the shear spring of its own contact and of the facing node's, whose edge it ends.
    /// (With `max(k_n, k_s)` alone, a direct-shear joint of Mohr-Coulomb elements that
    /// had just separated gained energy at the default safety of 0.8 and blew up;
    /// `data/direct_shear/README.md`.)
    pub fn joint_stiffness(&self) -> f64 {
        2.0 * (self.normal_stiffness + self.shear_stiffness)
    }
}

/// No joint on this element face (an entry of [`ContactConfig::face_joints`]).
pub const NO_JOINT: u32 = u32::MAX;

/// Configuration of a [`crate::ContactSystem`]: broad-phase skin, depth limit, the
/// table of law parameters per (node material, edge material) and the joints.
///
/// A joint is a set of element faces with a law of its own: an exposed edge on a joint
/// face takes the joint's law against every node, whatever the materials (the joint is a
/// property of the surface, as a bedding plane is). Every other edge takes the law of
/// the (node material, edge material) pair. The laws are looked up by *column*: column
/// `m < n_materials` is edge material `m`, column `n_materials + j` is joint `j`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactConfig {
    margin: f64,
    depth_limit: f64,
    vertex_tolerance: f64,
    n_materials: usize,
    table: Vec<ContactParams>,
    /// The law of each joint.
    joints: Vec<ContactParams>,
    /// Per element face (`4 element + local edge`): its joint, or [`NO_JOINT`]; empty
    /// when there are no joints.
    face_joint: Vec<u32>,
    /// Number of pair-list refreshes between full rebuilds of the bounding-volume trees;
    /// the refreshes in between only refit the trees (same topology, new boxes). 1 rebuilds
    /// at every refresh. Default 4 (see the benches: a rebuild costs a few refits, and a
    /// refitted tree degrades slowly under the small motions between refreshes).
    pub rebuild_interval: u32,
}

impl ContactConfig {
    /// A configuration with `n_materials` materials and `table[node_mat * n + edge_mat]`
    /// the parameters for a node of material `node_mat` against an edge of `edge_mat`.
    ///
    /// - `margin` [m]: Verlet skin of the broad phase; the candidate pair list is rebuilt
    ///   when any candidate node has moved more than `margin / 2` since the last build.
    ///   Take several steps' worth of motion (e.g. 1-5 % of the element size).
    /// - `depth_limit` [m]: largest penetration `y'` that still counts as contact (eq. 6);
    ///   keeps nodes deep inside a neighbour from snapping to far edges. Take a fraction of
    ///   the element size (e.g. 0.25 h).
    pub fn new(
        margin: f64,
        depth_limit: f64,
        n_materials: usize,
        table: Vec<ContactParams>,
    ) -> Result<Self, ContactError> {
        if !(margin > 0.0 && margin.is_finite()) {
            return Err(ContactError::InvalidParameter {
                name: "margin",
                value: margin,
                reason: "must be positive and finite",
            });
        }
        if !(depth_limit > 0.0 && depth_limit.is_finite()) {
            return Err(ContactError::InvalidParameter {
                name: "depth_limit",
                value: depth_limit,
                reason: "must be positive and finite",
            });
        }
        // Each edge's record holds its material in 16 bits (see `narrow::edge_table`). Checked
        // before the table, whose size (the count squared) could not be held anyway.
        let max = u16::MAX as usize + 1;
        if n_materials > max {
            return Err(ContactError::TooManyMaterials { n_materials, max });
        }
        if n_materials == 0 || table.len() != n_materials * n_materials {
            return Err(ContactError::TableSize {
                len: table.len(),
                expected: n_materials * n_materials,
                n_materials,
            });
        }
        for p in &table {
            p.validate()?;
        }
        Ok(ContactConfig {
            margin,
            depth_limit,
            vertex_tolerance: 1e-9,
            n_materials,
            table,
            joints: Vec::new(),
            face_joint: Vec::new(),
            rebuild_interval: 4,
        })
    }

    /// The same configuration with joints: `joints[j]` the law of joint `j`, and
    /// `face_joint[4 e + k]` the joint of face `k` of element `e` ([`NO_JOINT`] where
    /// none; one entry per face of every element the system will be given).
    pub fn with_joints(
        mut self,
        joints: Vec<ContactParams>,
        face_joint: Vec<u32>,
    ) -> Result<Self, ContactError> {
        // Each edge's record holds its law column in 16 bits (see `narrow::edge_table`).
        let max = u16::MAX as usize + 1;
        if self.n_materials + joints.len() > max {
            return Err(ContactError::TooManyMaterials {
                n_materials: self.n_materials + joints.len(),
                max,
            });
        }
        for p in &joints {
            p.validate()?;
        }
        if let Some(&j) = face_joint
            .iter()
            .find(|&&j| j != NO_JOINT && j as usize >= joints.len())
        {
            return Err(ContactError::InvalidParameter {
                name: "face_joint",
                value: j as f64,
                reason: "names a joint that has no law",
            });
        }
        self.joints = joints;
        self.face_joint = face_joint;
        Ok(self)
    }

    /// The same configuration (faces included) with new joint laws, one per joint (the
    /// strength reduction's trials).
    pub fn with_joint_laws(&self, joints: Vec<ContactParams>) -> Result<Self, ContactError> {
        if joints.len() != self.joints.len() {
            return Err(ContactError::LengthMismatch {
                what: "joints",
                len: joints.len(),
                expected: self.joints.len(),
            });
        }
        self.clone().with_joints(joints, self.face_joint.clone())
    }

    /// The law of each joint.
    pub fn joints(&self) -> &[ContactParams] {
        &self.joints
    }

    /// Per element face (`4 element + local edge`): its joint or [`NO_JOINT`] (empty
    /// without joints).
    pub fn face_joints(&self) -> &[u32] {
        &self.face_joint
    }

    /// Number of law columns: the materials, then the joints.
    pub fn n_columns(&self) -> usize {
        self.n_materials + self.joints.len()
    }

    /// The law column of face `local` of element `element` of material `material`: its
    /// joint's, or its material's.
    pub fn face_column(&self, element: u32, local: u8, material: u32) -> u32 {
        match self.face_joint.get(4 * element as usize + local as usize) {
            Some(&j) if j != NO_JOINT => self.n_materials as u32 + j,
            _ => material,
        }
    }

    /// Parameters for a node of material `node_material` against an edge of law column
    /// `column` (see [`Self::face_column`]).
    pub fn column_params(&self, node_material: u32, column: u32) -> &ContactParams {
        match (column as usize).checked_sub(self.n_materials) {
            Some(j) => &self.joints[j],
            None => self.params(node_material, column),
        }
    }

    /// Whether `other` differs from `self` in the laws only (same skin, depth limit,
    /// tolerance, materials and joint faces).
    pub fn same_geometry(&self, other: &ContactConfig) -> bool {
        self.margin == other.margin
            && self.depth_limit == other.depth_limit
            && self.vertex_tolerance == other.vertex_tolerance
            && self.n_materials == other.n_materials
            && self.joints.len() == other.joints.len()
            && self.face_joint == other.face_joint
            && self.rebuild_interval == other.rebuild_interval
    }

    /// One material: the same `params` for every pair.
    pub fn uniform(
        margin: f64,
        depth_limit: f64,
        params: ContactParams,
    ) -> Result<Self, ContactError> {
        Self::new(margin, depth_limit, 1, vec![params])
    }

    /// Sets the relative tolerance on `x'` at the ends of an edge (default 1e-9): a node
    /// within `tol * L` of a vertex counts as over the edge, so that round-off cannot let a
    /// node slip between two edges that meet there (see the vertex rule in the narrow
    /// phase).
    pub fn with_vertex_tolerance(mut self, tol: f64) -> Result<Self, ContactError> {
        if !(0.0..0.01).contains(&tol) {
            return Err(ContactError::InvalidParameter {
                name: "vertex_tolerance",
                value: tol,
                reason: "must be in [0, 0.01)",
            });
        }
        self.vertex_tolerance = tol;
        Ok(self)
    }

    /// Verlet skin [m].
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// Largest penetration that counts as contact [m].
    pub fn depth_limit(&self) -> f64 {
        self.depth_limit
    }

    /// Relative tolerance on `x'` at the edge ends.
    pub fn vertex_tolerance(&self) -> f64 {
        self.vertex_tolerance
    }

    /// Number of materials in the table.
    pub fn n_materials(&self) -> usize {
        self.n_materials
    }

    /// Parameters for a node of material `node_material` against an edge of
    /// `edge_material`.
    pub fn params(&self, node_material: u32, edge_material: u32) -> &ContactParams {
        &self.table[node_material as usize * self.n_materials + edge_material as usize]
    }

    /// The smallest [`ContactParams::critical_dt`] over the table and the joints, for
    /// nodes of mass at least `mass_min`.
    pub fn critical_dt(&self, mass_min: f64) -> f64 {
        self.table
            .iter()
            .chain(&self.joints)
            .map(|p| p.critical_dt(mass_min))
            .fold(f64::INFINITY, f64::min)
    }

    /// The largest stiffness in the table and the joints [Pa].
    pub fn max_stiffness(&self) -> f64 {
        self.table
            .iter()
            .chain(&self.joints)
            .map(ContactParams::max_stiffness)
            .fold(0.0, f64::max)
    }
}

/// Law constants derived once from [`ContactParams`] (tan of the friction angle).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Law {
    pub k_n: f64,
    pub k_s: f64,
    pub tan_phi: f64,
    pub cohesion: f64,
    /// `2 zeta sqrt(k_n)`: the dashpot's coefficient is this times `sqrt(m_eff)` (zero,
    /// and no dashpot, without damping).
    pub damping: f64,
}

impl From<&ContactParams> for Law {
    fn from(p: &ContactParams) -> Self {
        Law {
            k_n: p.normal_stiffness,
            k_s: p.shear_stiffness,
            tan_phi: p.friction.tan(),
            cohesion: p.cohesion,
            damping: 2.0 * p.damping_ratio * p.normal_stiffness.sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ContactParams {
        ContactParams {
            normal_stiffness: 1.614e6,
            shear_stiffness: 4.03e5,
            friction: 30f64.to_radians(),
            cohesion: 9806.65,
            damping_ratio: 0.0,
        }
    }

    #[test]
    fn from_elastic_rule() {
        let p = ContactParams::from_elastic(9.80665e6, 0.3, 0.1498);
        assert!((p.normal_stiffness / 1.614e6 - 1.0).abs() < 1e-3);
        assert!((p.shear_stiffness - p.normal_stiffness / 2.6).abs() < 1e-6);
    }

    #[test]
    fn critical_dt_of_two_masses() {
        let p = paper();
        let m = 2.65; // 1 dm^2 of rock per m thickness shared by four nodes, roughly
        let dt = p.critical_dt(m);
        // The joint stiffness: both springs of the node's own contact and of the facing
        // node's, 2 (k_n + k_s).
        let k = 2.0 * (p.normal_stiffness + p.shear_stiffness);
        assert!((dt - (2.0 * m / k).sqrt()).abs() < 1e-15);
        // Damping can only shorten it.
        assert!(p.with_damping(0.5).critical_dt(m) < dt);
    }

    #[test]
    fn config_validation() {
        assert!(ContactConfig::uniform(0.01, 0.1, paper()).is_ok());
        assert!(matches!(
            ContactConfig::uniform(0.0, 0.1, paper()),
            Err(ContactError::InvalidParameter { name: "margin", .. })
        ));
        assert!(matches!(
            ContactConfig::new(0.01, 0.1, 2, vec![paper(); 3]),
            Err(ContactError::TableSize { expected: 4, .. })
        ));
        let mut bad = paper();
        bad.friction = 2.0;
        assert!(matches!(
            ContactConfig::uniform(0.01, 0.1, bad),
            Err(ContactError::InvalidParameter {
                name: "friction",
                ..
            })
        ));
        let c = ContactConfig::new(0.01, 0.1, 2, vec![paper(); 4]).unwrap();
        assert_eq!(c.params(1, 0), &paper());
    }

    #[test]
    fn a_joint_face_takes_the_joints_law_against_every_material() {
        let mut joint = paper();
        joint.friction = 20f64.to_radians();
        joint.normal_stiffness = 9e9;
        // Two elements; face 2 of element 1 is on joint 0.
        let mut faces = vec![NO_JOINT; 8];
        faces[4 + 2] = 0;
        let c = ContactConfig::new(0.01, 0.1, 2, vec![paper(); 4])
            .unwrap()
            .with_joints(vec![joint], faces)
            .unwrap();
        assert_eq!(c.n_columns(), 3);
        assert_eq!(c.face_column(1, 2, 1), 2);
        assert_eq!(c.face_column(1, 1, 1), 1);
        assert_eq!(c.face_column(0, 2, 0), 0);
        for node_material in 0..2 {
            assert_eq!(c.column_params(node_material, 2), &joint);
            assert_eq!(c.column_params(node_material, 1), &paper());
        }
        // The stiffer joint sets the time step and the largest stiffness.
        assert_eq!(c.max_stiffness(), 9e9);
        assert_eq!(c.critical_dt(1.0), joint.critical_dt(1.0));
        // New laws keep the faces; a face naming a joint without a law is refused.
        let weaker = c.with_joint_laws(vec![paper()]).unwrap();
        assert!(weaker.same_geometry(&c) && weaker != c);
        assert!(c.with_joint_laws(vec![]).is_err());
        let bad = ContactConfig::uniform(0.01, 0.1, paper())
            .unwrap()
            .with_joints(vec![paper()], vec![1, NO_JOINT, NO_JOINT, NO_JOINT]);
        assert!(matches!(
            bad,
            Err(ContactError::InvalidParameter {
                name: "face_joint",
                ..
            })
        ));
    }

    #[test]
    fn more_materials_than_an_edge_record_holds_are_refused_with_the_limit() {
        // An edge's record holds its material in 16 bits: 65536 materials at most (refused
        // before the table, which for 65537 materials could not be made).
        let err = ContactConfig::new(0.01, 0.1, 65_537, Vec::new()).unwrap_err();
        assert!(matches!(
            err,
            ContactError::TooManyMaterials {
                n_materials: 65_537,
                max: 65_536
            }
        ));
        assert!(err.to_string().contains("at most 65536"), "{err}");
        // At the limit the table is the next check.
        assert!(matches!(
            ContactConfig::new(0.01, 0.1, 65_536, Vec::new()),
            Err(ContactError::TableSize { .. })
        ));
    }
}
