//! `flem info` and `flem plot` end to end: on the output of real runs (an elastic column,
//! a Mohr-Coulomb plate pulled apart until it separates) and on a file with histories
//! written here; the figures must be PNGs of the asked size that are not one flat
//! colour, and mistakes must give errors that name the file and the fix.

mod common;
use common::*;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use flem::io::output::{Field, FieldValues, FileHeader, FrameData, H5Reader, H5Writer, MeshData};

fn flem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flem"))
}

/// A fresh folder under the target directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str], extra: &[&Path]) -> Output {
    let mut cmd = flem();
    cmd.args(args);
    for p in extra {
        cmd.arg(p);
    }
    cmd.output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `flem` and panics with its stderr unless it succeeds.
fn ok(mut cmd: Command) -> String {
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "flem failed: {}", stderr(&o));
    stdout(&o)
}

/// Runs `flem` expecting a failure; returns stderr.
fn fails(mut cmd: Command) -> String {
    let o = cmd.output().unwrap();
    assert!(
        !o.status.success(),
        "flem should have failed; stdout: {}",
        stdout(&o)
    );
    let e = stderr(&o);
    assert!(e.starts_with("error: "), "{e}");
    e
}

/// Writes `text` as a scenario in `dir` and runs it; returns the output file.
fn run_scenario(dir: &Path, name: &str, text: &str) -> PathBuf {
    let scenario = dir.join(format!("{name}.toml"));
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join(format!("{name}.h5"));
    let o = run(&["run", "--quiet", "-o"], &[&out, &scenario]);
    assert!(o.status.success(), "flem run failed: {}", stderr(&o));
    out
}

/// A small elastic column settling under gravity (3 frames).
fn column(dir: &Path) -> PathBuf {
    let text = column_text(
        1.0,
        4.0,
        2,
        8,
        true,
        r#"
[[stage]]
name = "gravity"
kind = "equilibrium"
method = "explicit"
tolerance = 1e-5
max_steps = 20000

[output]
file = "unused.h5"
every_steps = 200
"#,
    );
    run_scenario(dir, "column", &text)
}

/// A Mohr-Coulomb plate pulled apart fast: it yields in tension and separates.
fn plate(dir: &Path) -> PathBuf {
    let plate = pulled_plate([20.0, 5.0], [20, 5]);
    let text = format!(
        r#"
{plate}
[[stage]]
name = "pull"
kind = "dynamic"
duration = 0.5

[output]
file = "unused.h5"
every_time = 0.1
"#
    );
    run_scenario(dir, "plate", &text)
}

/// Decodes the PNG at `path`, checks its size and that it is not one flat colour;
/// returns the number of distinct colours.
fn check_png(path: &Path, width: u32, height: u32) -> usize {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG signature");
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    assert_eq!((img.width(), img.height()), (width, height));
    let colours: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 20,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
    colours.len()
}

#[test]
fn info_describes_a_run() {
    let dir = scratch("plot_info");
    let out = column(&dir);
    let frames = H5Reader::open(&out).unwrap().frame_count();
    assert!(frames >= 2);
    let mut cmd = flem();
    cmd.arg("info").arg(&out);
    let text = ok(cmd);
    println!("{text}");
    assert!(text.contains(&format!("frames: {frames},")), "{text}");
    assert!(text.contains("format: flem version 1"), "{text}");
    assert!(
        text.contains("16 elements, 64 element nodes, 27 mesh points"),
        "{text}"
    );
    assert!(
        text.contains("stress") && text.contains("per element"),
        "{text}"
    );
    assert!(text.contains("separations: none"), "{text}");

    let plate = plate(&dir);
    let mut cmd = flem();
    cmd.arg("info").arg(&plate);
    let text = ok(cmd);
    let n = H5Reader::open(&plate)
        .unwrap()
        .series_f64("/separation/time")
        .unwrap()
        .len();
    assert!(n > 0, "the plate did not separate");
    assert!(text.contains(&format!("separations: {n} (")), "{text}");
    assert!(text.contains("/separation/time"), "{text}");
}

#[test]
fn plot_draws_frames() {
    let dir = scratch("plot_frames");
    let out = column(&dir);

    // Default: the last frame beside the output file, at the default size for a tall mesh.
    let mut cmd = flem();
    cmd.arg("plot").arg(&out);
    let text = ok(cmd);
    let last = H5Reader::open(&out).unwrap().frame_count() - 1;
    let default = dir.join(format!("column_frame{last:06}.png"));
    assert!(
        text.contains("wrote") && text.contains("max shear stress"),
        "{text}"
    );
    let img = image::open(&default).unwrap();
    check_png(&default, img.width(), img.height());
    assert!(img.height() > img.width(), "a tall mesh gets a tall figure");

    for (field, extra) in [
        ("stress.yy", vec!["--frame", "1"]),
        ("shear", vec!["--scale", "500"]),
        ("mises", vec![]),
        ("displacement.magnitude", vec!["--scale", "200"]),
        ("displacement.y", vec![]),
        ("plastic_strain", vec![]),
    ] {
        let fig = dir.join(format!("{field}.png"));
        let mut cmd = flem();
        cmd.args(["plot", "--size", "640x480", "--field", field])
            .args(&extra)
            .arg(&out)
            .arg("-o")
            .arg(&fig);
        ok(cmd);
        check_png(&fig, 640, 480);
    }

    // A plate that separated: plastic states with a legend, separated points marked.
    let plate = plate(&dir);
    let fig = dir.join("plate.png");
    let mut cmd = flem();
    cmd.args(["plot", "--scale", "20", "--size", "1200x600"])
        .arg(&plate)
        .arg("-o")
        .arg(&fig);
    let text = ok(cmd);
    assert!(text.contains("plastic state"), "{text}");
    assert!(!text.contains(" 0 separated"), "{text}");
    check_png(&fig, 1200, 600);
    let fig = dir.join("plate_first.png");
    let mut cmd = flem();
    cmd.args(["plot", "--frame", "0", "--field", "stress.xx"])
        .arg(&plate)
        .arg("-o")
        .arg(&fig);
    ok(cmd);
}

#[test]
fn plot_errors_name_the_file_and_the_fix() {
    let dir = scratch("plot_errors");
    let out = column(&dir);
    let frames = H5Reader::open(&out).unwrap().frame_count();

    let mut cmd = flem();
    cmd.args(["plot", "--frame", "99"]).arg(&out);
    let e = fails(cmd);
    assert!(e.contains("column.h5") && e.contains("no frame 99"), "{e}");
    assert!(e.contains(&format!("--frame 0 to {}", frames - 1)), "{e}");

    let mut cmd = flem();
    cmd.args(["plot", "--field", "nonsense"]).arg(&out);
    let e = fails(cmd);
    assert!(
        e.contains("no field `nonsense`") && e.contains("stress.xy"),
        "{e}"
    );

    let mut cmd = flem();
    cmd.args(["plot", "--field", "stress"]).arg(&out);
    let e = fails(cmd);
    assert!(e.contains("stress.xx"), "{e}");

    let missing = dir.join("nothing_here.h5");
    for sub in ["plot", "info"] {
        let mut cmd = flem();
        cmd.arg(sub).arg(&missing);
        let e = fails(cmd);
        assert!(
            e.contains("nothing_here.h5") && e.contains("no such file"),
            "{e}"
        );
        assert!(e.contains("flem run"), "{e}");
    }

    let not_h5 = dir.join("notes.h5");
    std::fs::write(&not_h5, "not an HDF5 file\n").unwrap();
    let mut cmd = flem();
    cmd.arg("info").arg(&not_h5);
    let e = fails(cmd);
    assert!(e.contains("notes.h5") && e.contains("flem run"), "{e}");

    let mut cmd = flem();
    cmd.arg("plot").arg(&out).args(["-o", "figure.jpg"]);
    let e = fails(cmd);
    assert!(e.contains(".png"), "{e}");
}

/// A one-element file with three histories: `wave` and `ramp` of 50 entries, `short` of 3.
fn history_file(dir: &Path) -> PathBuf {
    let path = dir.join("hist.h5");
    let reference = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let mesh = MeshData {
        element_nodes: &[0, 1, 2, 3],
        junction: &[0, 1, 2, 3],
        reference_position: &reference,
        material: &[0],
        extra: &[],
    };
    let header = FileHeader {
        flem_version: "test".into(),
        scenario: String::new(),
    };
    let mut w = H5Writer::create(&path, &header, &mesh).unwrap();
    let zeros = [0.0; 8];
    let stress = [0.0; 4];
    let fields = [
        Field::node("position", 2, FieldValues::F64(&reference)),
        Field::node("displacement", 2, FieldValues::F64(&zeros)),
        Field::node("velocity", 2, FieldValues::F64(&zeros)),
        Field::cell("stress", 4, FieldValues::F64(&stress)),
    ];
    let n = 50;
    let time: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
    let step: Vec<i64> = (0..n).map(|i| 10 * i as i64).collect();
    let wave: Vec<f64> = time.iter().map(|t| (20.0 * t).sin() * 1.0e4).collect();
    let ramp: Vec<f64> = time.iter().map(|t| t * t * 1e-3).collect();
    for (name, value) in [
        ("wave", &wave),
        ("ramp", &ramp),
        ("short", &wave[..3].to_vec()),
    ] {
        let len = value.len();
        w.append_series(
            &format!("/history/{name}/time"),
            FieldValues::F64(&time[..len]),
        )
        .unwrap();
        w.append_series(
            &format!("/history/{name}/step"),
            FieldValues::I64(&step[..len]),
        )
        .unwrap();
        w.append_series(&format!("/history/{name}/value"), FieldValues::F64(value))
            .unwrap();
    }
    w.write_frame(&FrameData {
        time: 0.0,
        step: 0,
        stage: 0,
        stage_name: "s",
        fields: &fields,
        attrs: &[],
    })
    .unwrap();
    w.close().unwrap();
    path
}

#[test]
fn plot_draws_histories() {
    let dir = scratch("plot_history");
    let file = history_file(&dir);

    let mut cmd = flem();
    cmd.arg("info").arg(&file);
    let text = ok(cmd);
    assert!(text.contains("histories (3): ramp, short, wave"), "{text}");
    assert!(text.contains("/history/wave/value"), "{text}");

    let fig = dir.join("wave.png");
    let mut cmd = flem();
    cmd.args(["plot", "--history", "wave", "--size", "800x600"])
        .arg(&file)
        .arg("-o")
        .arg(&fig);
    let text = ok(cmd);
    assert!(
        text.contains("50 points") && text.contains("time"),
        "{text}"
    );
    check_png(&fig, 800, 600);

    let fig = dir.join("wave_ramp.png");
    let mut cmd = flem();
    cmd.args(["plot", "--history", "wave", "--versus", "ramp"])
        .arg(&file)
        .arg("-o")
        .arg(&fig);
    ok(cmd);
    let img = image::open(&fig).unwrap();
    check_png(&fig, img.width(), img.height());

    let mut cmd = flem();
    cmd.args(["plot", "--history", "wave", "--versus", "short"])
        .arg(&file);
    let e = fails(cmd);
    assert!(
        e.contains("50") && e.contains("3") && e.contains("same length"),
        "{e}"
    );

    let mut cmd = flem();
    cmd.args(["plot", "--history", "nope"]).arg(&file);
    let e = fails(cmd);
    assert!(
        e.contains("hist.h5") && e.contains("no history `nope`"),
        "{e}"
    );
    assert!(e.contains("ramp, short, wave"), "{e}");

    // A run without histories says so.
    let out = column(&dir);
    let mut cmd = flem();
    cmd.args(["plot", "--history", "energy"]).arg(&out);
    let e = fails(cmd);
    assert!(e.contains("no histories"), "{e}");
}

/// A column settling under gravity, then shaken for a while: two stages, with monitors
/// of a displacement (m) and a reaction (N/m).
fn two_stage_column(dir: &Path) -> PathBuf {
    let text = column_text(
        1.0,
        4.0,
        2,
        8,
        true,
        r#"
[[stage]]
name = "settle"
kind = "equilibrium"
method = "explicit"
tolerance = 1e-5
max_steps = 20000

[[stage]]
name = "hold"
kind = "dynamic"
duration = 0.2

[[monitor]]
name = "settlement"
quantity = "displacement"
point = [0.0, 4.0]
component = "y"
every_steps = 20

[[monitor]]
name = "base"
quantity = "reaction"
nodes = "bottom"
component = "y"
every_steps = 20

[output]
file = "unused.h5"
every_steps = 500
"#,
    );
    run_scenario(dir, "two_stage", &text)
}

#[test]
fn history_axes_carry_units_and_one_stage_can_be_plotted() {
    let dir = scratch("plot_history_stage");
    let file = two_stage_column(&dir);

    let fig = dir.join("all.png");
    let mut cmd = flem();
    cmd.args(["plot", "--history", "base", "--versus", "settlement"])
        .arg(&file)
        .arg("-o")
        .arg(&fig);
    let text = ok(cmd);
    assert!(text.contains("base [N/m] versus settlement [m],"), "{text}");
    check_png(&fig, 1400, 960);

    // The samples of each stage, by the steps of its frames: the second stage's start
    // step is the first's end, whose sample belongs to the first.
    let reader = H5Reader::open(&file).unwrap();
    let steps = reader.frame_steps().unwrap();
    let stages: Vec<String> = (0..reader.frame_count())
        .map(|i| reader.frame_stage(i).unwrap().1)
        .collect();
    let end_of_settle = steps[stages.iter().rposition(|s| s == "settle").unwrap()];
    let sample_steps = reader.series_f64("/history/base/step").unwrap();
    let in_hold = sample_steps
        .iter()
        .filter(|&&s| s > end_of_settle as f64)
        .count();
    let in_settle = sample_steps.len() - in_hold;
    assert!(in_hold > 5 && in_settle > 5, "{in_settle} + {in_hold}");

    for (stage, count) in [("hold", in_hold), ("settle", in_settle)] {
        let mut cmd = flem();
        cmd.args(["plot", "--history", "settlement", "--stage", stage])
            .arg(&file);
        let text = ok(cmd);
        assert!(
            text.contains(&format!(
                "settlement [m] versus time [s] in stage `{stage}`, {count} points"
            )),
            "{text}"
        );
        let fig = dir.join(format!("two_stage_history_settlement_{stage}.png"));
        check_png(&fig, 1400, 960);
    }

    let mut cmd = flem();
    cmd.args(["plot", "--history", "settlement", "--stage", "shear"])
        .arg(&file);
    let e = fails(cmd);
    assert!(
        e.contains("no frames of a stage `shear`") && e.contains("settle, hold"),
        "{e}"
    );
}

/// The frames of the GIF at `path`, as RGB images.
fn gif_frames(path: &Path) -> Vec<image::RgbImage> {
    use image::AnimationDecoder;
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    image::codecs::gif::GifDecoder::new(std::io::BufReader::new(file))
        .unwrap()
        .into_frames()
        .map(|f| image::DynamicImage::ImageRgba8(f.unwrap().into_buffer()).to_rgb8())
        .collect()
}

#[test]
fn plot_animates_the_frames_of_a_run() {
    let dir = scratch("plot_animate");
    let plate = plate(&dir);
    let n = H5Reader::open(&plate).unwrap().frame_count() as usize;
    assert!(n >= 4, "the plate wrote {n} frames");

    // Every frame: one GIF frame each, all of the asked size; the plate is pulled apart,
    // so the first and the last picture differ, and every picture is more than a fill.
    let gif = dir.join("plate.gif");
    let mut cmd = flem();
    cmd.args([
        "plot", "--frames", "all", "--size", "640x400", "--scale", "20",
    ])
    .arg(&plate)
    .arg("-o")
    .arg(&gif);
    let text = ok(cmd);
    assert!(
        text.contains(&format!("{n} frames (0 to {})", n - 1)),
        "{text}"
    );
    assert!(text.contains("plastic state"), "{text}");
    let frames = gif_frames(&gif);
    assert_eq!(frames.len(), n);
    for f in &frames {
        assert_eq!((f.width(), f.height()), (640, 400));
        let colours: HashSet<[u8; 3]> = f.pixels().map(|p| p.0).collect();
        assert!(
            colours.len() > 8,
            "a frame of only {} colours",
            colours.len()
        );
    }
    assert_ne!(frames[0].as_raw(), frames[n - 1].as_raw());

    // A range with a stride and a field: the default name beside the file.
    let strided = || {
        let mut cmd = flem();
        cmd.args(["plot", "--frames", "1..last", "--every", "2"])
            .args(["--field", "stress.xx", "--size", "400x300"])
            .arg(&plate);
        cmd
    };
    let text = ok(strided());
    let default = dir.join("plate_frames_stress_xx.gif");
    assert!(text.contains("stress.xx from"), "{text}");
    assert_eq!(gif_frames(&default).len(), (n - 1).div_ceil(2));

    // The same animation twice is the same file: nothing in it depends on the clock.
    let again = dir.join("again.gif");
    let mut cmd = strided();
    cmd.arg("-o").arg(&again);
    ok(cmd);
    assert_eq!(
        std::fs::read(&default).unwrap(),
        std::fs::read(&again).unwrap()
    );

    // Mistakes name the fix.
    for (args, expect) in [
        (vec!["--frames", "0..99"], "no frame 99"),
        (vec!["--frames", "3..1"], "is empty"),
        (vec!["--frames", "all", "--every", "0"], "--every 0"),
        (vec!["--frames", "all", "--fps", "0"], "0.1 to 50"),
        (vec!["--frames", "all", "-o", "x.png"], ".gif"),
    ] {
        let mut cmd = flem();
        cmd.arg("plot").args(&args).arg(&plate);
        let e = fails(cmd);
        assert!(e.contains(expect), "{args:?}: {e}");
    }
}
