//! Number parsing for data cells, without allocation.
//!
//! Exports write short decimals (`-2.61E-05`, `752.445`). For those, Clinger's fast
//! path is exact: when the decimal significand fits in 2^53 and the power of ten is
//! at most 22, `m * 10^e` (or `m / 10^-e`) is a single correctly rounded IEEE
//! operation on two exactly representable numbers. Everything else (a lossless
//! export's 17-digit values) goes to fast-float2, the standard library's
//! algorithm on bytes, which is correctly rounded too. So the result always
//! equals `str::parse::<f64>`; the fast paths only save time.

/// Exactly representable powers of ten.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parse a trimmed, non-empty cell as `f64`. `decimal_comma` accepts `,` as the
/// decimal separator (files written with `;` as delimiter). Returns `None` when the
/// cell is not a number. The cell's end is known, so what the short-decimal
/// scanner leaves goes straight to [`slow_path`] (the general scanner is for
/// cells whose end is not known yet: [`scan_cell`]).
pub fn parse_f64(cell: &[u8], decimal_comma: bool) -> Option<f64> {
    // a whole cell is a cell that ends at the end of the slice (no delimiter
    // byte 0 occurs in text)
    match short_decimal(cell, 0, 0, decimal_comma) {
        Some((v, end)) if end == cell.len() => Some(v),
        _ => slow_path(cell, decimal_comma),
    }
}

/// Exactly representable powers of ten as integers, for joining digit runs.
const POW10_U64: [u64; 16] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
    10_000_000_000,
    100_000_000_000,
    1_000_000_000_000,
    10_000_000_000_000,
    100_000_000_000_000,
    1_000_000_000_000_000,
];

/// The leading ASCII digits of the 8 bytes `w` (first byte lowest): how many
/// (0..=8) and their value. SWAR: all eight bytes are tested and combined with
/// a few integer operations instead of a loop with a branch per byte.
#[inline(always)]
fn swar_digits(w: u64) -> (usize, u64) {
    const ONES: u64 = 0x0101_0101_0101_0101;
    // digit bytes become 0..=9 with a zero high nibble
    let x = w ^ (0x30 * ONES);
    let lo = x & (0x0F * ONES);
    // a byte is not a digit if its high nibble is set or its low nibble > 9
    let bad = (x & (0xF0 * ONES)) | ((lo + 0x06 * ONES) & (0x10 * ONES));
    // the high bit of each byte that is not zero in `bad`
    let flag = (((bad & (0x7F * ONES)) + 0x7F * ONES) | bad) & (0x80 * ONES);
    let len = if flag == 0 {
        8
    } else {
        (flag.trailing_zeros() / 8) as usize
    };
    if len == 0 {
        return (0, 0);
    }
    // keep the `len` digits as the last ones of an 8-digit number
    let mut v = lo << (8 * (8 - len));
    v = (v.wrapping_mul(10) + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v.wrapping_mul(100) + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
    v = (v.wrapping_mul(10_000) + (v >> 32)) & 0xFFFF_FFFF;
    (len, v)
}

/// Append the run of digits at `line[i..]` to `mant`: returns the new
/// mantissa, the number of digits read and the index after them, or `None`
/// past 19 digits in all (`count` already read), which the caller leaves to the
/// general parser.
#[inline(always)]
fn digit_run(
    line: &[u8],
    mut i: usize,
    mut mant: u64,
    mut count: usize,
) -> Option<(u64, usize, usize)> {
    let start = count;
    loop {
        if let Some(bytes) = line.get(i..i + 8) {
            let w = u64::from_le_bytes(bytes.try_into().expect("8 bytes"));
            let (len, v) = swar_digits(w);
            if count + len > 19 {
                return None;
            }
            mant = mant * POW10_U64[len] + v;
            count += len;
            i += len;
            if len < 8 {
                return Some((mant, count - start, i));
            }
        } else {
            // fewer than 8 bytes left in the line
            while i < line.len() && line[i].is_ascii_digit() {
                if count == 19 {
                    return None;
                }
                mant = mant * 10 + u64::from(line[i] - b'0');
                count += 1;
                i += 1;
            }
            return Some((mant, count - start, i));
        }
    }
}

/// The cell starting at `pos` of `line` when it has the short decimal shape
/// (`[-]D.DDDD[E[-]DD]`, at most 15 digits) and ends at the delimiter `d` or
/// the line's end: `Some((value, end))`, the correctly rounded value; `None`
/// for anything else, which the caller parses its own way (the JSON sample
/// arrays: a number before `]` or white space, or with 16 or more digits).
#[inline]
pub fn short_cell(line: &[u8], pos: usize, d: u8) -> Option<(f64, usize)> {
    short_decimal(line, pos, d, false)
}

/// Parse the cell starting at `pos` of `line` in one pass, stopping at the
/// delimiter `d`: `Some((value, end))` with `end` the index of the delimiter (or
/// the line's end); an empty cell is NaN. `None` when the cell is not a plain
/// decimal of the fast path (more than 19 digits, a power of ten beyond 22, or
/// not a number at all; the caller then takes the general route).
#[inline]
pub fn scan_cell(line: &[u8], pos: usize, d: u8, decimal_comma: bool) -> Option<(f64, usize)> {
    if let Some(r) = short_decimal(line, pos, d, decimal_comma) {
        return Some(r);
    }
    scan_general(line, pos, d, decimal_comma)
}

/// The number cell starting at `pos` of `line`, parsed in place when it is
/// written plainly (no spaces, a decimal point): `Some((value, end))` with
/// `end` the index of the delimiter `d` or the line's end, the value of
/// [`parse_f64`] on the cell. Short decimals take [`short_decimal`], longer
/// ones (a lossless export's 17 digits) fast-float2, which reads as far as
/// the number goes, so the cell is not split off and scanned again. `None`
/// for anything else (an empty cell, spaces, not a number), which the caller
/// splits off and gives to [`parse_f64`].
#[inline]
pub fn scan_plain_cell(line: &[u8], pos: usize, d: u8) -> Option<(f64, usize)> {
    if let Some(r) = short_decimal(line, pos, d, false) {
        return Some(r);
    }
    let (v, n) = fast_float2::parse_partial::<f64, _>(line.get(pos..)?).ok()?;
    let end = pos + n;
    let at_end = line.get(end).is_none_or(|&c| c == d);
    // `inf`/`nan` spelled out are not data values (as in `slow_path`)
    (at_end && v.is_finite()).then_some((v, end))
}

/// The shape nearly every cell of an export has, `[-]D.DDDD[E[-]DD]` with 1-7
/// digits before the point and at most 15 digits in all, parsed with one SWAR
/// digit run per side of the point (none before it for the single digit of E
/// notation: 16 -> 11.5 ns a cell on the benchmark's cells; two after it when
/// the first is all digits, as in `0.000221275`) and few branches
/// (the last cell of a line too: the words are padded with zeros past its
/// end). `None` for anything else (the general scanner then reads the cell
/// from the start), so this only ever saves time: the value is the same
/// correctly rounded `m * 10^e` or `m / 10^-e` as the general scanner's.
#[inline(always)]
fn short_decimal(line: &[u8], pos: usize, d: u8, decimal_comma: bool) -> Option<(f64, usize)> {
    // eight bytes from `at`, zeros (not digits) past the end of the line
    let word = |at: usize| -> Option<u64> {
        if let Some(b) = line.get(at..at + 8) {
            return Some(u64::from_le_bytes(b.try_into().expect("8 bytes")));
        }
        let rest = line.get(at..)?;
        let mut b = [0u8; 8];
        b[..rest.len()].copy_from_slice(rest);
        Some(u64::from_le_bytes(b))
    };
    let first = *line.get(pos)?;
    let neg = first == b'-';
    let i = pos + usize::from(neg);
    let is_point = |c: u8| c == b'.' || (decimal_comma && c == b',');
    // one digit before the point (every cell in E notation) needs no digit run
    let (len1, int) = match line.get(i..i + 2) {
        Some(&[c, p]) if c.is_ascii_digit() && is_point(p) => (1, u64::from(c - b'0')),
        _ => {
            let (len1, int) = swar_digits(word(i)?);
            if len1 == 0 || len1 == 8 || !is_point(*line.get(i + len1)?) {
                return None;
            }
            (len1, int)
        }
    };
    let j = i + len1 + 1;
    let (mut len2, mut frac) = swar_digits(word(j)?);
    if len2 == 8 {
        // a second run: small values in fixed notation, as spinelab's own
        // writers give them (`0.000221275`: nine digits after the point)
        let (more, rest) = swar_digits(word(j + 8)?);
        if more == 8 {
            return None;
        }
        len2 += more;
        frac = frac * POW10_U64[more] + rest;
    }
    if len1 + len2 > 15 {
        return None;
    }
    let mant = int * POW10_U64[len2] + frac;
    let mut k = j + len2;
    let mut exp = 0i32;
    match line.get(k) {
        None => {}
        Some(&c) if c == d => {}
        Some(b'e' | b'E') => {
            k += 1;
            let eneg = line.get(k) == Some(&b'-');
            if eneg || line.get(k) == Some(&b'+') {
                k += 1;
            }
            let start = k;
            while let Some(c) = line.get(k).filter(|c| c.is_ascii_digit()) {
                if k - start == 3 {
                    return None;
                }
                exp = exp * 10 + i32::from(c - b'0');
                k += 1;
            }
            if k == start || line.get(k).is_some_and(|&c| c != d) {
                return None;
            }
            if eneg {
                exp = -exp;
            }
        }
        Some(_) => return None,
    }
    Some((clinger(mant, exp - len2 as i32, neg)?, k))
}

/// `±mant · 10^e` when that is one correctly rounded operation on exact
/// operands (Clinger's fast path: `mant <= 2^53`, `|e| <= 22`), else `None`.
#[inline(always)]
fn clinger(mant: u64, e: i32, neg: bool) -> Option<f64> {
    if mant > (1u64 << 53) {
        return None;
    }
    let m = mant as f64;
    let v = if mant == 0 {
        0.0
    } else if (0..=22).contains(&e) {
        m * POW10[e as usize]
    } else if (-22..0).contains(&e) {
        m / POW10[(-e) as usize]
    } else {
        return None;
    };
    Some(with_sign(v, neg))
}

/// `-v` when `neg`, for `v >= 0`, without a branch: the sign of a data cell is
/// random, and a mispredicted branch per cell cost more than the parse.
#[inline(always)]
fn with_sign(v: f64, neg: bool) -> f64 {
    f64::from_bits(v.to_bits() | (u64::from(neg) << 63))
}

/// The general scanner behind [`scan_cell`].
fn scan_general(line: &[u8], pos: usize, d: u8, decimal_comma: bool) -> Option<(f64, usize)> {
    let n = line.len();
    let mut i = pos;
    if i == n || line[i] == d {
        return Some((f64::NAN, i));
    }
    let neg = line[i] == b'-';
    if neg || line[i] == b'+' {
        i += 1;
    }
    let (mut mant, int_digits, j) = digit_run(line, i, 0, 0)?;
    i = j;
    let mut frac = 0usize;
    if i < n && (line[i] == b'.' || (decimal_comma && line[i] == b',')) {
        i += 1;
        // zeros after the point of `0.000123` are not significant digits
        let mut zeros = 0;
        if mant == 0 {
            while i < n && line[i] == b'0' {
                i += 1;
                zeros += 1;
            }
        }
        let significant = if mant == 0 { 0 } else { int_digits };
        let (m, k, j) = digit_run(line, i, mant, significant)?;
        mant = m;
        frac = zeros + k;
        i = j;
    }
    if int_digits + frac == 0 {
        return None;
    }
    let mut exp: i32 = 0;
    if i < n && (line[i] == b'e' || line[i] == b'E') {
        i += 1;
        let eneg = i < n && line[i] == b'-';
        if i < n && (line[i] == b'-' || line[i] == b'+') {
            i += 1;
        }
        let start = i;
        while i < n && line[i].is_ascii_digit() && i - start < 5 {
            exp = exp * 10 + i32::from(line[i] - b'0');
            i += 1;
        }
        if i == start {
            return None;
        }
        if eneg {
            exp = -exp;
        }
    }
    if i < n && line[i] != d {
        return None;
    }
    Some((clinger(mant, exp - frac as i32, neg)?, i))
}

/// Cells the scanners leave (more than 15 significant digits, as a
/// lossless export's 17-digit values, or a power of ten beyond 22): parsed by
/// fast-float2 straight from the bytes, the algorithm (Eisel-Lemire with a
/// big-number fallback) and the correctly rounded result of `str::parse`
/// without its UTF-8 pass; a decimal comma is swapped for a point first.
fn slow_path(s: &[u8], decimal_comma: bool) -> Option<f64> {
    let comma = || s.iter().position(|&b| b == b',');
    let parsed = match decimal_comma.then(comma).flatten() {
        Some(at) => {
            let mut text = s.to_vec();
            text[at] = b'.';
            fast_float2::parse::<f64, _>(&text)
        }
        _ => fast_float2::parse::<f64, _>(s),
    };
    match parsed {
        // `inf`/`nan` spelled out are not data values in an export.
        Ok(v) if v.is_finite() => Some(v),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn typical_cells() {
        assert_eq!(parse_f64(b"752.445", false), Some(752.445));
        assert_eq!(parse_f64(b"-2.61E-05", false), Some(-2.61e-5));
        assert_eq!(parse_f64(b"0", false), Some(0.0));
        assert_eq!(parse_f64(b"-0.0220516", false), Some(-0.0220516));
        assert_eq!(parse_f64(b"1e3", false), Some(1000.0));
        assert_eq!(parse_f64(b"+5", false), Some(5.0));
        assert_eq!(parse_f64(b".5", false), Some(0.5));
        assert_eq!(parse_f64(b"5.", false), Some(5.0));
        assert_eq!(parse_f64(b"1,5", true), Some(1.5));
        assert_eq!(
            parse_f64(b"1.2345678901234567890123", false),
            Some(1.2345678901234567)
        );
        assert_eq!(parse_f64(b"1e-300", false), Some(1e-300));
    }

    #[test]
    fn non_numbers() {
        for s in [
            &b"abc"[..],
            b"1.2.3",
            b"-",
            b"e5",
            b"1e",
            b"nan",
            b"inf",
            b"1,5",
            b"--1",
        ] {
            assert_eq!(parse_f64(s, false), None, "{:?}", std::str::from_utf8(s));
        }
    }

    #[test]
    fn scan_cell_stops_at_the_delimiter() {
        let line = b"1.5,,-2.61E-05,abc,7";
        assert_eq!(scan_cell(line, 0, b',', false), Some((1.5, 3)));
        let (v, end) = scan_cell(line, 4, b',', false).unwrap();
        assert!(v.is_nan() && end == 4);
        assert_eq!(scan_cell(line, 5, b',', false), Some((-2.61e-5, 14)));
        assert_eq!(scan_cell(line, 15, b',', false), None);
        assert_eq!(scan_cell(line, 19, b',', false), Some((7.0, 20)));
        assert_eq!(scan_cell(b"1,5;2", 0, b';', true), Some((1.5, 3)));
    }

    #[test]
    fn plain_cells_are_read_in_place_and_the_rest_handed_back() {
        // what it reads is what parse_f64 reads of the cell split off; what
        // it leaves (spaces, empty, words, infinities, trailing text, decimal
        // commas) the caller splits off and parses as before
        let read = [
            "0.00012839175462391946",
            "-5.6155629519350826e-05",
            "1.2345678901234567890123",
            "752.445",
            "+5",
            ".5",
            "1.e5",
            "1e-300",
            "4.",
        ];
        let left = [
            "", " 1.5", "1.5 ", "1e400", "inf", "NaN", "1e5x", "0x10", "-", "e5",
        ];
        for cell in read.iter().chain(&left) {
            for (line, pos) in [
                (format!("{cell},0.1,0.2"), 0),
                (format!("0,{cell},7"), 2),
                (format!("0,{cell}"), 2),
            ] {
                let got = scan_plain_cell(line.as_bytes(), pos, b',');
                if read.contains(cell) {
                    let want = parse_f64(cell.as_bytes(), false).map(|v| (v, pos + cell.len()));
                    assert_eq!(got, want, "{line}");
                } else {
                    assert_eq!(got, None, "{line}");
                }
            }
        }
    }

    #[test]
    fn short_decimals_equal_std_parse_wherever_they_are_in_the_line() {
        // the cells the short path takes (16 bytes of line behind them) and
        // the ones it must hand back to the general scanner
        for cell in [
            "5.10381E-4",
            "-8.19100E-5",
            "-650.562",
            "1411.898",
            "0.000",
            "-0.0",
            "1.5e+05",
            "2.5E22",
            "7.25E-300",
            "9.9999999999999E-7",
            "12345678.5",
            "1.2345678901234567",
            "1.5E1234",
            "1.5E",
            "1.5E-",
            "1.5x",
            "-.5",
            "3.",
            "-7.25E-05",
            "0.5E1",
            "4.",
            "0.000221275",
            "-0.0000944216",
            "0.12345678",
            "0.123456789012345",
            "0.1234567890123456",
            "12.1234567890123",
            "12.12345678901234",
            "1.123456789012345E-3",
            "0.0000000000000001",
            "0.00000000000000012",
        ] {
            let want = cell.parse::<f64>().ok().filter(|v| v.is_finite());
            // first in a long line, and last in a line (fewer than 8 bytes left)
            for (line, pos) in [
                (format!("{cell},0.1,0.2,0.3,0.4,0.5"), 0),
                (format!("0,{cell}"), 2),
                (cell.to_string(), 0),
            ] {
                let got = scan_cell(line.as_bytes(), pos, b',', false);
                match (got, want) {
                    (Some((v, end)), Some(w)) => {
                        assert_eq!(v.to_bits(), w.to_bits(), "{line}");
                        assert_eq!(end, pos + cell.len(), "{line}");
                    }
                    (None, _) => assert!(
                        want.is_none() || parse_f64(cell.as_bytes(), false) == want,
                        "{line}"
                    ),
                    (Some(v), None) => panic!("{line} read as {v:?}"),
                }
            }
        }
    }

    #[test]
    fn swar_digit_runs() {
        let w = |s: &[u8; 8]| u64::from_le_bytes(*s);
        assert_eq!(swar_digits(w(b"12345678")), (8, 12_345_678));
        assert_eq!(swar_digits(w(b"00000009")), (8, 9));
        assert_eq!(swar_digits(w(b"1.234567")), (1, 1));
        assert_eq!(swar_digits(w(b"234567E-")), (6, 234_567));
        assert_eq!(swar_digits(w(b"E-05,1.2")), (0, 0));
        // the bytes next to '0' and '9', and bytes with the high bit set
        assert_eq!(swar_digits(w(b"9/:0\xff123")), (1, 9));
        assert_eq!(swar_digits(w(b"09\x80\x001234")), (2, 9));
        assert_eq!(swar_digits(w(b"99999999")), (8, 99_999_999));
    }

    #[test]
    fn the_slow_path_reads_what_std_reads() {
        let cells = [
            "1e",
            "e5",
            "1.e5",
            ".e5",
            "+.5",
            "-.5",
            "1e+5",
            "1E-5",
            " 1",
            "1 ",
            "0x10",
            "1_0",
            "inf",
            "-inf",
            "NaN",
            "infinity",
            "1e400",
            "1e-400",
            "00012",
            "1.5e0005",
            "--1",
            "+-1",
            "1.5.",
            "1e5.",
            "4.9406564584124654e-324",
            "2.2250738585072011e-308",
            "9007199254740993",
            "0.30000000000000004441",
            "1.7976931348623157e308",
            "-0.000123456789012345678",
            "123456789012345678901234567890e-40",
            "",
        ];
        for c in cells {
            let want = c.parse::<f64>().ok().filter(|v| v.is_finite());
            assert_eq!(slow_path(c.as_bytes(), false), want, "{c:?}");
            assert_eq!(parse_f64(c.as_bytes(), false), want, "{c:?}");
        }
        assert_eq!(slow_path(b"-1,25000000000000000001", true), Some(-1.25));
        assert_eq!(slow_path(b"1,2,5", true), None);
        assert_eq!(slow_path(b"1,25", false), None);
    }

    proptest! {
        /// Cells of 1 to 22 digits, with leading zeros, a point anywhere, an
        /// exponent, in the middle of a line: every value the fast path gives
        /// equals `str::parse`, and it gives one whenever the digits fit.
        #[test]
        fn scan_cell_equals_std_parse_on_digit_strings(
            digits in "[0-9]{1,22}",
            point in 0usize..23,
            exp in proptest::option::of(-25i32..25),
            neg in any::<bool>(),
            tail in "[0-9,]{0,12}",
        ) {
            let p = point.min(digits.len());
            let mut cell = format!("{}{}", if neg { "-" } else { "" }, &digits[..p]);
            if p < digits.len() || p == 0 {
                cell.push('.');
                cell.push_str(&digits[p..]);
            }
            if let Some(e) = exp {
                cell.push_str(&format!("E{e}"));
            }
            let line = format!("7,{cell},{tail}");
            let want: f64 = cell.parse().unwrap();
            let got = scan_cell(line.as_bytes(), 2, b',', false);
            if let Some((v, end)) = got {
                prop_assert_eq!(v, want, "{}", cell);
                prop_assert_eq!(end, 2 + cell.len());
            }
            let e = exp.unwrap_or(0) - (digits.len() - p) as i32;
            let mant: u128 = digits.parse().unwrap();
            if digits.len() <= 15 && (-22..=22).contains(&e) && mant <= 1 << 53 {
                prop_assert!(got.is_some(), "fast path refused {}", cell);
            }
            prop_assert_eq!(parse_f64(cell.as_bytes(), false), Some(want));
        }

        #[test]
        fn scan_cell_equals_parse(v in proptest::num::f64::NORMAL, prec in 1usize..12) {
            let text = format!("{v:.prec$e},x");
            let want: f64 = text[..text.len() - 2].parse().unwrap();
            if let Some((got, end)) = scan_cell(text.as_bytes(), 0, b',', false) {
                prop_assert_eq!(got, want);
                prop_assert_eq!(end, text.len() - 2);
            }
        }

        #[test]
        fn equals_std_parse(v in proptest::num::f64::NORMAL, prec in 1usize..17) {
            for text in [format!("{v:.prec$e}"), format!("{v}"), format!("{:.6}", v / 1e300)] {
                let want: f64 = text.parse().unwrap();
                prop_assert_eq!(parse_f64(text.as_bytes(), false), Some(want), "{}", text);
            }
        }

        #[test]
        fn plain_cells_in_a_line_equal_std_parse(v in proptest::num::f64::NORMAL, prec in 1usize..17) {
            for text in [format!("{v:.prec$e}"), format!("{v}"), format!("{v:?}")] {
                let want: f64 = text.parse().unwrap();
                let line = format!("0.5,{text},-1");
                let got = scan_plain_cell(line.as_bytes(), 4, b',');
                prop_assert_eq!(got, Some((want, 4 + text.len())), "{}", text);
            }
        }

        /// Fixed notation with up to 16 digits after the point, where the
        /// second digit run is needed, in a line and last in it.
        #[test]
        fn long_fractions_equal_std_parse(v in -1e3f64..1e3, prec in 6usize..17) {
            let text = format!("{v:.prec$}");
            let want: f64 = text.parse().unwrap();
            // the short scanner takes at most 15 digits; beyond, the value
            // is std's or the cell is handed back
            let digits = text.bytes().filter(u8::is_ascii_digit).count();
            for (line, pos) in [(format!("{text},0.5"), 0), (format!("7,{text}"), 2)] {
                let got = short_cell(line.as_bytes(), pos, b',');
                let read = Some((want, pos + text.len()));
                if digits <= 15 {
                    prop_assert_eq!(got, read, "{}", line);
                } else {
                    prop_assert!(got.is_none(), "{}", line);
                }
                let any = scan_cell(line.as_bytes(), pos, b',', false);
                prop_assert!(any.is_none() || any == read, "{}", line);
            }
        }

        #[test]
        fn short_decimals_equal_std_parse(m in -99_999_999i64..99_999_999, e in -30i32..30) {
            let text = format!("{m}e{e}");
            let want: f64 = text.parse().unwrap();
            prop_assert_eq!(parse_f64(text.as_bytes(), false), Some(want));
        }
    }
}
