//! What `flem bench` prints and writes: per case and thread count the median and spread
//! of element-steps per second, the speed-up against one thread and the parallel
//! efficiency; per case which stages of the step scale and the serial share of the run;
//! the samples as CSV.

use std::fmt::Write as _;
use std::path::Path;

use flem_core::Phase;

use crate::bench::{BenchCase, Machine, Sample, Scaling};
use crate::FlemError;

/// The samples of one case at one thread count.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Threads.
    pub threads: usize,
    /// Elements of the model.
    pub elements: usize,
    /// Median element-steps per second over the repeats.
    pub median: f64,
    /// Least and largest element-steps per second.
    pub min: f64,
    /// See `min`.
    pub max: f64,
    /// `median / median at 1 thread` (exactly 1 at 1 thread).
    pub speedup: f64,
    /// `speedup / threads`.
    pub efficiency: f64,
    /// Median seconds per element-step of each [`Phase`], then of the rest (`other`).
    pub phase_cost: Vec<f64>,
}

/// One case's rows, and whether its final states agreed.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSummary {
    /// The case.
    pub case: BenchCase,
    /// Strong or weak.
    pub scaling: Scaling,
    /// One per thread count, ascending.
    pub rows: Vec<Row>,
    /// The distinct `(elements, checksum)` of the final states: one per model size where
    /// the samples of each size agreed, whatever their thread count.
    pub checksums: Vec<(usize, u32)>,
}

impl CaseSummary {
    /// Whether two samples of one model ended in different states (results that depend
    /// on the thread count or the run).
    pub fn differs(&self) -> bool {
        let mut sizes: Vec<usize> = self.checksums.iter().map(|c| c.0).collect();
        sizes.sort_unstable();
        sizes.windows(2).any(|w| w[0] == w[1])
    }

    /// The serial fraction by the Karp-Flatt metric at the largest thread count `p`
    /// (`(1/S - 1/p) / (1 - 1/p)`: the share of one thread's time that would have to run
    /// serially for Amdahl's law to give the measured speed-up `S`). `None` with one
    /// thread count.
    pub fn serial_fraction(&self) -> Option<f64> {
        let last = self.rows.last().filter(|r| r.threads > 1)?;
        let p = last.threads as f64;
        Some((1.0 / last.speedup - 1.0 / p) / (1.0 - 1.0 / p))
    }
}

/// The median of `v` (the mean of the middle two for an even count).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Groups `samples` by case (in their order) and thread count.
pub fn summarize(samples: &[Sample]) -> Vec<CaseSummary> {
    let mut out: Vec<CaseSummary> = Vec::new();
    for s in samples {
        if out.last().is_none_or(|c| c.case != s.case) {
            out.push(CaseSummary {
                case: s.case,
                scaling: s.scaling,
                rows: Vec::new(),
                checksums: Vec::new(),
            });
        }
        let c = out.last_mut().expect("pushed above");
        if !c.checksums.contains(&(s.elements, s.checksum)) {
            c.checksums.push((s.elements, s.checksum));
        }
    }
    for c in &mut out {
        let mine: Vec<&Sample> = samples.iter().filter(|s| s.case == c.case).collect();
        let mut threads: Vec<usize> = mine.iter().map(|s| s.threads).collect();
        threads.dedup();
        for t in threads {
            let at: Vec<&&Sample> = mine.iter().filter(|s| s.threads == t).collect();
            let mut rates: Vec<f64> = at.iter().map(|s| s.rate()).collect();
            let m = median(&mut rates);
            let per_step = |s: &Sample| s.elements as f64 * s.steps as f64;
            let phase_cost: Vec<f64> = (0..=Phase::ALL.len())
                .map(|k| {
                    let mut v: Vec<f64> = at
                        .iter()
                        .map(|s| {
                            let secs = match s.phases.get(k) {
                                Some(&p) => p,
                                None => (s.seconds - s.phases.iter().sum::<f64>()).max(0.0),
                            };
                            secs / per_step(s)
                        })
                        .collect();
                    median(&mut v)
                })
                .collect();
            c.rows.push(Row {
                threads: t,
                elements: at[0].elements,
                median: m,
                min: rates[0],
                max: rates[rates.len() - 1],
                speedup: 1.0,
                efficiency: 1.0,
                phase_cost,
            });
        }
        let base = c.rows[0].median;
        for r in &mut c.rows {
            r.speedup = r.median / base;
            r.efficiency = r.speedup / r.threads as f64;
        }
    }
    out
}

/// Million element-steps per second, three significant figures.
fn mega(v: f64) -> String {
    let m = v / 1e6;
    if m >= 100.0 {
        format!("{m:.0}")
    } else if m >= 10.0 {
        format!("{m:.1}")
    } else {
        format!("{m:.2}")
    }
}

/// The text report: the machine, then per case its table, its stages and its checksum.
pub fn report(
    machine: &Machine,
    steps: u64,
    warmup: u64,
    repeat: usize,
    cases: &[CaseSummary],
) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "machine: {machine}");
    for c in cases {
        let elements: Vec<String> = c.rows.iter().map(|r| r.elements.to_string()).collect();
        let _ = writeln!(
            t,
            "\n{} ({} scaling), {} elements, {steps} steps after {warmup}, {repeat} repeats:",
            c.case,
            c.scaling.name(),
            if c.scaling == Scaling::Weak {
                elements.join("/")
            } else {
                elements[0].clone()
            },
        );
        let _ = writeln!(
            t,
            "  threads  M element-steps/s: median (min-max)  speed-up  efficiency"
        );
        for r in &c.rows {
            let _ = writeln!(
                t,
                "  {:>7}  {:>10} ({}-{}){:>pad$}{:>8.2}  {:>9.0}%",
                r.threads,
                mega(r.median),
                mega(r.min),
                mega(r.max),
                "",
                r.speedup,
                100.0 * r.efficiency,
                pad = 23usize.saturating_sub(mega(r.min).len() + mega(r.max).len() + 3),
            );
        }
        stage_table(&mut t, c);
        let list: Vec<String> = c
            .checksums
            .iter()
            .map(|(n, k)| format!("{k:08x} ({n} elements)"))
            .collect();
        match c.checksums.as_slice() {
            _ if c.differs() => {
                let _ = writeln!(
                    t,
                    "  final state DIFFERS between samples of one model (checksums {}): \
                     results depend on the thread count; please report this",
                    list.join(", ")
                );
            }
            [(_, one)] => {
                let _ = writeln!(
                    t,
                    "  final state: checksum {one:08x} for every thread count and repeat"
                );
            }
            _ => {
                let _ = writeln!(
                    t,
                    "  final state: checksum {}, each the same in every repeat",
                    list.join(", ")
                );
            }
        }
    }
    t
}

/// Per stage, ns per element-step at 1 and at the largest thread count, its speed-up
/// and share of one thread's step; then the serial fraction of the whole.
fn stage_table(t: &mut String, c: &CaseSummary) {
    let (first, last) = (&c.rows[0], &c.rows[c.rows.len() - 1]);
    let total1: f64 = first.phase_cost.iter().sum();
    let names = Phase::ALL.iter().map(|p| p.name()).chain(["other"]);
    let _ = writeln!(
        t,
        "  stage (stage timers)      ns/element-step at 1{}  share at 1",
        if last.threads > 1 {
            format!(" and {} threads  speed-up", last.threads)
        } else {
            String::new()
        }
    );
    for (k, name) in names.enumerate() {
        let (a, b) = (first.phase_cost[k], last.phase_cost[k]);
        if a == 0.0 && b == 0.0 {
            continue;
        }
        let _ = write!(t, "  {name:<24}{:>10.1}", 1e9 * a);
        if last.threads > 1 {
            let speedup = if b > 0.0 {
                format!("{:.2}", a / b)
            } else {
                "-".into()
            };
            let _ = write!(t, "{:>10.1}{:>10}", 1e9 * b, speedup);
        }
        let _ = writeln!(t, "{:>10.1}%", 100.0 * a / total1.max(1e-300));
    }
    match c.serial_fraction() {
        Some(e) if last.speedup > 1.0 => {
            let _ = writeln!(
                t,
                "  serial share (Karp-Flatt, {} threads): {:.1}% of one thread's time",
                last.threads,
                100.0 * e
            );
        }
        Some(_) => {
            let _ = writeln!(
                t,
                "  serial share (Karp-Flatt, {} threads): not defined, no speed-up measured \
                 (other work on the machine, or a model too small for the threads)",
                last.threads
            );
        }
        None => {}
    }
}

/// The CSV of the samples: case, mode, threads, elements, steps, repeat, seconds,
/// element_steps_per_s, checksum.
pub fn csv(samples: &[Sample]) -> String {
    let mut t = String::from(
        "case,mode,threads,elements,steps,repeat,seconds,element_steps_per_s,checksum\n",
    );
    for s in samples {
        let _ = writeln!(
            t,
            "{},{},{},{},{},{},{},{:.9e},{:08x}",
            s.case,
            s.scaling.name(),
            s.threads,
            s.elements,
            s.steps,
            s.repeat,
            s.seconds,
            s.rate(),
            s.checksum
        );
    }
    t
}

/// Writes [`csv`] to `path`.
///
/// # Errors
/// The file cannot be written (named with the reason).
pub fn write_csv(path: &Path, samples: &[Sample]) -> Result<(), FlemError> {
    std::fs::write(path, csv(samples))
        .map_err(|e| FlemError::Usage(format!("cannot write {}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(threads: usize, repeat: usize, seconds: f64) -> Sample {
        let mut phases = [0.0; Phase::ALL.len()];
        phases[Phase::ElementPass as usize] = 0.5 * seconds;
        Sample {
            case: BenchCase::Elastic,
            scaling: Scaling::Strong,
            threads,
            elements: 1000,
            steps: 10,
            repeat,
            seconds,
            phases,
            checksum: 7,
        }
    }

    #[test]
    fn medians_speed_up_and_efficiency_follow_from_the_samples() {
        let s = [
            sample(1, 0, 1.0),
            sample(1, 1, 2.0),
            sample(1, 2, 1.25),
            sample(2, 0, 0.5),
            sample(2, 1, 0.625),
        ];
        let c = &summarize(&s)[0];
        assert_eq!(c.checksums, vec![(1000, 7)]);
        assert!(!c.differs());
        let (a, b) = (&c.rows[0], &c.rows[1]);
        // 1e4 element-steps over 1, 2, 1.25 s: median 8000, spread 5000-10000.
        assert_eq!((a.median, a.min, a.max), (8000.0, 5000.0, 10000.0));
        assert_eq!(a.speedup, 1.0);
        // Median of 20000 and 16000.
        assert_eq!(b.median, 18000.0);
        assert_eq!(b.speedup, 2.25);
        assert_eq!(b.efficiency, 1.125);
        // Half the time in the element pass, the rest "other".
        assert_eq!(a.phase_cost[Phase::ElementPass as usize], 0.625e-4);
        assert_eq!(a.phase_cost[Phase::ALL.len()], 0.625e-4);
        // Karp-Flatt with S = 2.25 on 2 threads: (1/2.25 - 1/2) / (1/2) < 0.
        let e = c.serial_fraction().unwrap();
        assert!((e - (2.0 / 2.25 - 1.0)).abs() < 1e-15, "{e}");
    }

    #[test]
    fn a_differing_final_state_is_reported() {
        let mut s = [sample(1, 0, 1.0), sample(2, 0, 0.5)];
        s[1].checksum = 8;
        let c = summarize(&s);
        assert!(c[0].differs());
        let text = report(
            &Machine {
                cores: 2,
                cpu: "test".into(),
            },
            10,
            0,
            1,
            &c,
        );
        assert!(text.contains("DIFFERS"), "{text}");
        let csv = csv(&s);
        assert_eq!(csv.lines().count(), 3);
        assert!(csv
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("elastic,strong,2,1000,10,0,"));
    }
}
