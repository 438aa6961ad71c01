//! `[[monitor]]` histories end to end through the `flem` program: a plane-strain bar pulled
//! at constant velocity at one end and held at the other, slowly and damped, so that the
//! reaction follows `E' A v t / L` (`E' = E / (1 - nu^2)`, `sxx = 0` aside, `syy = 0`),
//! the driven end moves by exactly `v t` and the velocity field is linear. The histories
//! read back from `/history/<name>/{time,step,value}` and the CSV files agree, and a run
//! killed with SIGKILL keeps every history sample up to its last commit.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use flem::io::output::H5Reader;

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

const YOUNG: f64 = 1.0e8;
const POISSON: f64 = 0.3;
const DENSITY: f64 = 2000.0;
/// Pull velocity [m/s].
const V: f64 = 1.0e-3;

/// A bar `length` x `height` (elements `nx` x `ny`): left end held in x, bottom on rollers,
/// right end pulled at `V`; one damped dynamic stage of `duration`.
fn bar(length: f64, height: f64, nx: u32, ny: u32, duration: f64, rest: &str) -> String {
    format!(
        r#"
[[mesh.region]]
name = "bar"
kind = "rectangle"
origin = [0.0, 0.0]
size = [{length}, {height}]
divisions = [{nx}, {ny}]
material = "soil"

[[material]]
name = "soil"
model = "elastic"
density = {DENSITY}
young = {YOUNG}
poisson = {POISSON}

[[boundary]]
nodes = "left"
fix = "x"

[[boundary]]
nodes = "bottom"
fix = "y"

[[boundary]]
nodes = "right"
velocity = [{V}, 0.0]
velocity_components = "x"

[[stage]]
name = "pull"
kind = "dynamic"
duration = {duration}
local_damping = 0.8

{rest}
"#
    )
}

struct History {
    time: Vec<f64>,
    step: Vec<f64>,
    value: Vec<f64>,
}

fn history(reader: &H5Reader, name: &str) -> History {
    let read = |leaf: &str| {
        reader
            .series_f64(&format!("/history/{name}/{leaf}"))
            .unwrap_or_else(|e| panic!("/history/{name}/{leaf}: {e}"))
    };
    let h = History {
        time: read("time"),
        step: read("step"),
        value: read("value"),
    };
    assert_eq!(h.time.len(), h.value.len(), "{name}");
    assert_eq!(h.step.len(), h.value.len(), "{name}");
    h
}

/// `(step, time, value)` rows of a monitor CSV file.
fn csv_rows(path: &Path) -> Vec<(u64, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,time,value"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 3, "{l}");
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect()
}

/// The steps of a history: step 0 first, then multiples of `every`, and the last step of
/// the run last (which may fall between multiples); strictly increasing.
fn check_steps(h: &History, every: u64, last: Option<u64>) {
    assert_eq!(h.step[0], 0.0);
    assert_eq!(h.time[0], 0.0);
    let n = h.step.len();
    for (i, &s) in h.step.iter().enumerate() {
        assert_eq!(s.fract(), 0.0);
        if Some(i + 1) != last.map(|_| n) {
            assert_eq!(
                s as u64 % every,
                0,
                "step {s} of sample {i} is not a multiple of {every}"
            );
        }
    }
    assert!(h.step.windows(2).all(|w| w[0] < w[1]), "{:?}", h.step);
    assert!(h.time.windows(2).all(|w| w[0] < w[1]));
    if let Some(last) = last {
        assert_eq!(h.step[n - 1] as u64, last);
    }
}

#[test]
fn pulled_bar_histories_follow_the_closed_form() {
    let dir = scratch("monitors_bar");
    let (length, height, duration) = (1.0, 0.1, 0.2);
    let text = bar(
        length,
        height,
        10,
        1,
        duration,
        r#"
[output]
file = "bar.h5"
every_steps = 100

[[monitor]]
name = "pull"
quantity = "reaction"
nodes = "right"
component = "x"
csv = "pull.csv"

[[monitor]]
name = "hold"
quantity = "reaction"
nodes = "left"
component = "x"

[[monitor]]
name = "tip"
quantity = "displacement"
point = [1.0, 0.1]
component = "x"
csv = "tip.csv"

[[monitor]]
name = "sxx"
quantity = "stress"
elements = "bar"
component = "xx"

[[monitor]]
name = "ke"
quantity = "kinetic_energy"
every_steps = 25

[[monitor]]
name = "separations"
quantity = "separations"
"#,
    );
    let scenario = dir.join("bar.toml");
    std::fs::write(&scenario, &text).unwrap();
    let out = flem()
        .args(["run", "--quiet", "--threads", "1"])
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "flem run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reader = H5Reader::open(&dir.join("bar.h5")).unwrap();
    let last_step = *reader.frame_steps().unwrap().last().unwrap();
    assert!(last_step > 200, "{last_step} steps");

    let e_prime = YOUNG / (1.0 - POISSON * POISSON);
    let pull = history(&reader, "pull");
    let hold = history(&reader, "hold");
    let tip = history(&reader, "tip");
    let sxx = history(&reader, "sxx");
    let ke = history(&reader, "ke");
    let seps = history(&reader, "separations");
    for h in [&pull, &hold, &tip, &sxx, &seps] {
        check_steps(h, 10, Some(last_step));
        assert_eq!(h.step, pull.step);
        assert_eq!(h.time, pull.time);
    }
    check_steps(&ke, 25, Some(last_step));
    assert!((pull.time.last().unwrap() - duration).abs() < 1e-12);

    // The driven end moves by v t, exactly.
    for (t, u) in tip.time.iter().zip(&tip.value) {
        assert!((u - V * t).abs() < 1e-9, "tip displacement {u} at t = {t}");
    }
    // Quasi-static once the start-up wave is damped out: reaction = E' A v t / L at both
    // ends (opposite signs), sxx = reaction / A.
    let mut checked = 0;
    for i in 0..pull.value.len() {
        let t = pull.time[i];
        if t < 0.5 * duration {
            continue;
        }
        let expected = e_prime * height * V * t / length;
        let rel = |a: f64| (a - expected).abs() / expected;
        assert!(
            rel(pull.value[i]) < 0.03,
            "pull {} vs {expected} at t = {t}",
            pull.value[i]
        );
        assert!(
            rel(-hold.value[i]) < 0.03,
            "hold {} vs {expected} at t = {t}",
            hold.value[i]
        );
        assert!(
            rel(sxx.value[i] * height) < 0.03,
            "sxx {} vs {} at t = {t}",
            sxx.value[i],
            expected / height
        );
        checked += 1;
    }
    assert!(checked > 10);
    // At rest at first. At the end, the kinetic energy of the last frame's velocities
    // (every element node carries a quarter of its element's mass, rho A / 4); close to
    // that of a linear velocity field, rho H L v^2 / 6 (local damping leaves a little
    // vibration on the steady motion, so only roughly).
    assert_eq!(ke.value[0], 0.0);
    assert!(ke.value.iter().all(|k| k.is_finite() && *k >= 0.0));
    let ke_end = *ke.value.last().unwrap();
    let last = reader.frame(reader.frame_count() - 1).unwrap();
    assert_eq!(last.step, last_step);
    let node_mass = DENSITY * (length / 10.0) * height / 4.0;
    let ke_frame: f64 = last
        .f64_field("velocity")
        .unwrap()
        .chunks(2)
        .map(|v| 0.5 * node_mass * (v[0] * v[0] + v[1] * v[1]))
        .sum();
    assert!(
        (ke_end - ke_frame).abs() < 1e-9 * ke_frame,
        "kinetic energy {ke_end} vs {ke_frame} from the last frame"
    );
    let ke_linear = DENSITY * height * length * V * V / 6.0;
    assert!(
        ke_end > 0.8 * ke_linear && ke_end < 1.5 * ke_linear,
        "kinetic energy {ke_end} vs {ke_linear}"
    );
    assert!(seps.value.iter().all(|&s| s == 0.0));

    // The CSV files hold the same numbers.
    for (name, h) in [("pull", &pull), ("tip", &tip)] {
        let rows = csv_rows(&dir.join(format!("{name}.csv")));
        assert_eq!(rows.len(), h.value.len(), "{name}.csv");
        for (i, (s, t, v)) in rows.iter().enumerate() {
            assert_eq!(*s as f64, h.step[i]);
            assert_eq!(t.to_bits(), h.time[i].to_bits(), "{name}.csv row {i}");
            assert_eq!(v.to_bits(), h.value[i].to_bits(), "{name}.csv row {i}");
        }
    }

    // `flem plot --history` reads the layout.
    let png = dir.join("pull.png");
    let out = flem()
        .arg("plot")
        .arg(dir.join("bar.h5"))
        .args(["--history", "pull", "--versus", "tip", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "flem plot failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(png.exists());
}

#[test]
fn histories_are_committed_while_running_and_survive_sigkill() {
    let dir = scratch("monitors_kill");
    // A run far longer than the test waits, with no frame after the first: only the
    // periodic commits publish the samples.
    let text = bar(
        2.0,
        0.2,
        200,
        20,
        1000.0,
        r#"
[output]
file = "long.h5"
every_steps = 1000000000

[[monitor]]
name = "tip"
quantity = "displacement"
point = [2.0, 0.2]
component = "x"
every_steps = 10
csv = "tip.csv"
"#,
    );
    let scenario = dir.join("long.toml");
    std::fs::write(&scenario, &text).unwrap();
    let h5 = dir.join("long.h5");
    let mut child = flem()
        .args(["run", "--quiet", "--threads", "1"])
        .arg(&scenario)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();

    // A second reader sees samples past step 0 while the run goes.
    let started = Instant::now();
    let seen = loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read as _;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            panic!("the run ended early ({status}): {err}");
        }
        let steps = H5Reader::open(&h5)
            .ok()
            .and_then(|r| r.series_f64("/history/tip/step").ok())
            .unwrap_or_default();
        if steps.len() >= 3 {
            break steps.len();
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no history commit within 120 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    // SIGKILL: no chance to flush or close.
    child.kill().unwrap();
    child.wait().unwrap();

    let reader = H5Reader::open(&h5).unwrap();
    assert_eq!(reader.frame_count(), 1, "only the first frame was written");
    let tip = history(&reader, "tip");
    assert!(tip.value.len() >= seen, "{} < {seen}", tip.value.len());
    check_steps(&tip, 10, None);
    for (t, u) in tip.time.iter().zip(&tip.value) {
        assert!((u - V * t).abs() < 1e-9, "tip displacement {u} at t = {t}");
    }
    // The CSV is flushed line by line: it has at least what the file committed, the same.
    let rows = csv_rows(&dir.join("tip.csv"));
    assert!(rows.len() >= tip.value.len());
    for (i, (s, t, v)) in rows.iter().enumerate().take(tip.value.len()) {
        assert_eq!(*s as f64, tip.step[i]);
        assert_eq!(t.to_bits(), tip.time[i].to_bits());
        assert_eq!(v.to_bits(), tip.value[i].to_bits());
    }
}
