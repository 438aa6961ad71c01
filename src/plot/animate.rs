//! `flem plot FILE --frames all -o run.gif`: an animation of a run's frames. Each frame is
//! drawn as `flem plot` draws one, but on one region and one colour scale for them all,
//! so that what moves and what changes colour in the animation moved and changed in the
//! run.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use flem::io::output::H5Reader;
use flem::FlemError;
use plotters::prelude::*;

use super::colormap::general;
use super::field::ElementValues;
use super::mesh::{check_scale, draw_scene, load_scene, value_range, Bounds, View};
use super::{
    draw_error, figure_size, register_font, resolve_frame, title_band, Fonts, FrameSel, Size,
};

/// Which frames an animation shows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum FrameList {
    /// Every frame of the file.
    All,
    /// The frames from the first to the second, both included.
    Range(FrameSel, FrameSel),
    /// These frames, in this order.
    List(Vec<u64>),
}

impl FromStr for FrameList {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("all") {
            return Ok(FrameList::All);
        }
        if let Some((a, b)) = s.split_once("..") {
            return Ok(FrameList::Range(a.trim().parse()?, b.trim().parse()?));
        }
        s.split(',')
            .map(|v| {
                v.trim().parse::<u64>().map_err(|_| {
                    format!(
                        "`{s}` is not a list of frames: give `all`, a range `A..B` (B may be \
                         `last`) or indices `0,5,9`"
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(FrameList::List)
    }
}

/// What `flem plot FILE --frames SPEC` draws.
pub(crate) struct Animation {
    /// The frames shown.
    pub(crate) frames: FrameList,
    /// Show every `every`-th of them (1: all).
    pub(crate) every: u64,
    /// Field to colour by (default: the plastic state where anything has yielded by the
    /// last frame shown, else the max shear stress).
    pub(crate) field: Option<String>,
    /// Animation file (GIF).
    pub(crate) output: PathBuf,
    /// Displacement magnification.
    pub(crate) scale: f64,
    /// Figure size (default from the region the mesh sweeps).
    pub(crate) size: Option<Size>,
    /// Frames per second of the animation.
    pub(crate) fps: f64,
}

/// The frame indices `list` names in `reader`, every `every`-th, checked against the
/// frames the file holds.
fn resolve_frames(reader: &H5Reader, list: &FrameList, every: u64) -> Result<Vec<u64>, FlemError> {
    let indices: Vec<u64> = match list {
        FrameList::All => {
            let last = resolve_frame(reader, FrameSel::Last)?;
            (0..=last).collect()
        }
        FrameList::Range(a, b) => {
            let (a, b) = (resolve_frame(reader, *a)?, resolve_frame(reader, *b)?);
            if a > b {
                return Err(FlemError::Usage(format!(
                    "--frames {a}..{b} is empty: the first frame must not come after the last"
                )));
            }
            (a..=b).collect()
        }
        FrameList::List(v) => v
            .iter()
            .map(|&i| resolve_frame(reader, FrameSel::Index(i)))
            .collect::<Result<_, _>>()?,
    };
    Ok(indices.into_iter().step_by(every as usize).collect())
}

/// Checks that an animation can be written at `path` (a `.gif` in an existing folder).
fn check_animation_path(path: &Path) -> Result<(), FlemError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_deref() != Some("gif") {
        return Err(FlemError::Usage(format!(
            "{}: animations are written as GIF; give a file name ending in .gif (or draw one \
             frame as a PNG with --frame instead of --frames)",
            path.display()
        )));
    }
    super::check_folder(path)
}

/// Draws the animation; returns a one-line description of what was written.
pub(crate) fn animate(reader: &H5Reader, opts: &Animation) -> Result<String, FlemError> {
    check_scale(opts.scale)?;
    check_animation_path(&opts.output)?;
    if opts.every == 0 {
        return Err(FlemError::Usage(
            "--every 0: give 1 to show every frame, 2 for every other, ...".into(),
        ));
    }
    if !(opts.fps.is_finite() && (0.1..=50.0).contains(&opts.fps)) {
        return Err(FlemError::Usage(format!(
            "--fps {} is out of range: give 0.1 to 50 frames per second",
            opts.fps
        )));
    }
    let indices = resolve_frames(reader, &opts.frames, opts.every)?;
    let (Some(&first), Some(&last)) = (indices.first(), indices.last()) else {
        return Err(FlemError::Usage("--frames names no frame".into()));
    };
    let path = reader.path().to_path_buf();
    let mesh = reader.mesh()?;

    // One field for every frame: the default is decided on the last frame shown, so an
    // animation of a failure shows the plastic states from its first frame on.
    let field = match &opts.field {
        Some(f) => f.clone(),
        None => match load_scene(reader, &mesh, last, None, opts.scale)?.values {
            ElementValues::Categorical { .. } => "plastic_state".to_string(),
            ElementValues::Scalar { .. } => "shear".to_string(),
        },
    };

    // First pass: the region every frame covers and the range of the field over them.
    let mut bounds = None;
    let mut range: Option<(f64, f64)> = None;
    for &index in &indices {
        let scene = load_scene(reader, &mesh, index, Some(&field), opts.scale)?;
        let b = scene.bounds(&path)?;
        bounds = Some(bounds.map_or(b, |a: Bounds| a.union(b)));
        if let Some((lo, hi)) = scene.value_range() {
            range = Some(range.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        }
    }
    let bounds = bounds.expect("at least one frame");
    let view = View {
        bounds,
        range: value_range(range.unwrap_or((0.0, 0.0))),
        size: figure_size(opts.size, bounds.aspect()),
    };

    // Second pass: draw and encode each frame.
    let out = &opts.output;
    let delay_ms = (1000.0 / opts.fps).round() as u32;
    register_font();
    let fonts = Fonts::for_size(view.size.0, view.size.1);
    let root = BitMapBackend::gif(out, view.size, delay_ms)
        .map_err(|e| draw_error(out, e))?
        .into_drawing_area();
    let n_frames = reader.frame_count() as usize;
    let mut n_separated = 0;
    for &index in &indices {
        let scene = load_scene(reader, &mesh, index, Some(&field), opts.scale)?;
        let body = title_band(
            &root,
            out,
            &scene.title(&path, n_frames, opts.scale),
            &fonts,
        )?;
        draw_scene(&body, &scene, &mesh, &view, out)?;
        root.present().map_err(|e| draw_error(out, e))?;
        n_separated = scene.n_separated;
    }
    let (width, height) = view.size;
    let colours = if field == "plastic_state" {
        "plastic state".to_string()
    } else {
        let (lo, hi) = range.unwrap_or((0.0, 0.0));
        format!("{field} from {} to {}", general(lo, 4), general(hi, 4))
    };
    Ok(format!(
        "wrote {} ({width}x{height}): {} frames ({first} to {last}) at {} per second; {colours}; \
         {n_separated} separated element nodes in the last",
        out.display(),
        indices.len(),
        general(opts.fps, 3)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_lists_parse() {
        assert_eq!("all".parse::<FrameList>(), Ok(FrameList::All));
        assert_eq!(
            "2..last".parse::<FrameList>(),
            Ok(FrameList::Range(FrameSel::Index(2), FrameSel::Last))
        );
        assert_eq!(
            "0, 5,9".parse::<FrameList>(),
            Ok(FrameList::List(vec![0, 5, 9]))
        );
        assert!("1..x"
            .parse::<FrameList>()
            .unwrap_err()
            .contains("frame index"));
        assert!("a,b".parse::<FrameList>().unwrap_err().contains("`all`"));
    }
}
