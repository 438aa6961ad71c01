//! Sample data shared by the tests of the output modules.

use super::{AttrScalar, Field, FieldValues, FileHeader, FrameData, MeshData};

/// Two unit squares side by side, 8 element nodes on 6 junctions.
pub(crate) struct SampleMesh {
    pub element_nodes: Vec<u32>,
    pub junction: Vec<u32>,
    pub reference_position: Vec<f64>,
    pub material: Vec<u32>,
    pub density: Vec<f64>,
}

impl SampleMesh {
    pub(crate) fn new() -> Self {
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mut reference_position = Vec::new();
        for e in 0..2 {
            for c in corners {
                reference_position.push(c[0] + f64::from(e));
                reference_position.push(c[1]);
            }
        }
        SampleMesh {
            element_nodes: (0..8).collect(),
            junction: vec![0, 1, 4, 3, 1, 2, 5, 4],
            reference_position,
            material: vec![0, 1],
            density: vec![2650.0, 1800.5],
        }
    }

    pub(crate) fn data<'a>(&'a self, extra: &'a [Field<'a>]) -> MeshData<'a> {
        MeshData {
            element_nodes: &self.element_nodes,
            junction: &self.junction,
            reference_position: &self.reference_position,
            material: &self.material,
            extra,
        }
    }
}

pub(crate) fn header() -> FileHeader {
    FileHeader {
        flem_version: "0.1.0-test".into(),
        scenario: "[model]\nname = \"two blocks\" # ü, <&>\n".into(),
    }
}

/// Owned arrays of one sample frame, for `n_element_nodes` element nodes.
pub(crate) struct SampleFrame {
    pub time: f64,
    pub step: u64,
    pub stage: u32,
    pub stage_name: String,
    pub position: Vec<f64>,
    pub displacement: Vec<f64>,
    pub velocity: Vec<f64>,
    pub stress: Vec<f64>,
    pub group: Vec<u32>,
    pub separated: Vec<u8>,
    pub plastic_strain: Vec<f64>,
    pub contacts: Vec<f64>,
    pub attrs: Vec<(&'static str, AttrScalar)>,
}

impl SampleFrame {
    /// Frame `k` of a run on a mesh with `n_element_nodes` element nodes
    /// (4 per element) and the given reference positions.
    pub(crate) fn new(k: u64, reference_position: &[f64]) -> Self {
        let nn = reference_position.len() / 2;
        let ne = nn / 4;
        let kf = k as f64;
        let displacement: Vec<f64> = (0..2 * nn)
            .map(|i| 1e-3 * kf * (i as f64 * 0.37).sin() + 1e-17 * i as f64)
            .collect();
        let position = reference_position
            .iter()
            .zip(&displacement)
            .map(|(x, u)| x + u)
            .collect();
        let mut velocity: Vec<f64> = (0..2 * nn).map(|i| 0.1 / (1.0 + i as f64 + kf)).collect();
        velocity[0] = -0.0;
        let stress = (0..4 * ne)
            .map(|i| -1.0e5 * (i as f64 + 1.0) * (kf + 0.5))
            .collect();
        let mut plastic_strain: Vec<f64> = (0..ne).map(|e| 1e-4 * (e as f64) * kf).collect();
        plastic_strain[0] = f64::MIN_POSITIVE / 8.0; // subnormal
        let n_contacts = (k % 3) as usize; // 0, 1, 2 rows
        let contacts = (0..3 * n_contacts).map(|i| i as f64 + 0.25).collect();
        SampleFrame {
            time: 0.5 * kf,
            step: 100 * k,
            stage: u32::from(k >= 2),
            stage_name: if k >= 2 {
                "load".into()
            } else {
                "gravity".into()
            },
            position,
            displacement,
            velocity,
            stress,
            group: (0..nn as u32).map(|i| i / 4 + k as u32).collect(),
            separated: (0..nn)
                .map(|i| u8::from((i + k as usize).is_multiple_of(2)))
                .collect(),
            plastic_strain,
            contacts,
            attrs: vec![
                ("n_contacts", AttrScalar::U64(n_contacts as u64)),
                ("energy", AttrScalar::F64(-1.5 * kf)),
                ("note", AttrScalar::Str(format!("frame {k}"))),
            ],
        }
    }

    pub(crate) fn fields(&self) -> Vec<Field<'_>> {
        vec![
            Field::node("position", 2, FieldValues::F64(&self.position)),
            Field::node("displacement", 2, FieldValues::F64(&self.displacement)),
            Field::node("velocity", 2, FieldValues::F64(&self.velocity)),
            Field::cell("stress", 4, FieldValues::F64(&self.stress)),
            Field::node("group", 1, FieldValues::U32(&self.group)),
            Field::node("separated", 1, FieldValues::U8(&self.separated)),
            Field::cell("plastic_strain", 1, FieldValues::F64(&self.plastic_strain)),
            Field::other("contacts", 3, FieldValues::F64(&self.contacts)),
        ]
    }

    pub(crate) fn data<'a>(&'a self, fields: &'a [Field<'a>]) -> FrameData<'a> {
        FrameData {
            time: self.time,
            step: self.step,
            stage: self.stage,
            stage_name: &self.stage_name,
            fields,
            attrs: &self.attrs,
        }
    }
}
