//! Number formatting for every table spinelab writes.
//!
//! CSV cells hold the shortest text that reads back as the same `f64`; the
//! notation follows polars' CSV writer so that the tables are the same bytes with
//! or without the `tables` feature: fixed notation for decimal exponents −5..15
//! (`0.00001`, `123.0`, `1000000000000000.0`), otherwise scientific (`1e-7`,
//! `2.5e-300`, `1e+16`); `NaN`, `inf`, `-inf`.

/// Shortest round-trip text of `v`.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == 0.0 {
        return if v.is_sign_negative() {
            "-0.0".into()
        } else {
            "0.0".into()
        };
    }
    // `{:e}` gives the shortest round-trip digits: d.ddddde±x
    let sci = format!("{v:e}");
    let (mantissa, exp) = sci.split_once('e').expect("{:e} has an exponent");
    let exp: i32 = exp.parse().expect("integer exponent");
    let neg = mantissa.starts_with('-');
    let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
    let sign = if neg { "-" } else { "" };
    if (-5..16).contains(&exp) {
        let point = exp + 1; // digits before the decimal point
        if point <= 0 {
            format!("{sign}0.{}{digits}", "0".repeat((-point) as usize))
        } else if point as usize >= digits.len() {
            format!(
                "{sign}{digits}{}.0",
                "0".repeat(point as usize - digits.len())
            )
        } else {
            let (a, b) = digits.split_at(point as usize);
            format!("{sign}{a}.{b}")
        }
    } else {
        let (first, rest) = digits.split_at(1);
        let frac = if rest.is_empty() {
            String::new()
        } else {
            format!(".{rest}")
        };
        let esign = if exp >= 0 { "+" } else { "-" };
        format!("{sign}{first}{frac}e{esign}{}", exp.abs())
    }
}

/// A CSV field: quoted (with doubled quotes) when it holds a comma, quote or
/// line break.
pub fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `n` and the noun in the number it takes: `1 trial`, `0 trials`, `2 trials`.
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Round for reading: `digits` decimals, `NaN` shown as `–`.
pub fn fixed(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "–".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        }
    } else {
        let s = format!("{v:.digits$}");
        // avoid "-0.00"
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            s.trim_start_matches('-').to_string()
        } else {
            s
        }
    }
}

/// A p-value for reading: three decimals, `<0.001` below.
pub fn pvalue(p: f64) -> String {
    if p.is_nan() {
        "–".into()
    } else if p < 0.001 {
        "<0.001".into()
    } else {
        format!("{p:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_polars_notation() {
        let cases = [
            (0.1, "0.1"),
            (1e-7, "1e-7"),
            (1e20, "1e+20"),
            (123.0, "123.0"),
            (2.5e-300, "2.5e-300"),
            (0.30000000000000004, "0.30000000000000004"),
            (-0.0, "-0.0"),
            (1e16, "1e+16"),
            (12345678.9, "12345678.9"),
            (0.001, "0.001"),
            (1e-5, "0.00001"),
            (1.5e-5, "0.000015"),
            (1e15, "1000000000000000.0"),
            (1234567890123456.0, "1234567890123456.0"),
            (5e-324, "5e-324"),
            (1.7976931348623157e308, "1.7976931348623157e+308"),
            (-2.5e-6, "-2.5e-6"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ];
        for (v, want) in cases {
            assert_eq!(num(v), want, "{v:e}");
        }
    }

    #[test]
    fn round_trips() {
        for v in [1.0 / 3.0, -2.0 / 7.0, 6.02214076e23, 1.602e-19, 0.1 + 0.2] {
            assert_eq!(num(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn reading_formats() {
        assert_eq!(fixed(-0.0004, 2), "0.00");
        assert_eq!(fixed(1.23456, 2), "1.23");
        assert_eq!(pvalue(0.0004), "<0.001");
        assert_eq!(pvalue(0.0123), "0.012");
        assert_eq!(field("a,b"), "\"a,b\"");
    }
}
