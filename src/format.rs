//! Number formatting for every table spinelab writes.
//!
//! CSV cells hold the shortest text that reads back as the same `f64`; the
//! notation follows polars' CSV writer so that the tables are the same bytes with
//! or without the `tables` feature: fixed notation for decimal exponents −5..15
//! (`0.00001`, `123.0`, `1000000000000000.0`), otherwise scientific (`1e-7`,
//! `2.5e-300`, `1e+16`); `NaN`, `inf`, `-inf`.

/// Shortest round-trip text of `v`.
pub fn num(v: f64) -> String {
    let mut s = String::with_capacity(24);
    push_num(&mut s, v);
    s
}

/// Append the text of [`num`] to `out`, with no allocation of its own: the
/// writers of large files format every cell through this into one buffer.
/// The shortest round-trip digits are the standard library's `{:e}` (written
/// into a stack buffer); only the layout is ours, because polars' notation is
/// not Rust's. (`ryu` is not used: where two 17-digit texts both round-trip
/// it can pick the other one, e.g. 1658206780088562.2 for Rust's …562.3, and
/// every golden file would move.)
pub fn push_num(out: &mut String, v: f64) {
    if v.is_nan() {
        return out.push_str("NaN");
    }
    if v.is_infinite() {
        return out.push_str(if v > 0.0 { "inf" } else { "-inf" });
    }
    if v == 0.0 {
        return out.push_str(if v.is_sign_negative() { "-0.0" } else { "0.0" });
    }
    let mut buf = StackText::default();
    std::fmt::Write::write_fmt(&mut buf, format_args!("{v:e}")).expect("32 bytes hold any f64");
    let text = &buf.bytes[..buf.len];
    let (neg, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    let (digits, n, exp) = shortest_digits(text);
    if neg {
        out.push('-');
    }
    lay_out(out, &digits[..n], exp);
}

/// A formatter's output on the stack (an `f64` in `{:e}` is at most 24 bytes).
#[derive(Default)]
struct StackText {
    bytes: [u8; 32],
    len: usize,
}

impl std::fmt::Write for StackText {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        self.bytes
            .get_mut(self.len..end)
            .ok_or(std::fmt::Error)?
            .copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

/// The significant digits (ASCII, no leading or trailing zeros) of an
/// unsigned `{:e}` text (`d[.ddd]e[-]x`, shortest digits, so no trailing
/// zeros) and the decimal exponent of the first one.
fn shortest_digits(text: &[u8]) -> ([u8; 24], usize, i32) {
    let mut digits = [0u8; 24];
    let mut n = 0usize;
    let mut k = 0usize;
    while k < text.len() && text[k] != b'e' {
        if text[k] != b'.' {
            digits[n] = text[k];
            n += 1;
        }
        k += 1;
    }
    let (neg, mut k) = match text.get(k + 1) {
        Some(b'-') => (true, k + 2),
        _ => (false, k + 1),
    };
    let mut exp = 0i32;
    while k < text.len() {
        exp = 10 * exp + i32::from(text[k] - b'0');
        k += 1;
    }
    (digits, n, if neg { -exp } else { exp })
}

/// Append ASCII bytes.
fn push_ascii(out: &mut String, bytes: &[u8]) {
    for &b in bytes {
        out.push(char::from(b));
    }
}

/// Fixed notation for decimal exponents −5..15, else scientific.
fn lay_out(out: &mut String, digits: &[u8], exp: i32) {
    let zeros = |out: &mut String, k: usize| out.extend(std::iter::repeat_n('0', k));
    if (-5..16).contains(&exp) {
        let point = exp + 1; // digits before the decimal point
        if point <= 0 {
            out.push_str("0.");
            zeros(out, (-point) as usize);
            push_ascii(out, digits);
        } else if point as usize >= digits.len() {
            push_ascii(out, digits);
            zeros(out, point as usize - digits.len());
            out.push_str(".0");
        } else {
            let (a, b) = digits.split_at(point as usize);
            push_ascii(out, a);
            out.push('.');
            push_ascii(out, b);
        }
    } else {
        push_ascii(out, &digits[..1]);
        if digits.len() > 1 {
            out.push('.');
            push_ascii(out, &digits[1..]);
        }
        out.push('e');
        out.push(if exp >= 0 { '+' } else { '-' });
        out.push_str(itoa::Buffer::new().format(exp.unsigned_abs()));
    }
}

/// A CSV of numeric columns of equal length under `header` (a CSV line of
/// its own, without the line end): rows are formatted in parallel chunks,
/// each straight into one buffer ([`push_num`]), then joined in order.
pub fn numeric_csv(header: &str, columns: &[&[f64]]) -> String {
    use rayon::prelude::*;
    const ROWS: usize = 16 * 1024;
    let n = columns.first().map_or(0, |c| c.len());
    let chunks: Vec<String> = (0..n.div_ceil(ROWS))
        .into_par_iter()
        .map(|c| {
            let mut s = String::with_capacity(ROWS * columns.len() * 12);
            for i in c * ROWS..((c + 1) * ROWS).min(n) {
                for (k, col) in columns.iter().enumerate() {
                    if k > 0 {
                        s.push(',');
                    }
                    push_num(&mut s, col[i]);
                }
                s.push('\n');
            }
            s
        })
        .collect();
    let mut text =
        String::with_capacity(header.len() + 1 + chunks.iter().map(String::len).sum::<usize>());
    text.push_str(header);
    text.push('\n');
    for c in chunks {
        text.push_str(&c);
    }
    text
}

/// A CSV field: quoted (with doubled quotes) when it holds a comma, quote or
/// line break.
pub fn field(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    push_field(&mut out, s);
    out
}

/// Append [`field`]'s text of `s` to `out`.
pub fn push_field(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

/// Longest text an error message echoes whole (a cell, a name).
pub const ECHO_CHARS: usize = 60;

/// Text as an error message echoes it: whole up to [`ECHO_CHARS`]
/// characters, else its start, `…` and its length (`12345…
/// (5,000,000 characters)`), so that one malformed 5 MB cell is one
/// readable line.
pub fn echo(s: &str) -> String {
    let n = s.chars().count();
    if n <= ECHO_CHARS {
        return s.to_string();
    }
    let head: String = s.chars().take(ECHO_CHARS).collect();
    format!("{head}… ({} characters)", thousands(n))
}

/// `n` with a comma between groups of three digits: `5,000,000`.
pub fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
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
    fn echoes_are_cut_at_sixty_characters() {
        assert_eq!(thousands(5_000_000), "5,000,000");
        assert_eq!(
            (thousands(999), thousands(1000), thousands(0)),
            ("999".into(), "1,000".into(), "0".into())
        );
        let sixty = "é".repeat(60);
        assert_eq!(echo(&sixty), sixty);
        assert_eq!(echo(&"é".repeat(61)), format!("{sixty}… (61 characters)"));
    }

    /// The plain formatter `push_num` replaced: `{:e}`'s shortest digits,
    /// laid out with Strings; the oracle of the fast path.
    fn num_plain(v: f64) -> String {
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
        let sci = format!("{v:e}");
        let (mantissa, exp) = sci.split_once('e').unwrap();
        let exp: i32 = exp.parse().unwrap();
        let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
        let sign = if mantissa.starts_with('-') { "-" } else { "" };
        if (-5..16).contains(&exp) {
            let point = exp + 1;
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

    #[test]
    fn numeric_csv_is_the_row_by_row_text() {
        // more rows than one chunk, so the parallel join is exercised
        let a: Vec<f64> = (0..40_000).map(|i| i as f64 / 7.0).collect();
        let b: Vec<f64> = (0..40_000).map(|i| (i as f64).sqrt() * -1e-9).collect();
        let got = numeric_csv("a,b", &[&a, &b]);
        let mut want = String::from("a,b\n");
        for (x, y) in a.iter().zip(&b) {
            want.push_str(&format!("{},{}\n", num_plain(*x), num_plain(*y)));
        }
        assert_eq!(got, want);
        assert_eq!(numeric_csv("t", &[&[]]), "t\n");
    }

    #[test]
    fn the_buffer_formatter_writes_what_the_plain_one_does() {
        let mut edge = vec![
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            5e-324,
            1e-5,
            9.999999999999999e-6,
            1e15,
            9.999999999999998e15,
            1e16,
            123456789012345680.0,
            0.1 + 0.2,
            1.0,
            -1.0,
            100.0,
            0.5,
        ];
        for e in -320..=308 {
            edge.push(10f64.powi(e));
            edge.push(-3.7 * 10f64.powi(e));
        }
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            edge.push(f64::from_bits(x));
            edge.push((x >> 11) as f64 / 1e6);
        }
        let mut buf = String::new();
        for v in edge {
            buf.clear();
            push_num(&mut buf, v);
            assert_eq!(buf, num_plain(v), "{v:e}");
        }
    }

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
