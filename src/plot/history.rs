//! A history as a line plot: `/history/<name>/value` against `/history/<name>/time`, or
//! against another history's values.

use std::path::PathBuf;

use super::line_chart::{self, Chart, Line, Style};
use super::stage_samples::StageSteps;
use super::units::AxisLabels;
use super::{check_figure_path, Size};
use flem::io::output::H5Reader;
use flem::FlemError;

/// What `flem plot FILE --history NAME [--versus OTHER]` draws.
pub(crate) struct HistoryPlot {
    /// History on the y axis.
    pub(crate) name: String,
    /// History on the x axis (default: time).
    pub(crate) versus: Option<String>,
    /// Only the samples of this stage (default: all).
    pub(crate) stage: Option<String>,
    /// Figure file (PNG).
    pub(crate) output: PathBuf,
    /// Figure size.
    pub(crate) size: Option<Size>,
}

/// Names of the histories in the file: `<name>` of every series under `/history/`
/// (`/history/<name>/value` or a plain `/history/<name>` dataset), sorted.
pub(crate) fn history_names(reader: &H5Reader) -> Result<Vec<String>, FlemError> {
    let mut names: Vec<String> = reader
        .series_paths()?
        .iter()
        .filter_map(|p| p.strip_prefix("/history/"))
        .map(|rest| rest.split('/').next().unwrap_or(rest).to_string())
        .collect();
    names.sort();
    names.dedup();
    Ok(names)
}

/// One history's values and, where stored, its times and steps.
struct Series {
    value: Vec<f64>,
    time: Option<Vec<f64>>,
    step: Option<Vec<f64>>,
}

fn read_history(reader: &H5Reader, name: &str) -> Result<Series, FlemError> {
    let paths = reader.series_paths()?;
    let has = |p: &str| paths.iter().any(|q| q == p);
    let base = format!("/history/{name}");
    if has(&format!("{base}/value")) {
        let opt = |leaf: &str| -> Result<Option<Vec<f64>>, FlemError> {
            let p = format!("{base}/{leaf}");
            Ok(if has(&p) {
                Some(reader.series_f64(&p)?)
            } else {
                None
            })
        };
        return Ok(Series {
            value: reader.series_f64(&format!("{base}/value"))?,
            time: opt("time")?,
            step: opt("step")?,
        });
    }
    if has(&base) {
        return Ok(Series {
            value: reader.series_f64(&base)?,
            time: None,
            step: None,
        });
    }
    let names = history_names(reader)?;
    let listing = if names.is_empty() {
        "it has no histories (nothing under /history/)".to_string()
    } else {
        format!("its histories are: {}", names.join(", "))
    };
    Err(FlemError::Usage(format!(
        "{} has no history `{name}`; {listing}",
        reader.path().display()
    )))
}

/// Draws the history; returns a one-line description of what was written.
pub(crate) fn plot_history(reader: &H5Reader, opts: &HistoryPlot) -> Result<String, FlemError> {
    check_figure_path(&opts.output)?;
    let path = reader.path();
    let y = read_history(reader, &opts.name)?;
    let labels = AxisLabels::new(reader);
    let (x, x_name): (Vec<f64>, String) = match opts.versus.as_deref() {
        None | Some("time") if y.time.is_some() => {
            (y.time.clone().unwrap_or_default(), "time".into())
        }
        Some("step") if y.step.is_some() => (y.step.clone().unwrap_or_default(), "step".into()),
        None => (
            (0..y.value.len()).map(|i| i as f64).collect(),
            "entry".into(),
        ),
        Some(other) => {
            let v = read_history(reader, other).map_err(|e| match e {
                FlemError::Usage(m) if other == "time" || other == "step" => FlemError::Usage(
                    format!("history `{}` stores no {other}, and {m}", opts.name),
                ),
                e => e,
            })?;
            if v.value.len() != y.value.len() {
                return Err(FlemError::Usage(format!(
                    "{}: history `{}` has {} values but `{other}` has {}; --versus needs two \
                     histories recorded together (the same length)",
                    path.display(),
                    opts.name,
                    y.value.len(),
                    v.value.len()
                )));
            }
            (v.value, other.to_string())
        }
    };
    let in_stage = stage_filter(reader, opts, &y)?;
    let n = x.len().min(y.value.len());
    let pts: Vec<(f64, f64)> = x[..n]
        .iter()
        .zip(&y.value[..n])
        .zip(&in_stage)
        .filter(|(_, &keep)| keep)
        .map(|((&a, &b), _)| (a, b))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let of_stage = opts
        .stage
        .as_ref()
        .map_or_else(String::new, |s| format!(" in stage `{s}`"));
    if pts.is_empty() {
        return Err(FlemError::Usage(format!(
            "{}: history `{}` has no finite values to plot{of_stage}",
            path.display(),
            opts.name
        )));
    }
    let x_label = labels.label(&x_name);
    let y_label = labels.label(&opts.name);
    let file_name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let title = format!("{file_name}: {} versus {x_name}{of_stage}", opts.name);
    let spec = Chart {
        title: &title,
        x_label: &x_label,
        y_label: &y_label,
        size: opts.size,
        pad: 0.03,
    };
    // Markers only where they can be told apart.
    let marker = if pts.len() <= 60 { 0.22 } else { 0.0 };
    let n_points = pts.len();
    let line = Line {
        name: opts.name.clone(),
        points: pts,
        style: Style::Solid { marker, min: 2.0 },
    };
    let (width, height) = line_chart::draw(&opts.output, &spec, &[line])?;
    Ok(format!(
        "wrote {} ({width}x{height}): {y_label} versus {x_label}{of_stage}, {} points",
        opts.output.display(),
        n_points
    ))
}

/// Per sample of `y`, whether it is plotted: all of them, or with `--stage` those taken
/// in that stage (by the steps the history stores).
fn stage_filter(reader: &H5Reader, opts: &HistoryPlot, y: &Series) -> Result<Vec<bool>, FlemError> {
    let Some(stage) = &opts.stage else {
        return Ok(vec![true; y.value.len()]);
    };
    let Some(steps) = &y.step else {
        return Err(FlemError::Usage(format!(
            "{}: history `{}` stores no steps (/history/{}/step), which --stage needs to \
             tell the stages apart; plot it without --stage",
            reader.path().display(),
            opts.name,
            opts.name
        )));
    };
    let range = StageSteps::find(reader, stage)?;
    let mut keep: Vec<bool> = steps.iter().map(|&s| range.contains(s)).collect();
    keep.resize(y.value.len(), false);
    Ok(keep)
}
