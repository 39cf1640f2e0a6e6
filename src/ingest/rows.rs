//! The data rows of a Vicon section, parsed in blocks.
//!
//! Lines are gathered into a block of a few MB (one reused buffer; the file is
//! still read as a stream), the block's lines are parsed in parallel chunks with
//! a scanner that reads each number straight from the bytes, and the chunks'
//! columns are appended in order. Errors name the first bad cell in file order,
//! whichever chunk met it.

use std::path::Path;

use rayon::prelude::*;

use super::error::{ErrorKind, IngestError};
use super::lines::trim;
use super::number::{parse_f64, scan_cell};

/// Bytes gathered before a block is parsed. 4 MB blocks of 1024-line chunks
/// read the 230 MB benchmark file in 0.34-0.40 s against 0.38-0.48 s for
/// 512 KB blocks of 512 lines (alternating runs; 2 and 8 MB in between): fewer
/// hand-overs between the reading, parsing and appending tasks, and more
/// chunks per block to share between the threads.
const BLOCK_BYTES: usize = 4 << 20;
/// Lines per parallel chunk.
const CHUNK_LINES: usize = 1024;

/// How to read a row.
#[derive(Debug, Clone, Copy)]
pub struct Layout<'a> {
    /// Delimiter.
    pub delim: u8,
    /// Cells of the header (Frame and Sub Frame included).
    pub width: usize,
    /// Accept `,` as the decimal separator.
    pub decimal_comma: bool,
    /// Factor to SI of each data column.
    pub factors: &'a [f64],
    /// Names of the data columns (for messages).
    pub names: &'a [String],
}

/// Lines waiting to be parsed.
#[derive(Debug, Default)]
pub struct Block {
    bytes: Vec<u8>,
    /// (start, end, line number, ends with a line break)
    lines: Vec<(usize, usize, usize, bool)>,
    /// Bytes of the file the lines took, line ends included.
    taken: usize,
}

/// The parsed rows of a block.
#[derive(Debug, Default)]
pub struct Parsed {
    /// Frame numbers.
    pub frames: Vec<i64>,
    /// Sub frames.
    pub subs: Vec<i64>,
    /// Column values, SI.
    pub columns: Vec<Vec<f64>>,
}

/// A bad cell: 1-based column and what is wrong.
struct CellError {
    column: usize,
    kind: CellErrorKind,
}

enum CellErrorKind {
    NotInteger(String, &'static str),
    NonNumeric(String),
    TooWide(Vec<u8>),
    TooShort(usize),
}

impl Block {
    /// Read the next line of `lines` straight into the block (no intermediate
    /// copy). Returns false at the end of the file or at a blank line (the end of
    /// the section), which is not added.
    pub fn read_line<R: std::io::BufRead>(
        &mut self,
        lines: &mut super::lines::LineReader<R>,
        delim: u8,
    ) -> std::io::Result<bool> {
        use super::lines::Row;
        match lines.append_row(&mut self.bytes, delim, &mut self.lines)? {
            Row::Kept { taken } => {
                self.taken += taken;
                Ok(true)
            }
            Row::Blank | Row::End => Ok(false),
        }
    }

    /// Fill the block up to its size from `lines`, whole buffers of lines at a
    /// time (one copy, line ends found by `memchr`), one line at a time only
    /// where a line crosses the reader's buffer. Returns false once the file
    /// or the section (a blank line) has ended.
    pub fn fill<R: std::io::BufRead>(
        &mut self,
        lines: &mut super::lines::LineReader<R>,
        delim: u8,
    ) -> std::io::Result<bool> {
        use super::lines::Bulk;
        while !self.is_full() {
            let before = self.bytes.len();
            let bulk = lines.append_lines(
                &mut self.bytes,
                delim,
                BLOCK_BYTES,
                usize::MAX,
                &mut self.lines,
            )?;
            self.taken += self.bytes.len() - before;
            match bulk {
                Bulk::Lines => {}
                Bulk::Blank | Bulk::End => return Ok(false),
                Bulk::Partial => {
                    if !self.read_line(lines, delim)? {
                        return Ok(false);
                    }
                }
            }
        }
        Ok(true)
    }

    /// Mean bytes per line in the file (line ends included).
    pub fn bytes_per_line(&self) -> f64 {
        self.taken as f64 / self.lines.len().max(1) as f64
    }

    /// Number of lines in the block.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// No lines.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Enough to parse.
    pub fn is_full(&self) -> bool {
        self.bytes.len() >= BLOCK_BYTES
    }

    /// Forget the lines (keeping the buffers).
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.lines.clear();
        self.taken = 0;
    }

    /// Line number of the block's row `k`.
    pub fn line_no(&self, k: usize) -> usize {
        self.lines[k].2
    }

    /// Parse every line of the block, in chunks (in line order).
    pub fn parse(&self, path: &Path, l: &Layout<'_>) -> Result<Vec<Parsed>, IngestError> {
        let ncol = l.width - 2;
        let chunks: Vec<Result<Parsed, IngestError>> = self
            .lines
            .par_chunks(CHUNK_LINES)
            .map(|lines| {
                let mut out = Parsed {
                    frames: Vec::with_capacity(lines.len()),
                    subs: Vec::with_capacity(lines.len()),
                    columns: (0..ncol).map(|_| Vec::with_capacity(lines.len())).collect(),
                };
                for &(start, end, line_no, has_newline) in lines {
                    let text = &self.bytes[start..end];
                    parse_row(text, l, &mut out)
                        .map_err(|e| located(path, line_no, has_newline, l, e))?;
                }
                Ok(out)
            })
            .collect();
        chunks.into_iter().collect()
    }
}

impl Block {
    /// Frame and sub frame of each row before line `stop`, with its line
    /// number, parsed one by one (the error path: when a cell of this block is
    /// bad, an earlier frame error in the same block must be reported first).
    /// Stops at the first row that does not parse.
    pub fn frames_before(&self, l: &Layout<'_>, stop: usize) -> Vec<(usize, i64, i64)> {
        let mut out = Parsed {
            frames: Vec::new(),
            subs: Vec::new(),
            columns: vec![Vec::new(); l.width - 2],
        };
        let mut rows = Vec::new();
        for &(start, end, line_no, _) in self.lines.iter().take_while(|r| r.2 < stop) {
            if parse_row(&self.bytes[start..end], l, &mut out).is_err() {
                break;
            }
            rows.push(line_no);
        }
        rows.into_iter()
            .zip(out.frames.into_iter().zip(out.subs))
            .map(|(no, (f, s))| (no, f, s))
            .collect()
    }
}

fn located(
    path: &Path,
    line: usize,
    has_newline: bool,
    l: &Layout<'_>,
    e: CellError,
) -> IngestError {
    match e.kind {
        CellErrorKind::NotInteger(found, column) => IngestError::at(
            path,
            line,
            e.column,
            ErrorKind::NotInteger { found, column },
        ),
        CellErrorKind::NonNumeric(found) => IngestError::at(
            path,
            line,
            e.column,
            ErrorKind::NonNumeric {
                found,
                column: l.names[e.column - 3].clone(),
            },
        ),
        CellErrorKind::TooWide(cell) => IngestError::too_wide(path, line, e.column, l.width, &cell),
        CellErrorKind::TooShort(found) => {
            IngestError::too_short(path, line, found, l.width, !has_newline)
        }
    }
}

/// The end of the cell starting at `pos`.
#[inline(always)]
fn cell_end(line: &[u8], pos: usize, d: u8) -> usize {
    line[pos..]
        .iter()
        .position(|&b| b == d)
        .map_or(line.len(), |k| pos + k)
}

fn int_cell(cell: &[u8], column: usize, name: &'static str) -> Result<i64, CellError> {
    let t = trim(cell);
    let bad = || CellError {
        column,
        kind: CellErrorKind::NotInteger(String::from_utf8_lossy(t).into_owned(), name),
    };
    if t.is_empty() || t.len() > 18 {
        return Err(bad());
    }
    let (neg, digits) = match t[0] {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    if digits.is_empty() {
        return Err(bad());
    }
    let mut v: i64 = 0;
    for &b in digits {
        if !b.is_ascii_digit() {
            return Err(bad());
        }
        v = v * 10 + i64::from(b - b'0');
    }
    Ok(if neg { -v } else { v })
}

/// Parse one row into `out`.
fn parse_row(line: &[u8], l: &Layout<'_>, out: &mut Parsed) -> Result<(), CellError> {
    let d = l.delim;
    let n = line.len();
    let e0 = cell_end(line, 0, d);
    let frame = int_cell(&line[..e0], 1, "Frame")?;
    if e0 >= n {
        return Err(CellError {
            column: 2,
            kind: CellErrorKind::TooShort(1),
        });
    }
    let e1 = cell_end(line, e0 + 1, d);
    let sub = int_cell(&line[e0 + 1..e1], 2, "Sub Frame")?;
    let mut pos = e1 + 1;
    debug_assert!(out.columns.len() == l.width - 2 && l.factors.len() == l.width - 2);
    let cells = out.columns.iter_mut().zip(l.factors).enumerate();
    for (c, (column, &factor)) in cells {
        if pos > n {
            return Err(CellError {
                column: c + 3,
                kind: CellErrorKind::TooShort(c + 2),
            });
        }
        let (v, end) = match scan_cell(line, pos, d, l.decimal_comma) {
            // (a gap's NaN stays NaN when scaled)
            Some((v, end)) => (v * factor, end),
            None => {
                let end = cell_end(line, pos, d);
                let t = trim(&line[pos..end]);
                let v = if t.is_empty() {
                    f64::NAN
                } else if let Some(v) = parse_f64(t, l.decimal_comma) {
                    v * factor
                } else {
                    return Err(CellError {
                        column: c + 3,
                        kind: CellErrorKind::NonNumeric(String::from_utf8_lossy(t).into_owned()),
                    });
                };
                (v, end)
            }
        };
        column.push(v);
        pos = end + 1;
    }
    // anything beyond the header must be padding
    let mut column = l.width;
    while pos <= n {
        let end = cell_end(line, pos, d);
        column += 1;
        let t = trim(&line[pos..end]);
        if !t.is_empty() {
            return Err(CellError {
                column,
                kind: CellErrorKind::TooWide(t.to_vec()),
            });
        }
        pos = end + 1;
    }
    out.frames.push(frame);
    out.subs.push(sub);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::lines::LineReader;
    use std::io::BufReader;

    /// The lines of a block as (text, line number, has line end).
    fn lines_of(b: &Block) -> Vec<(String, usize, bool)> {
        b.lines
            .iter()
            .map(|&(s, e, no, nl)| (String::from_utf8_lossy(&b.bytes[s..e]).into_owned(), no, nl))
            .collect()
    }

    #[test]
    fn bulk_fill_equals_line_by_line_at_every_buffer_size() {
        // CRLF and LF, lines across the reader's buffer, a blank line ending
        // the section with the next section's first line still to be read, a
        // last line without a line end
        let text = "1,0,2.5\r\n1,1,-3\n2,0,4E-2\r\n,,\r\nTrajectories\n7,0,1\n8,0,2";
        for cap in 1..=48 {
            let mut slow_lines = LineReader::new(BufReader::with_capacity(cap, text.as_bytes()));
            let mut slow = Block::default();
            while slow.read_line(&mut slow_lines, b',').unwrap() {}
            let mut bulk_lines = LineReader::new(BufReader::with_capacity(cap, text.as_bytes()));
            let mut bulk = Block::default();
            assert!(!bulk.fill(&mut bulk_lines, b',').unwrap(), "cap {cap}");
            assert_eq!(lines_of(&bulk), lines_of(&slow), "cap {cap}");
            assert_eq!(bulk.len(), 3);
            let next = bulk_lines.next_line().unwrap().unwrap();
            assert_eq!((next.text, next.no), (&b"Trajectories"[..], 5), "cap {cap}");
            let mut rest = Block::default();
            assert!(!rest.fill(&mut bulk_lines, b',').unwrap());
            assert_eq!(
                lines_of(&rest),
                vec![("7,0,1".into(), 6, true), ("8,0,2".into(), 7, false)],
                "cap {cap}"
            );
            // bytes per line counts the line ends: 26 bytes in 3 lines
            assert!(
                (bulk.bytes_per_line() - 26.0 / 3.0).abs() < 1e-12,
                "cap {cap}"
            );
        }
    }
}
