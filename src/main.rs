//! `flem`: run and check FLEM-DEM scenario files.

use std::path::PathBuf;
use std::process::ExitCode;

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
    },
    /// Check a scenario: mesh size, masses, stable time step, stages.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            output,
            threads,
            quiet,
        } => set_threads(threads).and_then(|()| {
            run_scenario(&RunOptions {
                scenario,
                output,
                progress: !quiet,
                par: flem::core::Par::Rayon,
            })
            .map(|summary| println!("{summary}"))
        }),
        Command::Check { scenario } => check_scenario(&scenario).map(|s| println!("{s}")),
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

fn set_threads(threads: Option<usize>) -> Result<(), FlemError> {
    if let Some(n) = threads {
        if n == 0 {
            return Err(FlemError::Usage("--threads must be at least 1".into()));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| FlemError::Usage(format!("cannot start {n} threads: {e}")))?;
    }
    Ok(())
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
