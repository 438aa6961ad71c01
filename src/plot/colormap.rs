//! Colours: the viridis map for scalars, fixed colours for the plastic states, and the
//! number format of tick labels.

use plotters::style::RGBColor;

/// Viridis (matplotlib), 17 samples from 0 to 1, linearly interpolated.
const VIRIDIS: [[u8; 3]; 17] = [
    [68, 1, 84],
    [72, 24, 106],
    [71, 45, 123],
    [66, 64, 134],
    [59, 82, 139],
    [51, 99, 141],
    [44, 114, 142],
    [38, 130, 142],
    [33, 145, 140],
    [31, 160, 136],
    [40, 174, 128],
    [63, 188, 115],
    [94, 201, 98],
    [132, 212, 75],
    [173, 220, 48],
    [216, 226, 25],
    [253, 231, 37],
];

/// Colour of `t` in [0, 1] (clamped; NaN is grey).
pub(crate) fn viridis(t: f64) -> RGBColor {
    if t.is_nan() {
        return RGBColor(150, 150, 150);
    }
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    RGBColor(mix(a[0], b[0]), mix(a[1], b[1]), mix(a[2], b[2]))
}

/// Colour of plastic state `code` (0 elastic, 1 shear now, 2 tension now, 3 yielded in
/// the past; anything else black).
pub(crate) fn plastic_colour(code: u8) -> RGBColor {
    match code {
        0 => RGBColor(205, 214, 226),
        1 => RGBColor(214, 39, 40),
        2 => RGBColor(31, 119, 180),
        3 => RGBColor(255, 170, 80),
        _ => RGBColor(0, 0, 0),
    }
}

/// A tick label for `v` on an axis spanning `span`: fixed point with as many decimals
/// as the span needs, scientific for very large or small magnitudes.
pub(crate) fn tick_label(v: f64, span: f64, max_abs: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3) {
        // Each label with its own exponent, with the digits that tell ticks apart.
        let step = (span / 10.0).max(f64::MIN_POSITIVE);
        let sig = ((v.abs() / step).log10().ceil() as i32 + 1).clamp(1, 6) as usize;
        let s = format!("{v:.prec$e}", prec = sig - 1);
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
            None => s,
        };
    }
    // Ticks are about span / 10 apart: enough decimals for that, trailing zeros dropped.
    let decimals = if span > 0.0 {
        ((-(span / 10.0).log10()).ceil() + 1.0).clamp(0.0, 8.0) as usize
    } else {
        3
    };
    let s = trim_zeros(&format!("{v:.decimals$}"));
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// "2.500" -> "2.5", "3.000" -> "3"; strings without a '.' stay as they are.
fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// `v` with `sig` significant digits, trailing zeros dropped (like C's `%g`).
pub(crate) fn general(v: f64, sig: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let exp = v.abs().log10().floor() as i32;
    if !(-4..sig as i32).contains(&exp) {
        let s = format!("{:.prec$e}", v, prec = sig.saturating_sub(1));
        // "1.500e-5" -> "1.5e-5"
        if let Some((m, e)) = s.split_once('e') {
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            return format!("{m}e{e}");
        }
        return s;
    }
    let decimals = (sig as i32 - 1 - exp).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn general_format() {
        assert_eq!(general(0.5, 4), "0.5");
        assert_eq!(general(1234.5678, 4), "1235");
        assert_eq!(general(1.5e-5, 4), "1.5e-5");
        assert_eq!(general(2.0e7, 3), "2e7");
        assert_eq!(general(0.012345, 3), "0.0123");
    }

    #[test]
    fn ticks() {
        assert_eq!(tick_label(0.25, 1.0, 1.0), "0.25");
        assert_eq!(tick_label(10.0, 40.0, 40.0), "10");
        assert_eq!(tick_label(2.5, 8.0, 8.0), "2.5");
        assert_eq!(tick_label(-2.0e5, 2.0e5, 2.0e5), "-2e5");
        assert_eq!(tick_label(-1.5e5, 2.0e5, 2.0e5), "-1.5e5");
        assert_eq!(tick_label(-0.0001, 10.0, 10.0), "0");
        assert_eq!(tick_label(5.0e-5, 2.4e-4, 2.4e-4), "5e-5");
        assert_eq!(tick_label(1.5e-4, 2.4e-4, 2.4e-4), "1.5e-4");
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
    }
}
