//! Long runs: SIGTERM (as Ctrl-C) stops a run after the step with a final frame and a
//! checkpoint and tells how to resume; the resumed run completes. A run that cannot
//! write its output stops before anything is started (missing or read-only folder), or
//! during the run with the reason and a readable file (a checkpoint that cannot be
//! written).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::pulled_plate;
use flem::io::output::H5Reader;

fn flem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flem"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A Mohr-Coulomb plate pulled apart (it yields and separates) for `duration` s,
/// about 780 steps per second of simulated time.
fn plate(duration: f64, output: &str) -> String {
    let plate = pulled_plate([20.0, 5.0], [40, 10]);
    format!(
        r#"
{plate}
[[stage]]
name = "pull"
kind = "dynamic"
duration = {duration}

[output]
every_steps = 100
{output}

[[monitor]]
name = "energy"
quantity = "kinetic_energy"
every_steps = 10
"#
    )
}

/// Starts `flem run` on a 15 s plate in a fresh scratch folder `name` (stdout and stderr
/// piped) and waits until its output holds `frames` frames. Returns the child, the
/// folder, the scenario and output paths, and the frame count seen.
fn start_long_run(
    name: &str,
    frames: u64,
) -> (std::process::Child, PathBuf, PathBuf, PathBuf, u64) {
    let dir = scratch(name);
    let scenario = dir.join("plate.toml");
    std::fs::write(&scenario, plate(15.0, "")).unwrap();
    let output = dir.join("plate.h5");
    let mut child = flem()
        .arg("run")
        .arg(&scenario)
        .arg("--quiet")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if let Ok(r) = H5Reader::open(&output) {
            if r.frame_count() >= frames {
                return (child, dir, scenario, output, r.frame_count());
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "fewer than {frames} frames after 60 s"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn sigterm_writes_a_frame_and_a_checkpoint_and_the_run_resumes() {
    // Wait for the second frame (the first regular one).
    let (child, dir, scenario, output, _) = start_long_run("signals_term", 2);
    let status = Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    let checkpoint = dir.join("plate.ckpt");
    let resume = format!(
        "flem run {} --restart {} --quiet",
        scenario.display(),
        checkpoint.display()
    );
    assert!(stderr.contains("resume with:"), "{stderr}");
    assert!(
        stderr.contains(&resume),
        "expected `{resume}` in:\n{stderr}"
    );
    assert!(checkpoint.is_file());

    // The file is readable and its last frame is of the step the run stopped after.
    let stopped_at: u64 = stderr
        .split("after step ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no step in:\n{stderr}"));
    let r = H5Reader::open(&output).unwrap();
    let last = r.frame(r.frame_count() - 1).unwrap();
    assert_eq!(last.step, stopped_at);
    assert!(last.time < 15.0);
    drop(r);

    // The command it printed completes the run.
    let out = flem()
        .arg("run")
        .arg(&scenario)
        .arg("--restart")
        .arg(&checkpoint)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = H5Reader::open(&output).unwrap();
    let last = r.frame(r.frame_count() - 1).unwrap();
    assert_eq!(last.time, 15.0);
    let steps = r.frame_steps().unwrap();
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "{steps:?}");
    assert!(
        !steps.contains(&stopped_at) || stopped_at.is_multiple_of(100),
        "the interruption frame was kept"
    );
}

#[test]
fn missing_output_folder_is_refused_before_anything_is_written() {
    let dir = scratch("signals_missing_folder");
    let scenario = dir.join("plate.toml");
    std::fs::write(&scenario, plate(0.1, "")).unwrap();
    let out = flem()
        .arg("run")
        .arg(&scenario)
        .arg("-o")
        .arg(dir.join("nowhere/plate.h5"))
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("nowhere"), "{stderr}");
    assert!(stderr.contains("does not exist"), "{stderr}");
    assert!(!dir.join("nowhere").exists());
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(files.len(), 1, "only the scenario: {files:?}");
}

#[test]
fn read_only_output_folder_is_refused_before_anything_is_written() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("signals_read_only");
    let scenario = dir.join("plate.toml");
    std::fs::write(&scenario, plate(0.1, "")).unwrap();
    let folder = dir.join("locked");
    std::fs::create_dir(&folder).unwrap();
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::write(folder.join("probe"), b"x").is_ok() {
        println!("skipped: permissions do not apply to this user (root?)");
        let _ = std::fs::remove_file(folder.join("probe"));
        return;
    }
    let out = flem()
        .arg("run")
        .arg(&scenario)
        .arg("-o")
        .arg(folder.join("plate.h5"))
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert!(!out.status.success());
    assert!(
        stderr.contains("cannot write in the output folder"),
        "{stderr}"
    );
    assert!(stderr.contains("locked"), "{stderr}");
    assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);
}

#[test]
fn unstable_time_step_is_refused_before_anything_is_written() {
    let dir = scratch("signals_unstable");
    let scenario = dir.join("plate.toml");
    std::fs::write(
        &scenario,
        plate(0.1, "").replace("[[stage]]", "[time]\ndt = 0.01\n\n[[stage]]"),
    )
    .unwrap();
    let out = flem()
        .arg("run")
        .arg(&scenario)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("critical time step"), "{stderr}");
    assert!(!dir.join("plate.h5").exists());
}

#[test]
fn a_checkpoint_that_cannot_be_written_stops_the_run_with_a_readable_file() {
    let dir = scratch("signals_checkpoint_error");
    let scenario = dir.join("plate.toml");
    std::fs::write(&scenario, plate(0.5, "checkpoint_every = 150")).unwrap();
    // A folder where the checkpoint goes: the rename onto it fails (even for root).
    std::fs::create_dir(dir.join("plate.ckpt")).unwrap();
    std::fs::write(dir.join("plate.ckpt/keep"), b"x").unwrap();
    let out = flem()
        .arg("run")
        .arg(&scenario)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("plate.ckpt"), "{stderr}");
    assert!(stderr.contains("checkpoint"), "{stderr}");
    let r = H5Reader::open(&dir.join("plate.h5")).unwrap();
    let n = r.frame_count();
    assert!(n >= 2, "{n} frames");
    for i in 0..n {
        r.frame(i).unwrap();
    }
    assert_eq!(r.frame(n - 1).unwrap().step, 100);
    assert!(!dir.join("plate.ckpt.tmp").exists());
}

/// Killed with SIGKILL mid-run (no chance to flush or close): every frame committed
/// before the kill reads back whole, with the arrays of a frame of this mesh.
#[test]
fn sigkill_keeps_every_committed_frame_readable() {
    let (mut child, _, _, output, _) = start_long_run("signals_kill", 4);
    child.kill().unwrap();
    child.wait().unwrap();
    let r = H5Reader::open(&output).unwrap();
    let n = r.frame_count();
    assert!(n >= 4, "{n} frames");
    let mesh = r.mesh().unwrap();
    let steps = r.frame_steps().unwrap();
    for i in 0..n {
        let f = r.frame(i).unwrap();
        assert_eq!(f.step, steps[i as usize]);
        for name in ["position", "velocity", "stress", "group"] {
            let a = f
                .field(name)
                .unwrap_or_else(|| panic!("frame {i} lacks {name}"));
            assert!(a.rows() > 0);
        }
        let pos = f.field("position").unwrap().data.to_f64_vec();
        assert_eq!(pos.len(), 2 * mesh.junction.len());
        assert!(pos.iter().all(|v| v.is_finite()));
    }
    println!(
        "{n} frames read back after SIGKILL, last at step {}",
        steps[n as usize - 1]
    );
}

/// A disk that fills up during the run (`$FLEM_SMALL_FS`, a small tmpfs; `.ci/run` mounts
/// one): the run stops with the reason, naming the file, and every frame committed before
/// reads back.
#[test]
#[ignore = "needs a small filesystem in $FLEM_SMALL_FS (.ci/run mounts one)"]
fn disk_full_stops_the_run_and_keeps_the_file_readable() {
    let fs = PathBuf::from(std::env::var("FLEM_SMALL_FS").expect("set FLEM_SMALL_FS"));
    let dir = scratch("signals_disk_full");
    let scenario = dir.join("plate.toml");
    std::fs::write(&scenario, plate(15.0, "")).unwrap();
    let output = fs.join("plate_full.h5");
    let _ = std::fs::remove_file(&output);
    let out = flem()
        .arg("run")
        .arg(&scenario)
        .arg("-o")
        .arg(&output)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    assert!(!out.status.success(), "the run did not fail: {stderr}");
    assert!(
        stderr.contains("No space") || stderr.contains("os error 28"),
        "no reason given: {stderr}"
    );
    assert!(stderr.contains("plate_full.h5"), "file not named: {stderr}");
    let r = H5Reader::open(&output).unwrap();
    let n = r.frame_count();
    assert!(n >= 2, "{n} frames");
    for i in 0..n {
        r.frame(i).unwrap();
    }
    drop(r);
    std::fs::remove_file(&output).unwrap();
    let _ = std::fs::remove_file(output.with_extension("xdmf"));
}

/// The output file removed during the run: the run stops at its next write with the
/// reason, and the frames committed until then are written back to the path.
#[test]
fn output_removed_during_the_run_is_written_back_and_the_run_stops() {
    let (child, _, _, output, seen) = start_long_run("signals_removed", 3);
    std::fs::remove_file(&output).unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    assert!(!out.status.success(), "the run went on: {stderr}");
    assert!(stderr.contains("removed during the run"), "{stderr}");
    let r = H5Reader::open(&output).expect("the committed frames are written back");
    assert!(
        r.frame_count() >= seen,
        "{} < {seen} frames",
        r.frame_count()
    );
    for i in 0..r.frame_count() {
        r.frame(i).unwrap();
    }
}
