//! The picture of `flem collect` where one parameter varies: a result of the cases
//! (a final monitor value, the factor of safety) against that parameter.

use std::path::Path;

use flem::FlemError;

use super::figure_size;
use super::line_chart::{self, Line};

/// Draws `pts` (parameter, result), sorted by the parameter, as a line with markers.
pub(crate) fn draw(
    out: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    pts: &[(f64, f64)],
) -> Result<String, FlemError> {
    let line = Line {
        name: y_label.to_string(),
        points: pts.to_vec(),
        reference: false,
    };
    line_chart::draw(out, title, x_label, y_label, &[line])?;
    let (width, height) = figure_size(None, 0.7);
    Ok(format!(
        "wrote {} ({width}x{height}): {y_label} versus {x_label}, {} cases",
        out.display(),
        pts.len()
    ))
}
