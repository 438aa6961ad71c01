//! What a `fos` stage leaves for the user: a line per trial, the `/fos` group of the
//! HDF5 output, the frames of the last stable and the first failed trial, and a one-line
//! JSON summary (printed, and written to `<output stem>.fos.json` beside the output) that a
//! batch of runs can collect.

use std::path::{Path, PathBuf};

use flem_core::fos::{FosResult, FosTrial};
use flem_io::output::{FieldValues, H5Writer, OutputError};

/// Where the summary of a `fos` stage goes: `out/run.h5` -> `out/run.fos.json`.
pub fn fos_json_path(output: &Path) -> PathBuf {
    output.with_extension("fos.json")
}

/// One line for a finished trial (printed as the trials end).
pub fn trial_line(stage: &str, index: usize, t: &FosTrial) -> String {
    let state = if t.converged() {
        "stable".to_string()
    } else {
        format!("failed ({})", t.end.as_str())
    };
    format!(
        "stage `{stage}` trial {index}: F = {:.4} {state} after {} steps, largest displacement \
         {:.3e} m, nodal unbalanced ratio {:.3e}, {:.2} s",
        t.factor, t.steps, t.max_displacement, t.unbalanced_ratio, t.seconds
    )
}

/// A JSON number (`null` where it is not finite).
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:e}")
    } else {
        "null".to_string()
    }
}

/// A JSON string of `s` (quotes and backslashes escaped, control characters as `\u`).
fn string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The one-line JSON summary of a search.
pub fn summary_json(scenario: &Path, stage: &str, r: &FosResult) -> String {
    let trials: Vec<String> = r
        .trials
        .iter()
        .map(|t| {
            format!(
                "{{\"factor\":{},\"converged\":{},\"end\":\"{}\",\"steps\":{},\
                 \"max_displacement\":{},\"unbalanced_ratio\":{},\"seconds\":{}}}",
                num(t.factor),
                t.converged(),
                t.end.as_str(),
                t.steps,
                num(t.max_displacement),
                num(t.unbalanced_ratio),
                num(t.seconds)
            )
        })
        .collect();
    format!(
        "{{\"scenario\":{},\"stage\":{},\"factor_of_safety\":{},\"stable\":{},\"failed\":{},\
         \"budget_steps\":{},\"crossing_steps\":{},\"seconds\":{},\"trials\":[{}]}}",
        string(&scenario.display().to_string()),
        string(stage),
        num(r.factor),
        num(r.stable),
        r.failed.map_or("null".to_string(), num),
        r.budget,
        num(r.crossing_steps),
        num(r.seconds),
        trials.join(",")
    )
}

/// Writes the `/fos` group (committed with the next frame or flush): `/fos/factor`,
/// `/fos/stable`, `/fos/failed` (NaN when none failed), `/fos/stage`, and the trials
/// table `/fos/trials/{factor, converged, steps, max_displacement, unbalanced_ratio,
/// seconds}`, one row per trial in the order run. Several `fos` stages append rows.
pub fn write_fos_group(
    writer: &mut H5Writer,
    stage: usize,
    r: &FosResult,
    frames: [i64; 2],
) -> Result<(), OutputError> {
    let col = |f: &dyn Fn(&FosTrial) -> f64| r.trials.iter().map(f).collect::<Vec<f64>>();
    writer.append_series("/fos/factor", FieldValues::F64(&[r.factor]))?;
    writer.append_series("/fos/stable", FieldValues::F64(&[r.stable]))?;
    let failed = r.failed.unwrap_or(f64::NAN);
    writer.append_series("/fos/failed", FieldValues::F64(&[failed]))?;
    writer.append_series("/fos/stage", FieldValues::I64(&[stage as i64]))?;
    writer.append_series("/fos/stable_frame", FieldValues::I64(&frames[..1]))?;
    writer.append_series("/fos/failed_frame", FieldValues::I64(&frames[1..]))?;
    let trial_stage = vec![stage as i64; r.trials.len()];
    writer.append_series("/fos/trials/stage", FieldValues::I64(&trial_stage))?;
    writer.append_series("/fos/trials/factor", FieldValues::F64(&col(&|t| t.factor)))?;
    let converged: Vec<u8> = r.trials.iter().map(|t| u8::from(t.converged())).collect();
    writer.append_series("/fos/trials/converged", FieldValues::U8(&converged))?;
    let steps: Vec<i64> = r.trials.iter().map(|t| t.steps as i64).collect();
    writer.append_series("/fos/trials/steps", FieldValues::I64(&steps))?;
    let disp = col(&|t| t.max_displacement);
    writer.append_series("/fos/trials/max_displacement", FieldValues::F64(&disp))?;
    let ratio = col(&|t| t.unbalanced_ratio);
    writer.append_series("/fos/trials/unbalanced_ratio", FieldValues::F64(&ratio))?;
    writer.append_series(
        "/fos/trials/seconds",
        FieldValues::F64(&col(&|t| t.seconds)),
    )?;
    writer.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use flem_core::fos::TrialEnd;

    #[test]
    fn the_summary_is_one_line_of_json() {
        let t = FosTrial {
            factor: 2.0,
            end: TrialEnd::Budget,
            steps: 100,
            max_displacement: 0.5,
            unbalanced_ratio: f64::NAN,
            seconds: 0.25,
        };
        let r = FosResult {
            factor: 1.5,
            stable: 1.0,
            failed: Some(2.0),
            trials: vec![t],
            budget: 100,
            crossing_steps: 10.0,
            initial_ratio: 1e-4,
            seconds: 1.0,
        };
        let j = summary_json(Path::new("a \"b\".toml"), "fos", &r);
        assert!(!j.contains('\n'));
        assert!(j.contains("\"factor_of_safety\":1.5e0"));
        assert!(j.contains("\"scenario\":\"a \\\"b\\\".toml\""));
        assert!(j.contains("\"unbalanced_ratio\":null"));
        assert_eq!(
            fos_json_path(Path::new("out/run.h5")),
            PathBuf::from("out/run.fos.json")
        );
    }
}
