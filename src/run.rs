//! Running a scenario file end to end: parse, mesh, build, write frames, report.

use std::path::{Path, PathBuf};
use std::time::Instant;

use flem_core::stage::{
    run_stage, Control, StageKind, StageObserver, StageOutcome, StagePlan, StepInfo,
};
use flem_core::{Model, Par, Solver, State};
use flem_io::model_build::{build_model, BuiltModel};
use flem_io::output::{FileHeader, H5Writer, MeshData};
use flem_io::scenario::Scenario;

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

/// Runs every stage of a scenario, writing frames as it goes.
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
    let monitors = Monitors::new(&scenario, &mesh, &model, &output)?;
    drop(mesh);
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
    let mut observer = RunObserver {
        frames: FrameWriter::new(writer, scenario.output.every),
        progress: Progress::new(options.progress),
        stage_name: String::new(),
        error: None,
        monitors,
        n_stages: stages.len(),
        last_info: None,
    };
    let mut solver = Solver::new(&model, options.par);
    let mut summaries = Vec::new();
    for (i, plan) in stages.iter().enumerate() {
        let started = Instant::now();
        let result = run_stage(
            i,
            plan,
            &mut model,
            &mut state,
            &mut solver,
            &mut observer,
            Some(flem_core::implicit::solve_elastic_equilibrium),
        );
        match result {
            Ok(outcome) => {
                summaries.push(StageSummary {
                    name: plan.name.clone(),
                    outcome,
                    seconds: started.elapsed().as_secs_f64(),
                    end_time: state.time,
                    equilibrium: matches!(plan.kind, StageKind::Equilibrium { .. }),
                });
                if outcome.stopped {
                    break;
                }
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
    })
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
        Ok(Control::Continue)
    }

    fn separated(
        &mut self,
        _model: &Model,
        _state: &State,
        events: &[flem_core::SeparationEvent],
    ) -> flem_core::stage::ObserverResult<()> {
        self.monitors.separated(events.len());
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
