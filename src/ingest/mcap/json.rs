//! A reader for the two JSON messages of the spinelab profile, one pass over
//! the bytes.
//!
//! Written by hand because a block is ~95 % numbers: serde_json first
//! validates every byte of a sample array (to find where a raw value ends)
//! and the number scanner then reads it again, and a marker frame through
//! serde allocates a `String` per marker per frame. Here the sample arrays
//! are read once, number by number, where they stand (short decimals by the
//! CSV readers' scanner, the rest by fast-float2: the value
//! `str::parse::<f64>` gives either way), and every other value of the object (strings,
//! the channel list, units) is located with a small skipper and handed to
//! serde_json as its own slice, so escapes and types are serde's. Keys may
//! come in any order; unknown keys are skipped, as serde does.

use std::borrow::Cow;
use std::ops::Range;

/// Whether `c` ends a scalar token: a delimiter or white space.
fn ends_token(c: u8) -> bool {
    matches!(c, b',' | b']' | b'}' | b' ' | b'\n' | b'\r' | b'\t')
}

/// A position in one message.
struct Cursor<'a> {
    b: &'a [u8],
    i: usize,
}

type Parsed<T> = Result<T, String>;

impl<'a> Cursor<'a> {
    fn ws(&mut self) {
        while let Some(b' ' | b'\n' | b'\r' | b'\t') = self.b.get(self.i) {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.b.get(self.i).copied()
    }

    fn expect(&mut self, c: u8) -> Parsed<()> {
        match self.peek() {
            Some(x) if x == c => {
                self.i += 1;
                Ok(())
            }
            Some(x) => Err(format!(
                "expected `{}` at byte {}, found `{}`",
                c as char, self.i, x as char
            )),
            None => Err(format!(
                "expected `{}` at byte {}, found the end",
                c as char, self.i
            )),
        }
    }

    /// The byte range of the string starting here, quotes included.
    fn string_range(&mut self) -> Parsed<Range<usize>> {
        self.expect(b'"')?;
        let start = self.i - 1;
        while let Some(&c) = self.b.get(self.i) {
            self.i += 1;
            match c {
                b'"' => return Ok(start..self.i),
                b'\\' => self.i += 1,
                _ => {}
            }
        }
        Err(format!("a string from byte {start} is not closed"))
    }

    /// A key: borrowed when it has no escapes, else decoded by serde_json.
    fn key(&mut self) -> Parsed<Cow<'a, str>> {
        let r = self.string_range()?;
        let inner = &self.b[r.start + 1..r.end - 1];
        if !inner.contains(&b'\\')
            && let Ok(s) = std::str::from_utf8(inner)
        {
            return Ok(s.into());
        }
        serde_json::from_slice::<String>(&self.b[r])
            .map(Into::into)
            .map_err(|e| e.to_string())
    }

    /// Skip one value of any kind (brackets matched, strings whole); its
    /// byte range.
    fn skip_value(&mut self) -> Parsed<Range<usize>> {
        self.ws();
        let start = self.i;
        match self.b.get(self.i) {
            None => return Err(format!("a value is missing at byte {start}")),
            Some(b'"') => _ = self.string_range()?,
            Some(b'[' | b'{') => {
                let mut open: Vec<u8> = Vec::new();
                loop {
                    match self.b.get(self.i) {
                        None => return Err(format!("a value from byte {start} is not closed")),
                        Some(b'"') => {
                            self.string_range()?;
                            continue;
                        }
                        Some(b'[') => open.push(b']'),
                        Some(b'{') => open.push(b'}'),
                        Some(&c @ (b']' | b'}')) => {
                            if open.pop() != Some(c) {
                                return Err(format!(
                                    "`{}` at byte {} closes nothing",
                                    c as char, self.i
                                ));
                            }
                            if open.is_empty() {
                                self.i += 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                    self.i += 1;
                }
            }
            Some(_) => {
                self.token();
                if self.i == start {
                    return Err(format!("a value is missing at byte {start}"));
                }
            }
        }
        Ok(start..self.i)
    }

    /// Move past a scalar token (up to a delimiter or white space).
    fn token(&mut self) {
        while self.b.get(self.i).is_some_and(|&c| !ends_token(c)) {
            self.i += 1;
        }
    }

    /// The next value, decoded by serde_json from its own bytes.
    fn value<T: serde::de::DeserializeOwned>(&mut self, key: &str) -> Parsed<T> {
        let r = self.skip_value()?;
        serde_json::from_slice(&self.b[r]).map_err(|e| format!("`{key}`: {e}"))
    }

    /// One number, parsed where it stands (fast-float2: correctly rounded,
    /// the value `str::parse::<f64>` gives); a non-finite value, a leading
    /// `+` or anything but a delimiter after it is an error.
    fn number(&mut self) -> Parsed<f64> {
        self.ws();
        let start = self.i;
        // most samples are short decimals followed by a comma
        if let Some((v, end)) = crate::ingest::number::short_cell(self.b, start, b',') {
            self.i = end;
            return Ok(v);
        }
        let rest = &self.b[start..];
        if let Ok((v, n)) = fast_float2::parse_partial::<f64, _>(rest) {
            let delimited = rest.get(n).is_none_or(|&c| ends_token(c));
            if v.is_finite() && rest[0] != b'+' && delimited {
                self.i += n;
                return Ok(v);
            }
        }
        self.token();
        let token = &self.b[start..self.i];
        Err(format!(
            "`{}` at byte {start} is not a number",
            crate::format::echo(&String::from_utf8_lossy(token))
        ))
    }

    /// `open item, item, ... close` (or `open close`), `item` reading each.
    fn sequence(
        &mut self,
        open: u8,
        close: u8,
        mut item: impl FnMut(&mut Self) -> Parsed<()>,
    ) -> Parsed<()> {
        self.expect(open)?;
        if self.peek() == Some(close) {
            self.i += 1;
            return Ok(());
        }
        loop {
            item(self)?;
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(c) if c == close => {
                    self.i += 1;
                    return Ok(());
                }
                _ => {
                    return Err(format!(
                        "expected `,` or `{}` at byte {}",
                        close as char, self.i
                    ));
                }
            }
        }
    }

    /// `[n, n, ...]` into `out`.
    fn numbers(&mut self, out: &mut Vec<f64>) -> Parsed<()> {
        self.sequence(b'[', b']', |c| {
            out.push(c.number()?);
            Ok(())
        })
    }

    /// `[[...], [...]]`: one vector per inner array.
    fn arrays(&mut self) -> Parsed<Vec<Vec<f64>>> {
        let mut out: Vec<Vec<f64>> = Vec::new();
        self.sequence(b'[', b']', |c| {
            let mut v = Vec::with_capacity(out.first().map_or(0, Vec::len));
            c.numbers(&mut v)?;
            out.push(v);
            Ok(())
        })?;
        Ok(out)
    }

    /// Each `"key": value` of an object, `f` reading the value (the key
    /// borrowed from the message unless it has escapes).
    fn object(&mut self, mut f: impl FnMut(&mut Self, Cow<'a, str>) -> Parsed<()>) -> Parsed<()> {
        self.sequence(b'{', b'}', |c| {
            let key = c.key()?;
            c.expect(b':')?;
            f(c, key)
        })
    }

    /// `[x, y, z]`: exactly three numbers, without a vector of them; the
    /// count in the error when there are more or fewer.
    fn triple(&mut self, name: &str) -> Parsed<[f64; 3]> {
        let (mut p, mut n) = ([0.0; 3], 0usize);
        self.sequence(b'[', b']', |c| {
            let v = c.number()?;
            if let Some(slot) = p.get_mut(n) {
                *slot = v;
            }
            n += 1;
            Ok(())
        })?;
        if n != 3 {
            return Err(format!("marker `{name}`: {n} coordinates, expected 3"));
        }
        Ok(p)
    }

    /// Nothing but white space may follow the message.
    fn end(&mut self) -> Parsed<()> {
        match self.peek() {
            None => Ok(()),
            Some(_) => Err(format!("trailing bytes from byte {}", self.i)),
        }
    }
}

/// The fields of an EMG block.
#[derive(Debug, Default, PartialEq)]
pub(super) struct RawBlock {
    pub t0_ns: u64,
    pub rate_hz: f64,
    pub unit: String,
    pub channels: Vec<String>,
    pub units: Option<Vec<String>>,
    pub file_units: Option<Vec<String>>,
    pub descriptions: Option<Vec<String>>,
    pub samples: Vec<Vec<f64>>,
}

/// Parse an EMG block; an error names the first problem (and a missing
/// field as serde would: ``missing field `t0_ns` ``).
pub(super) fn emg_block(b: &[u8]) -> Parsed<RawBlock> {
    let mut c = Cursor { b, i: 0 };
    let mut out = RawBlock::default();
    let mut seen = [false; 5];
    c.object(|c, key| {
        let key = &*key;
        match key {
            "t0_ns" => (out.t0_ns, seen[0]) = (c.value(key)?, true),
            "rate_hz" => (out.rate_hz, seen[1]) = (c.value(key)?, true),
            "unit" => (out.unit, seen[2]) = (c.value(key)?, true),
            "channels" => (out.channels, seen[3]) = (c.value(key)?, true),
            "samples" => (out.samples, seen[4]) = (c.arrays()?, true),
            "units" => out.units = c.value(key)?,
            "file_units" => out.file_units = c.value(key)?,
            "descriptions" => out.descriptions = c.value(key)?,
            _ => _ = c.skip_value()?,
        }
        Ok(())
    })?;
    c.end()?;
    let names = ["t0_ns", "rate_hz", "unit", "channels", "samples"];
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(format!("missing field `{}`", names[k]));
    }
    Ok(out)
}

/// An EMG block's `t0_ns` alone: the keys before it are stepped over (the
/// writer puts it first), the rest of the message is not read.
pub(super) fn emg_t0(b: &[u8]) -> Parsed<u64> {
    let mut c = Cursor { b, i: 0 };
    c.expect(b'{')?;
    loop {
        let key = c.key()?;
        c.expect(b':')?;
        if key == "t0_ns" {
            return c.value(&key);
        }
        c.skip_value()?;
        if c.peek() != Some(b',') {
            return Err("missing field `t0_ns`".into());
        }
        c.i += 1;
    }
}

/// The fields of a marker frame: frame number, unit, and each marker's
/// position (`None` for `null`) in the message's order.
#[derive(Debug, Default, PartialEq)]
pub(super) struct RawFrame<'a> {
    pub frame: i64,
    pub unit: String,
    /// Names borrowed from the message (unless escaped).
    pub markers: Vec<(Cow<'a, str>, Option<[f64; 3]>)>,
}

/// Parse a marker frame.
pub(super) fn marker_frame(b: &[u8]) -> Parsed<RawFrame<'_>> {
    let mut c = Cursor { b, i: 0 };
    let mut out = RawFrame::default();
    let mut seen = [false; 3];
    c.object(|c, key| {
        let key = &*key;
        match key {
            "frame" => (out.frame, seen[0]) = (c.value(key)?, true),
            "unit" => (out.unit, seen[1]) = (c.value(key)?, true),
            "markers" => {
                seen[2] = true;
                c.object(|c, name| {
                    let p = if c.peek() == Some(b'n') {
                        let r = c.skip_value()?;
                        if &c.b[r] != b"null" {
                            return Err(format!("marker `{name}`: expected [x, y, z] or null"));
                        }
                        None
                    } else {
                        Some(c.triple(&name)?)
                    };
                    out.markers.push((name, p));
                    Ok(())
                })?;
            }
            _ => _ = c.skip_value()?,
        }
        Ok(())
    })?;
    c.end()?;
    let names = ["frame", "unit", "markers"];
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(format!("missing field `{}`", names[k]));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_block_as_serde_writes_it() {
        let v = serde_json::json!({"t0_ns": 17u64, "rate_hz": 2000.0, "unit": "V",
            "channels": ["A \"x\"", "B"], "descriptions": ["d\u{e9}", ""],
            "extra": {"nested": [1, [2, {"k": "]"}]]}, "samples": [[1.5, -2e-7], [0.1, 3]]});
        let b = emg_block(&serde_json::to_vec_pretty(&v).unwrap()).unwrap();
        assert_eq!((b.t0_ns, b.rate_hz, b.unit.as_str()), (17, 2000.0, "V"));
        assert_eq!(b.channels, ["A \"x\"", "B"]);
        assert_eq!(b.descriptions.unwrap(), ["d\u{e9}", ""]);
        assert_eq!(b.units, None);
        assert_eq!(b.samples, [vec![1.5, -2e-7], vec![0.1, 3.0]]);
    }

    #[test]
    fn the_block_start_alone_wherever_it_stands() {
        // first (as the writer puts it), after nested values, last; missing
        let first = br#"{"t0_ns": 5, "samples": [[1]]}"#;
        let after =
            br#"{"extra": {"a": [1, "}"]}, "samples": [[1, 2]], "t0_ns" : 1700000000000000000}"#;
        assert_eq!(emg_t0(first), Ok(5));
        assert_eq!(emg_t0(after), Ok(1_700_000_000_000_000_000));
        let whole = br#"{"rate_hz": 2000.0, "unit": "V", "channels": ["A"], "samples": [[0.5]], "t0_ns": 42}"#;
        assert_eq!(emg_t0(whole), Ok(emg_block(whole).unwrap().t0_ns));
        assert!(emg_t0(br#"{"rate_hz": 2000}"#).is_err());
        assert!(emg_t0(br#"{"t0_ns": "x"}"#).is_err());
        assert!(emg_t0(b"").is_err());
    }

    #[test]
    fn a_marker_frame_with_gaps() {
        let f = marker_frame(
            br#"{"markers": {"T\u0031": [1, 2, 3], "S1": null}, "unit": "mm", "frame": 4}"#,
        )
        .unwrap();
        assert_eq!((f.frame, f.unit.as_str()), (4, "mm"));
        assert_eq!(
            f.markers,
            [
                (Cow::from("T1"), Some([1.0, 2.0, 3.0])),
                (Cow::from("S1"), None)
            ]
        );
        // the escaped name decoded, the plain one borrowed from the message
        assert!(matches!(f.markers[0].0, Cow::Owned(_)));
        assert!(matches!(f.markers[1].0, Cow::Borrowed(_)));
        for bad in [
            &br#"{"frame": 1, "unit": "m", "markers": {"A": [1, 2]}}"#[..],
            br#"{"frame": 1, "unit": "m", "markers": {"A": nul}}"#,
            br#"{"frame": 1, "unit": "m"}"#,
            br#"{"frame": 1, "unit": "m", "markers": {}} x"#,
        ] {
            assert!(
                marker_frame(bad).is_err(),
                "{}",
                String::from_utf8_lossy(bad)
            );
        }
        for (p, n) in [("[1, 2]", 2), ("[1, 2, 3, 4]", 4), ("[]", 0)] {
            let text = format!(r#"{{"frame": 1, "unit": "m", "markers": {{"A": {p}}}}}"#);
            let e = marker_frame(text.as_bytes()).unwrap_err();
            assert_eq!(e, format!("marker `A`: {n} coordinates, expected 3"));
        }
    }

    #[test]
    fn every_cut_of_a_block_is_an_error_never_a_panic() {
        let text =
            br#"{"t0_ns":5,"rate_hz":10,"unit":"V","channels":["A"],"samples":[[1,2,-3.5e-3]]}"#;
        assert!(emg_block(text).is_ok());
        for n in 0..text.len() {
            assert!(emg_block(&text[..n]).is_err(), "cut at {n}");
        }
        let no_rate = br#"{"t0_ns":5,"unit":"V","channels":["A"],"samples":[[1]]}"#;
        assert_eq!(emg_block(no_rate).unwrap_err(), "missing field `rate_hz`");
        let bad = br#"{"t0_ns":5,"rate_hz":10,"unit":"V","channels":["A"],"samples":[[1,x]]}"#;
        assert!(emg_block(bad).unwrap_err().contains("`x` at byte"));
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(31),
            cases: 200,
            ..ProptestConfig::default()
        })]
        #[test]
        fn samples_read_back_bit_for_bit(v in proptest::collection::vec(proptest::num::f64::NORMAL | proptest::num::f64::ZERO, 0..40)) {
            let body = serde_json::json!({"t0_ns": 1u64, "rate_hz": 1.0, "unit": "V", "channels": ["A", "B"], "samples": [v, v]});
            let b = emg_block(&serde_json::to_vec(&body).unwrap()).unwrap();
            prop_assert_eq!(b.samples.len(), 2);
            for (x, y) in b.samples[1].iter().zip(&v) {
                prop_assert_eq!(x.to_bits(), y.to_bits());
            }
            prop_assert_eq!(b.samples[0].len(), v.len());
        }
    }
}
