//! The picture of `flem collect` where one parameter varies: a result of the cases
//! (a final monitor value, the factor of safety) against that parameter.

use std::path::Path;

use flem::FlemError;
use plotters::prelude::*;

use super::colormap::tick_label;
use super::{check_figure_path, draw_error, figure_size, register_font, titled_canvas, Fonts};

/// Draws `pts` (parameter, result), sorted by the parameter, as a line with markers.
pub(crate) fn draw(
    out: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    pts: &[(f64, f64)],
) -> Result<String, FlemError> {
    check_figure_path(out)?;
    let range = |f: fn(&(f64, f64)) -> f64| {
        let lo = pts.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        if hi > lo {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
            (lo - d, hi + d)
        }
    };
    let (x0, x1) = range(|p| p.0);
    let (y0, y1) = range(|p| p.1);
    let (width, height) = figure_size(None, 0.7);
    let fonts = Fonts::for_size(width, height);
    register_font();
    let (root, body) = titled_canvas(out, (width, height), title, &fonts)?;
    let mut chart = ChartBuilder::on(&body)
        .margin((fonts.label * 0.8) as u32)
        .margin_right((fonts.label * 2.0) as u32)
        .x_label_area_size((fonts.label * 3.2) as u32)
        .y_label_area_size((fonts.label * 6.0) as u32)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_error(out, e))?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let (xm, ym) = (x0.abs().max(x1.abs()), y0.abs().max(y1.abs()));
    let x_fmt = |v: &f64| tick_label(*v, xs, xm);
    let y_fmt = |v: &f64| tick_label(*v, ys, ym);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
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
    let r = (fonts.label * 0.3).max(3.0) as i32;
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, r, blue.filled())))
        .map_err(|e| draw_error(out, e))?;
    root.present().map_err(|e| draw_error(out, e))?;
    Ok(format!(
        "wrote {} ({width}x{height}): {y_label} versus {x_label}, {} cases",
        out.display(),
        pts.len()
    ))
}
