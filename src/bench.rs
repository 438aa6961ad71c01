//! `flem bench`: how fast the explicit step runs on this machine, and how it scales with
//! the thread count. Each case is a generated square ([`crate::bench_model`]) stepped as a
//! run steps it (the step, then the separation check where a material separates); each
//! thread count runs in its own rayon pool, the driver on one of its workers, and every
//! timed sample starts from the same snapshot, so that its final state (a checksum) is
//! the same, bit for bit, for every thread count and repeat.

use std::fmt;
use std::str::FromStr;
use std::time::Instant;

use flem_core::separation::{apply_separation, check_separation_with, CheckScratch};
use flem_core::{CoreError, Model, Par, Phase, Solver, State, StepParams};

use crate::bench_model;
use crate::FlemError;

/// A model state that `flem bench` times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchCase {
    /// Linear elastic, under gravity, local damping 0.8.
    Elastic,
    /// Mohr-Coulomb under gravity, elastic branch (nothing yields), with the separation
    /// check after each step.
    McRest,
    /// Mohr-Coulomb driven in pure shear, every sub-triangle yielding at every step,
    /// every group evaluated by the separation check (none separates).
    McYield,
    /// Every mesh point separated, elements resting on each other through contact.
    Contact,
}

impl BenchCase {
    /// Every case, in the order they run.
    pub const ALL: [BenchCase; 4] = [
        BenchCase::Elastic,
        BenchCase::McRest,
        BenchCase::McYield,
        BenchCase::Contact,
    ];

    /// Name on the command line and in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            BenchCase::Elastic => "elastic",
            BenchCase::McRest => "mc-rest",
            BenchCase::McYield => "mc-yield",
            BenchCase::Contact => "contact",
        }
    }

    /// Parses a comma-separated list of case names, or `all`.
    ///
    /// # Errors
    /// An unknown name, with the known ones.
    pub fn parse_list(list: &str) -> Result<Vec<BenchCase>, FlemError> {
        let mut cases = Vec::new();
        for item in list.split(',').map(str::trim) {
            if item == "all" {
                cases.extend(BenchCase::ALL);
            } else {
                cases.push(item.parse()?);
            }
        }
        // In the order of ALL, each once.
        Ok(BenchCase::ALL
            .into_iter()
            .filter(|c| cases.contains(c))
            .collect())
    }
}

impl FromStr for BenchCase {
    type Err = FlemError;

    fn from_str(s: &str) -> Result<Self, FlemError> {
        BenchCase::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = BenchCase::ALL.iter().map(|c| c.name()).collect();
                FlemError::Usage(format!(
                    "--case: unknown case `{s}`; the cases are {} (comma-separated), or all",
                    names.join(", ")
                ))
            })
    }
}

impl fmt::Display for BenchCase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Strong scaling (one model for every thread count) or weak (elements per thread).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scaling {
    /// The same model for every thread count.
    Strong,
    /// The model grows with the thread count: the given elements per thread.
    Weak,
}

impl Scaling {
    /// Name in the CSV and the report.
    pub fn name(self) -> &'static str {
        match self {
            Scaling::Strong => "strong",
            Scaling::Weak => "weak",
        }
    }
}

/// What `flem bench` measures.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Elements of the model (strong), or per thread (weak); rounded to a square.
    pub elements: usize,
    /// The cases, in the order of [`BenchCase::ALL`].
    pub cases: Vec<BenchCase>,
    /// Timed steps of a sample.
    pub steps: u64,
    /// Steps before the timed ones in each sample (not timed).
    pub warmup: u64,
    /// Thread counts, ascending, each once, starting with 1.
    pub threads: Vec<usize>,
    /// Samples per case and thread count.
    pub repeat: usize,
    /// Strong or weak scaling.
    pub scaling: Scaling,
}

/// The largest model `flem bench` builds: element node ids are 32-bit.
pub const MAX_ELEMENTS: usize = 100_000_000;

impl BenchOptions {
    /// Checks the options, naming the one to fix.
    ///
    /// # Errors
    /// No elements or more than [`MAX_ELEMENTS`], no steps, no repeats, no cases, no
    /// thread counts.
    pub fn validate(&self) -> Result<(), FlemError> {
        let usage = |m: &str| Err(FlemError::Usage(m.into()));
        let largest = match self.scaling {
            Scaling::Strong => self.elements,
            Scaling::Weak => self
                .elements
                .saturating_mul(self.threads.last().copied().unwrap_or(1)),
        };
        if self.elements == 0 {
            usage("--elements must be at least 1 (e.g. --elements 100k)")
        } else if largest > MAX_ELEMENTS {
            Err(FlemError::Usage(format!(
                "--elements: the largest model would have {largest} elements, more than the \
                 {MAX_ELEMENTS} flem bench builds; give fewer (with --weak, per thread)"
            )))
        } else if self.steps == 0 {
            usage("--steps must be at least 1")
        } else if self.repeat == 0 {
            usage("--repeat must be at least 1")
        } else if self.cases.is_empty() {
            usage("--case names no case")
        } else if self.threads.first() != Some(&1) {
            usage("--threads must start with 1 (the reference of the speed-up)")
        } else {
            Ok(())
        }
    }

    /// Side of the square for `threads` threads: the elements (times the threads when
    /// weak) rounded to the nearest square.
    pub fn side(&self, threads: usize) -> u32 {
        let n = match self.scaling {
            Scaling::Strong => self.elements,
            Scaling::Weak => self.elements * threads,
        };
        ((n as f64).sqrt().round() as u32).max(1)
    }
}

/// Parses an element count: digits, or with a suffix `k` (thousand) or `M` (million), e.g.
/// `100k`, `1M`, `2.5M`.
///
/// # Errors
/// Anything else, or a fraction of an element.
pub fn parse_elements(s: &str) -> Result<usize, FlemError> {
    let s = s.trim();
    let (digits, scale) = match s.strip_suffix(['k', 'K']) {
        Some(d) => (d, 1e3),
        None => match s.strip_suffix('M') {
            Some(d) => (d, 1e6),
            None => (s, 1.0),
        },
    };
    let bad = || {
        FlemError::Usage(format!(
            "--elements: `{s}` is not an element count; give a whole number, e.g. 100000, \
             100k or 1M"
        ))
    };
    let v: f64 = digits.parse().map_err(|_| bad())?;
    let n = v * scale;
    if !(n >= 0.0) || n.fract() != 0.0 || n > usize::MAX as f64 {
        return Err(bad());
    }
    Ok(n as usize)
}

/// Parses a thread list `1,2,4` (ascending and each once in the result; 1 added where
/// it is missing, as the reference of the speed-up).
///
/// # Errors
/// An item that is not a whole number, or 0.
pub fn parse_threads(list: &str) -> Result<Vec<usize>, FlemError> {
    let mut threads = vec![1];
    for item in list.split(',').map(str::trim) {
        match item.parse::<usize>() {
            Ok(0) => {
                return Err(FlemError::Usage(
                    "--threads: 0 is not a thread count; give counts of at least 1, e.g. \
                     --threads 1,2,4"
                        .into(),
                ))
            }
            Ok(n) => threads.push(n),
            Err(_) => {
                return Err(FlemError::Usage(format!(
                    "--threads: `{item}` is not a thread count; give whole numbers separated \
                     by commas, e.g. --threads 1,2,4"
                )))
            }
        }
    }
    threads.sort_unstable();
    threads.dedup();
    Ok(threads)
}

/// The default thread list: 1, 2, 4, ... below `cores`, then `cores`.
pub fn default_threads(cores: usize) -> Vec<usize> {
    let mut t: Vec<usize> = std::iter::successors(Some(1usize), |&n| Some(2 * n))
        .take_while(|&n| n < cores)
        .collect();
    t.push(cores.max(1));
    t.dedup();
    t
}

/// One timed sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The case.
    pub case: BenchCase,
    /// Strong or weak.
    pub scaling: Scaling,
    /// Threads of the pool.
    pub threads: usize,
    /// Elements of the model.
    pub elements: usize,
    /// Timed steps.
    pub steps: u64,
    /// Which repeat (from 0).
    pub repeat: usize,
    /// Wall-clock seconds of the timed steps.
    pub seconds: f64,
    /// Seconds per [`Phase`] within them (the stage timers).
    pub phases: [f64; Phase::ALL.len()],
    /// CRC-32 of the final positions, velocities and stresses.
    pub checksum: u32,
}

impl Sample {
    /// Element-steps per second.
    pub fn rate(&self) -> f64 {
        self.elements as f64 * self.steps as f64 / self.seconds
    }
}

/// A case's model ready to time: what every sample starts from.
struct Prepared {
    model: Model,
    state: State,
    params: StepParams,
    /// Whether a material separates (the separation check runs after each step).
    separates: bool,
}

/// Builds `case` at side `n` and brings it to the state that is timed (for `mc-yield`,
/// until every sub-triangle yields). Run on the largest pool (the results do not depend
/// on it).
fn prepare(case: BenchCase, n: u32) -> Result<Prepared, CoreError> {
    let (model, mut state, dt) = match case {
        BenchCase::Elastic => bench_model::model_of(n, bench_model::elastic()),
        BenchCase::McRest => bench_model::mohr_coulomb_model(n),
        BenchCase::McYield => bench_model::sheared_model(n),
        BenchCase::Contact => bench_model::separated_model(n),
    };
    // Equilibrium stages relax with local damping; the sheared block runs undamped so
    // that it keeps yielding (as the criterion benches do).
    let local_damping = if case == BenchCase::McYield { 0.0 } else { 0.8 };
    let params = StepParams {
        dt,
        local_damping,
        viscous_alpha: 0.0,
        track_unbalanced: false,
    };
    if case == BenchCase::McYield {
        let mut solver = Solver::new(&model, Par::Rayon);
        solver.prepare(&model, &mut state)?;
        let all = 4 * model.n_elements();
        bench_model::step_until_yielding(&model, &mut state, &mut solver, &params, all)?;
    }
    let separates = (0..model.materials.len()).any(|m| model.separation_role(m).0);
    Ok(Prepared {
        model,
        state,
        params,
        separates,
    })
}

/// Steps `prepared` (a copy) `warmup` steps, then `steps` timed with the stage timers;
/// the seconds, per-phase seconds and the checksum of the final state.
fn time_sample(
    prepared: &Prepared,
    warmup: u64,
    steps: u64,
) -> Result<(f64, [f64; Phase::ALL.len()], u32), CoreError> {
    let mut model = prepared.model.clone();
    let mut state = prepared.state.clone();
    let mut solver = Solver::new(&model, Par::Rayon);
    solver.prepare(&model, &mut state)?;
    if let Some(c) = solver.contact_mut() {
        // As the steps between output frames: no contact records kept.
        c.set_keep_records(false);
    }
    let mut scratch = CheckScratch::default();
    let mut events = Vec::new();
    let mut one_step = |model: &mut Model, state: &mut State, solver: &mut Solver| {
        solver.step(model, state, &prepared.params)?;
        if prepared.separates {
            let started = solver.timings().start();
            let clock = solver.stress_clock();
            check_separation_with(model, state, &mut scratch, clock, &mut events, solver.par);
            if !events.is_empty() {
                apply_separation(model, state, &events)?;
                solver.resize(model);
                solver.topology_changed(model, state)?;
            }
            solver.timings_mut().lap(Phase::Separation, started);
        }
        Ok::<(), CoreError>(())
    };
    for _ in 0..warmup {
        one_step(&mut model, &mut state, &mut solver)?;
    }
    solver.time_phases(true);
    let start = Instant::now();
    for _ in 0..steps {
        one_step(&mut model, &mut state, &mut solver)?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let phases = Phase::ALL.map(|p| solver.timings().get(p).as_secs_f64());
    Ok((seconds, phases, checksum(&state)))
}

/// CRC-32 of the bits of every group's position and velocity and every stress.
pub fn checksum(state: &State) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for m in &state.motion {
        for v in m.x.iter().chain(&m.v) {
            h.update(&v.to_bits().to_le_bytes());
        }
    }
    for s in state.stress.iter().flatten().flatten() {
        h.update(&s.to_bits().to_le_bytes());
    }
    h.finalize()
}

/// A pool of `threads` workers.
fn pool(threads: usize) -> Result<rayon::ThreadPool, FlemError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| FlemError::Usage(format!("cannot start {threads} threads: {e}")))
}

/// Runs every case and thread count of `options`, calling `done` after each sample.
///
/// # Errors
/// Bad options, a pool that cannot start, a numerical fault of the model (a bug).
pub fn run_bench(
    options: &BenchOptions,
    mut done: impl FnMut(&Sample),
) -> Result<Vec<Sample>, FlemError> {
    options.validate()?;
    let pools = options
        .threads
        .iter()
        .map(|&t| pool(t))
        .collect::<Result<Vec<_>, _>>()?;
    let fault = |case: BenchCase| {
        move |e: CoreError| FlemError::Bench {
            case: case.name(),
            source: e,
        }
    };
    let largest = pools.last().expect("validated: at least one thread count");
    let mut samples = Vec::new();
    for &case in &options.cases {
        let mut prepared = None;
        for (&threads, pool) in options.threads.iter().zip(&pools) {
            let n = options.side(threads);
            if options.scaling == Scaling::Weak || prepared.is_none() {
                // One model at a time (at 1M elements each holds about half a gigabyte);
                // built on the largest pool, which is quickest.
                drop(prepared.take());
                prepared = Some(largest.install(|| prepare(case, n)).map_err(fault(case))?);
            }
            let p = prepared.as_ref().expect("made above");
            for repeat in 0..options.repeat {
                let (seconds, phases, checksum) = pool
                    .install(|| time_sample(p, options.warmup, options.steps))
                    .map_err(fault(case))?;
                let sample = Sample {
                    case,
                    scaling: options.scaling,
                    threads,
                    elements: p.model.n_elements(),
                    steps: options.steps,
                    repeat,
                    seconds,
                    phases,
                    checksum,
                };
                done(&sample);
                samples.push(sample);
            }
        }
    }
    Ok(samples)
}

/// The machine: logical cores and the CPU's model name (from `/proc/cpuinfo`, where it
/// exists).
#[derive(Debug, Clone, PartialEq)]
pub struct Machine {
    /// Logical cores available to this process.
    pub cores: usize,
    /// CPU model name, or `unknown CPU`.
    pub cpu: String,
}

impl Machine {
    /// This machine.
    pub fn this() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_else(|| "unknown CPU".into());
        Machine { cores, cpu }
    }
}

impl fmt::Display for Machine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} logical cores, {}", self.cores, self.cpu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_lists_parse_sorted_with_one_and_refuse_zero() {
        assert_eq!(parse_threads("4,2").unwrap(), vec![1, 2, 4]);
        assert_eq!(parse_threads("1, 2,2").unwrap(), vec![1, 2]);
        let e = parse_threads("1,0").unwrap_err().to_string();
        assert!(e.contains("0 is not a thread count"), "{e}");
        let e = parse_threads("1,two").unwrap_err().to_string();
        assert!(e.contains("`two`"), "{e}");
    }

    #[test]
    fn default_threads_double_up_to_the_cores() {
        assert_eq!(default_threads(1), vec![1]);
        assert_eq!(default_threads(2), vec![1, 2]);
        assert_eq!(default_threads(6), vec![1, 2, 4, 6]);
        assert_eq!(default_threads(8), vec![1, 2, 4, 8]);
    }

    #[test]
    fn element_counts_take_k_and_m_suffixes() {
        assert_eq!(parse_elements("2000").unwrap(), 2000);
        assert_eq!(parse_elements("100k").unwrap(), 100_000);
        assert_eq!(parse_elements("2.5M").unwrap(), 2_500_000);
        for bad in ["", "1.5", "-3", "ten", "1e"] {
            assert!(parse_elements(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn cases_parse_in_order_and_unknown_ones_are_named() {
        assert_eq!(
            BenchCase::parse_list("contact,elastic").unwrap(),
            vec![BenchCase::Elastic, BenchCase::Contact]
        );
        assert_eq!(BenchCase::parse_list("all").unwrap(), BenchCase::ALL);
        let e = BenchCase::parse_list("elastic,plastic")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`plastic`") && e.contains("mc-yield"), "{e}");
    }

    #[test]
    fn weak_scaling_grows_the_square_with_the_threads() {
        let mut o = BenchOptions {
            elements: 10_000,
            cases: vec![BenchCase::Elastic],
            steps: 1,
            warmup: 0,
            threads: vec![1, 4],
            repeat: 1,
            scaling: Scaling::Strong,
        };
        assert_eq!((o.side(1), o.side(4)), (100, 100));
        o.scaling = Scaling::Weak;
        assert_eq!((o.side(1), o.side(4)), (100, 200));
        o.elements = 0;
        assert!(o.validate().unwrap_err().to_string().contains("--elements"));
    }
}
