//! `flem info`: what an output file holds, as plain text.

use std::fmt::Write as _;
use std::path::Path;

use flem::io::output::{Center, H5Reader};
use flem::FlemError;

use crate::plot::{general, history_names, open_output};

/// The description of the output file at `path`.
pub(crate) fn info(path: &Path) -> Result<String, FlemError> {
    let reader = open_output(path, "info")?;
    describe(&reader)
}

fn describe(reader: &H5Reader) -> Result<String, FlemError> {
    let mut s = String::new();
    let h = reader.header();
    let bytes = std::fs::metadata(reader.path()).map_or(0, |m| m.len());
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "file: {} ({})",
        reader.path().display(),
        human_bytes(bytes)
    );
    let _ = writeln!(
        s,
        "format: {} version {}, written by flem {}",
        h.format, h.format_version, h.flem_version
    );
    let title = scenario_title(&h.scenario);
    let _ = writeln!(
        s,
        "scenario: {} lines{}",
        h.scenario.lines().count(),
        title.map_or_else(String::new, |t| format!(", title \"{t}\""))
    );

    let mesh = reader.mesh()?;
    let n_points = mesh
        .junction
        .iter()
        .map(|&j| j as usize + 1)
        .max()
        .unwrap_or(0);
    let mut materials = mesh.material.clone();
    materials.sort_unstable();
    materials.dedup();
    let _ = writeln!(
        s,
        "mesh: {} elements, {} element nodes, {} mesh points, {} material{}",
        mesh.n_elements(),
        mesh.n_element_nodes(),
        n_points,
        materials.len(),
        if materials.len() == 1 { "" } else { "s" }
    );
    let r = &mesh.reference_position;
    if !r.is_empty() {
        let range = |c: usize| {
            let v = r.iter().skip(c).step_by(2);
            let lo = v.clone().copied().fold(f64::INFINITY, f64::min);
            let hi = v.copied().fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        };
        let (x0, x1) = range(0);
        let (y0, y1) = range(1);
        let _ = writeln!(
            s,
            "  reference extent: x {} to {} m, y {} to {} m",
            general(x0, 6),
            general(x1, 6),
            general(y0, 6),
            general(y1, 6)
        );
    }
    for (name, a) in &mesh.extra {
        let _ = writeln!(
            s,
            "  /mesh/{name}: {} {:?} ({})",
            a.data.value_type().name(),
            a.shape,
            a.center.as_str()
        );
    }

    let n = reader.frame_count();
    let times = reader.frame_times()?;
    let steps = reader.frame_steps()?;
    if n == 0 {
        let _ = writeln!(s, "frames: 0");
    } else {
        let last = (n - 1) as usize;
        let _ = writeln!(
            s,
            "frames: {n}, time {} to {} s, step {} to {}",
            general(times[0], 6),
            general(times[last], 6),
            steps[0],
            steps[last]
        );
        // Stage names are frame attributes, read with the whole frame: skip them on
        // big meshes, where that means hundreds of MB.
        let small = mesh.n_element_nodes() <= 400_000;
        let first = small.then(|| reader.frame(0).ok()).flatten();
        let last_frame = (small && n > 1).then(|| reader.frame(n - 1).ok()).flatten();
        let stage = |f: &Option<flem::io::output::Frame>| {
            f.as_ref()
                .map(|f| format!("stage {} `{}`", f.stage, f.stage_name))
        };
        if let Some(a) = stage(&first) {
            match stage(&last_frame) {
                Some(b) if b != a => {
                    let _ = writeln!(s, "  first frame in {a}, last in {b}");
                }
                _ => {
                    let _ = writeln!(s, "  frames in {a}");
                }
            }
        }
        let _ = writeln!(s, "fields (of frame {last}):");
        for f in reader.frame_field_info(n - 1)? {
            let rows = match f.center {
                Center::Node => "per element node",
                Center::Cell => "per element",
                Center::Other => "table",
            };
            let _ = writeln!(
                s,
                "  {:<16} {:<17} {} component{}, {}",
                f.name,
                rows,
                f.components,
                if f.components == 1 { "" } else { "s" },
                f.value_type.name()
            );
        }
    }

    let series = reader.series_paths()?;
    if series.is_empty() {
        let _ = writeln!(s, "series: none");
    } else {
        let _ = writeln!(s, "series:");
        for p in &series {
            match reader.series(p) {
                Ok(a) => {
                    let _ = writeln!(
                        s,
                        "  {:<32} {} x {}",
                        p,
                        a.data.value_type().name(),
                        a.rows()
                    );
                }
                Err(e) => {
                    let _ = writeln!(s, "  {p:<32} unreadable: {e}");
                }
            }
        }
    }
    let histories = history_names(reader)?;
    if !histories.is_empty() {
        let _ = writeln!(
            s,
            "histories ({}): {}",
            histories.len(),
            histories.join(", ")
        );
    }
    if series.iter().any(|p| p == "/separation/time") {
        let cause = reader.series_f64("/separation/cause").unwrap_or_default();
        let time = reader.series_f64("/separation/time")?;
        let shear = cause.iter().filter(|&&c| c == 1.0).count();
        let tension = cause.iter().filter(|&&c| c == 2.0).count();
        let when = if time.is_empty() {
            String::new()
        } else {
            let lo = time.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = time.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!(", from t = {} to {} s", general(lo, 5), general(hi, 5))
        };
        let _ = writeln!(
            s,
            "separations: {} ({shear} shear, {tension} tension){when}",
            time.len()
        );
    } else {
        let _ = writeln!(s, "separations: none recorded");
    }
    Ok(s.trim_end().to_string())
}

/// The value of a top-level `title = "..."` line of the scenario text, if any.
fn scenario_title(scenario: &str) -> Option<String> {
    for line in scenario.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            break;
        }
        if let Some(rest) = line.strip_prefix("title") {
            let rest = rest.trim_start().strip_prefix('=')?.trim();
            let rest = rest.strip_prefix('"')?;
            return rest.find('"').map(|end| rest[..end].to_string());
        }
    }
    None
}

fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.2} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else if b >= 1e3 {
        format!("{:.1} kB", b / 1e3)
    } else {
        format!("{b} bytes")
    }
}
