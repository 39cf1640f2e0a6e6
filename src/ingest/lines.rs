//! Line and cell scanning shared by the CSV readers: one reusable line buffer, cells
//! as byte slices, nothing allocated per cell.

use std::io::BufRead;

/// Reads a file line by line into one reused buffer, counting lines from 1 and
/// dropping the line end (`\n` or `\r\n`).
#[derive(Debug)]
pub struct LineReader<R> {
    inner: R,
    buf: Vec<u8>,
    line_no: usize,
}

/// One line of a file.
#[derive(Debug, Clone, Copy)]
pub struct Line<'a> {
    /// The bytes, without the line end.
    pub text: &'a [u8],
    /// 1-based line number.
    pub no: usize,
    /// False for a last line that ends without a line end (a truncated file).
    pub has_newline: bool,
}

impl<R: BufRead> LineReader<R> {
    /// Wrap a buffered reader.
    pub fn new(inner: R) -> Self {
        LineReader {
            inner,
            buf: Vec::with_capacity(4096),
            line_no: 0,
        }
    }

    /// The next line, or `None` at end of file.
    pub fn next_line(&mut self) -> std::io::Result<Option<Line<'_>>> {
        self.buf.clear();
        let n = self.inner.read_until(b'\n', &mut self.buf)?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        let has_newline = self.buf.last() == Some(&b'\n');
        let mut end = self.buf.len();
        if end > 0 && self.buf[end - 1] == b'\n' {
            end -= 1;
        }
        if end > 0 && self.buf[end - 1] == b'\r' {
            end -= 1;
        }
        let start = if self.line_no == 1 && self.buf.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3.min(end)
        } else {
            0
        };
        Ok(Some(Line {
            text: &self.buf[start..end],
            no: self.line_no,
            has_newline,
        }))
    }

    /// Append the next line (without its line end) to `dst`; returns its line
    /// number, whether it had a line end and the bytes it took in the file
    /// (line end included), or `None` at the end of the file.
    pub fn append_line(
        &mut self,
        dst: &mut Vec<u8>,
    ) -> std::io::Result<Option<(usize, bool, usize)>> {
        let start = dst.len();
        let n = self.inner.read_until(b'\n', dst)?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        let has_newline = dst.last() == Some(&b'\n');
        if has_newline {
            dst.pop();
        }
        if dst.len() > start && dst.last() == Some(&b'\r') {
            dst.pop();
        }
        Ok(Some((self.line_no, has_newline, n)))
    }

    /// Append the next line to `dst`, as [`Self::append_line`], and record
    /// its `(start, end, number, has_newline)` in `rows`, unless it is blank
    /// (nothing but `delim` and white space: taken off `dst` again, not
    /// recorded). The one-line step of the block readers, for a line across
    /// the reader's buffer ([`Bulk::Partial`]).
    pub fn append_row(
        &mut self,
        dst: &mut Vec<u8>,
        delim: u8,
        rows: &mut Vec<(usize, usize, usize, bool)>,
    ) -> std::io::Result<Row> {
        let start = dst.len();
        let Some((no, has_newline, taken)) = self.append_line(dst)? else {
            return Ok(Row::End);
        };
        if is_blank(&dst[start..], delim) {
            dst.truncate(start);
            return Ok(Row::Blank);
        }
        rows.push((start, dst.len(), no, has_newline));
        Ok(Row::Kept { taken })
    }

    /// Append whole lines from the reader's buffer to `dst` in one copy, as
    /// long as `dst` is shorter than `limit` bytes and `rows` shorter than
    /// `max_rows`: each line's `(start, end, number)` in `dst` (line end
    /// excluded from the range, kept in `dst`) goes to `rows`. Stops after a
    /// line of nothing but `delim` and white space, which is consumed and not
    /// recorded. `Bulk::Partial` when the buffer
    /// holds no whole line (a line across the buffer's end, or the file's last
    /// line without a line end): read that one with [`Self::append_line`].
    pub fn append_lines(
        &mut self,
        dst: &mut Vec<u8>,
        delim: u8,
        limit: usize,
        max_rows: usize,
        rows: &mut Vec<(usize, usize, usize, bool)>,
    ) -> std::io::Result<Bulk> {
        let buf = self.inner.fill_buf()?;
        if buf.is_empty() {
            return Ok(Bulk::End);
        }
        let base = dst.len();
        let (mut taken, mut kept) = (0, 0);
        let mut result = Bulk::Partial;
        for nl in memchr::memchr_iter(b'\n', buf) {
            let start = taken;
            let mut end = nl;
            if end > start && buf[end - 1] == b'\r' {
                end -= 1;
            }
            self.line_no += 1;
            taken = nl + 1;
            if is_blank(&buf[start..end], delim) {
                result = Bulk::Blank;
                break;
            }
            rows.push((base + start, base + end, self.line_no, true));
            kept = taken;
            result = Bulk::Lines;
            if base + kept >= limit || rows.len() >= max_rows {
                break;
            }
        }
        dst.extend_from_slice(&buf[..kept]);
        self.inner.consume(taken);
        Ok(result)
    }

    /// 1-based number of the line last returned.
    pub fn line_no(&self) -> usize {
        self.line_no
    }
}

/// What [`LineReader::append_row`] read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Row {
    /// A line, recorded; the bytes it took in the file (line end included).
    Kept {
        /// Bytes taken.
        taken: usize,
    },
    /// A blank line, not recorded.
    Blank,
    /// The end of the file.
    End,
}

/// What [`LineReader::append_lines`] met.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bulk {
    /// Whole lines were appended (maybe none: the limit was reached).
    Lines,
    /// A blank line, after the lines appended.
    Blank,
    /// No whole line in the buffer.
    Partial,
    /// The end of the file.
    End,
}

/// Trim ASCII spaces and tabs.
pub fn trim(cell: &[u8]) -> &[u8] {
    let start = cell
        .iter()
        .position(|b| !matches!(b, b' ' | b'\t'))
        .unwrap_or(cell.len());
    let end = cell
        .iter()
        .rposition(|b| !matches!(b, b' ' | b'\t'))
        .map_or(start, |i| i + 1);
    &cell[start..end.max(start)]
}

/// A line with nothing but delimiters and white space.
pub fn is_blank(line: &[u8], delim: u8) -> bool {
    line.iter()
        .all(|&b| b == delim || b == b' ' || b == b'\t' || b == b'\r')
}

/// A line with nothing but `,`/`;` delimiters and white space (used before the
/// delimiter of a file is known).
pub fn is_blank_any(line: &[u8]) -> bool {
    line.iter()
        .all(|&b| matches!(b, b',' | b';' | b' ' | b'\t' | b'\r'))
}

/// Pick the delimiter of a file from its first non-blank line: `;` when it has more
/// semicolons than commas, else `,`.
pub fn sniff_delimiter(line: &[u8]) -> u8 {
    let commas = line.iter().filter(|&&b| b == b',').count();
    let semis = line.iter().filter(|&&b| b == b';').count();
    if semis > commas { b';' } else { b',' }
}

/// The delimiter of a file from `head`, the start of its text: sniffed (as
/// [`sniff_delimiter`]) from the first line that holds a `,` or `;` and is
/// not blank, because the first rows of a Vicon export (`Devices`, `2000`)
/// may hold neither. Only whole lines of `head` are looked at; `None` when
/// none of them holds a delimiter (the caller then sniffs the first line it
/// reads, as before).
pub fn sniff_head(head: &[u8]) -> Option<u8> {
    let whole = head.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    head[..whole]
        .split(|&b| b == b'\n')
        .find(|l| l.iter().any(|&b| b == b',' || b == b';') && !is_blank_any(l))
        .map(sniff_delimiter)
}

/// Split a header line into owned, trimmed cells, honouring double quotes
/// (header rows only; data rows use the allocation-free splitter).
pub fn header_cells(line: &[u8], delim: u8) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    let mut quoted = false;
    let mut i = 0;
    while i < line.len() {
        let b = line[i];
        if quoted {
            if b == b'"' {
                if line.get(i + 1) == Some(&b'"') {
                    cur.push(b'"');
                    i += 1;
                } else {
                    quoted = false;
                }
            } else {
                cur.push(b);
            }
        } else if b == b'"' {
            quoted = true;
        } else if b == delim {
            out.push(String::from_utf8_lossy(trim(&cur)).into_owned());
            cur.clear();
        } else {
            cur.push(b);
        }
        i += 1;
    }
    out.push(String::from_utf8_lossy(trim(&cur)).into_owned());
    out
}

/// Number of cells after dropping trailing empty ones (export padding).
pub fn width_without_padding(cells: &[String]) -> usize {
    cells
        .iter()
        .rposition(|c| !c.is_empty())
        .map_or(0, |i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crlf_and_bom_are_dropped() {
        let data = b"\xEF\xBB\xBFa,b\r\nc\n\nd";
        let mut r = LineReader::new(&data[..]);
        let text = |r: &mut LineReader<&[u8]>| {
            r.next_line()
                .unwrap()
                .map(|l| (l.text.to_vec(), l.has_newline))
        };
        assert_eq!(text(&mut r), Some((b"a,b".to_vec(), true)));
        assert_eq!(text(&mut r), Some((b"c".to_vec(), true)));
        assert_eq!(text(&mut r), Some((b"".to_vec(), true)));
        assert_eq!(text(&mut r), Some((b"d".to_vec(), false)));
        assert_eq!(r.line_no(), 4);
        assert_eq!(text(&mut r), None);
    }

    #[test]
    fn header_cells_trim_and_unquote() {
        let cells = header_cells(b" a ,\"b,c\",,\"d\"\"e\"", b',');
        assert_eq!(cells, vec!["a", "b,c", "", "d\"e"]);
        assert_eq!(width_without_padding(&cells), 4);
        assert_eq!(width_without_padding(&header_cells(b"x,,,", b',')), 1);
        assert_eq!(sniff_delimiter(b"Devices;;;"), b';');
        assert_eq!(sniff_delimiter(b"Devices,,,"), b',');
        // a bare first row: the delimiter of the first row that has one
        assert_eq!(
            sniff_head(b"\r\nDevices\r\n2000\r\n;;EMG;\r\nFrame"),
            Some(b';')
        );
        assert_eq!(sniff_head(b"Devices\n,,;;\n2000\n,,EMG;x,\n"), Some(b','));
        assert_eq!(sniff_head(b"Devices;;;\nFrame,Sub Frame,A\n"), Some(b';'));
        // a line cut by the end of the buffer is not looked at
        assert_eq!(sniff_head(b"Devices\n2000\n;;EMG"), None);
        assert_eq!(sniff_head(b""), None);
        assert!(is_blank(b",,, ,", b','));
        assert!(!is_blank(b",1,", b','));
    }
}
