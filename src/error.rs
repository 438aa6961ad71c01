//! Errors of the program, with what a user needs to fix them.

use std::path::PathBuf;

use flem_core::stage::RunError;
use flem_core::CoreError;
use flem_io::output::OutputError;
use flem_io::scenario::ScenarioError;
use thiserror::Error;

/// Anything that stops `flem run` or `flem check`.
#[derive(Debug, Error)]
pub enum FlemError {
    /// The scenario file is wrong (syntax, keys, values, sets).
    #[error("{0}")]
    Scenario(Box<ScenarioError>),
    /// The model cannot be built (inverted element, unstable time step, conflicts).
    #[error("{file}: {source}")]
    Model {
        /// Scenario file.
        file: PathBuf,
        /// What the engine said.
        source: CoreError,
    },
    /// The output cannot be created or written.
    #[error("{0}")]
    Output(#[from] OutputError),
    /// The run stopped on a numerical fault; frames written before it are readable.
    #[error("the run stopped: {source}\n  every frame written before the fault is in {output} ({frames} frames)")]
    Run {
        /// The fault.
        source: RunError,
        /// Output file.
        output: PathBuf,
        /// Frames committed.
        frames: u64,
    },
    /// A model of `flem bench` failed in a step (a fault of the solver, not of the input).
    #[error("flem bench, case {case}: {source}")]
    Bench {
        /// The case.
        case: &'static str,
        /// What the engine said.
        source: CoreError,
    },
    /// Bad command-line use.
    #[error("{0}")]
    Usage(String),
}

impl From<ScenarioError> for FlemError {
    fn from(e: ScenarioError) -> Self {
        // Boxed: the error carries the scenario text and would bloat every Result.
        FlemError::Scenario(Box::new(e))
    }
}
