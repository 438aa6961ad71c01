//! Piecewise-linear time curves that multiply loads and prescribed velocities.

/// A piecewise-linear factor `f(t)` given by `(time, factor)` points with strictly
/// increasing time; constant beyond the first and last points.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeCurve {
    times: Vec<f64>,
    factors: Vec<f64>,
}

impl TimeCurve {
    /// Builds a curve; `points` must have strictly increasing times and at least one point.
    pub fn new(points: &[[f64; 2]]) -> Result<Self, String> {
        if points.is_empty() {
            return Err("a time curve needs at least one point".into());
        }
        for w in points.windows(2) {
            if w[1][0] <= w[0][0] {
                return Err(format!(
                    "time curve times must increase strictly ({} is followed by {})",
                    w[0][0], w[1][0]
                ));
            }
        }
        if points
            .iter()
            .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return Err("time curve points must be finite numbers".into());
        }
        Ok(Self {
            times: points.iter().map(|p| p[0]).collect(),
            factors: points.iter().map(|p| p[1]).collect(),
        })
    }

    /// The factor at time `t` (linear interpolation, clamped at the ends).
    pub fn eval(&self, t: f64) -> f64 {
        let n = self.times.len();
        if t <= self.times[0] {
            return self.factors[0];
        }
        if t >= self.times[n - 1] {
            return self.factors[n - 1];
        }
        // Curves are short (a few points): a binary search keeps long tables cheap too.
        let i = self.times.partition_point(|&ti| ti <= t);
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let (f0, f1) = (self.factors[i - 1], self.factors[i]);
        f0 + (f1 - f0) * (t - t0) / (t1 - t0)
    }
}

/// The factor of an optional curve (1 when there is none).
pub fn curve_factor(curves: &[TimeCurve], curve: Option<u32>, t: f64) -> f64 {
    match curve {
        Some(c) => curves[c as usize].eval(t),
        None => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_clamps() {
        let c = TimeCurve::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 2.0]]).unwrap();
        assert_eq!(c.eval(-1.0), 0.0);
        assert_eq!(c.eval(0.5), 1.0);
        assert_eq!(c.eval(2.0), 2.0);
        assert_eq!(c.eval(10.0), 2.0);
    }

    #[test]
    fn rejects_non_increasing_times() {
        assert!(TimeCurve::new(&[[0.0, 0.0], [0.0, 1.0]]).is_err());
    }
}
