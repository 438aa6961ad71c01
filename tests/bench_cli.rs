//! `flem bench` end to end on small models: the CSV's columns and rows, positive and
//! finite rates, a speed-up of exactly 1 on one thread, the PNG beside the CSV, and the
//! final state of every case the same, bit for bit, on one and on two threads (the
//! checksum each sample records); bad options fail with a message naming the option.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn flem_bench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flem"))
        .arg("bench")
        .args(args)
        .output()
        .unwrap()
}

/// A fresh folder under the target directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One row of the CSV, by column.
struct Row {
    case: String,
    mode: String,
    threads: usize,
    elements: usize,
    steps: u64,
    repeat: usize,
    seconds: f64,
    rate: f64,
    checksum: String,
}

fn read_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("case,mode,threads,elements,steps,repeat,seconds,element_steps_per_s,checksum")
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c.len(), 9, "{l}");
            Row {
                case: c[0].into(),
                mode: c[1].into(),
                threads: c[2].parse().unwrap(),
                elements: c[3].parse().unwrap(),
                steps: c[4].parse().unwrap(),
                repeat: c[5].parse().unwrap(),
                seconds: c[6].parse().unwrap(),
                rate: c[7].parse().unwrap(),
                checksum: c[8].into(),
            }
        })
        .collect()
}

#[test]
fn every_case_on_one_and_two_threads_gives_the_same_final_state() {
    let dir = scratch("bench_strong");
    let csv = dir.join("bench.csv");
    let out = flem_bench(&[
        "--elements",
        "2000",
        "--steps",
        "5",
        "--repeat",
        "2",
        "--threads",
        "1,2",
        "--quiet",
        "-o",
        csv.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = read_csv(&csv);
    let cases = ["elastic", "mc-rest", "mc-yield", "contact"];
    // Every case, thread count and repeat, in that order.
    assert_eq!(rows.len(), cases.len() * 2 * 2);
    let mut k = 0;
    for case in cases {
        for threads in [1, 2] {
            for repeat in 0..2 {
                let r = &rows[k];
                k += 1;
                assert_eq!(
                    (r.case.as_str(), r.threads, r.repeat),
                    (case, threads, repeat)
                );
                assert_eq!(r.mode, "strong");
                // 2000 rounded to the nearest square: 45 x 45.
                assert_eq!((r.elements, r.steps), (2025, 5));
                assert!(r.seconds > 0.0 && r.seconds.is_finite(), "{}", r.seconds);
                assert!(r.rate > 0.0 && r.rate.is_finite(), "{}", r.rate);
                // The rate column is elements x steps / seconds (to its 7 digits).
                let rate = 2025.0 * 5.0 / r.seconds;
                assert!((r.rate - rate).abs() <= 1e-6 * rate, "{} {rate}", r.rate);
            }
        }
        // The determinism check: one checksum of the final state for the case.
        let sums: Vec<&str> = rows
            .iter()
            .filter(|r| r.case == case)
            .map(|r| r.checksum.as_str())
            .collect();
        assert!(sums.iter().all(|s| *s == sums[0]), "{case}: {sums:?}");
        assert!(
            stdout.contains(&format!("checksum {} for every thread count", sums[0])),
            "{stdout}"
        );
    }
    // The checksum sees the state: the elastic block settling under gravity, the sheared
    // one and the separated one end in different states. (Mohr-Coulomb at rest may end
    // bit for bit as the elastic block: it takes the same elastic update.)
    let sum_of = |case: &str| &rows.iter().find(|r| r.case == case).unwrap().checksum;
    let (a, b, c) = (sum_of("elastic"), sum_of("mc-yield"), sum_of("contact"));
    assert!(a != b && b != c && a != c, "{a} {b} {c}");
    // Speed-up exactly 1 on one thread, efficiency 100%, in every case's table.
    let one: Vec<&str> = stdout
        .lines()
        .filter(|l| l.trim_start().starts_with("1 "))
        .collect();
    assert_eq!(one.len(), cases.len(), "{stdout}");
    for l in one {
        let cols: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(&cols[cols.len() - 2..], ["1.00", "100%"], "{l}");
    }
    assert!(stdout.contains("machine: "), "{stdout}");
    assert!(
        stdout.contains("serial share (Karp-Flatt, 2 threads)"),
        "{stdout}"
    );
    assert!(stdout.contains("element pass"), "{stdout}");
    let png = image::open(dir.join("bench.png")).unwrap();
    assert!(png.width() > 200 && png.height() > 200);
}

#[test]
fn weak_scaling_grows_the_model_with_the_threads() {
    let dir = scratch("bench_weak");
    let csv = dir.join("weak.csv");
    let out = flem_bench(&[
        "--weak",
        "--case",
        "elastic",
        "--elements",
        "500",
        "--steps",
        "2",
        "--warmup",
        "0",
        "--repeat",
        "1",
        "--threads",
        "2",
        "--quiet",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = read_csv(&csv);
    // 1 is added as the reference; 500 per thread: 22 x 22, then 1000: 32 x 32.
    let got: Vec<_> = rows
        .iter()
        .map(|r| (r.mode.as_str(), r.threads, r.elements))
        .collect();
    assert_eq!(got, [("weak", 1, 484), ("weak", 2, 1024)]);
    assert!(dir.join("weak.png").is_file());
}

#[test]
fn bad_options_are_refused_with_the_option_named() {
    for (args, message) in [
        (&["--elements", "0"][..], "--elements must be at least 1"),
        (
            &["--elements", "many"][..],
            "`many` is not an element count",
        ),
        (&["--threads", "1,0"][..], "0 is not a thread count"),
        (&["--threads", "1,x"][..], "`x` is not a thread count"),
        (&["--case", "plastic"][..], "unknown case `plastic`"),
        (&["--steps", "0"][..], "--steps must be at least 1"),
        (&["--repeat", "0"][..], "--repeat must be at least 1"),
    ] {
        let out = flem_bench(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}
