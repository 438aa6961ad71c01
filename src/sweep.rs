//! `flem sweep`: the cases of a scenario's `[sweep]` (`--list`), an sbatch script for
//! them (`--slurm`), the cases still to run (`--resubmit`); and which case a
//! `flem run` of a sweep scenario runs (`--case N`, or `SLURM_ARRAY_TASK_ID`).

use std::fmt::Write;
use std::path::{Path, PathBuf};

use flem_io::scenario::sweep::{Sweep, SweepMode};

use crate::case_summary::{
    json_value, read_json, write_json, CaseStatus, CaseSummary, Manifest, ManifestCase,
    SUMMARY_FILE,
};
use crate::error::FlemError;
use crate::slurm::{script, SlurmOptions};

/// The environment variable of a SLURM array task's index.
pub const ARRAY_TASK_VAR: &str = "SLURM_ARRAY_TASK_ID";

/// For `flem run`: the sweep of `scenario` and the case to run, or `None` for a plain
/// scenario (run as before). The case is `--case`, else `SLURM_ARRAY_TASK_ID` (read only
/// for a scenario with a `[sweep]`, so a plain run inside an array job is not changed).
///
/// # Errors
/// `--case` without a `[sweep]`, a sweep scenario without a case, a case past the last.
pub fn sweep_for_run(
    scenario: &Path,
    case: Option<usize>,
) -> Result<Option<(Sweep, usize)>, FlemError> {
    let Some(sweep) = Sweep::from_path(scenario)? else {
        if case.is_some() {
            // A file that is not a scenario says so first.
            flem_io::scenario::Scenario::from_path(scenario)?;
            return Err(FlemError::Usage(format!(
                "{}: --case needs a scenario with a [sweep] table; this one has none",
                scenario.display()
            )));
        }
        return Ok(None);
    };
    let index = match case {
        Some(n) => n,
        None => match std::env::var(ARRAY_TASK_VAR) {
            Ok(v) => v.trim().parse::<usize>().map_err(|_| {
                FlemError::Usage(format!("{ARRAY_TASK_VAR} = `{v}` is not a case index"))
            })?,
            Err(_) => {
                return Err(FlemError::Usage(format!(
                    "{} has a [sweep] of {} cases: run one with --case N (0 to {}), list \
                     them with `flem sweep {} --list`",
                    scenario.display(),
                    sweep.len(),
                    sweep.len() - 1,
                    shell_word(scenario)
                )))
            }
        },
    };
    if index >= sweep.len() {
        return Err(FlemError::Usage(format!(
            "{}: there is no sweep case {index}; the sweep has {} cases (0 to {})",
            scenario.display(),
            sweep.len(),
            sweep.len() - 1
        )));
    }
    Ok(Some((sweep, index)))
}

/// The cases of `--cases 1,4,7-9`, each below `count`.
///
/// # Errors
/// A list that does not parse, or a case past the last.
pub fn parse_cases(list: &str, count: usize) -> Result<Vec<usize>, FlemError> {
    let bad = |what: &str| {
        FlemError::Usage(format!(
            "--cases {list}: {what} (give indices and ranges such as 1,4,7-9, from 0 to {})",
            count.saturating_sub(1)
        ))
    };
    let mut out = Vec::new();
    for part in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (a, b) = part.split_once('-').unwrap_or((part, part));
        let (Ok(a), Ok(b)) = (a.trim().parse::<usize>(), b.trim().parse::<usize>()) else {
            return Err(bad(&format!("`{part}` is not an index or a range")));
        };
        if a > b || b >= count {
            return Err(bad(&format!("`{part}` is not a range of cases")));
        }
        out.extend(a..=b);
    }
    out.sort_unstable();
    out.dedup();
    if out.is_empty() {
        return Err(bad("no cases"));
    }
    Ok(out)
}

/// `flem sweep --list`: one line per case (index, values, folder), a case whose scenario
/// is invalid with its error, and a line saying how many there are.
pub fn list(sweep: &Sweep) -> String {
    let mut out = String::new();
    let how = match sweep.mode {
        SweepMode::Product => "product",
        SweepMode::Zip => "zip",
    };
    let _ = writeln!(
        out,
        "sweep of {}: {} cases ({how} of {}), in {}",
        sweep.file.display(),
        sweep.len(),
        sweep
            .parameters
            .iter()
            .map(|p| format!("{} ({} values)", p.key, p.len()))
            .collect::<Vec<_>>()
            .join(", "),
        sweep.folder.display()
    );
    let mut invalid = 0;
    for case in sweep.cases() {
        let _ = writeln!(
            out,
            "case {}: {}  ->  {}",
            case.index,
            case.describe(),
            case.folder.display()
        );
        if let Err(e) = sweep.case_scenario(case.index) {
            invalid += 1;
            let _ = writeln!(out, "  invalid: {}", e.to_string().replace('\n', "\n  "));
        }
    }
    if invalid > 0 {
        let _ = writeln!(
            out,
            "{invalid} of {} cases are invalid: they fail when run (the others are not \
             affected)",
            sweep.len()
        );
    }
    out.trim_end().to_string()
}

/// Writes `sweep.json` (the cases and their values) into the folder of the sweep,
/// creating it: what `flem collect` reads to report the cases that never ran.
pub fn write_manifest(sweep: &Sweep) -> Result<PathBuf, FlemError> {
    std::fs::create_dir_all(&sweep.folder)
        .map_err(|e| FlemError::Usage(format!("cannot create {}: {e}", sweep.folder.display())))?;
    let manifest = Manifest {
        scenario: sweep.file.clone(),
        keys: sweep.parameters.iter().map(|p| p.key.clone()).collect(),
        cases: sweep
            .cases()
            .into_iter()
            .map(|c| ManifestCase {
                case: c.index,
                folder: c
                    .folder
                    .strip_prefix(&sweep.folder)
                    .map_or(c.folder.clone(), Path::to_path_buf),
                parameters: c
                    .values
                    .iter()
                    .map(|v| (v.key.clone(), json_value(&v.value)))
                    .collect(),
            })
            .collect(),
    };
    let path = sweep.folder.join(crate::case_summary::MANIFEST_FILE);
    // Every task of an array writes it as it starts: only the first (or a changed sweep)
    // needs to, the others leave the file alone.
    let unchanged = read_json::<Manifest>(&path)
        .is_ok_and(|m| serde_json::to_value(&m).ok() == serde_json::to_value(&manifest).ok());
    if !unchanged {
        write_json(&path, &manifest)?;
    }
    Ok(path)
}

/// The summary of case `index`, if it wrote one.
fn summary_of(sweep: &Sweep, index: usize) -> Option<CaseSummary> {
    read_json(&sweep.case_folder(index).join(SUMMARY_FILE)).ok()
}

/// Cases that are not done: failed, interrupted, never ran, or with a summary that still
/// says running (killed before it could end it).
pub fn cases_to_rerun(sweep: &Sweep) -> Vec<usize> {
    (0..sweep.len())
        .filter(|&i| summary_of(sweep, i).is_none_or(|s| s.status != CaseStatus::Ok))
        .collect()
}

/// `flem sweep --slurm` (all cases, or `cases`): writes the sbatch script to `path`
/// (default `<sweep folder>/sweep.sbatch`) and the manifest, and says how to submit it.
pub fn write_slurm(
    sweep: &Sweep,
    cases: &[usize],
    options: &SlurmOptions,
    path: Option<&Path>,
    name: &str,
) -> Result<String, FlemError> {
    write_manifest(sweep)?;
    let path = path.map_or_else(
        || sweep.folder.join(format!("{name}.sbatch")),
        Path::to_path_buf,
    );
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let flem = std::env::current_exe()
        .map(|p| absolute(&p))
        .unwrap_or_else(|_| PathBuf::from("flem"));
    let job = sweep
        .file
        .file_stem()
        .map_or("flem-sweep".into(), |s| s.to_string_lossy().into_owned());
    let text = script(
        &absolute(&sweep.file),
        &job,
        cases,
        &absolute(&sweep.folder),
        &flem,
        options,
    );
    std::fs::write(&path, text)
        .map_err(|e| FlemError::Usage(format!("cannot write {}: {e}", path.display())))?;
    Ok(format!(
        "wrote {} ({} array tasks); submit it with\n  sbatch {}",
        path.display(),
        cases.len(),
        shell_word(&path)
    ))
}

/// `flem sweep --resubmit` without `--slurm`: the command line of every case to rerun
/// (an interrupted case with its checkpoint goes on from it).
pub fn resubmit_commands(sweep: &Sweep, cases: &[usize]) -> String {
    if cases.is_empty() {
        return format!("every case of {} is done (status ok)", sweep.file.display());
    }
    let mut out = format!("# {} of {} cases:\n", cases.len(), sweep.len());
    for &i in cases {
        let mut cmd = format!("flem run {} --case {i}", shell_word(&sweep.file));
        if let Some(ck) = summary_of(sweep, i)
            .filter(|s| s.status == CaseStatus::Interrupted)
            .and_then(|s| s.checkpoint)
            .filter(|c| c.exists())
        {
            cmd.push_str(&format!(" --restart {}", shell_word(&ck)));
        }
        out.push_str(&cmd);
        out.push('\n');
    }
    out.trim_end().to_string()
}

/// A path as a POSIX shell word (single-quoted when it has anything unusual).
pub fn shell_word(p: &Path) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_lists() {
        assert_eq!(parse_cases("1,4,7-9", 10).unwrap(), [1, 4, 7, 8, 9]);
        assert_eq!(parse_cases(" 2, 2,0", 3).unwrap(), [0, 2]);
        assert!(parse_cases("3", 3).is_err());
        assert!(parse_cases("2-1", 3).is_err());
        assert!(parse_cases("x", 3).is_err());
        assert!(parse_cases("", 3).is_err());
    }
}
