//! What a stage did: a leaf read by the run driver (`run.rs`) and by the checkpoint
//! (`run_checkpoint.rs`), which keeps the summaries of the stages a restarted run finished.

use flem_core::stage::StageOutcome;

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
