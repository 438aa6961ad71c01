//! The progress line of `flem run` (hidden when stderr is not a terminal).

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A progress bar per stage: stage, step, time, steps/s and ETA (dynamic stages) or the
/// unbalanced-force ratio (equilibrium stages).
pub struct Progress {
    bar: Option<ProgressBar>,
    started: Instant,
    last_draw: Instant,
}

impl Progress {
    /// A progress display on stderr; `enabled = false` (or a non-terminal stderr) hides it.
    pub fn new(enabled: bool) -> Self {
        Progress {
            bar: enabled.then(|| ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())),
            started: Instant::now(),
            last_draw: Instant::now(),
        }
    }

    /// A new stage begins: `steps` is its planned length for dynamic stages (`None`
    /// for equilibrium stages, whose length is not known).
    pub fn start_stage(&mut self, name: &str, steps: Option<u64>) {
        self.started = Instant::now();
        if let Some(bar) = &self.bar {
            bar.reset();
            match steps {
                Some(n) => {
                    bar.set_length(n);
                    bar.set_style(
                        ProgressStyle::with_template(
                            "{prefix} [{bar:30}] {pos}/{len} steps  {msg}  ETA {eta}",
                        )
                        .unwrap_or_else(|_| ProgressStyle::default_bar())
                        .progress_chars("=> "),
                    );
                }
                None => {
                    bar.unset_length();
                    bar.set_style(
                        ProgressStyle::with_template("{prefix} {spinner} step {pos}  {msg}")
                            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
                    );
                }
            }
            bar.set_prefix(format!("stage `{name}`"));
        }
    }

    /// After a step (cheap: redraws at most ten times a second).
    pub fn step(&mut self, stage_step: u64, time: f64, ratio: Option<f64>) {
        let Some(bar) = &self.bar else { return };
        let now = Instant::now();
        if now.duration_since(self.last_draw) < Duration::from_millis(100) {
            return;
        }
        self.last_draw = now;
        bar.set_position(stage_step);
        let rate = stage_step as f64 / self.stage_seconds().max(1e-9);
        match ratio {
            Some(r) => bar.set_message(format!(
                "t = {time:.4e} s  ratio = {r:.2e}  {rate:.0} steps/s"
            )),
            None => bar.set_message(format!("t = {time:.4e} s  {rate:.0} steps/s")),
        }
    }

    /// A trial of a `fos` stage is at this step (redraws at most ten times a second).
    pub fn fos(&mut self, p: &flem_core::fos::FosProgress) {
        let Some(bar) = &self.bar else { return };
        let now = Instant::now();
        if now.duration_since(self.last_draw) < Duration::from_millis(100) {
            return;
        }
        self.last_draw = now;
        bar.set_position(p.step);
        bar.set_message(format!(
            "trial {}: F = {:.4}  step {}/{}  ratio = {:.2e}",
            p.trial, p.factor, p.step, p.budget, p.measure
        ));
    }

    /// Prints a line above the bar (or on stdout when there is none).
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) if !bar.is_hidden() => bar.println(line),
            _ => println!("{line}"),
        }
    }

    /// Seconds since the stage started.
    pub fn stage_seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Removes the bar.
    pub fn finish(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
