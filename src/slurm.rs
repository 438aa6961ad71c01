//! The sbatch script of a sweep: `scripts/slurm/sweep.sbatch` with its fields filled in.

use std::path::Path;

/// The template (the file users read in `scripts/slurm/`).
const TEMPLATE: &str = include_str!("../scripts/slurm/sweep.sbatch");

/// What the script asks the scheduler for.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// `--time`, `HH:MM:SS` (or any form sbatch takes).
    pub time: String,
    /// `--mem`, e.g. `4G`.
    pub mem: String,
    /// `--cpus-per-task`, also the `--threads` of each case.
    pub cpus: usize,
    /// At most this many tasks at once (`%M` of `--array`).
    pub max_parallel: Option<usize>,
    /// `--partition`, when given.
    pub partition: Option<String>,
}

/// `--array` of `cases`: `0-5` for a run of indices, `1,4,7` otherwise, with `%M`.
pub fn array_spec(cases: &[usize], max_parallel: Option<usize>) -> String {
    let contiguous = cases.windows(2).all(|w| w[1] == w[0] + 1);
    let mut spec = match (cases.first(), cases.last()) {
        (Some(a), Some(b)) if contiguous && a != b => format!("{a}-{b}"),
        _ => cases
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(","),
    };
    if let Some(m) = max_parallel {
        spec.push_str(&format!("%{m}"));
    }
    spec
}

/// The script running `cases` of the sweep of `scenario` (an absolute path, so that the
/// script works from any folder), writing the scheduler's logs into `log_dir`.
pub fn script(
    scenario: &Path,
    job_name: &str,
    cases: &[usize],
    log_dir: &Path,
    flem: &Path,
    o: &SlurmOptions,
) -> String {
    let extra = o
        .partition
        .as_ref()
        .map_or(String::new(), |p| format!("#SBATCH --partition={p}"));
    TEMPLATE
        .replace("{{JOB_NAME}}", job_name)
        .replace("{{ARRAY}}", &array_spec(cases, o.max_parallel))
        .replace("{{TIME}}", &o.time)
        .replace("{{MEM}}", &o.mem)
        .replace("{{CPUS}}", &o.cpus.to_string())
        .replace("{{LOG_DIR}}", &log_dir.display().to_string())
        .replace(
            "{{EXTRA}}\n",
            &if extra.is_empty() {
                extra
            } else {
                extra + "\n"
            },
        )
        .replace("{{FLEM}}", &crate::sweep::shell_word(flem))
        .replace("{{SCENARIO}}", &crate::sweep::shell_word(scenario))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs() {
        assert_eq!(array_spec(&[0, 1, 2, 3], Some(2)), "0-3%2");
        assert_eq!(array_spec(&[1, 4], None), "1,4");
        assert_eq!(array_spec(&[3], None), "3");
    }
}
