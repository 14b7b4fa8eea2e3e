//! Numbers in messages.
//!
//! A message that prints an `f64` with `{}` spells 1e300 with 301 digits
//! and 1e-300 with 300 zeros. [`num`] prints the shortest text that reads
//! back as the same number, in exponent form (`1e300`, `2.5e-12`) outside
//! the ordinary magnitudes; [`approx`] rounds to a few significant digits
//! for estimates and hints. Neither is used for numbers written into output
//! files (their formats fix their own spelling).

/// Magnitudes from this up print in exponent form.
pub const EXP_ABOVE: f64 = 1e15;
/// Non-zero magnitudes below this print in exponent form.
pub const EXP_BELOW: f64 = 1e-5;

fn ordinary(x: f64) -> bool {
    x == 0.0 || (EXP_BELOW..EXP_ABOVE).contains(&x.abs())
}

/// `x` for a message: the shortest round-trip spelling (`0.1`, `-42`,
/// `1234.5`), or exponent form (`1e300`, `-2.5e-12`) when `|x| ≥ 1e15` or
/// `0 < |x| < 1e-5`; `NaN`, `inf` and `-inf` as such.
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return non_finite(x);
    }
    if ordinary(x) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// `x` rounded to `digits` significant digits (at least 1) for a message,
/// trailing zeros dropped: `approx(0.011234, 3)` is `0.0112`,
/// `approx(123456.0, 2)` is `120000`, `approx(1e300, 3)` is `1e300`.
pub fn approx(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return non_finite(x);
    }
    let digits = digits.clamp(1, 17);
    // round in exponent form, then spell the rounded value
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    num(rounded)
}

/// `x` with `decimals` digits after the point (`{:.N}`) at ordinary
/// magnitudes (and 0), else as [`num`] (`1e-300` instead of `0.000000`,
/// `1e300` instead of 301 digits).
pub fn fixed(x: f64, decimals: usize) -> String {
    if x.is_finite() && ordinary(x) {
        format!("{x:.decimals$}")
    } else {
        num(x)
    }
}

fn non_finite(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings() {
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(-1e300), "-1e300");
        assert_eq!(num(1e-300), "1e-300");
        assert_eq!(num(2.5e-12), "2.5e-12");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(1.0), "1");
        assert_eq!(num(0.1), "0.1");
        assert_eq!(num(-123.25), "-123.25");
        assert_eq!(num(1e14), "100000000000000");
        assert_eq!(num(1e15), "1e15");
        assert_eq!(num(0.00001), "0.00001");
        assert_eq!(num(0.000001), "1e-6");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        assert_eq!(num(f64::MAX).len(), "1.7976931348623157e308".len());
        for x in [1e300, 3.3e-200, 0.1 + 0.2, -7.0, 12345.678] {
            assert_eq!(num(x).parse::<f64>().unwrap(), x);
        }
        assert_eq!(approx(0.011234, 3), "0.0112");
        assert_eq!(approx(123456.0, 2), "120000");
        assert_eq!(approx(1.23e300, 2), "1.2e300");
        assert_eq!(approx(0.00061234, 2), "0.00061");
        assert_eq!(approx(2.0, 4), "2");
        assert_eq!(fixed(0.5, 3), "0.500");
        assert_eq!(fixed(1e-300, 6), "1e-300");
        assert_eq!(fixed(1e300, 6), "1e300");
    }
}
