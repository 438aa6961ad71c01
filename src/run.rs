//! Running a scenario file end to end: parse, mesh, build, write frames, report.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use flem_core::stage::{
    resume_stage, run_stage, Control, StageKind, StageObserver, StageOutcome, StagePlan,
    StageResume, StepInfo,
};
use flem_core::{Model, Par, Solver, State};
use flem_io::model_build::{build_model, BuiltModel};
use flem_io::output::{
    ArrayData, Field, FieldArray, FieldValues, FileHeader, FrameData, H5Reader, H5Writer, MeshData,
    OutputError,
};
use flem_io::scenario::Scenario;

use crate::checkpoint::{checkpoint_path, fnv1a64, Checkpoint, StageRecord};
use crate::error::FlemError;
use crate::frames::FrameWriter;
use crate::monitor::{MonitorError, Monitors};
use crate::progress::Progress;

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Output file (overrides the scenario's `[output] file`).
    pub output: Option<PathBuf>,
    /// Show a progress bar (only drawn on a terminal).
    pub progress: bool,
    /// Passes on one thread (`Par::Seq`) or the rayon pool.
    pub par: Par,
    /// Continue from this checkpoint (`flem run --restart`): same scenario text, same
    /// output file, which keeps the frames and series the checkpoint had.
    pub restart: Option<PathBuf>,
    /// Set (by a signal handler) to stop after the current step: the run then writes a
    /// checkpoint and a final frame and returns a summary with
    /// [`RunSummary::interrupted`].
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Stop as if interrupted after this step of the run (tests and batch use).
    pub stop_after_step: Option<u64>,
}

/// Where an interrupted run stopped.
#[derive(Debug, Clone)]
pub struct Interrupted {
    /// The checkpoint to restart from.
    pub checkpoint: PathBuf,
    /// Step of the run after which it stopped.
    pub step: u64,
    /// Time [s].
    pub time: f64,
}

/// What a stage did.
#[derive(Debug, Clone)]
pub struct StageSummary {
    /// Name.
    pub name: String,
    /// Outcome.
    pub outcome: StageOutcome,
    /// Wall time [s].
    pub seconds: f64,
    /// Simulated time at its end [s].
    pub end_time: f64,
    /// Whether it was an equilibrium stage (its ratio is meaningful).
    pub equilibrium: bool,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Output file.
    pub output: PathBuf,
    /// Frames written.
    pub frames: u64,
    /// Number of elements.
    pub n_elements: usize,
    /// Time step [s].
    pub dt: f64,
    /// Critical time step [s].
    pub critical_dt: f64,
    /// Stages.
    pub stages: Vec<StageSummary>,
    /// Checkpoints written.
    pub checkpoints: u64,
    /// Set when the run was interrupted (signal or step limit) before its end.
    pub interrupted: Option<Interrupted>,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} elements, dt = {:.4e} s (critical {:.4e} s)",
            self.n_elements, self.dt, self.critical_dt
        )?;
        for s in &self.stages {
            let rate = s.outcome.steps as f64 * self.n_elements as f64 / s.seconds.max(1e-9);
            let state = if s.outcome.stopped {
                "stopped".to_string()
            } else if s.outcome.converged {
                "done".to_string()
            } else {
                format!(
                    "NOT CONVERGED (ratio {:.3e} at the step limit)",
                    s.outcome.unbalanced_ratio
                )
            };
            let ratio = if s.equilibrium {
                format!(", unbalanced ratio {:.3e}", s.outcome.unbalanced_ratio)
            } else {
                String::new()
            };
            writeln!(
                f,
                "stage `{}`: {} steps, t = {:.6e} s{ratio}, {:.2} s wall ({:.3e} element-steps/s): {}",
                s.name, s.outcome.steps, s.end_time, s.seconds, rate, state
            )?;
        }
        if let Some(i) = &self.interrupted {
            writeln!(
                f,
                "interrupted after step {} (t = {:.6e} s); checkpoint {}",
                i.step,
                i.time,
                i.checkpoint.display()
            )?;
        }
        write!(
            f,
            "output: {} ({} frames); open {} in ParaView",
            self.output.display(),
            self.frames,
            self.output.with_extension("xdmf").display()
        )
    }
}

/// Reads a scenario and builds its model (what `flem check` and `flem run` share).
pub fn load(path: &Path) -> Result<(Scenario, flem_io::mesh::Mesh, BuiltModel), FlemError> {
    let scenario = Scenario::from_path(path)?;
    let mesh = scenario.build_mesh()?;
    let built = build_model(&scenario, &mesh).map_err(|source| FlemError::Model {
        file: path.to_path_buf(),
        source,
    })?;
    Ok((scenario, mesh, built))
}

/// A description of the model for `flem check`.
pub fn check_scenario(path: &Path) -> Result<String, FlemError> {
    let (scenario, mesh, built) = load(path)?;
    let mut out = String::new();
    use std::fmt::Write;
    let _ = writeln!(out, "scenario: {}", path.display());
    if let Some(t) = &scenario.title {
        let _ = writeln!(out, "title: {t}");
    }
    let _ = writeln!(
        out,
        "mesh: {} elements, {} mesh points, {} element nodes, {} regions",
        mesh.elements.len(),
        mesh.points.len(),
        built.model.nodes.len(),
        mesh.regions.len()
    );
    let _ = writeln!(
        out,
        "total mass: {:.6e} kg per m of thickness",
        built.model.total_mass()
    );
    for (i, m) in scenario.materials.iter().enumerate() {
        let n = built
            .model
            .element_material
            .iter()
            .filter(|&&k| k as usize == i)
            .count();
        let _ = writeln!(
            out,
            "material `{}`: {:?}, density {} kg/m^3, {} elements",
            m.name, m.model, m.density, n
        );
    }
    let _ = writeln!(
        out,
        "critical time step: {:.6e} s (element {}); dt = {:.6e} s",
        built.critical_dt, built.critical_element, built.dt
    );
    for s in &built.stages {
        let kind = match s.kind {
            StageKind::Equilibrium {
                tolerance,
                max_steps,
                method,
            } => format!(
                "equilibrium ({method:?}, ratio <= {tolerance:e}, at most {max_steps} steps)"
            ),
            StageKind::Dynamic { duration } => format!(
                "dynamic, {duration} s ({} steps)",
                flem_core::stage::dynamic_step_count(duration, s.dt)
            ),
        };
        let _ = writeln!(
            out,
            "stage `{}`: {kind}; {} node conditions, {} pressure edges, {} nodal forces",
            s.name,
            s.conditions.len(),
            s.pressures.len(),
            s.nodal_forces.len()
        );
    }
    let _ = write!(out, "output: {}", scenario.output.file.display());
    Ok(out)
}

/// Checks, before anything is written, that the output folder exists and takes files.
///
/// # Errors
/// [`FlemError::Usage`] naming the folder and the fix.
pub fn check_output_folder(output: &Path) -> Result<(), FlemError> {
    let folder = match output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !folder.is_dir() {
        return Err(FlemError::Usage(format!(
            "the output folder {} does not exist (output file {}); create it or give \
             another output file with -o",
            folder.display(),
            output.display()
        )));
    }
    let probe = folder.join(format!(".flem-write-test-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(FlemError::Usage(format!(
            "cannot write in the output folder {} ({e}); make it writable or give \
             another output file with -o",
            folder.display()
        ))),
    }
}

fn restart_error(path: &Path, reason: impl std::fmt::Display) -> FlemError {
    FlemError::Usage(format!("cannot restart from {}: {reason}", path.display()))
}

/// Series of the separation table.
const SEPARATION_SERIES: [&str; 3] = [
    "/separation/time",
    "/separation/junction",
    "/separation/cause",
];

/// Re-creates the output file of a restarted run with what the checkpoint had: the
/// mesh, frames `0..ck.frames` and every series cut to its checkpoint length (later
/// frames and samples, written after the checkpoint, are dropped). The old file is
/// renamed to `<file>.restart-old` while it is copied and removed afterwards.
fn reopen_output(
    output: &Path,
    scenario: &Scenario,
    ck: &Checkpoint,
    restart: &Path,
) -> Result<H5Writer, FlemError> {
    let fail = |r: String| restart_error(restart, r);
    let old = H5Reader::open(output).map_err(|e| {
        fail(format!(
            "the output of the interrupted run cannot be read ({e}); the restart continues \
             that file (give it with -o if it is not the scenario's)"
        ))
    })?;
    if old.header().scenario != scenario.source_text {
        return Err(fail(format!(
            "{} was written by another scenario",
            output.display()
        )));
    }
    if old.frame_count() < ck.frames {
        return Err(fail(format!(
            "{} has {} frames, the checkpoint {}: it is not the file the checkpoint belongs to",
            output.display(),
            old.frame_count(),
            ck.frames
        )));
    }
    let flem_version = old.header().flem_version.clone();
    drop(old);
    let mut backup = output.as_os_str().to_owned();
    backup.push(".restart-old");
    let backup = PathBuf::from(backup);
    std::fs::rename(output, &backup)
        .map_err(|e| fail(format!("cannot rename {}: {e}", output.display())))?;
    let copy = || -> Result<H5Writer, OutputError> {
        let old = H5Reader::open(&backup)?;
        let mesh = old.mesh()?;
        let extra: Vec<Field<'_>> = mesh.extra.values().map(FieldArray::as_field).collect();
        let mut data = mesh.as_data();
        data.extra = &extra;
        let mut writer = H5Writer::create(
            output,
            &FileHeader {
                flem_version,
                scenario: scenario.source_text.clone(),
            },
            &data,
        )?;
        for i in 0..ck.frames {
            let frame = old.frame(i)?;
            let fields: Vec<Field<'_>> = frame.fields.values().map(FieldArray::as_field).collect();
            let attrs: Vec<(&str, _)> = frame
                .attrs
                .iter()
                .map(|(k, v)| (k.as_str(), v.clone()))
                .collect();
            writer.write_frame(&FrameData {
                time: frame.time,
                step: frame.step,
                stage: frame.stage,
                stage_name: &frame.stage_name,
                fields: &fields,
                attrs: &attrs,
            })?;
        }
        for (path, n) in &ck.series {
            let n = *n as usize;
            if n == 0 {
                continue;
            }
            let a = old.series(path)?;
            if a.data.len() < n {
                return Err(OutputError::Create {
                    path: backup.clone(),
                    reason: format!("{path} has {} values, the checkpoint {n}", a.data.len()),
                });
            }
            let values = match &a.data {
                ArrayData::F64(v) => FieldValues::F64(&v[..n]),
                ArrayData::U32(v) => FieldValues::U32(&v[..n]),
                ArrayData::U8(v) => FieldValues::U8(&v[..n]),
                ArrayData::I64(v) => FieldValues::I64(&v[..n]),
            };
            writer.append_series(path, values)?;
        }
        writer.flush()?;
        Ok(writer)
    };
    match copy() {
        Ok(w) => {
            let _ = std::fs::remove_file(&backup);
            Ok(w)
        }
        Err(e) => Err(fail(format!(
            "{e}; the output of the interrupted run is kept as {}",
            backup.display()
        ))),
    }
}

/// Runs every stage of a scenario, writing frames as it goes (or continues a run from
/// [`RunOptions::restart`]).
pub fn run_scenario(options: &RunOptions) -> Result<RunSummary, FlemError> {
    let (scenario, mesh, built) = load(&options.scenario)?;
    let BuiltModel {
        mut model,
        mut state,
        stages,
        dt,
        critical_dt,
        ..
    } = built;
    let output = options
        .output
        .clone()
        .unwrap_or_else(|| scenario.output.file.clone());
    check_output_folder(&output)?;
    let scenario_hash = fnv1a64(scenario.source_text.as_bytes());
    let ckpt_path = checkpoint_path(&output);
    let model_error = |source| FlemError::Model {
        file: options.scenario.clone(),
        source,
    };

    // A restart: everything is checked before the output is touched.
    let restart = match &options.restart {
        None => None,
        Some(path) => {
            let ck = Checkpoint::read(path, scenario_hash).map_err(|e| restart_error(path, e))?;
            let bad = |what: &str, a: usize, b: usize| {
                restart_error(
                    path,
                    format!("the checkpoint has {a} {what}, the model {b}"),
                )
            };
            if ck.group.len() != model.nodes.len() || ck.reference.len() != model.nodes.len() {
                return Err(bad("element nodes", ck.group.len(), model.nodes.len()));
            }
            if ck.state.stress.len() != model.n_elements()
                || ck.state.points.len() != model.n_elements()
                || ck.state.plastic.len() != model.n_elements()
                || ck.state.force.len() != model.nodes.len()
            {
                return Err(bad("elements", ck.state.stress.len(), model.n_elements()));
            }
            if ck.stage as usize >= stages.len() {
                return Err(bad("stages", ck.stage as usize + 1, stages.len()));
            }
            Some((path.clone(), ck))
        }
    };

    let mut solver = Solver::new(&model, options.par);
    let (writer, monitors, first_stage, resume, mut summaries) = match restart {
        None => {
            let monitors = Monitors::new(&scenario, &mesh, &model, &output)?;
            let element_nodes: Vec<u32> = (0..model.nodes.len() as u32).collect();
            let reference: Vec<f64> = model.nodes.reference.as_flattened().to_vec();
            let writer = H5Writer::create(
                &output,
                &FileHeader {
                    flem_version: env!("CARGO_PKG_VERSION").to_string(),
                    scenario: scenario.source_text.clone(),
                },
                &MeshData {
                    element_nodes: &element_nodes,
                    junction: &model.nodes.junction,
                    reference_position: &reference,
                    material: &model.element_material,
                    extra: &[],
                },
            )?;
            (writer, monitors, 0, None, Vec::new())
        }
        Some((path, ck)) => {
            let i = ck.stage as usize;
            let plan = &stages[i];
            // The grouping and reference of the checkpoint, the stage's conditions on it.
            model.nodes.group.clone_from(&ck.group);
            model.nodes.reference.clone_from(&ck.reference);
            // (The loads are set first, so the rebuild maps them on the new groups.)
            model.conditions.clone_from(&plan.conditions);
            model.nodal_forces.clone_from(&plan.nodal_forces);
            model.pressures.clone_from(&plan.pressures);
            model.rebuild_groups().map_err(model_error)?;
            if ck.state.motion.len() != model.groups.len()
                || ck.state.reaction.len() != model.groups.len()
            {
                return Err(restart_error(
                    &path,
                    format!(
                        "the checkpoint has {} node groups, its grouping {}",
                        ck.state.motion.len(),
                        model.groups.len()
                    ),
                ));
            }
            let writer = reopen_output(&output, &scenario, &ck, &path)?;
            let mut monitors = Monitors::new(&scenario, &mesh, &model, &output)?;
            let reader = H5Reader::open(&output)?;
            monitors.restore(&ck.monitors, &reader)?;
            drop(reader);
            state = ck.state.clone();
            // The contact stage is made by a prepare (which recomputes the forces: the
            // saved ones, those of the uninterrupted run, are put back), then given the
            // saved history.
            solver.resize(&model);
            let force = state.force.clone();
            solver
                .prepare(&model, &mut state)
                .map_err(|e| restart_error(&path, e))?;
            state.force = force;
            if let (Some(history), Some(contact)) = (&ck.contact_history, solver.contact_mut()) {
                contact.set_history(history);
            }
            let resume = StageResume {
                steps_done: ck.steps_done,
                start_time: ck.stage_start_time,
                unbalanced_ratio: ck.stage_ratio,
            };
            let summaries = ck
                .finished
                .iter()
                .map(|r| StageSummary {
                    name: r.name.clone(),
                    outcome: r.outcome,
                    seconds: r.seconds,
                    end_time: r.end_time,
                    equilibrium: r.equilibrium,
                })
                .collect();
            (writer, monitors, i, Some((resume, ck)), summaries)
        }
    };
    drop(mesh);
    let mut observer = RunObserver {
        frames: FrameWriter::new(writer, &scenario.output),
        progress: Progress::new(options.progress),
        stage_name: String::new(),
        error: None,
        monitors,
        n_stages: stages.len(),
        last_info: None,
        stage: first_stage,
        stage_steps: 0,
        stage_start_time: state.time,
        stage_ratio: f64::INFINITY,
        separation_events: 0,
        checkpoint_every: scenario.output.checkpoint_every,
        interrupt: options.interrupt.clone(),
        stop_after_step: options.stop_after_step,
        pause: None,
    };
    let mut resume = resume.map(|(resume, ck)| {
        let plan = &stages[first_stage];
        observer.stage_name = plan.name.clone();
        observer.stage_steps = ck.steps_done;
        observer.stage_start_time = ck.stage_start_time;
        observer.stage_ratio = ck.stage_ratio;
        observer.last_info = ck.last_info;
        observer.separation_events = ck.separation_events;
        observer
            .frames
            .set_schedule(ck.next_frame_time, ck.last_frame_step);
        let steps = match plan.kind {
            StageKind::Dynamic { duration } => {
                Some(flem_core::stage::dynamic_step_count(duration, plan.dt))
            }
            StageKind::Equilibrium { .. } => None,
        };
        observer.progress.start_stage(&plan.name, steps);
        resume
    });

    let mut checkpoints = 0;
    let mut interrupted = None;
    let mut i = first_stage;
    let mut stage_seconds = 0.0;
    while i < stages.len() {
        let plan = &stages[i];
        let started = Instant::now();
        let result = match resume.take() {
            Some(r) => resume_stage(
                i,
                plan,
                &mut model,
                &mut state,
                &mut solver,
                &mut observer,
                &r,
            ),
            None => run_stage(
                i,
                plan,
                &mut model,
                &mut state,
                &mut solver,
                &mut observer,
                Some(flem_core::implicit::solve_elastic_equilibrium),
            ),
        };
        stage_seconds += started.elapsed().as_secs_f64();
        match result {
            Ok(outcome) => {
                if let Some(pause) = observer.pause.take() {
                    let r = write_checkpoint(
                        &mut observer,
                        &model,
                        &state,
                        &solver,
                        &summaries,
                        &ckpt_path,
                        scenario_hash,
                    );
                    if let Err(e) = r {
                        observer.progress.finish();
                        let _ = observer.frames.close();
                        return Err(e);
                    }
                    checkpoints += 1;
                    if pause == Pause::Interrupt {
                        summaries.push(StageSummary {
                            name: plan.name.clone(),
                            outcome,
                            seconds: stage_seconds,
                            end_time: state.time,
                            equilibrium: matches!(plan.kind, StageKind::Equilibrium { .. }),
                        });
                        observer.finish_interrupted(&model, &state)?;
                        interrupted = Some(Interrupted {
                            checkpoint: ckpt_path.clone(),
                            step: state.step,
                            time: state.time,
                        });
                        break;
                    }
                    resume = Some(StageResume {
                        steps_done: observer.stage_steps,
                        start_time: observer.stage_start_time,
                        unbalanced_ratio: observer.stage_ratio,
                    });
                    continue;
                }
                summaries.push(StageSummary {
                    name: plan.name.clone(),
                    outcome,
                    seconds: stage_seconds,
                    end_time: state.time,
                    equilibrium: matches!(plan.kind, StageKind::Equilibrium { .. }),
                });
                stage_seconds = 0.0;
                if outcome.stopped {
                    break;
                }
                i += 1;
            }
            Err(source) => {
                observer.progress.finish();
                let frames = observer.frames.frames_written();
                // An output error is reported as such; the file keeps what was committed.
                if let Some(e) = observer.error.take() {
                    let _ = observer.frames.close();
                    return Err(FlemError::Output(e));
                }
                let _ = observer.frames.close();
                return Err(FlemError::Run {
                    source,
                    output,
                    frames,
                });
            }
        }
    }
    observer.progress.finish();
    let frames = observer.frames.frames_written();
    observer.frames.close()?;
    Ok(RunSummary {
        output,
        frames,
        n_elements: model.n_elements(),
        dt,
        critical_dt,
        stages: summaries,
        checkpoints,
        interrupted,
    })
}

/// Commits what the output buffers, then writes the checkpoint of the current state.
fn write_checkpoint(
    observer: &mut RunObserver,
    model: &Model,
    state: &State,
    solver: &Solver,
    summaries: &[StageSummary],
    path: &Path,
    scenario_hash: u64,
) -> Result<(), FlemError> {
    // The file then holds at least what the checkpoint counts.
    observer.frames.writer_mut().flush()?;
    observer.monitors.committed();
    let snapshot = observer.monitors.snapshot();
    let mut series: Vec<(String, u64)> = Vec::new();
    if observer.separation_events > 0 {
        for p in SEPARATION_SERIES {
            series.push((p.to_string(), observer.separation_events));
        }
    }
    series.extend(
        observer
            .monitors
            .series_lengths(&snapshot)
            .into_iter()
            .filter(|(_, n)| *n > 0),
    );
    let (next_frame_time, last_frame_step) = observer.frames.schedule();
    let ck = Checkpoint {
        stage: observer.stage as u64,
        steps_done: observer.stage_steps,
        stage_start_time: observer.stage_start_time,
        stage_ratio: observer.stage_ratio,
        separation_events: observer.separation_events,
        last_info: observer.last_info,
        group: model.nodes.group.clone(),
        reference: model.nodes.reference.clone(),
        state: state.clone(),
        contact_history: solver.contact().map(|c| c.history()),
        frames: observer.frames.frames_written(),
        next_frame_time,
        last_frame_step,
        series,
        monitors: snapshot,
        finished: summaries
            .iter()
            .map(|s| StageRecord {
                name: s.name.clone(),
                outcome: s.outcome,
                seconds: s.seconds,
                end_time: s.end_time,
                equilibrium: s.equilibrium,
            })
            .collect(),
    };
    ck.write(path, scenario_hash).map_err(|reason| {
        FlemError::Output(OutputError::Create {
            path: path.to_path_buf(),
            reason: format!("checkpoint: {reason}"),
        })
    })
}

/// Why the observer handed control back to the driver in the middle of a stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pause {
    /// A periodic checkpoint is due; the stage goes on after it.
    Checkpoint,
    /// Interrupted: checkpoint, final frame, stop.
    Interrupt,
}

/// Writes frames and draws progress while the stages run.
struct RunObserver {
    frames: FrameWriter,
    progress: Progress,
    stage_name: String,
    error: Option<flem_io::output::OutputError>,
    monitors: Monitors,
    n_stages: usize,
    /// The report of the last step (for the monitors' last sample).
    last_info: Option<StepInfo>,
    /// The stage running, its steps so far, its start time and last measured ratio.
    stage: usize,
    stage_steps: u64,
    stage_start_time: f64,
    stage_ratio: f64,
    /// Separation events since the start of the run.
    separation_events: u64,
    checkpoint_every: Option<u64>,
    interrupt: Option<Arc<AtomicBool>>,
    stop_after_step: Option<u64>,
    pause: Option<Pause>,
}

impl RunObserver {
    fn write(
        &mut self,
        model: &Model,
        state: &State,
        stage: usize,
    ) -> flem_core::stage::ObserverResult<()> {
        match self.frames.write(model, state, stage, &self.stage_name) {
            Ok(_) => {
                // The frame's commit carries the buffered history samples.
                self.monitors.committed();
                Ok(())
            }
            Err(e) => {
                let msg = e.to_string();
                self.error = Some(e);
                Err(msg.into())
            }
        }
    }

    /// After the checkpoint of an interruption: the monitors' last samples and a final
    /// frame of the state, then the file is closed by the caller. (A restart drops
    /// both: the checkpoint counts neither.)
    fn finish_interrupted(&mut self, model: &Model, state: &State) -> Result<(), FlemError> {
        let info = self.last_info;
        let r = self
            .monitors
            .finish(self.frames.writer_mut(), model, state, info.as_ref());
        let r = self.monitor_result(r).and_then(|()| {
            if self.frames.has_step(state.step) {
                Ok(())
            } else {
                self.write(model, state, self.stage)
            }
        });
        self.progress.finish();
        match r {
            Ok(()) => Ok(()),
            Err(e) => Err(match self.error.take() {
                Some(o) => FlemError::Output(o),
                None => FlemError::Usage(e.to_string()),
            }),
        }
    }
}

impl RunObserver {
    /// Keeps a monitor error for the caller and turns it into an observer error.
    fn monitor_result(
        &mut self,
        r: Result<(), MonitorError>,
    ) -> flem_core::stage::ObserverResult<()> {
        match r {
            Ok(()) => Ok(()),
            Err(MonitorError::Output(e)) => {
                let msg = e.to_string();
                self.error = Some(e);
                Err(msg.into())
            }
            Err(MonitorError::Scenario(e)) => Err(e.to_string().into()),
        }
    }
}

impl StageObserver for RunObserver {
    fn stage_started(
        &mut self,
        stage: usize,
        plan: &StagePlan,
        model: &Model,
        state: &State,
    ) -> flem_core::stage::ObserverResult<()> {
        self.stage_name = plan.name.clone();
        self.stage = stage;
        self.stage_steps = 0;
        self.stage_start_time = state.time;
        self.stage_ratio = f64::INFINITY;
        let steps = match plan.kind {
            StageKind::Dynamic { duration } => {
                Some(flem_core::stage::dynamic_step_count(duration, plan.dt))
            }
            StageKind::Equilibrium { .. } => None,
        };
        self.progress.start_stage(&plan.name, steps);
        if stage == 0 {
            let r = self.monitors.start(self.frames.writer_mut(), model, state);
            self.monitor_result(r)?;
        }
        // A stage opens with a frame unless the previous stage ended on this very state.
        if !self.frames.has_step(state.step) || plan.reset_displacement || plan.reset_velocity {
            self.write(model, state, stage)?;
        }
        Ok(())
    }

    fn step_done(
        &mut self,
        model: &Model,
        state: &State,
        info: &StepInfo,
    ) -> flem_core::stage::ObserverResult<Control> {
        self.progress.step(
            info.stage_step,
            state.time,
            info.ratio_checked.then_some(info.report.unbalanced_ratio),
        );
        self.last_info = Some(*info);
        let r = self
            .monitors
            .step(self.frames.writer_mut(), model, state, info);
        self.monitor_result(r)?;
        if self.frames.due(state) {
            self.write(model, state, info.stage)?;
        }
        self.stage_steps = info.stage_step;
        if info.ratio_checked {
            self.stage_ratio = info.report.unbalanced_ratio;
        }
        // Stopping hands control back to the driver (which has the solver and its
        // contact history) for the checkpoint; it then resumes the stage.
        let interrupted = self
            .interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
            || self.stop_after_step == Some(state.step);
        if interrupted {
            self.pause = Some(Pause::Interrupt);
            return Ok(Control::Stop);
        }
        if self
            .checkpoint_every
            .is_some_and(|n| state.step.is_multiple_of(n))
        {
            self.pause = Some(Pause::Checkpoint);
            return Ok(Control::Stop);
        }
        Ok(Control::Continue)
    }

    fn wants_contacts(&self, state: &State, count: usize) -> bool {
        self.frames.wants_contacts(state, count)
    }

    fn may_want_contacts(&self, step: u64, time: f64, last_count: usize) -> bool {
        self.frames.may_want_contacts(step, time, last_count)
    }

    fn contacts(
        &mut self,
        _model: &Model,
        state: &State,
        records: &[flem_contact::ContactRecord],
    ) -> flem_core::stage::ObserverResult<()> {
        self.frames.offer_contacts(state, records);
        Ok(())
    }

    fn separated(
        &mut self,
        _model: &Model,
        _state: &State,
        events: &[flem_core::SeparationEvent],
    ) -> flem_core::stage::ObserverResult<()> {
        self.monitors.separated(events.len());
        self.separation_events += events.len() as u64;
        match self.frames.separations(events) {
            Ok(()) => Ok(()),
            Err(e) => {
                let msg = e.to_string();
                self.error = Some(e);
                Err(msg.into())
            }
        }
    }

    fn stage_finished(
        &mut self,
        stage: usize,
        _plan: &StagePlan,
        model: &Model,
        state: &State,
        outcome: &StageOutcome,
    ) -> flem_core::stage::ObserverResult<()> {
        if self.pause.is_some() {
            // Not the end of the stage: the driver checkpoints and resumes it.
            return Ok(());
        }
        if stage + 1 == self.n_stages || outcome.stopped {
            // The last state of the run. The last step's report describes it unless the
            // stage took no step (an implicit solve).
            let info = self.last_info.filter(|_| outcome.steps > 0);
            let r = self
                .monitors
                .finish(self.frames.writer_mut(), model, state, info.as_ref());
            self.monitor_result(r)?;
        }
        if !self.frames.has_step(state.step) {
            self.write(model, state, stage)?;
        }
        Ok(())
    }
}
