//! A chart of one or more lines on labelled axes: a history of `flem plot`, the picture
//! of `flem collect` (a result against the parameter that varies) and of `flem bench`
//! (speed-up against threads, with the ideal line).

use std::path::Path;

use flem::FlemError;
use plotters::prelude::*;

use super::colormap::tick_label;
use super::{
    check_figure_path, draw_error, figure_size, register_font, titled_canvas, Fonts, Size,
};

/// The frame of a chart.
pub(crate) struct Chart<'a> {
    /// Title above the chart.
    pub(crate) title: &'a str,
    /// Axis labels.
    pub(crate) x_label: &'a str,
    /// See `x_label`.
    pub(crate) y_label: &'a str,
    /// Figure size (default 0.7 as high as wide).
    pub(crate) size: Option<Size>,
    /// Margin of the axes beyond the data, a fraction of its range.
    pub(crate) pad: f64,
}

/// How a line is drawn.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Style {
    /// Solid, in the next colour, with a marker of `marker` times the label size (at
    /// least `min` pixels) at each point, or none where `marker` is 0.
    Solid {
        /// Marker radius per label size.
        marker: f64,
        /// Least marker radius [px].
        min: f64,
    },
    /// Dashed grey without markers (a reference such as the ideal).
    Reference,
}

/// One line of a chart.
pub(crate) struct Line {
    /// Legend entry (the legend is drawn when a chart has more than one line).
    pub(crate) name: String,
    /// `(x, y)` in the order they are joined.
    pub(crate) points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub(crate) style: Style,
}

/// The colours of the solid lines, in turn (matplotlib's tab10).
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// The range of `v` padded by `pad` of it (a single value by 5% of itself, or 1 about 0).
fn padded(v: impl Iterator<Item = f64> + Clone, pad: f64) -> (f64, f64) {
    let lo = v.clone().fold(f64::INFINITY, f64::min);
    let hi = v.fold(f64::NEG_INFINITY, f64::max);
    if hi > lo {
        let pad = pad * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// Draws `lines` into the PNG `out`; its size in pixels.
pub(crate) fn draw(out: &Path, spec: &Chart, lines: &[Line]) -> Result<(u32, u32), FlemError> {
    check_figure_path(out)?;
    let all = lines.iter().flat_map(|l| l.points.iter());
    let (x0, x1) = padded(all.clone().map(|p| p.0), spec.pad);
    let (y0, y1) = padded(all.map(|p| p.1), spec.pad);
    let (width, height) = figure_size(spec.size, 0.7);
    let fonts = Fonts::for_size(width, height);
    register_font();
    let (root, body) = titled_canvas(out, (width, height), spec.title, &fonts)?;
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
        .x_desc(spec.x_label)
        .y_desc(spec.y_label)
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
    let line_w = (fonts.label / 10.0).round().max(1.0) as u32;
    let mut solid = 0;
    for line in lines {
        let pts = line.points.iter().copied();
        let (colour, drawn) = match line.style {
            Style::Reference => {
                let grey = RGBColor(120, 120, 120);
                let dash = (fonts.label * 0.6) as i32;
                let style = grey.stroke_width(line_w);
                let d = chart
                    .draw_series(DashedLineSeries::new(pts, dash, dash / 2, style))
                    .map_err(|e| draw_error(out, e))?;
                (grey, d)
            }
            Style::Solid { marker, min } => {
                let c = PALETTE[solid % PALETTE.len()];
                solid += 1;
                if marker > 0.0 {
                    let r = (fonts.label * marker).max(min) as i32;
                    chart
                        .draw_series(pts.clone().map(|p| Circle::new(p, r, c.filled())))
                        .map_err(|e| draw_error(out, e))?;
                }
                let d = chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(line_w)))
                    .map_err(|e| draw_error(out, e))?;
                (c, d)
            }
        };
        let half = (fonts.label * 0.9) as i32;
        drawn.label(line.name.clone()).legend(move |(x, y)| {
            PathElement::new([(x, y), (x + 2 * half, y)], colour.stroke_width(line_w))
        });
    }
    if lines.len() > 1 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .legend_area_size((fonts.label * 2.4) as u32)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", fonts.tick))
            .draw()
            .map_err(|e| draw_error(out, e))?;
    }
    root.present().map_err(|e| draw_error(out, e))?;
    Ok((width, height))
}
