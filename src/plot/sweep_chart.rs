//! The picture of `flem collect` where one parameter varies: a result of the cases
//! (a final monitor value, the factor of safety) against that parameter.

use std::path::Path;

use flem::FlemError;

use super::line_chart::{self, Chart, Line, Style};

/// Draws `pts` (parameter, result), sorted by the parameter, as a line with markers.
pub(crate) fn draw(
    out: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    pts: &[(f64, f64)],
) -> Result<String, FlemError> {
    let spec = Chart {
        title,
        x_label,
        y_label,
        size: None,
        pad: 0.05,
    };
    let line = Line {
        name: y_label.to_string(),
        points: pts.to_vec(),
        style: Style::Solid {
            marker: 0.3,
            min: 3.0,
        },
    };
    let (width, height) = line_chart::draw(out, &spec, &[line])?;
    Ok(format!(
        "wrote {} ({width}x{height}): {y_label} versus {x_label}, {} cases",
        out.display(),
        pts.len()
    ))
}
