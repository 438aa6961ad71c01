//! `flem plot`: PNG figures of an output file, drawn with plotters' bitmap backend and
//! the DejaVu Sans font shipped in `assets/fonts/` (no system fonts are used).
//!
//! - a frame: the deformed mesh drawn element by element (each element from its own
//!   four element nodes, so separated parts show gaps), coloured by a per-element field,
//!   with separated element nodes marked;
//! - a history: `/history/<name>/value` against its time, or against another history;
//! - an animation (GIF) of several frames on one region and one colour scale.

mod animate;
pub(crate) mod bench_chart;
mod colormap;
mod field;
mod history;
mod line_chart;
mod mesh;
mod stage_samples;
pub(crate) mod sweep_chart;
mod units;

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Once;

use flem::io::output::{H5Reader, OutputError};
use flem::FlemError;
use plotters::style::FontStyle;

pub(crate) use animate::{animate, Animation, FrameList};
pub(crate) use colormap::general;
pub(crate) use history::{history_names, plot_history, HistoryPlot};
pub(crate) use mesh::{plot_frame, FramePlot};

/// The font every figure uses (DejaVu Sans, see `assets/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the shipped font under every family name plotters may ask for.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for family in ["sans-serif", "serif", "monospace"] {
            for style in [FontStyle::Normal, FontStyle::Bold] {
                // The font is valid TrueType, checked by the tests.
                let _ = plotters::style::register_font(family, style, FONT);
            }
        }
    });
}

/// Which frame to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FrameSel {
    /// A frame index, from 0.
    Index(u64),
    /// The last frame.
    Last,
}

impl FromStr for FrameSel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("last") {
            return Ok(FrameSel::Last);
        }
        s.parse::<u64>()
            .map(FrameSel::Index)
            .map_err(|_| format!("`{s}` is not a frame index: give a number from 0, or `last`"))
    }
}

/// Figure size in pixels, `WIDTHxHEIGHT`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Size {
    pub(crate) width: u32,
    pub(crate) height: u32,
}

impl FromStr for Size {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not a size: give WIDTHxHEIGHT in pixels, e.g. 1200x900");
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let width: u32 = w.trim().parse().map_err(|_| bad())?;
        let height: u32 = h.trim().parse().map_err(|_| bad())?;
        if !(200..=10000).contains(&width) || !(200..=10000).contains(&height) {
            return Err(format!(
                "size {width}x{height} is out of range: each side 200 to 10000 pixels"
            ));
        }
        Ok(Size { width, height })
    }
}

/// Opens an output file, turning the common mistakes into errors that say what to do.
pub(crate) fn open_output(path: &Path, command: &str) -> Result<H5Reader, FlemError> {
    if !path.exists() {
        return Err(FlemError::Usage(format!(
            "{}: no such file; `flem {command}` reads the .h5 file that `flem run` writes \
             (the scenario's [output] file, or the path given with `flem run -o`)",
            path.display()
        )));
    }
    if path.is_dir() {
        return Err(FlemError::Usage(format!(
            "{} is a folder; give the .h5 file that `flem run` wrote",
            path.display()
        )));
    }
    H5Reader::open(path).map_err(|e| match e {
        OutputError::Open { .. } => FlemError::Usage(format!(
            "{e}\n  `flem {command}` reads the .h5 file that `flem run` writes; this one is not \
             an HDF5 file (or is damaged)"
        )),
        OutputError::NotFlemFile { .. } => FlemError::Usage(format!(
            "{e}\n  `flem {command}` reads the .h5 file that `flem run` writes"
        )),
        e => FlemError::Output(e),
    })
}

/// The frame index `sel` names in `reader`, or an error that gives the valid range.
pub(crate) fn resolve_frame(reader: &H5Reader, sel: FrameSel) -> Result<u64, FlemError> {
    let count = reader.frame_count();
    if count == 0 {
        return Err(FlemError::Usage(format!(
            "{} holds no frames yet (the run wrote none before it stopped, or is still \
             starting); nothing to plot",
            reader.path().display()
        )));
    }
    match sel {
        FrameSel::Last => Ok(count - 1),
        FrameSel::Index(i) if i < count => Ok(i),
        FrameSel::Index(i) => Err(FlemError::Usage(format!(
            "{} has {count} frames, there is no frame {i}; use --frame 0 to {} (or --frame last)",
            reader.path().display(),
            count - 1
        ))),
    }
}

/// `<stem><suffix>.png` beside `input`.
pub(crate) fn default_figure_path(input: &Path, suffix: &str) -> PathBuf {
    let stem = input
        .file_stem()
        .map_or_else(|| "flem".into(), |s| s.to_string_lossy().into_owned());
    input.with_file_name(format!("{stem}{suffix}.png"))
}

/// Checks that a figure can be written at `path` (a `.png` in an existing folder).
fn check_figure_path(path: &Path) -> Result<(), FlemError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_deref() != Some("png") {
        return Err(FlemError::Usage(format!(
            "{}: figures are written as PNG; give a file name ending in .png (or an \
             animation ending in .gif with --frames)",
            path.display()
        )));
    }
    check_folder(path)
}

/// Checks that the folder `path` is to be written in exists.
fn check_folder(path: &Path) -> Result<(), FlemError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(FlemError::Usage(format!(
                "cannot write {}: folder {} does not exist",
                path.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// A drawing area of a figure (a PNG, or one frame of a GIF).
type Canvas<'a> =
    plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'a>, plotters::coord::Shift>;

/// A white PNG canvas of `size` with `title` centred in a band at the top; returns the
/// whole canvas (to present it) and the area below the title.
fn titled_canvas<'a>(
    out: &'a Path,
    (width, height): (u32, u32),
    title: &str,
    fonts: &Fonts,
) -> Result<(Canvas<'a>, Canvas<'a>), FlemError> {
    use plotters::prelude::*;
    let root = BitMapBackend::new(out, (width, height)).into_drawing_area();
    let body = title_band(&root, out, title, fonts)?;
    Ok((root, body))
}

/// Fills `root` white and writes `title` centred in a band at its top; returns the area
/// below the band.
fn title_band<'a>(
    root: &Canvas<'a>,
    out: &Path,
    title: &str,
    fonts: &Fonts,
) -> Result<Canvas<'a>, FlemError> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let (width, _) = root.dim_in_pixel();
    root.fill(&WHITE).map_err(|e| draw_error(out, e))?;
    let title_h = (fonts.title * 2.2) as u32;
    let (top, body) = root.split_vertically(title_h);
    top.draw_text(
        title,
        &("sans-serif", fonts.title)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center)),
        (width as i32 / 2, title_h as i32 / 2),
    )
    .map_err(|e| draw_error(out, e))?;
    Ok(body)
}

/// A drawing error, naming the figure.
fn draw_error(path: &Path, e: impl std::fmt::Display) -> FlemError {
    FlemError::Usage(format!("cannot draw {}: {e}", path.display()))
}

/// Font sizes for a figure of `height` pixels.
#[derive(Clone, Copy)]
struct Fonts {
    title: f64,
    label: f64,
    tick: f64,
}

impl Fonts {
    fn for_size(width: u32, height: u32) -> Fonts {
        let base =
            ((f64::from(width) * f64::from(height)).sqrt() / 1200.0 * 25.0).clamp(14.0, 60.0);
        Fonts {
            title: base * 1.1,
            label: base,
            tick: base * 0.85,
        }
    }
}

/// A figure's pixel size: `size`, or a default that suits content whose height is
/// `aspect` times its width (1 for a line plot).
fn figure_size(size: Option<Size>, aspect: f64) -> (u32, u32) {
    if let Some(s) = size {
        return (s.width, s.height);
    }
    if !(aspect.is_finite() && aspect > 0.0) {
        return (1200, 900);
    }
    if aspect <= 0.7 {
        (1400, (1000.0 * aspect + 260.0).clamp(650.0, 1000.0) as u32)
    } else if aspect >= 1.4 {
        ((900.0 / aspect + 450.0).clamp(750.0, 1100.0) as u32, 1100)
    } else {
        (1300, 1050)
    }
}
