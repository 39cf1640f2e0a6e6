//! The bytes of a C3D file: numbers in the file's processor encoding, and the
//! parameter section (groups and parameters, with their types and dimensions).
//!
//! Encodings, from the processor byte of the parameter section's header:
//! 84 Intel (little-endian integers, IEEE floats), 85 DEC (little-endian
//! integers, VAX F floats: the two 16-bit words of an IEEE float swapped, the
//! value 4 times smaller, exponent 0 = zero), 86 MIPS/SGI (big-endian integers
//! and IEEE floats).

use std::collections::BTreeMap;

/// Where a C3D file could not be read, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// Byte offset from the start of the file.
    pub offset: u64,
    /// What was expected there.
    pub message: String,
}

pub(crate) fn fault(offset: usize, message: impl Into<String>) -> Fault {
    Fault {
        offset: offset as u64,
        message: message.into(),
    }
}

/// Number encoding of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Processor type 84.
    Intel,
    /// Processor type 85.
    Dec,
    /// Processor type 86.
    Mips,
}

impl Encoding {
    /// From the processor byte.
    pub fn from_processor(byte: u8) -> Option<Encoding> {
        match byte {
            84 => Some(Encoding::Intel),
            85 => Some(Encoding::Dec),
            86 => Some(Encoding::Mips),
            _ => None,
        }
    }

    /// The name used in `inspect` and messages.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Intel => "Intel",
            Encoding::Dec => "DEC",
            Encoding::Mips => "MIPS",
        }
    }
}

/// The file's bytes with their encoding; every read is bounds-checked.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bytes<'a> {
    pub data: &'a [u8],
    pub enc: Encoding,
}

impl<'a> Bytes<'a> {
    pub fn slice(&self, at: usize, len: usize, what: &str) -> Result<&'a [u8], Fault> {
        at.checked_add(len)
            .and_then(|end| self.data.get(at..end))
            .ok_or_else(|| {
                fault(
                    at.min(self.data.len()),
                    format!(
                        "{what} needs {len} bytes from byte {at}, beyond the end of the file ({} bytes)",
                        self.data.len()
                    ),
                )
            })
    }

    pub fn u8(&self, at: usize, what: &str) -> Result<u8, Fault> {
        Ok(self.slice(at, 1, what)?[0])
    }

    pub fn i8(&self, at: usize, what: &str) -> Result<i8, Fault> {
        Ok(self.u8(at, what)? as i8)
    }

    pub fn u16(&self, at: usize, what: &str) -> Result<u16, Fault> {
        let b: [u8; 2] = self.slice(at, 2, what)?.try_into().expect("2 bytes");
        Ok(self.u16_of(b))
    }

    pub fn i16(&self, at: usize, what: &str) -> Result<i16, Fault> {
        Ok(self.u16(at, what)? as i16)
    }

    pub fn f32(&self, at: usize, what: &str) -> Result<f64, Fault> {
        let b: [u8; 4] = self.slice(at, 4, what)?.try_into().expect("4 bytes");
        Ok(self.f32_of(b))
    }

    #[inline]
    pub fn u16_of(&self, b: [u8; 2]) -> u16 {
        match self.enc {
            Encoding::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }

    #[inline]
    pub fn f32_of(&self, b: [u8; 4]) -> f64 {
        match self.enc {
            Encoding::Intel => f32::from_le_bytes(b) as f64,
            Encoding::Mips => f32::from_be_bytes(b) as f64,
            Encoding::Dec => vax_f(b),
        }
    }
}

/// A VAX F float as stored by DEC processors: word 0 (little-endian) holds the
/// sign, the 8-bit exponent (excess 128) and the top 7 fraction bits, word 1
/// the low 16; the value is 0.1f × 2^(e − 128) with a hidden leading 1, and an
/// exponent of 0 is zero. Computed exactly in f64.
fn vax_f(b: [u8; 4]) -> f64 {
    let hi = u16::from_le_bytes([b[0], b[1]]) as u32;
    let lo = u16::from_le_bytes([b[2], b[3]]) as u32;
    let bits = (hi << 16) | lo;
    let exp = ((bits >> 23) & 0xff) as i32;
    if exp == 0 {
        return 0.0;
    }
    let frac = (bits & 0x7f_ffff) as f64 / (1u32 << 23) as f64;
    let v = (1.0 + frac) * 2f64.powi(exp - 129);
    if bits >> 31 == 1 { -v } else { v }
}

/// One parameter: its type (-1 char, 1 byte, 2 int16, 4 float), dimensions
/// and data bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// C3D type code.
    pub kind: i8,
    /// Dimensions, first varying fastest.
    pub dims: Vec<usize>,
    /// Offset of the data in the file.
    pub offset: usize,
    /// Length of the data in bytes.
    pub len: usize,
}

/// The parameter section: `(GROUP, NAME)` in upper case -> parameter.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Params {
    pub(crate) map: BTreeMap<(String, String), Param>,
}

/// Parse the parameter section that starts at `start` (its 4-byte header
/// included) and spans `blocks` 512-byte blocks. Items are followed by their
/// `next` offsets; the section ends at a zero offset, a zero name length, or
/// the end of its blocks. A parameter's data may run past the blocks (some
/// writers do that) but not past the file.
pub(crate) fn parse_params(b: &Bytes, start: usize, blocks: usize) -> Result<Params, Fault> {
    let end = start + 512 * blocks.max(1);
    let mut groups: BTreeMap<i8, String> = BTreeMap::new();
    let mut pending: Vec<(i8, String, Param)> = Vec::new();
    let mut pos = start + 4;
    while pos + 2 <= end.min(b.data.len()) {
        let name_len = b.i8(pos, "a parameter's name length")?;
        if name_len == 0 {
            break;
        }
        let id = b.i8(pos + 1, "a parameter's group id")?;
        let n = name_len.unsigned_abs() as usize;
        let raw = b.slice(pos + 2, n, "a parameter name")?;
        let name = text(raw).trim().to_ascii_uppercase();
        let next_at = pos + 2 + n;
        let next = b.i16(next_at, "the offset to the next parameter")?;
        if id < 0 {
            groups.insert(-id, name);
        } else if id > 0 {
            let kind = b.i8(next_at + 2, "a parameter's type")?;
            if !matches!(kind, -1 | 1 | 2 | 4) {
                return Err(fault(
                    next_at + 2,
                    format!("parameter `{name}` has type {kind} (expected -1, 1, 2 or 4)"),
                ));
            }
            let ndims = b.u8(next_at + 3, "a parameter's dimension count")? as usize;
            let dims: Vec<usize> = b
                .slice(next_at + 4, ndims, "a parameter's dimensions")?
                .iter()
                .map(|&d| d as usize)
                .collect();
            let offset = next_at + 4 + ndims;
            let len = dims
                .iter()
                .try_fold(kind.unsigned_abs() as usize, |n, &d| n.checked_mul(d))
                .filter(|&n| n <= b.data.len())
                .ok_or_else(|| {
                    fault(
                        next_at + 4,
                        format!("parameter `{name}` has dimensions {dims:?}, more data than the file holds"),
                    )
                })?;
            b.slice(offset, len, &format!("the data of parameter `{name}`"))?;
            pending.push((
                id,
                name,
                Param {
                    kind,
                    dims,
                    offset,
                    len,
                },
            ));
        }
        if next == 0 {
            break;
        }
        if next < 0 {
            return Err(fault(
                next_at,
                format!("the offset to the next parameter is negative ({next})"),
            ));
        }
        pos = next_at + next as usize;
    }
    let mut map = BTreeMap::new();
    for (id, name, p) in pending {
        // a parameter whose group is not defined is kept under `#id`
        let group = groups.get(&id).cloned().unwrap_or_else(|| format!("#{id}"));
        map.entry((group, name)).or_insert(p);
    }
    Ok(Params { map })
}

/// ASCII/UTF-8 text, else Latin-1 (C3D predates UTF-8: a `²` is one byte).
pub(crate) fn text(raw: &[u8]) -> String {
    match std::str::from_utf8(raw) {
        Ok(s) => s.to_string(),
        Err(_) => raw.iter().map(|&c| c as char).collect(),
    }
}

impl Params {
    /// The parameter, if present.
    pub fn get(&self, group: &str, name: &str) -> Option<&Param> {
        self.map.get(&(group.to_string(), name.to_string()))
    }

    /// Its values as numbers, whatever the stored type (bytes as unsigned).
    pub(crate) fn numbers(&self, b: &Bytes, group: &str, name: &str) -> Option<Vec<f64>> {
        let p = self.get(group, name)?;
        let data = &b.data[p.offset..p.offset + p.len];
        Some(match p.kind {
            1 => data.iter().map(|&v| v as f64).collect(),
            2 => data
                .chunks_exact(2)
                .map(|c| b.u16_of([c[0], c[1]]) as i16 as f64)
                .collect(),
            4 => data
                .chunks_exact(4)
                .map(|c| b.f32_of([c[0], c[1], c[2], c[3]]))
                .collect(),
            _ => return None,
        })
    }

    /// The first value as a number.
    pub(crate) fn number(&self, b: &Bytes, group: &str, name: &str) -> Option<f64> {
        self.numbers(b, group, name)?.first().copied()
    }

    /// Its values as strings: a char array's first dimension is the length of
    /// each string (trailing blanks and NULs removed).
    pub(crate) fn strings(&self, b: &Bytes, group: &str, name: &str) -> Option<Vec<String>> {
        let p = self.get(group, name)?;
        if p.kind != -1 {
            return None;
        }
        let data = &b.data[p.offset..p.offset + p.len];
        let width = p.dims.first().copied().unwrap_or(data.len()).max(1);
        if p.dims.is_empty() {
            return Some(vec![clean(data)]);
        }
        Some(data.chunks(width).map(clean).collect())
    }

    /// `GROUP:NAME`, `NAME2`, `NAME3`, ... concatenated as strings (label
    /// lists longer than 255 entries continue in numbered parameters).
    pub(crate) fn string_list(&self, b: &Bytes, group: &str, name: &str) -> Vec<String> {
        self.continued(group, name, |n| self.strings(b, group, n))
            .unwrap_or_default()
    }

    /// The same continuation as numbers; `None` without `GROUP:NAME`.
    pub(crate) fn number_list(&self, b: &Bytes, group: &str, name: &str) -> Option<Vec<f64>> {
        self.continued(group, name, |n| self.numbers(b, group, n))
    }

    /// `read(NAME)` followed by `read(NAME2)`, `read(NAME3)`, ... while they exist.
    fn continued<T>(
        &self,
        group: &str,
        name: &str,
        read: impl Fn(&str) -> Option<Vec<T>>,
    ) -> Option<Vec<T>> {
        self.get(group, name)?;
        let mut out = read(name).unwrap_or_default();
        for k in 2.. {
            match read(&format!("{name}{k}")) {
                Some(more) => out.extend(more),
                None => break,
            }
        }
        Some(out)
    }
}

fn clean(raw: &[u8]) -> String {
    text(raw)
        .trim_end_matches([' ', '\0'])
        .trim_start()
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vax_floats_are_ieee_with_swapped_words_over_four() {
        for v in [1.0f32, -2.5, 0.1, 1234.5678, -1e-3, 3.0e8] {
            let le = (v * 4.0).to_le_bytes();
            let dec = [le[2], le[3], le[0], le[1]];
            assert_eq!(vax_f(dec), v as f64, "{v}");
        }
        assert_eq!(vax_f([0, 0, 0, 0]), 0.0);
        // exponent 255 is an ordinary number in VAX F (2^126 × 1.5)
        let bits: u32 = (255 << 23) | (1 << 22);
        let w = [(bits >> 16) as u16, bits as u16];
        let b = [w[0] as u8, (w[0] >> 8) as u8, w[1] as u8, (w[1] >> 8) as u8];
        assert_eq!(vax_f(b), 1.5 * 2f64.powi(126));
    }

    #[test]
    fn latin1_text_is_read_as_latin1() {
        assert_eq!(text(b"mm/s\xb2"), "mm/s²");
        assert_eq!(text("µV".as_bytes()), "µV");
    }
}
