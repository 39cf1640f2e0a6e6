//! Tidy CSV: one header row, then one row per sample.
//!
//! ```text
//! time,LES [mV],TES,T12_x [mm],T12_y [mm],T12_z [mm]
//! 0.0000,0.012,0.003,12.1,-803.4,1220.9
//! ```
//! - `time` (or `t`, any case) in seconds (`[ms]` accepted); when absent, the rate
//!   must be given.
//! - `<marker>_x/_y/_z` columns form a marker; every other column is a channel.
//! - A unit comes from the header suffix `[unit]` or `(unit)`, else from the
//!   defaults in [`TidyOptions`] (the pipeline's `[ingest]` section).
//! - Empty cells are gaps (NaN). Delimiter `,` or `;`.
//! - Rows are gathered 4 MB at a time and parsed in parallel chunks,
//!   appended in file order; an error is the first bad cell in the file.
//!   A plainly written number is read where it stands in the line; any other
//!   cell (spaces, empty, a decimal comma, not a number) is split off and
//!   parsed on its own, with the same value or error.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use super::error::{ErrorKind, IngestError};
use super::lines::{
    Line, LineReader, header_cells, is_blank, is_blank_any, sniff_delimiter, trim,
    width_without_padding,
};
use super::number::{parse_f64, scan_plain_cell};
use crate::model::{Channel, Markers, Signal};
use crate::units::{Quantity, Unit, parse_unit};

/// Reader options.
#[derive(Debug, Clone)]
pub struct TidyOptions {
    /// Sample rate when the file has no time column (or to override it).
    pub rate_hz: Option<f64>,
    /// Unit of marker columns without a header unit.
    pub marker_unit: Unit,
    /// Unit of channel columns without a header unit.
    pub channel_unit: Unit,
}

impl Default for TidyOptions {
    fn default() -> Self {
        TidyOptions {
            rate_hz: None,
            marker_unit: parse_unit("mm").expect("mm is a known unit"),
            channel_unit: Unit::volt(),
        }
    }
}

/// What a tidy CSV holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Tidy {
    /// The time column in seconds, if there was one.
    pub time: Option<Vec<f64>>,
    /// Channel columns.
    pub signal: Option<Signal>,
    /// Marker columns.
    pub markers: Option<Markers>,
    /// Header names of the channel columns, as written (without unit suffix).
    pub channel_names: Vec<String>,
}

/// Split `LES [mV]` into (`LES`, Some(`mV`)).
fn split_unit(header: &str) -> (String, Option<String>) {
    let h = header.trim();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if h.ends_with(close)
            && let Some(i) = h.rfind(open)
        {
            return (
                h[..i].trim().to_string(),
                Some(h[i + 1..h.len() - 1].trim().to_string()),
            );
        }
    }
    (h.to_string(), None)
}

/// Read a tidy CSV file.
pub fn read(path: &Path, opts: &TidyOptions) -> Result<Tidy, IngestError> {
    let file = File::open(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
    read_from(BufReader::with_capacity(1 << 16, file), path, opts)
}

#[derive(Debug, Clone, Copy)]
enum Role {
    Time(f64),
    Channel(usize, f64),
    Marker(usize, usize, f64),
}

/// Read a tidy CSV from any buffered reader; `path` is used in messages.
pub fn read_from<R: BufRead>(
    reader: R,
    path: &Path,
    opts: &TidyOptions,
) -> Result<Tidy, IngestError> {
    let mut s = TidyStream::from_reader(reader, path, opts)?;
    let mut cols = Columns::new(&s.layout);
    s.fill(&mut cols, usize::MAX)?;
    assemble(s.layout, cols, path, s.header_line, opts)
}

/// A tidy CSV read a block of rows at a time, for recordings that need not
/// fit in memory (`spinelab emg`): the header as [`read`] takes it, then
/// the rows in order, every cell checked as [`read`] checks it. The rate is
/// the caller's: [`TidyStream::time_span`] gives what [`read`] estimates it
/// from.
pub struct TidyStream<R> {
    lines: LineReader<R>,
    delimiter: u8,
    header: Vec<String>,
    layout: Layout,
    header_line: usize,
    path: std::path::PathBuf,
}

impl<R> std::fmt::Debug for TidyStream<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TidyStream")
            .field("path", &self.path)
            .field("header", &self.header)
            .finish_non_exhaustive()
    }
}

/// One block of rows of a [`TidyStream`].
#[derive(Debug, Clone, PartialEq)]
pub struct TidyBlock {
    /// The time column's values in s (empty without one).
    pub time: Vec<f64>,
    /// The line of each row.
    pub lines: Vec<usize>,
    /// The channel columns, in SI units.
    pub channels: Vec<Vec<f64>>,
}

/// The time column's extent: rows, first and last time (s), the last row's
/// line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeSpan {
    /// Rows.
    pub rows: usize,
    /// The first time, s.
    pub first_s: f64,
    /// The last time, s.
    pub last_s: f64,
    /// The last row's line.
    pub last_line: usize,
}

impl TimeSpan {
    /// The rate [`read`] estimates, `(rows − 1) / (last − first)`, with its
    /// errors (fewer than two rows, a time column that does not increase).
    pub fn rate(&self, path: &Path) -> Result<f64, IngestError> {
        if self.rows < 2 {
            return Err(IngestError::file(path, ErrorKind::NoTime));
        }
        let dt = (self.last_s - self.first_s) / (self.rows - 1) as f64;
        if !(dt > 0.0) {
            return Err(IngestError::at_line(
                path,
                self.last_line,
                ErrorKind::Other(format!(
                    "the time column does not increase ({} s at the start, {} s at the end)",
                    self.first_s, self.last_s
                )),
            ));
        }
        Ok(1.0 / dt)
    }
}

impl TidyStream<BufReader<File>> {
    /// Opens a tidy CSV file and reads its header.
    pub fn open(path: &Path, opts: &TidyOptions) -> Result<Self, IngestError> {
        let file = File::open(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
        TidyStream::from_reader(BufReader::with_capacity(1 << 16, file), path, opts)
    }
}

impl<R: BufRead> TidyStream<R> {
    /// Reads the header from `reader`; `path` is used in messages.
    pub fn from_reader(reader: R, path: &Path, opts: &TidyOptions) -> Result<Self, IngestError> {
        let io = |e: std::io::Error| IngestError::file(path, ErrorKind::Io(e));
        let mut lines = LineReader::new(reader);
        let (header, delimiter) = loop {
            let Some(l) = lines.next_line().map_err(io)? else {
                return Err(IngestError::file(path, ErrorKind::Empty));
            };
            if !is_blank_any(l.text) {
                let d = sniff_delimiter(l.text);
                break (header_cells(l.text, d), d);
            }
        };
        let header_line = lines.line_no();
        let layout = Layout::of(&header, path, header_line, opts)?;
        Ok(TidyStream {
            lines,
            delimiter,
            header,
            layout,
            header_line,
            path: path.to_path_buf(),
        })
    }

    /// The channel columns' names and units, as [`Tidy`] gives them.
    pub fn channels(&self) -> (&[String], &[Unit]) {
        (&self.layout.channel_names, &self.layout.channel_units)
    }

    /// The markers' names (of the `_x/_y/_z` columns), which the stream
    /// reads but does not give ([`TidyBlock`] holds the channels only).
    pub fn marker_names(&self) -> &[String] {
        &self.layout.marker_names
    }

    /// Whether the file has a time column, and its 1-based column.
    pub fn time_column(&self) -> Option<usize> {
        let j = self
            .layout
            .roles
            .iter()
            .position(|r| matches!(r, Role::Time(_)))?;
        Some(j + 1)
    }

    /// The header's line.
    pub fn header_line(&self) -> usize {
        self.header_line
    }

    /// Up to `max` rows into `cols`; the number read (0 at the end). The
    /// lines are gathered [`GATHER_BYTES`] at a time and parsed in parallel
    /// chunks, appended in file order (an error is the first bad line's);
    /// the next block is gathered on this thread while the last one is
    /// parsed on the pool.
    fn fill(&mut self, cols: &mut Columns, max: usize) -> Result<usize, IngestError> {
        let TidyStream {
            lines,
            delimiter,
            header,
            layout,
            path,
            ..
        } = self;
        let rows = RowParser {
            d: *delimiter,
            layout,
            header,
            path,
        };
        let (mut g, mut next) = (Gathered::default(), Gathered::default());
        let mut more = gather(lines, rows.d, path, &mut g, max)?;
        let mut n = g.spans.len();
        while more && n < max {
            next.clear();
            let (parsed, gathered) = std::thread::scope(|s| {
                let parser = s.spawn(|| rows.parse(&g, cols));
                let gathered = gather(lines, rows.d, path, &mut next, max - n);
                let parsed = parser
                    .join()
                    .unwrap_or_else(|p| std::panic::resume_unwind(p));
                (parsed, gathered)
            });
            parsed?;
            more = gathered?;
            n += next.spans.len();
            std::mem::swap(&mut g, &mut next);
        }
        rows.parse(&g, cols)?;
        Ok(n)
    }

    /// The next block of up to `max` rows, `None` at the end.
    pub fn next_block(&mut self, max: usize) -> Result<Option<TidyBlock>, IngestError> {
        let mut cols = Columns::new(&self.layout);
        if self.fill(&mut cols, max)? == 0 {
            return Ok(None);
        }
        let lines = if self.layout.has_time {
            cols.time_lines
        } else {
            Vec::new()
        };
        Ok(Some(TidyBlock {
            time: cols.time,
            lines,
            channels: cols.chans,
        }))
    }

    /// Reads the remaining rows' time cells only (the other cells are not
    /// parsed) for the span [`read`] estimates the rate from; `None`
    /// without a time column.
    pub fn time_span(mut self) -> Result<Option<TimeSpan>, IngestError> {
        let Some(col) = self.time_column() else {
            return Ok(None);
        };
        let Role::Time(factor) = self.layout.roles[col - 1] else {
            unreachable!("the time column's role")
        };
        let path = self.path.clone();
        let io = |e: std::io::Error| IngestError::file(&path, ErrorKind::Io(e));
        let mut span = TimeSpan {
            rows: 0,
            first_s: f64::NAN,
            last_s: f64::NAN,
            last_line: self.header_line,
        };
        while let Some(l) = self.lines.next_line().map_err(io)? {
            if is_blank(l.text, self.delimiter) {
                continue;
            }
            let cell = l
                .text
                .split(|&b| b == self.delimiter)
                .nth(col - 1)
                .map(trim);
            let v = cell
                .filter(|c| !c.is_empty())
                .and_then(|c| parse_f64(c, self.delimiter == b';'))
                .ok_or_else(|| {
                    let found = String::from_utf8_lossy(cell.unwrap_or_default()).into_owned();
                    let column = self.header[col - 1].clone();
                    IngestError::at(&path, l.no, col, ErrorKind::NonNumeric { found, column })
                })?;
            let t = v * factor;
            if span.rows == 0 {
                span.first_s = t;
            }
            span.rows += 1;
            span.last_s = t;
            span.last_line = l.no;
        }
        Ok(Some(span))
    }
}

/// What each column of the header is.
struct Layout {
    width: usize,
    roles: Vec<Role>,
    has_time: bool,
    channel_names: Vec<String>,
    channel_units: Vec<Unit>,
    marker_names: Vec<String>,
    marker_axes: Vec<[Option<usize>; 3]>,
}

impl Layout {
    /// Read the header: names (unique, non-empty), units, the time column,
    /// markers from their `_x`/`_y`/`_z` triples (all three required).
    fn of(
        header: &[String],
        path: &Path,
        line: usize,
        opts: &TidyOptions,
    ) -> Result<Layout, IngestError> {
        let width = width_without_padding(header);
        let mut l = Layout {
            width,
            roles: Vec::with_capacity(width),
            has_time: false,
            channel_names: Vec::new(),
            channel_units: Vec::new(),
            marker_names: Vec::new(),
            marker_axes: Vec::new(),
        };
        let mut seen: BTreeMap<String, usize> = BTreeMap::new();
        for (j, h) in header.iter().take(width).enumerate() {
            let at = |kind| IngestError::at(path, line, j + 1, kind);
            let (name, unit_text) = split_unit(h);
            if name.is_empty() {
                return Err(at(ErrorKind::Unnamed { column: j + 1 }));
            }
            if let Some(&first) = seen.get(&name) {
                return Err(at(ErrorKind::DuplicateName {
                    name,
                    first_column: first,
                }));
            }
            seen.insert(name.clone(), j + 1);
            l.add_column(j, name, unit_text, opts).map_err(at)?;
        }
        l.check_markers_complete(path, line)?;
        Ok(l)
    }

    /// The role of column `j`, named `name` with the declared unit `unit_text`.
    fn add_column(
        &mut self,
        j: usize,
        name: String,
        unit_text: Option<String>,
        opts: &TidyOptions,
    ) -> Result<(), ErrorKind> {
        // the time column first: its units (s, ms) are not a channel's
        let lower = name.to_ascii_lowercase();
        if !self.has_time && (lower == "time" || lower == "t") {
            let factor = match unit_text.as_deref() {
                None | Some("s") => 1.0,
                Some("ms") => 1e-3,
                Some(u) => {
                    return Err(ErrorKind::UnknownUnit {
                        unit: u.to_string(),
                        column: name,
                        expected: "s, ms".into(),
                    });
                }
            };
            self.has_time = true;
            self.roles.push(Role::Time(factor));
            return Ok(());
        }
        let unit = match &unit_text {
            Some(u) => Some(parse_unit(u).ok_or_else(|| ErrorKind::UnknownUnit {
                unit: u.clone(),
                column: name.clone(),
                expected: "m, cm, mm, V, mV, uV".into(),
            })?),
            None => None,
        };
        let axis = ["_x", "_y", "_z"]
            .iter()
            .position(|suffix| lower.ends_with(suffix) && lower.len() > 2);
        let Some(axis) = axis else {
            let unit = unit.unwrap_or_else(|| opts.channel_unit.clone());
            self.roles
                .push(Role::Channel(self.channel_names.len(), unit.to_si));
            self.channel_names.push(name);
            self.channel_units.push(unit);
            return Ok(());
        };
        let unit = unit.unwrap_or_else(|| opts.marker_unit.clone());
        if unit.quantity != Quantity::Length {
            return Err(ErrorKind::WrongUnit {
                unit: unit.declared,
                column: name,
                expected: "length (m, cm, mm)",
            });
        }
        let marker = name[..name.len() - 2].to_string();
        let m = match self.marker_names.iter().position(|n| *n == marker) {
            Some(m) => m,
            None => {
                self.marker_names.push(marker);
                self.marker_axes.push([None; 3]);
                self.marker_names.len() - 1
            }
        };
        self.marker_axes[m][axis] = Some(j);
        self.roles.push(Role::Marker(m, axis, unit.to_si));
        Ok(())
    }

    fn check_markers_complete(&self, path: &Path, line: usize) -> Result<(), IngestError> {
        for (m, axes) in self.marker_axes.iter().enumerate() {
            if let Some(k) = axes.iter().position(Option::is_none) {
                let marker = self.marker_names[m].clone();
                let missing = format!("{marker}{}", ["_x", "_y", "_z"][k]);
                return Err(IngestError::at_line(
                    path,
                    line,
                    ErrorKind::PartialMarker { marker, missing },
                ));
            }
        }
        Ok(())
    }
}

/// The values read so far, by role.
struct Columns {
    time: Vec<f64>,
    time_lines: Vec<usize>,
    chans: Vec<Vec<f64>>,
    marks: Vec<Vec<[f64; 3]>>,
}

/// Up to `max` lines that are not blank, or [`GATHER_BYTES`] of them, into
/// `g`; false once the file has ended. Whole lines are taken from the
/// reader's buffer in one copy; a line across its end, one at a time.
fn gather<R: BufRead>(
    lines: &mut LineReader<R>,
    d: u8,
    path: &Path,
    g: &mut Gathered,
    max: usize,
) -> Result<bool, IngestError> {
    use crate::ingest::lines::{Bulk, Row};
    let io = |e: std::io::Error| IngestError::file(path, ErrorKind::Io(e));
    while g.spans.len() < max && g.bytes.len() < GATHER_BYTES {
        let bulk = lines
            .append_lines(&mut g.bytes, d, GATHER_BYTES, max, &mut g.spans)
            .map_err(io)?;
        match bulk {
            // a blank line is skipped, as below
            Bulk::Lines | Bulk::Blank => continue,
            Bulk::End => return Ok(false),
            Bulk::Partial => {}
        }
        // a line across the reader's buffer; a blank one is skipped
        if lines
            .append_row(&mut g.bytes, d, &mut g.spans)
            .map_err(io)?
            == Row::End
        {
            return Ok(false);
        }
    }
    Ok(true)
}

/// What a data row is parsed with: the stream's delimiter, layout, header
/// and path (for messages), borrowed apart from its line reader.
struct RowParser<'a> {
    d: u8,
    layout: &'a Layout,
    header: &'a [String],
    path: &'a Path,
}

impl RowParser<'_> {
    /// The gathered lines parsed in chunks of [`CHUNK_LINES`] in parallel,
    /// appended to `cols` in order.
    fn parse(&self, g: &Gathered, cols: &mut Columns) -> Result<(), IngestError> {
        use rayon::prelude::*;
        let (d, layout, header, path) = (self.d, self.layout, self.header, self.path);
        let parsed: Vec<Result<Columns, IngestError>> = g
            .spans
            .par_chunks(CHUNK_LINES)
            .map(|spans| {
                let mut c = Columns::with_rows(layout, spans.len());
                for &(start, end, no, has_newline) in spans {
                    let text = &g.bytes[start..end];
                    let l = Line {
                        text,
                        no,
                        has_newline,
                    };
                    c.row(&l, d, layout, header, path)?;
                }
                Ok(c)
            })
            .collect();
        for c in parsed {
            cols.append(c?);
        }
        Ok(())
    }
}

/// Bytes of lines gathered before they are parsed: 4 MB, as the Vicon
/// reader's blocks (`ingest::rows`).
const GATHER_BYTES: usize = 4 << 20;
/// Lines per parallel chunk.
const CHUNK_LINES: usize = 1024;

/// Lines waiting to be parsed: their bytes, and each line's (start, end,
/// line number, whether it had a line end).
#[derive(Default)]
struct Gathered {
    bytes: Vec<u8>,
    spans: Vec<(usize, usize, usize, bool)>,
}

impl Gathered {
    fn clear(&mut self) {
        self.bytes.clear();
        self.spans.clear();
    }
}

impl Columns {
    /// The rows of `c` after these.
    fn append(&mut self, c: Columns) {
        self.time.extend(c.time);
        self.time_lines.extend(c.time_lines);
        for (a, b) in self.chans.iter_mut().zip(c.chans) {
            a.extend(b);
        }
        for (a, b) in self.marks.iter_mut().zip(c.marks) {
            a.extend(b);
        }
    }

    fn new(l: &Layout) -> Columns {
        Columns::with_rows(l, 0)
    }

    /// Empty columns with room for `rows` rows (a parallel chunk's).
    fn with_rows(l: &Layout, rows: usize) -> Columns {
        let time_rows = if l.has_time { rows } else { 0 };
        Columns {
            time: Vec::with_capacity(time_rows),
            time_lines: Vec::with_capacity(time_rows),
            chans: (0..l.channel_names.len())
                .map(|_| Vec::with_capacity(rows))
                .collect(),
            marks: (0..l.marker_names.len())
                .map(|_| Vec::with_capacity(rows))
                .collect(),
        }
    }

    /// One data row: every cell parsed into its column (an empty cell is a
    /// gap, NaN, except in the time column), no cell beyond the header.
    /// Plainly written numbers are read in place ([`scan_plain_cell`]); any
    /// other cell is split off, trimmed and parsed on its own.
    fn row(
        &mut self,
        l: &crate::ingest::lines::Line<'_>,
        d: u8,
        layout: &Layout,
        header: &[String],
        path: &Path,
    ) -> Result<(), IngestError> {
        let (line_no, width, text) = (l.no, layout.width, l.text);
        for m in self.marks.iter_mut() {
            m.push([f64::NAN; 3]);
        }
        let decimal_comma = d == b';';
        let (mut pos, mut col) = (0usize, 0usize);
        loop {
            let plain = (col < width && !decimal_comma)
                .then(|| scan_plain_cell(text, pos, d))
                .flatten();
            let (v, end) = match plain {
                Some((v, end)) => (Some(v), end),
                None => {
                    let end = memchr::memchr(d, &text[pos..]).map_or(text.len(), |k| pos + k);
                    let cell = trim(&text[pos..end]);
                    if col >= width && !cell.is_empty() {
                        return Err(IngestError::too_wide(path, line_no, col + 1, width, cell));
                    }
                    let v = match (col < width, cell.is_empty()) {
                        (false, _) => None,
                        (true, true) => Some(f64::NAN),
                        (true, false) => Some(parse_f64(cell, decimal_comma).ok_or_else(|| {
                            IngestError::non_numeric(
                                path,
                                line_no,
                                col + 1,
                                cell,
                                header[col].clone(),
                            )
                        })?),
                    };
                    (v, end)
                }
            };
            if let Some(v) = v {
                self.put(layout.roles[col], v, line_no).map_err(|kind| {
                    IngestError::at(path, line_no, col + 1, kind(header[col].clone()))
                })?;
            }
            col += 1;
            if end >= text.len() {
                break;
            }
            pos = end + 1;
        }
        if col < width {
            return Err(IngestError::too_short(
                path,
                line_no,
                col,
                width,
                !l.has_newline,
            ));
        }
        Ok(())
    }

    /// Store one value; a missing time is refused (the error is made with the
    /// column's name by the caller).
    fn put(&mut self, role: Role, v: f64, line_no: usize) -> Result<(), fn(String) -> ErrorKind> {
        match role {
            Role::Time(f) => {
                if v.is_nan() {
                    return Err(|column| ErrorKind::NonNumeric {
                        found: String::new(),
                        column,
                    });
                }
                self.time.push(v * f);
                self.time_lines.push(line_no);
            }
            Role::Channel(c, f) => self.chans[c].push(v * f),
            Role::Marker(m, a, f) => {
                if let Some(p) = self.marks[m].last_mut() {
                    p[a] = v * f;
                }
            }
        }
        Ok(())
    }
}

/// The rate and start (from the time column, or `opts.rate_hz`), and the
/// channels and markers in the trial model.
fn assemble(
    l: Layout,
    c: Columns,
    path: &Path,
    header_line: usize,
    opts: &TidyOptions,
) -> Result<Tidy, IngestError> {
    let rows = if l.has_time {
        c.time.len()
    } else {
        c.chans
            .first()
            .map(Vec::len)
            .or(c.marks.first().map(Vec::len))
            .unwrap_or(0)
    };
    if rows == 0 {
        let section = "table".into();
        return Err(IngestError::at_line(
            path,
            header_line,
            ErrorKind::NoData { section },
        ));
    }
    let (rate_hz, start_s) = match (opts.rate_hz, l.has_time) {
        (Some(r), true) => (r, c.time[0]),
        (Some(r), false) => (r, 0.0),
        (None, true) => (estimate_rate(path, &c.time, &c.time_lines)?, c.time[0]),
        (None, false) => return Err(IngestError::file(path, ErrorKind::NoTime)),
    };
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        let found = rate_hz.to_string();
        return Err(IngestError::file(path, ErrorKind::BadRate { found }));
    }
    let signal = (!l.channel_names.is_empty()).then(|| Signal {
        rate_hz,
        start_s,
        channels: l
            .channel_names
            .iter()
            .zip(l.channel_units)
            .zip(c.chans)
            .map(|((n, unit), data)| Channel {
                description: String::new(),
                name: n.clone(),
                component: n.clone(),
                unit,
                data,
            })
            .collect(),
    });
    let markers = (!l.marker_names.is_empty()).then(|| Markers {
        descriptions: Vec::new(),
        events: Vec::new(),
        rate_hz,
        first_frame: 1 + (start_s * rate_hz).round() as i64,
        start_s,
        names: l.marker_names,
        positions: c.marks,
    });
    Ok(Tidy {
        time: l.has_time.then_some(c.time),
        signal,
        markers,
        channel_names: l.channel_names,
    })
}

/// Rate from the time column: `(n - 1) / (t_last - t_0)`, with every sample within
/// half a sample period of the uniform grid (exports round the time column).
fn estimate_rate(path: &Path, time: &[f64], lines: &[usize]) -> Result<f64, IngestError> {
    let span = TimeSpan {
        rows: time.len(),
        first_s: time.first().copied().unwrap_or(f64::NAN),
        last_s: time.last().copied().unwrap_or(f64::NAN),
        last_line: lines.last().copied().unwrap_or(0),
    };
    let hz = span.rate(path)?;
    on_grid(path, time, lines, 1, hz)?;
    Ok(hz)
}

/// Every time of a time column (1-based `column`; `lines[i]` the line of
/// time `i`) within half a sample of `t0 + i / hz`, else a jitter error
/// naming the first one off (exports round their time columns).
pub(crate) fn on_grid(
    path: &Path,
    time: &[f64],
    lines: &[usize],
    column: usize,
    hz: f64,
) -> Result<(), IngestError> {
    match time.first() {
        Some(&t0) => on_grid_from(path, (t0, 0), time, lines, column, hz),
        None => Ok(()),
    }
}

/// [`on_grid`] for a block of a longer column: `time[i]` is sample
/// `first + i` of a grid that starts at `t0`.
pub fn on_grid_from(
    path: &Path,
    (t0, first): (f64, usize),
    time: &[f64],
    lines: &[usize],
    column: usize,
    hz: f64,
) -> Result<(), IngestError> {
    for (i, &t) in time.iter().enumerate() {
        let expected = t0 + (first + i) as f64 / hz;
        if (t - expected).abs() > 0.5 / hz {
            return Err(IngestError::at(
                path,
                lines[i],
                column,
                ErrorKind::Jitter {
                    found: t,
                    expected,
                    rate_hz: hz,
                },
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Tidy, IngestError> {
        read_from(text.as_bytes(), Path::new("t.csv"), &TidyOptions::default())
    }

    /// A file of `rows` rows (two channels in mV, one marker in mm) with
    /// a blank line every 997 rows; row `i`'s values are known by formula.
    fn long_file(rows: usize, bad: &[usize]) -> (String, Vec<usize>) {
        let mut text = String::from("time,A [mV],B [mV],M_x,M_y,M_z\n");
        let mut lines = Vec::new();
        let mut line = 1;
        for i in 0..rows {
            if i % 997 == 500 {
                text.push_str(",,,,,\n");
                line += 1;
            }
            line += 1;
            lines.push(line);
            let b = if bad.contains(&i) {
                "x".to_string()
            } else {
                format!("{}", value(i))
            };
            let t = i as f64 / 2000.0;
            text.push_str(&format!("{t},{},{b},{},2,3\n", -value(i), value(i) * 10.0));
        }
        (text, lines)
    }

    fn value(i: usize) -> f64 {
        ((i * 7919) % 10007) as f64 / 1234.5
    }

    /// Lines across the reader's buffer ends (a 61-byte buffer), CRLF line
    /// ends, blank lines and a last line without a line end, read in blocks
    /// of at most 7 rows and whole: every row, value and line number is the
    /// file's.
    #[test]
    fn gathered_lines_across_buffer_ends_keep_rows_and_line_numbers() {
        let mut text = String::from("time,A [mV]\n");
        let mut want = Vec::new();
        let mut line = 1;
        for i in 0..200 {
            match i % 13 {
                3 => text.push_str(",\n"),
                7 => text.push_str("  \r\n"),
                _ => line -= 1,
            }
            line += 2;
            let (t, a) = (i as f64 / 2000.0, value(i));
            let end = match i {
                199 => "",
                _ if i % 5 == 0 => "\r\n",
                _ => "\n",
            };
            text.push_str(&format!("{t},{a}{end}"));
            want.push((line, t, a * 1e-3));
        }
        let opts = TidyOptions::default();
        let reader = || std::io::BufReader::with_capacity(61, text.as_bytes());
        let mut s = TidyStream::from_reader(reader(), Path::new("t.csv"), &opts).unwrap();
        let mut got = Vec::new();
        while let Some(b) = s.next_block(7).unwrap() {
            assert!((1..=7).contains(&b.time.len()));
            for k in 0..b.time.len() {
                got.push((b.lines[k], b.time[k], b.channels[0][k]));
            }
        }
        assert_eq!(got, want);
        let whole = read_from(reader(), Path::new("t.csv"), &opts).unwrap();
        let a: Vec<f64> = want.iter().map(|w| w.2).collect();
        assert_eq!(whole.signal.unwrap().channels[0].data, a);
    }

    /// Rows gathered past several 4 MB blocks and 1024-line chunks, parsed
    /// in parallel: every value where the formula puts it, blank lines
    /// skipped, and of two bad cells the one earlier in the file reported
    /// (at its line), whichever chunk meets it first.
    #[test]
    fn rows_parsed_in_parallel_chunks_keep_file_order() {
        let rows = 250_000; // ~14 MB: four gathered blocks
        let (text, _) = long_file(rows, &[]);
        assert!(text.len() > 3 * GATHER_BYTES);
        let t = parse(&text).unwrap();
        let s = t.signal.unwrap();
        let m = t.markers.unwrap();
        assert_eq!(s.len(), rows);
        for i in (0..rows).step_by(131).chain([rows - 1]) {
            assert_eq!(s.channels[0].data[i], -value(i) * 1e-3, "row {i}");
            assert_eq!(s.channels[1].data[i], value(i) * 1e-3, "row {i}");
            assert_eq!(m.positions[0][i][0], value(i) * 10.0 * 1e-3, "row {i}");
        }
        let (text, lines) = long_file(rows, &[200_001, 150_000]);
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains(&format!("t.csv:{}:3", lines[150_000])), "{e}");
    }

    #[test]
    fn a_time_column_in_ms_is_read_in_s() {
        let t = parse("time [ms],LES\n0,1\n0.5,2\n1.0,3\n").unwrap();
        assert_eq!(t.time.unwrap(), [0.0, 0.0005, 0.001]);
        assert!((t.signal.unwrap().rate_hz - 2000.0).abs() < 1e-6);
        let e = parse("time [h],LES\n0,1\n1,2\n").unwrap_err().to_string();
        assert!(e.contains("unknown unit `h`") && e.contains("s, ms"), "{e}");
    }

    #[test]
    fn channels_markers_units_and_time() {
        let t = parse("time,LES [mV],TES,T12_x [mm],T12_y [mm],T12_z [mm]\n0.5,1,2,10,20,30\n0.51,3,,40,50,60\n").unwrap();
        let s = t.signal.unwrap();
        assert!((s.rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(s.start_s, 0.5);
        assert_eq!(s.channels[0].data, vec![1e-3, 3e-3]);
        assert!(s.channels[1].data[1].is_nan());
        let m = t.markers.unwrap();
        assert_eq!(m.names, vec!["T12"]);
        assert_eq!(m.positions[0][1], [0.04, 0.05, 0.06]);
    }

    #[test]
    fn missing_axis_is_an_error() {
        let e = parse("t,A_x,A_y\n0,1,2\n").unwrap_err();
        assert!(e.to_string().contains("A_z"), "{e}");
    }

    #[test]
    fn jitter_is_an_error_with_line() {
        let e = parse("t,a\n0,1\n0.01,1\n0.026,1\n0.03,1\n").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
    }

    #[test]
    fn no_time_needs_a_rate() {
        let e = parse("a,b\n1,2\n").unwrap_err();
        assert!(matches!(e.kind, ErrorKind::NoTime));
        let t = read_from(
            &b"a,b\n1,2\n3,4\n"[..],
            Path::new("t.csv"),
            &TidyOptions {
                rate_hz: Some(2000.0),
                ..TidyOptions::default()
            },
        )
        .unwrap();
        assert_eq!(t.signal.unwrap().rate_hz, 2000.0);
    }
}
