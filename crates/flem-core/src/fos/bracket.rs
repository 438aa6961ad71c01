//! The choice of the trial factors: grow from the stable `F = 1` until a trial fails, then
//! bisect between the largest stable and the smallest failed factor until the bracket is
//! at most `width` wide. Pure bookkeeping, no physics.

/// The bracket `[stable, failed)` of the factor of safety and the next trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bracket {
    /// Largest factor found stable [-] (starts at 1, the equilibrium state).
    pub stable: f64,
    /// Smallest factor found to fail [-] (`None` until a trial fails).
    pub failed: Option<f64>,
    /// Width at which the search stops [-].
    pub width: f64,
    /// Largest factor tried while no trial has failed [-].
    pub max_factor: f64,
}

impl Bracket {
    /// A bracket that starts from the stable `F = 1`.
    pub fn new(width: f64, max_factor: f64) -> Self {
        Bracket {
            stable: 1.0,
            failed: None,
            width,
            max_factor,
        }
    }

    /// The next factor to try; `None` when the search is over (bracket narrow enough, or
    /// `max_factor` stable).
    pub fn next(&self) -> Option<f64> {
        match self.failed {
            None if self.stable >= self.max_factor => None,
            None => Some((2.0 * self.stable).min(self.max_factor)),
            Some(f) if f - self.stable <= self.width => None,
            Some(f) => Some(0.5 * (self.stable + f)),
        }
    }

    /// Records the outcome of a trial at `factor`.
    pub fn record(&mut self, factor: f64, converged: bool) {
        if converged {
            self.stable = self.stable.max(factor);
        } else {
            self.failed = Some(self.failed.map_or(factor, |f| f.min(factor)));
        }
    }

    /// The factor of safety: the middle of the bracket, or the largest stable factor
    /// when none failed.
    pub fn factor(&self) -> f64 {
        match self.failed {
            Some(f) => 0.5 * (self.stable + f),
            None => self.stable,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the search against a model that is stable below `fs`.
    fn search(fs: f64, width: f64, max: f64) -> (Bracket, Vec<f64>) {
        let mut b = Bracket::new(width, max);
        let mut tried = Vec::new();
        while let Some(f) = b.next() {
            tried.push(f);
            b.record(f, f < fs);
            assert!(tried.len() < 100);
        }
        (b, tried)
    }

    #[test]
    fn bisection_brackets_the_factor_to_the_width() {
        let (b, tried) = search(1.37, 0.01, 100.0);
        assert_eq!(&tried[..3], &[2.0, 1.5, 1.25]);
        let failed = b.failed.unwrap();
        assert!(b.stable < 1.37 && 1.37 <= failed);
        assert!(failed - b.stable <= 0.01);
        assert!((b.factor() - 1.37).abs() <= 0.005);
        // From [1, 2] to 0.01: 7 halvings after the first trial.
        assert_eq!(tried.len(), 8);
    }

    #[test]
    fn growth_doubles_until_a_failure() {
        let (b, tried) = search(5.3, 0.05, 100.0);
        assert_eq!(&tried[..3], &[2.0, 4.0, 8.0]);
        assert!((b.factor() - 5.3).abs() <= 0.025);
    }

    #[test]
    fn a_model_stable_up_to_the_limit_reports_the_limit() {
        let (b, tried) = search(1e9, 0.01, 5.0);
        assert_eq!(tried, vec![2.0, 4.0, 5.0]);
        assert_eq!(b.failed, None);
        assert_eq!(b.factor(), 5.0);
    }

    #[test]
    fn a_factor_just_above_one() {
        let (b, _) = search(1.004, 0.01, 100.0);
        assert!(b.stable < 1.004 && 1.004 <= b.failed.unwrap());
    }
}
