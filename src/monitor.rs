//! `[[monitor]]` histories: quantities at a point or over a set, sampled while the run
//! goes into `/history/<name>/{time,step,value}` (appendable f64 series) and optional
//! CSV files.
//!
//! A monitor samples at step 0 (the state before the first step of the run), at every
//! step of the run that is a multiple of its `every_steps`, and at the last step. The
//! samples are buffered by the HDF5 writer and committed with the next frame, or by a
//! flush once [`COMMIT_INTERVAL`] of wall time has passed since the last commit, so a
//! reader (or a run killed on the way) sees every sample up to a few seconds old. CSV
//! lines are flushed one by one.

use std::fs::File;
use std::io::{LineWriter, Write as _};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use flem_core::element::mean_stress;
use flem_core::stage::{measure_unbalanced_ratio, StepInfo};
use flem_core::step::kinetic_energy;
use flem_core::{DofKind, Model, State};
use flem_io::mesh::Mesh;
use flem_io::output::{FieldValues, H5Writer, OutputError};
use flem_io::scenario::{
    MonitorComponent, MonitorQuantity, MonitorReduce, MonitorTarget, Scenario, ScenarioError,
};

/// Longest wall time buffered samples wait for a commit when no frame is written.
pub const COMMIT_INTERVAL: Duration = Duration::from_secs(2);

/// What a monitor samples over, resolved to model entities.
enum Target {
    /// The whole model.
    Model,
    /// Mesh points, as the element nodes at each: `nodes[start[i]..start[i + 1]]`.
    Points { start: Vec<usize>, nodes: Vec<u32> },
    /// Elements.
    Elements(Vec<u32>),
}

/// Why the last sample was taken.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Origin {
    /// Before the first step of the run.
    Start,
    /// After a step.
    Step,
}

struct Monitor {
    quantity: MonitorQuantity,
    component: Option<MonitorComponent>,
    reduce: MonitorReduce,
    every_steps: u64,
    target: Target,
    time_path: String,
    step_path: String,
    value_path: String,
    csv: Option<(PathBuf, LineWriter<File>)>,
    last: Option<(u64, Origin)>,
    /// Samples taken since the start of the run.
    samples: u64,
}

/// The sampling state of the monitors, as a restart checkpoint keeps it.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MonitorsSnapshot {
    /// Separation events since the start of the run.
    pub separations: u64,
    /// Per monitor: the step of its last sample and whether that sample was taken
    /// after a step (`false`: the sample before the first step of the run).
    pub last: Vec<Option<(u64, bool)>>,
    /// Per monitor: samples taken (the length of each of its three series).
    pub samples: Vec<u64>,
}

/// The monitors of a run.
pub struct Monitors {
    items: Vec<Monitor>,
    /// Separation events since the start of the run.
    separations: u64,
    /// Samples appended since the last commit.
    pending: bool,
    last_commit: Instant,
    groups: Vec<u32>,
}

impl Monitors {
    /// Resolves the scenario's monitors on the mesh and model and creates their CSV files
    /// (relative paths are taken from the folder of `output`).
    ///
    /// # Errors
    /// A monitor point off the mesh (located), or a CSV file that cannot be created.
    pub fn new(
        scenario: &Scenario,
        mesh: &Mesh,
        model: &Model,
        output: &Path,
    ) -> Result<Monitors, MonitorError> {
        // Element nodes at each mesh point, in id order.
        let n_points = model.n_junctions;
        let mut start = vec![0usize; n_points + 1];
        for &j in &model.nodes.junction {
            start[j as usize + 1] += 1;
        }
        for j in 0..n_points {
            start[j + 1] += start[j];
        }
        let mut fill = start.clone();
        let mut at_point = vec![0u32; model.nodes.len()];
        for (en, &j) in model.nodes.junction.iter().enumerate() {
            at_point[fill[j as usize]] = en as u32;
            fill[j as usize] += 1;
        }
        let of = |p: u32| &at_point[start[p as usize]..start[p as usize + 1]];
        let points_target = |points: &[u32]| {
            let mut s = vec![0usize];
            let mut nodes = Vec::new();
            for &p in points {
                nodes.extend_from_slice(of(p));
                s.push(nodes.len());
            }
            Target::Points { start: s, nodes }
        };

        let folder = output.parent().unwrap_or(Path::new(""));
        let mut items = Vec::with_capacity(scenario.monitors.len());
        for m in &scenario.monitors {
            let target = match &m.target {
                MonitorTarget::Model => Target::Model,
                MonitorTarget::Nodes(set) => points_target(&mesh.node_sets[&set.name]),
                MonitorTarget::Elements(set) => {
                    Target::Elements(mesh.element_sets[&set.name].clone())
                }
                MonitorTarget::Point { at, span } => {
                    let p = scenario.monitor_point(mesh, &m.name, *at, span)?;
                    if m.quantity == MonitorQuantity::Stress {
                        let mut elements: Vec<u32> = of(p).iter().map(|&en| en / 4).collect();
                        elements.sort_unstable();
                        elements.dedup();
                        Target::Elements(elements)
                    } else {
                        points_target(&[p])
                    }
                }
            };
            let csv = match &m.csv {
                None => None,
                Some(c) => {
                    let path = if c.is_absolute() {
                        c.clone()
                    } else {
                        folder.join(c)
                    };
                    let mut file = File::create(&path)
                        .map(LineWriter::new)
                        .map_err(|e| csv_error(&path, &e))?;
                    writeln!(file, "step,time,value").map_err(|e| csv_error(&path, &e))?;
                    Some((path, file))
                }
            };
            let base = format!("/history/{}", m.name);
            items.push(Monitor {
                quantity: m.quantity,
                component: m.component,
                reduce: m.reduce,
                every_steps: m.every_steps,
                target,
                time_path: format!("{base}/time"),
                step_path: format!("{base}/step"),
                value_path: format!("{base}/value"),
                csv,
                last: None,
                samples: 0,
            });
        }
        Ok(Monitors {
            items,
            separations: 0,
            pending: false,
            last_commit: Instant::now(),
            groups: Vec::new(),
        })
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Samples every monitor on the state before the first step of the run.
    pub fn start(
        &mut self,
        writer: &mut H5Writer,
        model: &Model,
        state: &State,
    ) -> Result<(), MonitorError> {
        for i in 0..self.items.len() {
            if self.items[i].last.is_none() {
                self.sample(i, writer, model, state, None, Origin::Start)?;
            }
        }
        Ok(())
    }

    /// After a step: samples the monitors due at this step of the run.
    pub fn step(
        &mut self,
        writer: &mut H5Writer,
        model: &Model,
        state: &State,
        info: &StepInfo,
    ) -> Result<(), MonitorError> {
        let mut any = false;
        for i in 0..self.items.len() {
            if state.step.is_multiple_of(self.items[i].every_steps) {
                self.sample(i, writer, model, state, Some(info), Origin::Step)?;
                any = true;
            }
        }
        if any {
            self.flush_if_due(writer)?;
        }
        Ok(())
    }

    /// At the end of the run: samples the monitors not yet sampled on this state.
    /// `info` is the report of the step that produced it, if one did.
    pub fn finish(
        &mut self,
        writer: &mut H5Writer,
        model: &Model,
        state: &State,
        info: Option<&StepInfo>,
    ) -> Result<(), MonitorError> {
        for i in 0..self.items.len() {
            if self.items[i].last != Some((state.step, Origin::Step)) {
                self.sample(i, writer, model, state, info, Origin::Step)?;
            }
        }
        Ok(())
    }

    /// The sampling state (for a restart checkpoint).
    pub fn snapshot(&self) -> MonitorsSnapshot {
        MonitorsSnapshot {
            separations: self.separations,
            last: self
                .items
                .iter()
                .map(|m| m.last.map(|(s, o)| (s, o == Origin::Step)))
                .collect(),
            samples: self.items.iter().map(|m| m.samples).collect(),
        }
    }

    /// The series each monitor writes, with the length `snapshot` says they have.
    pub fn series_lengths(&self, snapshot: &MonitorsSnapshot) -> Vec<(String, u64)> {
        let mut out = Vec::new();
        for (m, &n) in self.items.iter().zip(&snapshot.samples) {
            for p in [&m.time_path, &m.step_path, &m.value_path] {
                out.push((p.clone(), n));
            }
        }
        out
    }

    /// Restores the sampling state of a checkpoint (restart) and rewrites each CSV file
    /// with the samples the checkpoint had, read from `reader` (the run's output file).
    ///
    /// # Errors
    /// A snapshot of another set of monitors, a history missing from `reader`, or a CSV
    /// write error.
    pub fn restore(
        &mut self,
        snapshot: &MonitorsSnapshot,
        reader: &flem_io::output::H5Reader,
    ) -> Result<(), MonitorError> {
        let bad = |reason: String| {
            MonitorError::Output(OutputError::Create {
                path: reader.path().to_path_buf(),
                reason,
            })
        };
        if snapshot.last.len() != self.items.len() || snapshot.samples.len() != self.items.len() {
            return Err(bad(format!(
                "the checkpoint has {} monitors, the scenario {}",
                snapshot.samples.len(),
                self.items.len()
            )));
        }
        self.separations = snapshot.separations;
        for (i, m) in self.items.iter_mut().enumerate() {
            m.last = snapshot.last[i].map(|(s, after_step)| {
                (
                    s,
                    if after_step {
                        Origin::Step
                    } else {
                        Origin::Start
                    },
                )
            });
            m.samples = snapshot.samples[i];
            if let Some((path, file)) = &mut m.csv {
                let n = m.samples as usize;
                let read = |p: &str| {
                    reader
                        .series_f64(p)
                        .map_err(MonitorError::Output)
                        .and_then(|v| {
                            if v.len() < n {
                                Err(bad(format!(
                                    "{p} has {} samples, the checkpoint {n}",
                                    v.len()
                                )))
                            } else {
                                Ok(v)
                            }
                        })
                };
                let (time, step, value) = (
                    read(&m.time_path)?,
                    read(&m.step_path)?,
                    read(&m.value_path)?,
                );
                for k in 0..n {
                    writeln!(file, "{},{:e},{:e}", step[k] as u64, time[k], value[k])
                        .map_err(|e| csv_error(path, &e))?;
                }
            }
        }
        Ok(())
    }

    /// Counts separation events.
    pub fn separated(&mut self, events: usize) {
        self.separations += events as u64;
    }

    /// Tells that the writer committed (a frame was written): buffered samples are in.
    pub fn committed(&mut self) {
        self.pending = false;
        self.last_commit = Instant::now();
    }

    /// Commits buffered samples when the last commit is [`COMMIT_INTERVAL`] old.
    fn flush_if_due(&mut self, writer: &mut H5Writer) -> Result<(), MonitorError> {
        if self.pending && self.last_commit.elapsed() >= COMMIT_INTERVAL {
            writer.flush()?;
            self.committed();
        }
        Ok(())
    }

    fn sample(
        &mut self,
        i: usize,
        writer: &mut H5Writer,
        model: &Model,
        state: &State,
        info: Option<&StepInfo>,
        origin: Origin,
    ) -> Result<(), MonitorError> {
        let value = self.value(i, model, state, info);
        let m = &mut self.items[i];
        writer.append_series(&m.time_path, FieldValues::F64(&[state.time]))?;
        writer.append_series(&m.step_path, FieldValues::F64(&[state.step as f64]))?;
        writer.append_series(&m.value_path, FieldValues::F64(&[value]))?;
        if let Some((path, file)) = &mut m.csv {
            writeln!(file, "{},{:e},{:e}", state.step, state.time, value)
                .map_err(|e| csv_error(path, &e))?;
        }
        m.last = Some((state.step, origin));
        m.samples += 1;
        self.pending = true;
        Ok(())
    }

    fn value(&mut self, i: usize, model: &Model, state: &State, info: Option<&StepInfo>) -> f64 {
        let m = &self.items[i];
        let component = m.component.unwrap_or(MonitorComponent::X);
        match (m.quantity, &m.target) {
            (MonitorQuantity::UnbalancedRatio, _) => match info {
                Some(info) if info.ratio_checked => info.report.unbalanced_ratio,
                _ => measure_unbalanced_ratio(model, state),
            },
            (MonitorQuantity::KineticEnergy, _) => match info {
                Some(info) => info.report.kinetic_energy,
                None => kinetic_energy(model, state),
            },
            (MonitorQuantity::Contacts, _) => info.map_or(0, |i| i.contacts) as f64,
            (MonitorQuantity::Separations, _) => self.separations as f64,
            (
                MonitorQuantity::Displacement | MonitorQuantity::Velocity,
                Target::Points { start, nodes },
            ) => {
                let displacement = m.quantity == MonitorQuantity::Displacement;
                let items = start.windows(2).map(|w| {
                    let ens = &nodes[w[0]..w[1]];
                    let mut s = [0.0; 2];
                    for &en in ens {
                        let g = model.nodes.group[en as usize] as usize;
                        let v = if displacement {
                            let x = state.motion[g].x;
                            let r = model.nodes.reference[en as usize];
                            [x[0] - r[0], x[1] - r[1]]
                        } else {
                            state.motion[g].v
                        };
                        s[0] += v[0];
                        s[1] += v[1];
                    }
                    let n = ens.len().max(1) as f64;
                    ([s[0] / n, s[1] / n], 1.0)
                });
                reduce(items, m.reduce, |v: &[f64; 2]| {
                    vector_component(v, component)
                })
            }
            (MonitorQuantity::Reaction, Target::Points { nodes, .. }) => {
                self.groups.clear();
                self.groups
                    .extend(nodes.iter().map(|&en| model.nodes.group[en as usize]));
                self.groups.sort_unstable();
                self.groups.dedup();
                let items = self
                    .groups
                    .iter()
                    .filter(|&&g| {
                        model.groups.dof[g as usize]
                            .kind
                            .iter()
                            .any(|&k| k != DofKind::Free)
                    })
                    .map(|&g| (state.reaction[g as usize], 1.0));
                reduce(items, m.reduce, |v: &[f64; 2]| {
                    vector_component(v, component)
                })
            }
            (MonitorQuantity::Stress, Target::Elements(elements)) => {
                let items = elements.iter().map(|&e| {
                    let x = state.corners(model, e as usize);
                    (mean_stress(&x, &state.stress[e as usize]), quad_area(&x))
                });
                reduce(items, m.reduce, |s: &[f64; 4]| {
                    stress_component(s, component)
                })
            }
            // The scenario check pairs every quantity with its kind of target.
            _ => f64::NAN,
        }
    }
}

/// Combines `(value, weight)` items: `sum` and `mean` (weighted) combine the values and
/// then take `component`; `max` and `min` take the component of each. Empty: 0 for
/// `sum`, NaN otherwise.
fn reduce<const N: usize>(
    items: impl Iterator<Item = ([f64; N], f64)>,
    how: MonitorReduce,
    component: impl Fn(&[f64; N]) -> f64,
) -> f64 {
    match how {
        MonitorReduce::Sum => {
            let mut s = [0.0; N];
            for (v, _) in items {
                for (a, b) in s.iter_mut().zip(v) {
                    *a += b;
                }
            }
            component(&s)
        }
        MonitorReduce::Mean => {
            let mut s = [0.0; N];
            let mut w_total = 0.0;
            for (v, w) in items {
                for (a, b) in s.iter_mut().zip(v) {
                    *a += w * b;
                }
                w_total += w;
            }
            if w_total > 0.0 {
                component(&s.map(|a| a / w_total))
            } else {
                f64::NAN
            }
        }
        MonitorReduce::Max => items
            .map(|(v, _)| component(&v))
            .reduce(f64::max)
            .unwrap_or(f64::NAN),
        MonitorReduce::Min => items
            .map(|(v, _)| component(&v))
            .reduce(f64::min)
            .unwrap_or(f64::NAN),
    }
}

fn vector_component(v: &[f64; 2], c: MonitorComponent) -> f64 {
    match c {
        MonitorComponent::Y => v[1],
        MonitorComponent::Magnitude => v[0].hypot(v[1]),
        _ => v[0],
    }
}

fn stress_component(s: &[f64; 4], c: MonitorComponent) -> f64 {
    let [sxx, syy, sxy, szz] = *s;
    match c {
        MonitorComponent::Yy => syy,
        MonitorComponent::Xy => sxy,
        MonitorComponent::Zz => szz,
        MonitorComponent::Mises => (0.5
            * ((sxx - syy).powi(2) + (syy - szz).powi(2) + (szz - sxx).powi(2))
            + 3.0 * sxy * sxy)
            .sqrt(),
        MonitorComponent::Mean => (sxx + syy + szz) / 3.0,
        _ => sxx,
    }
}

/// Area of a quadrilateral (shoelace), corners counter-clockwise.
fn quad_area(x: &[[f64; 2]; 4]) -> f64 {
    let mut a = 0.0;
    for k in 0..4 {
        let (p, q) = (x[k], x[(k + 1) % 4]);
        a += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * a
}

fn csv_error(path: &Path, e: &std::io::Error) -> MonitorError {
    MonitorError::Output(OutputError::Create {
        path: path.to_path_buf(),
        reason: format!("monitor CSV file: {e}"),
    })
}

/// Why monitors could not be set up or written.
#[derive(Debug)]
pub enum MonitorError {
    /// A monitor's `point` is off the mesh.
    Scenario(Box<ScenarioError>),
    /// The output file or a CSV file could not be written.
    Output(OutputError),
}

impl From<ScenarioError> for MonitorError {
    fn from(e: ScenarioError) -> Self {
        MonitorError::Scenario(Box::new(e))
    }
}

impl From<OutputError> for MonitorError {
    fn from(e: OutputError) -> Self {
        MonitorError::Output(e)
    }
}

impl From<MonitorError> for crate::FlemError {
    fn from(e: MonitorError) -> Self {
        match e {
            MonitorError::Scenario(e) => crate::FlemError::Scenario(e),
            MonitorError::Output(e) => crate::FlemError::Output(e),
        }
    }
}
