//! The samples of a history that belong to one stage, found from the steps and stages
//! of the frames (every stage ends with a frame).

use flem::io::output::H5Reader;
use flem::FlemError;

/// The steps of the run that a stage covers: after the last step of the stages before
/// it (whose sample shows the end of the earlier stage, before any reset the stage
/// makes) up to its own last frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct StageSteps {
    /// The last step of the stages before (`None` for the first stage).
    after: Option<u64>,
    last: u64,
}

impl StageSteps {
    /// The steps of the stage named `name`, from the frames of the file.
    pub(crate) fn find(reader: &H5Reader, name: &str) -> Result<StageSteps, FlemError> {
        let steps = reader.frame_steps()?;
        let mut stages = Vec::with_capacity(steps.len());
        for index in 0..reader.frame_count() {
            stages.push(reader.frame_stage(index)?);
        }
        let Some(&(index, _)) = stages.iter().find(|(_, n)| n == name) else {
            let mut names: Vec<&str> = stages.iter().map(|(_, n)| n.as_str()).collect();
            names.dedup();
            return Err(FlemError::Usage(format!(
                "{} has no frames of a stage `{name}`; its stages are: {}",
                reader.path().display(),
                names.join(", ")
            )));
        };
        let steps_of = |keep: &dyn Fn(u32) -> bool| {
            steps
                .iter()
                .zip(&stages)
                .filter(|(_, (i, _))| keep(*i))
                .map(|(&step, _)| step)
                .max()
        };
        let last = steps_of(&|i| i == index).unwrap_or(0);
        Ok(StageSteps {
            after: steps_of(&|i| i < index),
            last,
        })
    }

    /// Whether a sample taken at `step` belongs to the stage.
    pub(crate) fn contains(&self, step: f64) -> bool {
        self.after.is_none_or(|a| step > a as f64) && step <= self.last as f64
    }
}
