//! The picture of `flem bench`: speed-up against threads, a line per case, with the ideal
//! (speed-up = threads) dashed.

use std::path::Path;

use flem::bench_report::CaseSummary;
use flem::FlemError;

use super::line_chart::{self, Chart, Line, Style};

/// Draws the speed-up of every case of `cases` against its thread counts into `out`.
pub(crate) fn draw(out: &Path, title: &str, cases: &[CaseSummary]) -> Result<(), FlemError> {
    let most = cases
        .iter()
        .flat_map(|c| c.rows.iter().map(|r| r.threads))
        .max()
        .unwrap_or(1);
    let mut lines = vec![Line {
        name: "ideal".into(),
        points: vec![(1.0, 1.0), (most as f64, most as f64)],
        style: Style::Reference,
    }];
    lines.extend(cases.iter().map(|c| {
        Line {
            name: c.case.name().into(),
            points: c
                .rows
                .iter()
                .map(|r| (r.threads as f64, r.speedup))
                .collect(),
            style: Style::Solid {
                marker: 0.3,
                min: 3.0,
            },
        }
    }));
    let y = match cases.first().map(|c| c.scaling) {
        Some(flem::bench::Scaling::Weak) => "scaled speed-up (weak scaling)",
        _ => "speed-up against 1 thread",
    };
    let spec = Chart {
        title,
        x_label: "threads",
        y_label: y,
        size: None,
        pad: 0.05,
    };
    line_chart::draw(out, &spec, &lines).map(|_| ())
}
