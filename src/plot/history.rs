//! A history as a line plot: `/history/<name>/value` against `/history/<name>/time`, or
//! against another history's values.

use std::path::PathBuf;

use flem::io::output::H5Reader;
use flem::FlemError;
use plotters::prelude::*;

use super::colormap::tick_label;
use super::stage_samples::StageSteps;
use super::units::AxisLabels;
use super::{
    check_figure_path, draw_error, figure_size, register_font, titled_canvas, Fonts, Size,
};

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
    let range = |f: fn(&(f64, f64)) -> f64| {
        let lo = pts.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        if hi > lo {
            let pad = 0.03 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
            (lo - d, hi + d)
        }
    };
    let (x0, x1) = range(|p| p.0);
    let (y0, y1) = range(|p| p.1);

    let (width, height) = figure_size(opts.size, 0.7);
    let fonts = Fonts::for_size(width, height);
    register_font();
    let out = &opts.output;
    let file_name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let title = format!("{file_name}: {} versus {x_name}{of_stage}", opts.name);
    let (root, body) = titled_canvas(out, (width, height), &title, &fonts)?;
    let mut chart = ChartBuilder::on(&body)
        .margin((fonts.label * 0.8) as u32)
        .margin_right((fonts.label * 2.0) as u32)
        .x_label_area_size((fonts.label * 3.2) as u32)
        .y_label_area_size((fonts.label * 6.0) as u32)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_error(out, e))?;
    let xs = x1 - x0;
    let ys = y1 - y0;
    let xm = x0.abs().max(x1.abs());
    let ym = y0.abs().max(y1.abs());
    let x_fmt = |v: &f64| tick_label(*v, xs, xm);
    let y_fmt = |v: &f64| tick_label(*v, ys, ym);
    chart
        .configure_mesh()
        .x_desc(x_label.as_str())
        .y_desc(y_label.as_str())
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .label_style(("sans-serif", fonts.tick))
        .axis_desc_style(("sans-serif", fonts.label))
        .draw()
        .map_err(|e| draw_error(out, e))?;
    let blue = RGBColor(31, 119, 180);
    let line_w = (fonts.label / 10.0).round().max(1.0) as u32;
    chart
        .draw_series(LineSeries::new(
            pts.iter().copied(),
            blue.stroke_width(line_w),
        ))
        .map_err(|e| draw_error(out, e))?;
    if pts.len() <= 60 {
        let r = (fonts.label * 0.22).max(2.0) as i32;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, r, blue.filled())))
            .map_err(|e| draw_error(out, e))?;
    }
    root.present().map_err(|e| draw_error(out, e))?;
    Ok(format!(
        "wrote {} ({width}x{height}): {y_label} versus {x_label}{of_stage}, {} points",
        out.display(),
        pts.len()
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
