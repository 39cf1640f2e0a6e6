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
///
/// The digits are the shortest that read back as `v` and, of those, the
/// closest to `v`: the standard library's `{:e}` digits, which every golden
/// file holds. `zmij` finds the same digits at twice ryu's speed on this
/// project's machine (15 against 30 ns a value; ryu was ~4x the standard
/// formatter), and is used wherever it cannot differ: the two differ only
/// when `v` lies exactly halfway between two shortest candidates (zmij
/// rounds such a tie to even, Rust up:
/// 1658206780088562.25 is …562.2 to zmij, …562.3 to Rust), and a tie needs
/// `v`'s exact decimal expansion to end after at most 18 significant digits
/// ([`tie_is_impossible`] proves it longer). Values with short expansions
/// (integers, halves, quarters, …) take the standard formatter, written into
/// a stack buffer, laid out here because Rust's notation is not polars'.
/// zmij's own text is polars' notation already: fixed for the decimal
/// exponents −5..15 (`0.00001`, `123.0`, `1000000000000000.0`), else
/// scientific with a signed exponent (`1e-7`, `1e+16`).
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
    if tie_is_impossible(v) {
        return out.push_str(zmij::Buffer::new().format_finite(v));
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

/// Whether `v`'s exact decimal expansion has at least 19 significant digits,
/// so that no two shortest round-trip texts (at most 17 digits) are equally
/// close to it. With `v = m·2^q`, `m` odd, and `q < 0`, the expansion is
/// `m·5^-q · 10^q`, and `m·5^-q` is odd, so its digits are all significant:
/// at `-q >= 26` it is at least 5^26 ≈ 1.5e18, 19 digits. (Measured values
/// nearly always qualify: the `f64` nearest 0.0123 is exactly a decimal of
/// 58 significant digits.)
fn tie_is_impossible(v: f64) -> bool {
    let bits = v.to_bits();
    let field = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (m, q) = if field == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), field - 1075)
    };
    m != 0 && q + (m.trailing_zeros() as i32) <= -26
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
/// its own, without the line end): every part of [`NumericCsv`] joined.
pub fn numeric_csv(header: &str, columns: &[&[f64]]) -> String {
    use rayon::prelude::*;
    let csv = NumericCsv { header, columns };
    let parts: Vec<String> = (0..csv.parts())
        .into_par_iter()
        .map(|i| csv.part(i))
        .collect();
    parts.concat()
}

/// A CSV of numeric columns of equal length under a header line, as
/// consecutive parts made independently (so in parallel, and written as they
/// are made): the header line, then chunks of [`NumericCsv::ROWS`] rows, each
/// formatted straight into one buffer ([`push_num`]).
#[derive(Debug, Clone, Copy)]
pub struct NumericCsv<'a> {
    /// The header, a CSV line without its line end.
    pub header: &'a str,
    /// The columns, of equal length.
    pub columns: &'a [&'a [f64]],
}

impl NumericCsv<'_> {
    /// Rows per part.
    pub const ROWS: usize = 4 * 1024;

    /// How many parts: the header and the row chunks.
    pub fn parts(&self) -> usize {
        1 + self.rows().div_ceil(Self::ROWS)
    }

    fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.len())
    }

    /// Part `i` (`0` is the header line).
    pub fn part(&self, i: usize) -> String {
        let mut s = String::new();
        self.push_part(i, &mut s);
        s
    }

    /// Append part `i` to `out` (a buffer the writer fills again for each
    /// part it makes).
    pub fn push_part(&self, i: usize, out: &mut String) {
        let Some(c) = i.checked_sub(1) else {
            out.push_str(self.header);
            return out.push('\n');
        };
        let rows = c * Self::ROWS..((c + 1) * Self::ROWS).min(self.rows());
        // room for the longest cells, so the buffer is never copied to grow
        // (only the pages written are ever touched)
        out.reserve(rows.len() * (self.columns.len() * (LONGEST + 1) + 1));
        for r in rows {
            for (k, col) in self.columns.iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                push_num(out, col[r]);
            }
            out.push('\n');
        }
    }
}

/// The longest text [`push_num`] writes: `-2.2250738585072014e-308`.
const LONGEST: usize = 24;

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

/// Sorted indices as runs: `0, 5–7, 100`.
pub fn ranges(idx: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut k = 0;
    while k < idx.len() {
        let start = idx[k];
        while k + 1 < idx.len() && idx[k + 1] == idx[k] + 1 {
            k += 1;
        }
        out.push(match idx[k] {
            end if end == start => start.to_string(),
            end => format!("{start}–{end}"),
        });
        k += 1;
    }
    out.join(", ")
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
        // two whole chunks and a partial one, so the parallel join is exercised
        let rows = 2 * NumericCsv::ROWS + 1234;
        let a: Vec<f64> = (0..rows).map(|i| i as f64 / 7.0).collect();
        let b: Vec<f64> = (0..rows).map(|i| (i as f64).sqrt() * -1e-9).collect();
        let got = numeric_csv("a,b", &[&a, &b]);
        let csv = NumericCsv {
            header: "a,b",
            columns: &[&a, &b],
        };
        assert_eq!((csv.parts(), csv.part(0).as_str()), (4, "a,b\n"));
        assert_eq!(csv.part(3).lines().count(), 1234);
        // a part appended to a buffer that held another is the part alone
        let mut reused = csv.part(1);
        reused.clear();
        csv.push_part(2, &mut reused);
        assert_eq!(reused, csv.part(2));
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
    fn ties_take_the_standard_formatter() {
        // 2^-26 = 1.490116119384765625e-8 (19 digits) cannot tie; 2^-25
        // (18 digits) and every quarter or integer might
        assert!(tie_is_impossible(2f64.powi(-26)) && tie_is_impossible(0.1));
        assert!(tie_is_impossible(5e-324) && tie_is_impossible(-0.0123));
        assert!(!tie_is_impossible(2f64.powi(-25)) && !tie_is_impossible(0.5));
        assert!(!tie_is_impossible(1e300) && !tie_is_impossible(-3.0));
        // an exact tie between two 17-digit texts: zmij rounds it to even
        let tie = 1_658_206_780_088_562.0 + 0.25; // exact: f64 steps are 1/4 here
        assert!(!tie_is_impossible(tie));
        assert_eq!(zmij::Buffer::new().format(tie), "1658206780088562.2");
        // the longest texts fit the room a part reserves per cell
        assert_eq!(num(-2.2250738585072014e-308).len(), LONGEST);
        assert_eq!(num(-1.2345678901234567e-5).len(), LONGEST);
        assert_eq!(num(tie), "1658206780088562.3");
        assert_eq!(num(tie), num_plain(tie));
        // sample times and measured-looking values take zmij, with Rust's digits
        let mut buf = String::new();
        for i in 0..100_000 {
            for v in [i as f64 / 2000.0, (i as f64 * 0.37).sin() * 1e-3] {
                buf.clear();
                push_num(&mut buf, v);
                assert_eq!(buf, num_plain(v), "{v:e}");
            }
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
