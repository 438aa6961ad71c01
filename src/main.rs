//! `flem`: run and check FLEM-DEM scenario files, inspect and plot their output.

mod info;
mod plot;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::{Parser, Subcommand};
use flem::{check_scenario, run_scenario, FlemError, RunOptions};
use miette::{LabeledSpan, MietteDiagnostic, NamedSource, Report};

#[derive(Parser)]
#[command(
    name = "flem",
    version,
    about = "FLEM-DEM analysis in 2D (plane strain, SI units)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run every stage of a scenario and write HDF5 + XDMF output.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output file (default: the scenario's `[output] file`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Do not draw the progress bar.
        #[arg(long)]
        quiet: bool,
        /// Continue an interrupted run from its checkpoint (`<output stem>.ckpt`), with
        /// the same scenario file and output file; the result is the same, bit for bit,
        /// as an uninterrupted run.
        #[arg(long, value_name = "CHECKPOINT")]
        restart: Option<PathBuf>,
        /// Time each stage of the step and print where the time went (seconds and share
        /// of the stages' wall time: element pass, gather and integration, external
        /// loads, contact, separation check, implicit solve, output, other) at the end.
        #[arg(long)]
        timings: bool,
        /// Run case N of the scenario's `[sweep]` into its own folder (scenario.toml,
        /// output, summary.json, log.txt). Inside a SLURM array job the default is
        /// `SLURM_ARRAY_TASK_ID` (for a scenario with a `[sweep]` only).
        #[arg(long, value_name = "N")]
        case: Option<usize>,
    },
    /// Parameter studies: the cases of a scenario's `[sweep]` (`--list`, the default), an
    /// sbatch script for a SLURM array of them (`--slurm`), or the cases still to run
    /// (`--resubmit`: failed, interrupted or never ran).
    Sweep {
        /// Scenario file with a `[sweep]` table.
        scenario: PathBuf,
        /// Print the cases: index, values, folder (and the error of an invalid case).
        #[arg(long, conflicts_with = "resubmit")]
        list: bool,
        /// Write an sbatch script running the cases as an array job (with `--resubmit`:
        /// only the cases still to run).
        #[arg(long, conflicts_with = "list")]
        slurm: bool,
        /// Only the cases that failed, were interrupted or never ran: their `flem run
        /// --case` commands, or with `--slurm` an sbatch script for them.
        #[arg(long)]
        resubmit: bool,
        /// Only these cases (`1,4,7-9`; e.g. the list `flem collect` gives): with
        /// `--slurm` an sbatch script for them, else their `flem run --case` commands.
        #[arg(long, value_name = "LIST", conflicts_with_all = ["resubmit", "list"])]
        cases: Option<String>,
        /// `--slurm`: time limit of each task.
        #[arg(long, default_value = "01:00:00", value_name = "HH:MM:SS")]
        time: String,
        /// `--slurm`: memory of each task.
        #[arg(long, default_value = "4G")]
        mem: String,
        /// `--slurm`: CPUs of each task (and its `--threads`).
        #[arg(long, default_value_t = 1)]
        cpus: usize,
        /// `--slurm`: at most M tasks at once (`--array=0-N%M`).
        #[arg(long, value_name = "M")]
        max_parallel: Option<usize>,
        /// `--slurm`: the partition to submit to.
        #[arg(long)]
        partition: Option<String>,
        /// `--slurm`: the script file (default: `sweep.sbatch` or `resubmit.sbatch` in
        /// the folder of the cases).
        #[arg(short, long, value_name = "FILE")]
        output: Option<PathBuf>,
    },
    /// Gather the `summary.json` of every case of a sweep folder into one CSV table
    /// (case, status, values, seconds, final monitor values, factor of safety, error),
    /// and list the cases that failed or never ran. Where one parameter varies, also a
    /// PNG per result against it (`<result>_vs_<key>.png` in FOLDER).
    Collect {
        /// Folder of the cases (`<scenario stem>.sweep`).
        folder: PathBuf,
        /// CSV file (default: `summary.csv` in FOLDER).
        #[arg(short, long, value_name = "FILE.csv")]
        output: Option<PathBuf>,
    },
    /// Factor of safety by strength reduction: run the scenario's stages up to its first
    /// `fos` stage (or up to its last equilibrium stage, then a `fos` stage with the
    /// defaults); report every trial, F, and a JSON summary (also `<output stem>.fos.json`).
    Fos {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output file (default: the scenario's `[output] file`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Do not draw the progress bar or print the trials.
        #[arg(long)]
        quiet: bool,
    },
    /// Check a scenario: mesh size, masses, stable time step, stages.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Draw a frame of an output file (the deformed mesh coloured by a field), or a history.
    #[command(after_help = PLOT_HELP)]
    Plot {
        /// Output file written by `flem run` (.h5).
        file: PathBuf,
        /// Frame to draw: an index from 0, or `last`.
        #[arg(long, default_value = "last", value_name = "N|last")]
        frame: plot::FrameSel,
        /// Animate these frames into a GIF instead of drawing one: `all`, a range `A..B`
        /// (B may be `last`) or a list `0,5,9`; one region and one colour scale for all.
        #[arg(long, value_name = "SPEC", conflicts_with_all = ["frame", "history"])]
        frames: Option<plot::FrameList>,
        /// With --frames: show every K-th of them.
        #[arg(long, value_name = "K", default_value_t = 1, requires = "frames")]
        every: u64,
        /// With --frames: frames per second of the animation.
        #[arg(long, value_name = "F", default_value_t = 10.0, requires = "frames")]
        fps: f64,
        /// Field colouring the elements (default: plastic_state where anything yielded,
        /// else max shear stress). See below.
        #[arg(long, value_name = "F")]
        field: Option<String>,
        /// Draw the history /history/NAME (value versus time) instead of a frame.
        #[arg(long, value_name = "NAME", conflicts_with_all = ["field", "scale"])]
        history: Option<String>,
        /// With --history: put this history's values on the x axis (same length), or
        /// `step`.
        #[arg(long, value_name = "OTHER", requires = "history")]
        versus: Option<String>,
        /// With --history: only the samples of stage NAME (as named in the scenario).
        #[arg(long, value_name = "NAME", requires = "history")]
        stage: Option<String>,
        /// Figure file, PNG, or GIF with --frames (default: beside FILE, named after the
        /// frame, the history or `_frames`).
        #[arg(short, long, value_name = "FIG.png")]
        output: Option<PathBuf>,
        /// Magnify displacements by this factor (reference + S * displacement).
        #[arg(long, value_name = "S")]
        scale: Option<f64>,
        /// Figure size in pixels (default: fitted to the mesh; 1400x960 for a history).
        #[arg(long, value_name = "WxH")]
        size: Option<plot::Size>,
    },
    /// Measure the speed of the step on this machine and how it scales with threads: a
    /// generated square of elements per case, a fixed number of steps timed per thread
    /// count (each in its own pool), repeated; prints element-steps per second (median,
    /// min-max), speed-up, efficiency and the stages that do not scale; writes the samples
    /// as CSV and a PNG of speed-up against threads beside it.
    Bench {
        /// Elements of the model, or per thread with --weak (rounded to a square): e.g.
        /// 2000, 100k, 1M.
        #[arg(long, default_value = "100k", value_name = "N")]
        elements: String,
        /// Cases, comma-separated: elastic, mc-rest (Mohr-Coulomb at rest), mc-yield
        /// (Mohr-Coulomb, every sub-triangle yielding), contact (every point separated,
        /// with contact), or all.
        #[arg(long, default_value = "all", value_name = "LIST")]
        case: String,
        /// Timed steps of each sample.
        #[arg(long, default_value_t = 50)]
        steps: u64,
        /// Untimed steps before them.
        #[arg(long, default_value_t = 10)]
        warmup: u64,
        /// Thread counts, comma-separated (1 is always run: the reference). Default 1, 2,
        /// 4, ... up to the cores, and the core count.
        #[arg(long, value_name = "LIST")]
        threads: Option<String>,
        /// Samples per case and thread count.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Weak scaling: --elements per thread, the model grows with the thread count
        /// (default: strong scaling, one model for every thread count).
        #[arg(long)]
        weak: bool,
        /// CSV of the samples; the PNG is beside it (`.png`).
        #[arg(short, long, default_value = "bench.csv", value_name = "FILE.csv")]
        output: PathBuf,
        /// Do not print a line per sample while it runs.
        #[arg(long)]
        quiet: bool,
    },
    /// Describe an output file: header, mesh, frames, fields, series, separations.
    Info {
        /// Output file written by `flem run` (.h5).
        file: PathBuf,
    },
}

const PLOT_HELP: &str = "\
Fields for --field:
  any per-element field with one component (plastic_state, plastic_strain, ...)
  stress.xx, stress.yy, stress.xy, stress.zz   (Pa, tension positive)
  shear      max in-plane shear stress sqrt(((sxx-syy)/2)^2 + sxy^2)
  mises      von Mises stress (with szz)
  pressure   -(sxx+syy+szz)/3
  per-element-node fields, averaged over each element's 4 element nodes:
  displacement.x, displacement.y, displacement.magnitude (or just displacement),
  velocity.x, ...
Separated element nodes are marked with black dots.

Examples:
  flem plot out.h5                          last frame, default field
  flem plot out.h5 --frame 3 --field stress.yy -o syy.png
  flem plot out.h5 --history energy --versus displacement -o curve.png
  flem plot out.h5 --history push --versus delta --stage shear
Axis labels carry the unit of what each [[monitor]] measures (m, m/s, Pa, N/m, J/m).";

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            output,
            threads,
            quiet,
            restart,
            timings,
            case,
        } => match flem::sweep::sweep_for_run(&scenario, case) {
            Err(e) => Err(e),
            Ok(Some(_)) if output.is_some() => Err(FlemError::Usage(
                "-o does not go with a sweep case: each case writes into its own folder".into(),
            )),
            Ok(Some((sweep, n))) => {
                let options = flem::sweep_case::CaseOptions {
                    threads,
                    quiet,
                    restart,
                    timings,
                };
                match flem::sweep_case::run_case(&sweep, n, &options) {
                    Ok(code) => return code,
                    Err(e) => Err(e),
                }
            }
            Ok(None) => match thread_pool(threads).and_then(|pool| {
                let interrupt = install_interrupt_handler()?;
                let options = RunOptions {
                    scenario: scenario.clone(),
                    output: output.clone(),
                    progress: !quiet,
                    par: flem::core::Par::Rayon,
                    restart,
                    interrupt: Some(interrupt),
                    stop_after_step: None,
                    timings,
                    fos: false,
                };
                // The whole run on a worker of the pool, so that each parallel pass starts by
                // a split among the workers, not a hand-over from this thread and a wait.
                pool.install(|| run_scenario(&options))
            }) {
                Ok(summary) => {
                    println!("{summary}");
                    if let Some(i) = &summary.interrupted {
                        eprintln!(
                            "interrupted: the run stopped after step {} (t = {:e} s) with a final \
                         frame in {} and a checkpoint in {}\nresume with:\n  {}",
                            i.step,
                            i.time,
                            summary.output.display(),
                            i.checkpoint.display(),
                            resume_command(
                                &scenario,
                                output.as_deref(),
                                threads,
                                quiet,
                                timings,
                                &i.checkpoint
                            )
                        );
                        return ExitCode::from(130);
                    }
                    Ok(())
                }
                Err(e) => Err(e),
            },
        },
        Command::Sweep {
            scenario,
            list,
            slurm,
            resubmit,
            cases,
            time,
            mem,
            cpus,
            max_parallel,
            partition,
            output,
        } => sweep_command(
            &scenario,
            list || !(slurm || resubmit || cases.is_some()),
            resubmit,
            cases.as_deref(),
            slurm.then_some(flem::slurm::SlurmOptions {
                time,
                mem,
                cpus,
                max_parallel,
                partition,
            }),
            output.as_deref(),
        ),
        Command::Collect { folder, output } => collect_command(&folder, output.as_deref()),
        Command::Fos {
            scenario,
            output,
            threads,
            quiet,
        } => thread_pool(threads).and_then(|pool| {
            let interrupt = install_interrupt_handler()?;
            let options = RunOptions {
                scenario,
                output,
                progress: !quiet,
                par: flem::core::Par::Rayon,
                interrupt: Some(interrupt),
                fos: true,
                ..RunOptions::default()
            };
            pool.install(|| run_scenario(&options))
                .map(|s| println!("{s}"))
        }),
        Command::Check { scenario } => check_scenario(&scenario)
            .map(|s| println!("{s}"))
            .and_then(|()| check_sweep(&scenario)),
        Command::Plot {
            file,
            frame,
            frames,
            every,
            fps,
            field,
            history,
            versus,
            stage,
            output,
            scale,
            size,
        } => match frames {
            Some(frames) => animate_command(file, frames, every, fps, field, output, scale, size),
            None => plot_command(
                file, frame, field, history, versus, stage, output, scale, size,
            ),
        },
        Command::Info { file } => info::info(&file).map(|s| println!("{s}")),
        Command::Bench {
            elements,
            case,
            steps,
            warmup,
            threads,
            repeat,
            weak,
            output,
            quiet,
        } => bench_options(
            &elements,
            &case,
            steps,
            warmup,
            threads.as_deref(),
            repeat,
            weak,
        )
        .and_then(|options| bench_command(&options, &output, quiet)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(FlemError::Scenario(s)) if s.span.is_some() => {
            eprintln!("{:?}", scenario_report(&s));
            ExitCode::FAILURE
        }
        Err(e) => {
            // Plain text (not wrapped), so the numbers stay greppable in logs.
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `flem collect`: the table, the report and, where one parameter varies, a picture per
/// result against it (`<result>_vs_<key>.png` in the folder).
fn collect_command(folder: &Path, output: Option<&Path>) -> Result<(), FlemError> {
    let c = flem::collect::collect(folder, output)?;
    println!("{}", c.report);
    if let Some(flem::collect::Varying { key, results }) = c.varying {
        for (name, pts) in results {
            let path = folder.join(format!("{}_vs_{}.png", file_safe(&name), file_safe(&key)));
            let title = format!("{}: {name} versus {key}", folder.display());
            println!(
                "{}",
                plot::sweep_chart::draw(&path, &title, &key, &name, &pts)?
            );
        }
    }
    Ok(())
}

/// The options of `flem bench` from its command line.
fn bench_options(
    elements: &str,
    case: &str,
    steps: u64,
    warmup: u64,
    threads: Option<&str>,
    repeat: usize,
    weak: bool,
) -> Result<flem::bench::BenchOptions, FlemError> {
    use flem::bench::{default_threads, parse_elements, parse_threads, BenchCase, Scaling};
    let options = flem::bench::BenchOptions {
        elements: parse_elements(elements)?,
        cases: BenchCase::parse_list(case)?,
        steps,
        warmup,
        threads: match threads {
            Some(list) => parse_threads(list)?,
            None => default_threads(flem::bench::Machine::this().cores),
        },
        repeat,
        scaling: if weak { Scaling::Weak } else { Scaling::Strong },
    };
    options.validate()?;
    Ok(options)
}

/// `flem bench`: runs the samples, prints the report, writes the CSV and the PNG; fails
/// when the final states differ between samples.
fn bench_command(
    options: &flem::bench::BenchOptions,
    output: &Path,
    quiet: bool,
) -> Result<(), FlemError> {
    use flem::bench_report::{report, summarize, write_csv};
    // The header first: a path that cannot be written fails before the minutes of work.
    write_csv(output, &[])?;
    let figure = output.with_extension("png");
    let machine = flem::bench::Machine::this();
    let samples = flem::bench::run_bench(options, |s| {
        if !quiet {
            eprintln!(
                "{} {} threads, {} elements, repeat {}/{}: {:.3} s, {:.3e} element-steps/s",
                s.case,
                s.threads,
                s.elements,
                s.repeat + 1,
                options.repeat,
                s.seconds,
                s.rate()
            );
        }
    })?;
    write_csv(output, &samples)?;
    let cases = summarize(&samples);
    print!(
        "{}",
        report(
            &machine,
            options.steps,
            options.warmup,
            options.repeat,
            &cases
        )
    );
    let title = format!("flem bench, {} scaling: {machine}", options.scaling.name());
    plot::bench_chart::draw(&figure, &title, &cases)?;
    println!("wrote {} and {}", output.display(), figure.display());
    match cases.iter().find(|c| c.differs()) {
        Some(c) => Err(FlemError::Usage(format!(
            "case {}: the final state differs between samples of one model (thread counts \
             or repeats): please report this",
            c.case
        ))),
        None => Ok(()),
    }
}

/// `flem check` of a scenario with a `[sweep]`: after the base case, every case's
/// scenario, failing when one is invalid.
fn check_sweep(scenario: &Path) -> Result<(), FlemError> {
    let Some(sweep) = flem::io::scenario::sweep::Sweep::from_path(scenario)? else {
        return Ok(());
    };
    println!("{}", flem::sweep::list(&sweep));
    let invalid = (0..sweep.len())
        .filter(|&i| sweep.case_scenario(i).is_err())
        .count();
    if invalid > 0 {
        return Err(FlemError::Usage(format!(
            "{invalid} of {} sweep cases are invalid (listed above)",
            sweep.len()
        )));
    }
    Ok(())
}

/// `flem sweep`: the list of cases, the sbatch script, or what to resubmit.
fn sweep_command(
    scenario: &Path,
    list: bool,
    resubmit: bool,
    only: Option<&str>,
    slurm: Option<flem::slurm::SlurmOptions>,
    output: Option<&Path>,
) -> Result<(), FlemError> {
    let Some(sweep) = flem::io::scenario::sweep::Sweep::from_path(scenario)? else {
        // A file that is not a scenario says so first.
        flem::io::scenario::Scenario::from_path(scenario)?;
        return Err(FlemError::Usage(format!(
            "{} has no [sweep] table (see `flem sweep --help` and the README)",
            scenario.display()
        )));
    };
    if let Some(0) = slurm.as_ref().and_then(|o| o.max_parallel) {
        return Err(FlemError::Usage("--max-parallel must be at least 1".into()));
    }
    let cases: Vec<usize> = match only {
        Some(list) => flem::sweep::parse_cases(list, sweep.len())?,
        None if resubmit => flem::sweep::cases_to_rerun(&sweep),
        None => (0..sweep.len()).collect(),
    };
    let text = match slurm {
        Some(_) if cases.is_empty() => flem::sweep::resubmit_commands(&sweep, &cases),
        Some(options) => {
            let name = if resubmit || only.is_some() {
                "resubmit"
            } else {
                "sweep"
            };
            flem::sweep::write_slurm(&sweep, &cases, &options, output, name)?
        }
        None if resubmit || only.is_some() => flem::sweep::resubmit_commands(&sweep, &cases),
        None => {
            debug_assert!(list);
            flem::sweep::list(&sweep)
        }
    };
    println!("{text}");
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn plot_command(
    file: PathBuf,
    frame: plot::FrameSel,
    field: Option<String>,
    history: Option<String>,
    versus: Option<String>,
    stage: Option<String>,
    output: Option<PathBuf>,
    scale: Option<f64>,
    size: Option<plot::Size>,
) -> Result<(), FlemError> {
    let reader = plot::open_output(&file, "plot")?;
    let summary = match history {
        Some(name) => {
            let output = output.unwrap_or_else(|| {
                let stage = stage
                    .as_deref()
                    .map_or(String::new(), |s| format!("_{}", file_safe(s)));
                plot::default_figure_path(&file, &format!("_history_{}{stage}", file_safe(&name)))
            });
            plot::plot_history(
                &reader,
                &plot::HistoryPlot {
                    name,
                    versus,
                    stage,
                    output,
                    size,
                },
            )?
        }
        None => {
            let index = plot::resolve_frame(&reader, frame)?;
            let output = output.unwrap_or_else(|| {
                let field = field
                    .as_deref()
                    .map_or(String::new(), |f| format!("_{}", file_safe(f)));
                plot::default_figure_path(&file, &format!("_frame{index:06}{field}"))
            });
            plot::plot_frame(
                &reader,
                &plot::FramePlot {
                    frame: plot::FrameSel::Index(index),
                    field,
                    output,
                    scale: scale.unwrap_or(1.0),
                    size,
                },
            )?
        }
    };
    println!("{summary}");
    Ok(())
}

/// `flem plot FILE --frames SPEC`: a GIF of the frames.
#[allow(clippy::too_many_arguments)] // one per command-line option
fn animate_command(
    file: PathBuf,
    frames: plot::FrameList,
    every: u64,
    fps: f64,
    field: Option<String>,
    output: Option<PathBuf>,
    scale: Option<f64>,
    size: Option<plot::Size>,
) -> Result<(), FlemError> {
    let reader = plot::open_output(&file, "plot")?;
    let output = output.unwrap_or_else(|| {
        let field = field
            .as_deref()
            .map_or(String::new(), |f| format!("_{}", file_safe(f)));
        plot::default_figure_path(&file, &format!("_frames{field}")).with_extension("gif")
    });
    let summary = plot::animate(
        &reader,
        &plot::Animation {
            frames,
            every,
            field,
            output,
            scale: scale.unwrap_or(1.0),
            size,
            fps,
        },
    )?;
    println!("{summary}");
    Ok(())
}

/// `name` with anything but letters, digits, `-` and `_` replaced by `_`.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Makes Ctrl-C, SIGTERM and SIGHUP set a flag the run checks after every step; a
/// second signal ends the program at once.
fn install_interrupt_handler() -> Result<Arc<AtomicBool>, FlemError> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            eprintln!("second interrupt: stopping now, without a checkpoint");
            std::process::exit(130);
        }
        eprintln!("interrupt: finishing the step, then writing a frame and a checkpoint (again to quit now)");
    })
    .map_err(|e| FlemError::Usage(format!("cannot install the signal handler: {e}")))?;
    Ok(flag)
}

/// The command line that resumes an interrupted run.
fn resume_command(
    scenario: &Path,
    output: Option<&Path>,
    threads: Option<usize>,
    quiet: bool,
    timings: bool,
    checkpoint: &Path,
) -> String {
    let mut cmd = format!(
        "flem run {} --restart {}",
        shell_quote(scenario),
        shell_quote(checkpoint)
    );
    if let Some(o) = output {
        cmd.push_str(&format!(" -o {}", shell_quote(o)));
    }
    if let Some(n) = threads {
        cmd.push_str(&format!(" --threads {n}"));
    }
    if quiet {
        cmd.push_str(" --quiet");
    }
    if timings {
        cmd.push_str(" --timings");
    }
    cmd
}

/// A path as a POSIX shell word (single-quoted when it has anything unusual).
fn shell_quote(p: &Path) -> String {
    let s = p.display().to_string();
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,".contains(c))
    {
        s
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The pool a run works on: `threads` workers (default: rayon's, one per core).
fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, FlemError> {
    if threads == Some(0) {
        return Err(FlemError::Usage("--threads must be at least 1".into()));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| {
            let n = threads.map_or("the default number of".into(), |n| n.to_string());
            FlemError::Usage(format!("cannot start {n} threads: {e}"))
        })
}

/// A miette report that shows the offending text of a scenario error.
fn scenario_report(s: &flem::io::scenario::ScenarioError) -> Report {
    let span = s.span.clone().unwrap_or(0..0);
    let mut diag = MietteDiagnostic::new(format!(
        "{}:{}:{}: {}",
        s.file.display(),
        s.line,
        s.column,
        s.message
    ))
    .with_label(LabeledSpan::at(span, "here"));
    if let Some(h) = &s.help {
        diag = diag.with_help(h.clone());
    }
    Report::new(diag).with_source_code(NamedSource::new(
        s.file.display().to_string(),
        s.source.clone(),
    ))
}
