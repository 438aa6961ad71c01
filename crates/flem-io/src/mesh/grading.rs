//! Graded divisions: the positions of the division points along one direction of a
//! block, as FLAC's `gen zone ... ratio`: each element is `ratio` times the one before.

/// The `n + 1` parameters `0 = t_0 < t_1 < ... < t_n = 1` of `n` divisions whose sizes
/// grow by `ratio` from one to the next: `t_i = (ratio^i - 1) / (ratio^n - 1)`, and
/// `t_i = i / n` for `ratio = 1` (uniform divisions, computed exactly as before grading
/// existed so that ungraded meshes keep their bits). `ratio` must be positive and
/// finite (checked by [`check_ratio`]).
pub(crate) fn graded(n: u32, ratio: f64) -> Vec<f64> {
    if ratio == 1.0 {
        return (0..=n).map(|i| i as f64 / n as f64).collect();
    }
    let total = ratio.powi(n as i32) - 1.0;
    let mut t: Vec<f64> = (0..=n)
        .map(|i| (ratio.powi(i as i32) - 1.0) / total)
        .collect();
    // The formula gives both ends exactly already; pinned so that no rounding can move
    // a block's corner.
    t[0] = 0.0;
    t[n as usize] = 1.0;
    t
}

/// Why `ratio` cannot grade `n` divisions, if it cannot: it must be positive and finite,
/// and the first and last elements must stay within a factor 1e12 of each other (beyond
/// that the smallest element is lost in the rounding of the largest).
pub(crate) fn check_ratio(n: u32, ratio: f64) -> Result<(), String> {
    if !(ratio > 0.0 && ratio.is_finite()) {
        return Err(format!(
            "a ratio must be positive and finite, got {ratio} (1 gives uniform divisions; \
             1.1 makes each element 10% larger than the one before)"
        ));
    }
    let spread = ratio.powi(n.saturating_sub(1) as i32);
    if !(1e-12..=1e12).contains(&spread) {
        return Err(format!(
            "ratio {ratio} over {n} divisions makes the last element {spread:e} times the \
             first; use a ratio nearer 1 or fewer divisions"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_i_over_n_bitwise() {
        let t = graded(7, 1.0);
        for (i, v) in t.iter().enumerate() {
            assert_eq!(v.to_bits(), (i as f64 / 7.0).to_bits());
        }
    }

    #[test]
    fn sizes_grow_by_the_ratio_and_fill_the_side() {
        for ratio in [0.8, 1.25, 2.0] {
            let t = graded(6, ratio);
            assert_eq!((t[0], t[6]), (0.0, 1.0));
            let sizes: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            for w in sizes.windows(2) {
                approx::assert_relative_eq!(w[1] / w[0], ratio, max_relative = 1e-12);
            }
        }
    }

    #[test]
    fn bad_ratios_are_refused_with_the_reason() {
        assert!(check_ratio(4, 0.0).unwrap_err().contains("positive"));
        assert!(check_ratio(4, -1.0).unwrap_err().contains("positive"));
        assert!(check_ratio(4, f64::NAN).unwrap_err().contains("positive"));
        assert!(check_ratio(400, 2.0)
            .unwrap_err()
            .contains("times the first"));
        assert!(check_ratio(4, 1.5).is_ok());
    }
}
