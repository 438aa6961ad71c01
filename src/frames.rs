//! Writing frames of a running model to the HDF5 output (the observer side of a run).

use flem_core::separation::corner_stress;
use flem_core::{Model, SeparationEvent, State};
use flem_io::output::{AttrScalar, Field, FieldValues, FrameData, H5Writer, OutputError};
use flem_io::scenario::{OutputInterval, OutputSpec};

/// Decides when to write and turns the state into output arrays; buffers are reused, so
/// writing a frame allocates nothing in the solver's arrays.
pub struct FrameWriter {
    writer: H5Writer,
    interval: OutputInterval,
    next_time: f64,
    last_step: Option<u64>,
    position: Vec<[f64; 2]>,
    displacement: Vec<[f64; 2]>,
    velocity: Vec<[f64; 2]>,
    stress: Vec<[f64; 4]>,
    group: Vec<u32>,
    separated: Vec<u8>,
    junction_size: Vec<u32>,
    plastic_state: Vec<u8>,
    plastic_strain: Vec<f64>,
    /// Per element node, the stress of its element at that corner; `None` unless
    /// `[output] corner_stress = true`.
    corner_stress: Option<Vec<[f64; 4]>>,
    contacts: ContactTable,
}

/// The contacts of one step (kept when a frame may be written at it), and the output
/// columns and per-element-node force made from them when the frame is written.
#[derive(Default)]
struct ContactTable {
    /// The step `records` are of (`None`: no contact in the model, or none kept).
    step: Option<u64>,
    records: Vec<flem_contact::ContactRecord>,
    node: Vec<u32>,
    element: Vec<u32>,
    local: Vec<u8>,
    point: Vec<[f64; 2]>,
    normal_force: Vec<f64>,
    shear_force: Vec<f64>,
    sliding: Vec<u8>,
    /// Sum of the contact forces on each element node [N/m].
    force: Vec<[f64; 2]>,
}

impl ContactTable {
    /// The columns and the contact force per element node of the kept records, on the
    /// current configuration (the records are of this very state).
    fn fill(&mut self, model: &Model, state: &State) {
        self.node.clear();
        self.element.clear();
        self.local.clear();
        self.point.clear();
        self.normal_force.clear();
        self.shear_force.clear();
        self.sliding.clear();
        self.force.clear();
        self.force.resize(model.nodes.len(), [0.0; 2]);
        for r in &self.records {
            self.node.push(r.node);
            self.element.push(r.element);
            self.local.push(r.local);
            self.point.push(r.point);
            self.normal_force.push(r.normal_force);
            self.shear_force.push(r.shear_force);
            self.sliding.push(u8::from(r.sliding));
            // The force on p, and its opposite shared by the edge's ends as eqs. (11)-(12).
            let tangent = [r.normal[1], -r.normal[0]];
            let f = [
                -(r.normal_force * r.normal[0] + r.shear_force * tangent[0]),
                -(r.normal_force * r.normal[1] + r.shear_force * tangent[1]),
            ];
            let (i, j) = (
                4 * r.element as usize + r.local as usize,
                4 * r.element as usize + (r.local as usize + 1) % 4,
            );
            let (xi, xj) = (
                state.motion[model.nodes.group[i] as usize].x,
                state.motion[model.nodes.group[j] as usize].x,
            );
            let len2 = (xj[0] - xi[0]).powi(2) + (xj[1] - xi[1]).powi(2);
            let w = (((r.point[0] - xi[0]) * (xj[0] - xi[0])
                + (r.point[1] - xi[1]) * (xj[1] - xi[1]))
                / len2)
                .clamp(0.0, 1.0);
            for d in 0..2 {
                self.force[r.node as usize][d] += f[d];
                self.force[i][d] -= (1.0 - w) * f[d];
                self.force[j][d] -= w * f[d];
            }
        }
    }
}

/// Up to this many contacts are kept every step (so the stage-end frame has them);
/// beyond, only at the steps where a regular frame is due.
const CONTACTS_ALWAYS_KEPT: usize = 1 << 16;

impl FrameWriter {
    /// Writes frames to `writer` at the interval and with the fields `output` asks for.
    pub fn new(writer: H5Writer, output: &OutputSpec) -> Self {
        FrameWriter {
            writer,
            interval: output.every,
            next_time: 0.0,
            last_step: None,
            position: Vec::new(),
            displacement: Vec::new(),
            velocity: Vec::new(),
            stress: Vec::new(),
            group: Vec::new(),
            separated: Vec::new(),
            junction_size: Vec::new(),
            plastic_state: Vec::new(),
            plastic_strain: Vec::new(),
            corner_stress: output.corner_stress.then(Vec::new),
            contacts: ContactTable::default(),
        }
    }

    /// Whether the `count` contacts of this state are to be kept: a frame may be written
    /// at this step (see [`CONTACTS_ALWAYS_KEPT`]).
    pub fn wants_contacts(&self, state: &State, count: usize) -> bool {
        count <= CONTACTS_ALWAYS_KEPT || self.due(state)
    }

    /// Before a step to `step` at `time`: whether [`wants_contacts`](Self::wants_contacts)
    /// may say yes after it (`last_count`, the contacts of the step before, stands for the
    /// step's own; where it is above [`CONTACTS_ALWAYS_KEPT`] and the step's falls to it, that
    /// step's contacts are missed, as they would be one step later).
    pub fn may_want_contacts(&self, step: u64, time: f64, last_count: usize) -> bool {
        last_count <= CONTACTS_ALWAYS_KEPT || self.due_at(step, time)
    }

    /// Keeps the contacts of the current state for a frame of this step (a copy; the
    /// columns are made only when the frame is written).
    pub fn offer_contacts(&mut self, state: &State, records: &[flem_contact::ContactRecord]) {
        self.contacts.step = Some(state.step);
        self.contacts.records.clear();
        self.contacts.records.extend_from_slice(records);
    }

    /// Whether the regular interval asks for a frame now.
    pub fn due(&self, state: &State) -> bool {
        self.due_at(state.step, state.time)
    }

    /// Whether the regular interval asks for a frame at step `step`, time `time`.
    fn due_at(&self, step: u64, time: f64) -> bool {
        match self.interval {
            OutputInterval::Steps(n) => step.is_multiple_of(n),
            OutputInterval::Time(_) => time >= self.next_time,
        }
    }

    /// Whether a frame of this very step is already written.
    pub fn has_step(&self, step: u64) -> bool {
        self.last_step == Some(step)
    }

    /// Writes a frame of the current state.
    pub fn write(
        &mut self,
        model: &Model,
        state: &State,
        stage: usize,
        stage_name: &str,
    ) -> Result<u64, OutputError> {
        state.element_node_positions(model, &mut self.position);
        state.element_node_displacements(model, &mut self.displacement);
        state.element_node_velocities(model, &mut self.velocity);
        state.element_stresses(model, &mut self.stress);
        self.group.clear();
        self.group.extend_from_slice(&model.nodes.group);
        if self.junction_size.len() != model.n_junctions {
            self.junction_size = vec![0; model.n_junctions];
            for &j in &model.nodes.junction {
                self.junction_size[j as usize] += 1;
            }
        }
        self.separated.clear();
        self.separated
            .extend(
                model
                    .nodes
                    .group
                    .iter()
                    .zip(&model.nodes.junction)
                    .map(|(&g, &j)| {
                        let members = model.groups.members_of(g as usize).len() as u32;
                        u8::from(members < self.junction_size[j as usize])
                    }),
            );
        self.plastic_state.clear();
        self.plastic_state
            .extend(state.plastic.iter().map(|p| worst_plastic_state(*p)));
        self.plastic_strain.clear();
        self.plastic_strain.extend(
            state
                .points
                .iter()
                .map(|p| p.iter().map(|q| q.plastic_shear_strain).sum::<f64>() / 4.0),
        );
        let with_contacts = self.contacts.step == Some(state.step);
        if with_contacts {
            self.contacts.fill(model, state);
        }
        let c = &self.contacts;
        let n_contacts = [("n_contacts", AttrScalar::U64(c.node.len() as u64))];
        let contact_fields = [
            Field::node("contact_force", 2, FieldValues::F64(flat2(&c.force))),
            Field::other("contact_node", 1, FieldValues::U32(&c.node)),
            Field::other("contact_element", 1, FieldValues::U32(&c.element)),
            Field::other("contact_local", 1, FieldValues::U8(&c.local)),
            Field::other("contact_point", 2, FieldValues::F64(flat2(&c.point))),
            Field::other("contact_normal_force", 1, FieldValues::F64(&c.normal_force)),
            Field::other("contact_shear_force", 1, FieldValues::F64(&c.shear_force)),
            Field::other("contact_sliding", 1, FieldValues::U8(&c.sliding)),
        ];
        let base = [
            Field::node("position", 2, FieldValues::F64(flat2(&self.position))),
            Field::node(
                "displacement",
                2,
                FieldValues::F64(flat2(&self.displacement)),
            ),
            Field::node("velocity", 2, FieldValues::F64(flat2(&self.velocity))),
            Field::cell("stress", 4, FieldValues::F64(flat4(&self.stress))),
            Field::node("group", 1, FieldValues::U32(&self.group)),
            Field::node("separated", 1, FieldValues::U8(&self.separated)),
            Field::cell("plastic_state", 1, FieldValues::U8(&self.plastic_state)),
            Field::cell("plastic_strain", 1, FieldValues::F64(&self.plastic_strain)),
        ];
        let mut fields: Vec<Field<'_>> = base.to_vec();
        if let Some(corner_stress) = &mut self.corner_stress {
            fill_corner_stress(model, state, corner_stress);
            fields.push(Field::node(
                "corner_stress",
                4,
                FieldValues::F64(flat4(corner_stress)),
            ));
        }
        if with_contacts {
            fields.extend_from_slice(&contact_fields);
        }
        let frame = FrameData {
            time: state.time,
            step: state.step,
            stage: stage as u32,
            stage_name,
            fields: &fields,
            attrs: if with_contacts { &n_contacts } else { &[] },
        };
        let index = self.writer.write_frame(&frame)?;
        self.last_step = Some(state.step);
        if let OutputInterval::Time(dt) = self.interval {
            while self.next_time <= state.time {
                self.next_time += dt;
            }
        }
        Ok(index)
    }

    /// Appends separation events to the `/separation` table (`time` [s], `junction`
    /// (initial mesh point), `cause`: 1 shear, 2 tension), committed with the next frame.
    pub fn separations(&mut self, events: &[SeparationEvent]) -> Result<(), OutputError> {
        let time: Vec<f64> = events.iter().map(|e| e.time).collect();
        let junction: Vec<u32> = events.iter().map(|e| e.junction).collect();
        let cause: Vec<u8> = events.iter().map(|e| e.cause as u8).collect();
        self.writer
            .append_series("/separation/time", FieldValues::F64(&time))?;
        self.writer
            .append_series("/separation/junction", FieldValues::U32(&junction))?;
        self.writer
            .append_series("/separation/cause", FieldValues::U8(&cause))
    }

    /// The frame schedule `(next frame time, step of the last frame)`, for a restart
    /// checkpoint.
    pub fn schedule(&self) -> (f64, Option<u64>) {
        (self.next_time, self.last_step)
    }

    /// Restores a schedule saved by [`schedule`](Self::schedule) (restart).
    pub fn set_schedule(&mut self, next_time: f64, last_step: Option<u64>) {
        self.next_time = next_time;
        self.last_step = last_step;
    }

    /// The HDF5 writer, for other series (monitor histories).
    pub fn writer_mut(&mut self) -> &mut H5Writer {
        &mut self.writer
    }

    /// Frames committed so far.
    pub fn frames_written(&self) -> u64 {
        self.writer.frames_written()
    }

    /// Output path.
    pub fn path(&self) -> &std::path::Path {
        self.writer.path()
    }

    /// Flushes and closes the file.
    pub fn close(self) -> Result<(), OutputError> {
        self.writer.close()
    }
}

/// The stress of each element at each of its corners (element node `4e + k` is corner
/// `k` of element `e`): what the separation test evaluates there (METHOD.md eq. 4).
fn fill_corner_stress(model: &Model, state: &State, out: &mut Vec<[f64; 4]>) {
    out.clear();
    out.extend(
        (0..model.n_elements())
            .flat_map(|e| (0..4).map(move |k| corner_stress(model, state, e, k))),
    );
}

fn flat2(v: &[[f64; 2]]) -> &[f64] {
    v.as_flattened()
}

fn flat4(v: &[[f64; 4]]) -> &[f64] {
    v.as_flattened()
}

/// The most severe plastic state of an element's sub-triangles: yielding now (tension
/// before shear) over yielded in the past over never yielded. Codes as
/// `flem_core::mohr_coulomb::PlasticState`: 0 elastic, 1 shear, 2 tension, 3 past.
fn worst_plastic_state(states: [u8; 4]) -> u8 {
    let rank = |s: u8| match s {
        2 => 3,
        1 => 2,
        3 => 1,
        _ => 0,
    };
    states.into_iter().max_by_key(|&s| rank(s)).unwrap_or(0)
}
