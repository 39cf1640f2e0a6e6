//! Vicon Nexus CSV exports ("C3D-derived CSV").
//!
//! Layout: one or more sections, each
//! ```text
//! <name>                      Devices | Trajectories | Model Outputs | ...
//! <rate>                      Hz
//! ,,<group>,,,<group>,...     device or marker name in the first column of its group
//! Frame,Sub Frame,X,Y,Z,...   components
//! ,,mm,mm,mm,...              units
//! 1,0,752.445,,,...           data; empty cell = gap (NaN)
//! <blank line>                ends the section
//! ```
//! Quirks handled: leading blank lines, CRLF, rows padded with delimiters, `,` or `;`
//! delimiter (with `;`, a decimal comma is accepted; sniffed from the first row
//! that holds either, so a bare `Devices` first row does not decide it), `Subject:Marker` prefixes
//! (stripped unless [`ViconOptions::keep_subject_prefix`]), a first frame other than
//! 1, and `Sub Frame` running `0..device_rate/camera_rate`, checked against both
//! rates. Values are converted to SI while they are read.
//!
//! The reader streams: one line buffer is reused, cells are byte slices, and each
//! value goes straight into its column.

mod stream;

pub use stream::DeviceStream;

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use super::error::{ErrorKind, IngestError};
use super::lines::{
    LineReader, header_cells, is_blank, is_blank_any, sniff_delimiter, sniff_head,
    width_without_padding,
};
use super::number::parse_f64;
use super::rows;
use crate::model::{Channel, Markers, Signal};
use crate::units::{Quantity, Unit, known_units, parse_unit};

/// Reader options.
#[derive(Debug, Clone, Default)]
pub struct ViconOptions {
    /// Keep `Subject:` prefixes of marker names (default: strip them).
    pub keep_subject_prefix: bool,
}

/// What a section holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionKind {
    /// Groups of X, Y, Z columns (trajectories, model outputs).
    Markers,
    /// Device channels (analog, EMG, force plates).
    Analog,
}

/// One data column of a section, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Marker or device name (prefix stripped unless kept).
    pub group: String,
    /// Component (`X`, `EMG1`, ...).
    pub component: String,
    /// Declared unit and its SI factor.
    pub unit: Unit,
    /// Values, SI; NaN = gap.
    pub data: Vec<f64>,
}

/// One section of an export.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// Name as written (`Devices`, `Trajectories`, ...).
    pub name: String,
    /// Markers or analog.
    pub kind: SectionKind,
    /// Sampling rate of the section.
    pub rate_hz: f64,
    /// First camera frame number.
    pub first_frame: i64,
    /// Number of camera frames.
    pub frames: usize,
    /// Samples per camera frame (1 for trajectories).
    pub per_frame: usize,
    /// Data columns (Frame and Sub Frame excluded).
    pub columns: Vec<Column>,
    /// Line of the section name.
    pub line: usize,
}

impl Section {
    /// Number of samples per column.
    pub fn samples(&self) -> usize {
        self.columns.first().map_or(0, |c| c.data.len())
    }
}

/// A parsed export: its sections in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct ViconCsv {
    /// Sections in file order.
    pub sections: Vec<Section>,
}

/// Read an export from a file.
pub fn read(path: &Path, opts: &ViconOptions) -> Result<ViconCsv, IngestError> {
    let file = File::open(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
    let size = file.metadata().ok().map(|m| m.len());
    read_impl(BufReader::with_capacity(1 << 16, file), path, opts, size)
}

/// Read an export held in memory; `path` is used in messages.
pub fn parse(bytes: &[u8], path: &Path, opts: &ViconOptions) -> Result<ViconCsv, IngestError> {
    read_impl(bytes, path, opts, Some(bytes.len() as u64))
}

/// Read an export from any buffered reader; `path` is used in messages.
pub fn read_from<R: BufRead + Send>(
    reader: R,
    path: &Path,
    opts: &ViconOptions,
) -> Result<ViconCsv, IngestError> {
    read_impl(reader, path, opts, None)
}

/// `size_hint`: the file's length, to size the columns once instead of growing
/// them.
fn read_impl<R: BufRead + Send>(
    reader: R,
    path: &Path,
    opts: &ViconOptions,
    size_hint: Option<u64>,
) -> Result<ViconCsv, IngestError> {
    let mut reader = reader;
    let mut delim = head_delimiter(&mut reader, path)?;
    let mut lines = LineReader::new(reader);
    let mut sections = Vec::new();
    while let Some((name_cells, line_no, d)) = next_section(&mut lines, &mut delim, path)? {
        let section = read_section(&mut lines, path, opts, d, name_cells, line_no, size_hint)?;
        sections.push(section);
    }
    if sections.is_empty() {
        return Err(IngestError::file(path, ErrorKind::Empty));
    }
    check_rates(&sections, path)?;
    Ok(ViconCsv { sections })
}

/// The file's delimiter, from the rows at its start ([`sniff_head`]: a bare
/// `Devices` row does not tell; the rows after it do), without consuming
/// them; `None` when the reader's buffer holds no row with a delimiter.
fn head_delimiter<R: BufRead>(reader: &mut R, path: &Path) -> Result<Option<u8>, IngestError> {
    let head = reader
        .fill_buf()
        .map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
    Ok(sniff_head(head))
}

/// The next section's first line (blank lines before it skipped): its
/// cells, its line number and the file's delimiter (kept in `delim`: from
/// [`head_delimiter`], else sniffed from the file's first line that is not
/// blank); `None` at the end.
fn next_section<R: BufRead>(
    lines: &mut LineReader<R>,
    delim: &mut Option<u8>,
    path: &Path,
) -> Result<Option<(Vec<String>, usize, u8)>, IngestError> {
    let io = |e: std::io::Error| IngestError::file(path, ErrorKind::Io(e));
    while let Some(l) = lines.next_line().map_err(io)? {
        if delim.is_none() && is_blank_any(l.text) {
            continue;
        }
        let d = *delim.get_or_insert_with(|| sniff_delimiter(l.text));
        if !is_blank(l.text, d) {
            return Ok(Some((header_cells(l.text, d), l.no, d)));
        }
    }
    Ok(None)
}

/// Read one section: its five header rows, then its data rows.
fn read_section<R: BufRead + Send>(
    lines: &mut LineReader<R>,
    path: &Path,
    opts: &ViconOptions,
    d: u8,
    name_cells: Vec<String>,
    name_line: usize,
    size_hint: Option<u64>,
) -> Result<Section, IngestError> {
    let (mut section, width) = section_header(lines, path, opts, d, &name_cells, name_line)?;
    read_rows(lines, path, d, width, &mut section, size_hint)?;
    Ok(section)
}

/// A section's five header rows, checked: the section without data, and
/// the cells of its header (Frame and Sub Frame included).
fn section_header<R: BufRead + Send>(
    lines: &mut LineReader<R>,
    path: &Path,
    opts: &ViconOptions,
    d: u8,
    name_cells: &[String],
    name_line: usize,
) -> Result<(Section, usize), IngestError> {
    let name = section_name(path, name_cells, name_line)?;

    // rate row
    let (rate_line, rate_cells) = header_row(lines, path, d, name_line + 1, "rate row")?;
    let rate_hz = section_rate(path, d, rate_line, &rate_cells)?;

    // names row
    let names_line = rate_line + 1;
    let (_, names) = header_row(
        lines,
        path,
        d,
        names_line,
        "names row (device or marker names)",
    )?;

    // components row
    let comp_line = names_line + 1;
    let (_, comps) = header_row(
        lines,
        path,
        d,
        comp_line,
        "components row (`Frame,Sub Frame,...`)",
    )?;
    let width = check_components(path, &comps, comp_line)?;

    // units row
    let units_line = comp_line + 1;
    let (_, units) = header_row(lines, path, d, units_line, "units row")?;
    check_units(path, &units, units_line)?;

    let columns = build_columns(
        path, opts, &names, &comps, &units, width, names_line, units_line,
    )?;
    let kind = checked_kind(path, &name, &columns, comp_line)?;
    check_duplicates(path, &columns, kind, names_line)?;

    let section = Section {
        name,
        kind,
        rate_hz,
        first_frame: 0,
        frames: 0,
        per_frame: 0,
        columns,
        line: name_line,
    };
    Ok((section, width))
}

/// The section name (first cell of its first line): not empty, not a number.
fn section_name(
    path: &Path,
    name_cells: &[String],
    name_line: usize,
) -> Result<String, IngestError> {
    let name = name_cells[0].clone();
    if name.is_empty() || parse_f64(name.as_bytes(), false).is_some() {
        return Err(IngestError::at(
            path,
            name_line,
            1,
            ErrorKind::MissingHeader {
                expected: "section name (e.g. `Trajectories` or `Devices`)",
                found: name,
            },
        ));
    }
    Ok(name)
}

/// The next line's number and header cells; at the end of the file, a missing-row error.
fn header_row<R: BufRead + Send>(
    lines: &mut LineReader<R>,
    path: &Path,
    d: u8,
    line_no: usize,
    expected: &'static str,
) -> Result<(usize, Vec<String>), IngestError> {
    let io = |e: std::io::Error| IngestError::file(path, ErrorKind::Io(e));
    match lines.next_line().map_err(io)? {
        Some(l) => Ok((l.no, header_cells(l.text, d))),
        None => Err(IngestError::at_line(
            path,
            line_no,
            ErrorKind::MissingHeader {
                expected,
                found: "end of file".to_string(),
            },
        )),
    }
}

/// The rate in the rate row's first cell (finite, > 0).
fn section_rate(
    path: &Path,
    d: u8,
    rate_line: usize,
    rate_cells: &[String],
) -> Result<f64, IngestError> {
    parse_f64(rate_cells[0].as_bytes(), d == b';')
        .filter(|r| *r > 0.0 && r.is_finite())
        .ok_or_else(|| {
            IngestError::at(
                path,
                rate_line,
                1,
                ErrorKind::BadRate {
                    found: rate_cells[0].clone(),
                },
            )
        })
}

/// Check the components row (`Frame,Sub Frame,...`); its width without padding.
fn check_components(path: &Path, comps: &[String], comp_line: usize) -> Result<usize, IngestError> {
    let is_frame = comps
        .first()
        .is_some_and(|c| c.eq_ignore_ascii_case("frame"));
    let is_sub = comps
        .get(1)
        .is_some_and(|c| c.eq_ignore_ascii_case("sub frame"));
    if !is_frame || !is_sub {
        return Err(IngestError::at(
            path,
            comp_line,
            if is_frame { 2 } else { 1 },
            ErrorKind::MissingHeader {
                expected: "components row starting `Frame,Sub Frame`",
                found: comps.iter().take(3).cloned().collect::<Vec<_>>().join(","),
            },
        ));
    }
    let width = width_without_padding(comps);
    if width < 3 {
        return Err(IngestError::at_line(
            path,
            comp_line,
            ErrorKind::MissingHeader {
                expected: "components row with at least one data column",
                found: comps.join(","),
            },
        ));
    }
    Ok(width)
}

/// Check that the units row leaves the frame columns empty and names a unit.
fn check_units(path: &Path, units: &[String], units_line: usize) -> Result<(), IngestError> {
    if !units.first().is_some_and(String::is_empty) || units.iter().skip(2).all(String::is_empty) {
        return Err(IngestError::at_line(
            path,
            units_line,
            ErrorKind::MissingHeader {
                expected: "units row (`,,mm,mm,...`)",
                found: units.iter().take(4).cloned().collect::<Vec<_>>().join(","),
            },
        ));
    }
    Ok(())
}

/// The kind of a section's columns; a `Trajectories` section must be markers.
fn checked_kind(
    path: &Path,
    name: &str,
    columns: &[Column],
    comp_line: usize,
) -> Result<SectionKind, IngestError> {
    let kind = section_kind(columns);
    if name.eq_ignore_ascii_case("trajectories") && kind != SectionKind::Markers {
        let (marker, found) = first_non_xyz(columns);
        return Err(IngestError::at_line(
            path,
            comp_line,
            ErrorKind::NotXyz { marker, found },
        ));
    }
    Ok(kind)
}

#[allow(clippy::too_many_arguments)]
fn build_columns(
    path: &Path,
    opts: &ViconOptions,
    names: &[String],
    comps: &[String],
    units: &[String],
    width: usize,
    names_line: usize,
    units_line: usize,
) -> Result<Vec<Column>, IngestError> {
    let mut columns = Vec::with_capacity(width - 2);
    let mut group: Option<String> = None;
    for j in 2..width {
        if let Some(n) = names.get(j).filter(|n| !n.is_empty()) {
            group = Some(if opts.keep_subject_prefix {
                n.clone()
            } else {
                strip_prefix(n).to_string()
            });
        }
        let Some(g) = group.clone() else {
            return Err(IngestError::at(
                path,
                names_line,
                j + 1,
                ErrorKind::Unnamed { column: j + 1 },
            ));
        };
        let component = comps[j].clone();
        let declared = units.get(j).map_or("", String::as_str);
        let unit = parse_unit(declared).ok_or_else(|| {
            IngestError::at(
                path,
                units_line,
                j + 1,
                ErrorKind::UnknownUnit {
                    unit: declared.to_string(),
                    column: format!("{g} {component}"),
                    expected: known_unit_list(),
                },
            )
        })?;
        columns.push(Column {
            group: g,
            component,
            unit,
            data: Vec::new(),
        });
    }
    Ok(columns)
}

fn known_unit_list() -> String {
    let mut all = known_units(Quantity::Length);
    all.extend(known_units(Quantity::Voltage));
    all.extend(known_units(Quantity::Angle));
    all.extend(known_units(Quantity::Force));
    all.extend(known_units(Quantity::Moment));
    all.join(", ")
}

/// `Subject:Marker` -> `Marker`.
pub(crate) fn strip_prefix(name: &str) -> &str {
    name.rsplit_once(':').map_or(name, |(_, m)| m)
}

fn section_kind(columns: &[Column]) -> SectionKind {
    if !columns.len().is_multiple_of(3) {
        return SectionKind::Analog;
    }
    let xyz = columns.chunks(3).all(|c| {
        c[0].group == c[1].group
            && c[1].group == c[2].group
            && c[0].component.eq_ignore_ascii_case("x")
            && c[1].component.eq_ignore_ascii_case("y")
            && c[2].component.eq_ignore_ascii_case("z")
    });
    if xyz {
        SectionKind::Markers
    } else {
        SectionKind::Analog
    }
}

fn first_non_xyz(columns: &[Column]) -> (String, String) {
    let mut i = 0;
    while i < columns.len() {
        let g = &columns[i].group;
        let comps: Vec<&str> = columns[i..]
            .iter()
            .take_while(|c| &c.group == g)
            .map(|c| c.component.as_str())
            .collect();
        if comps.len() != 3
            || !comps[0].eq_ignore_ascii_case("x")
            || !comps[1].eq_ignore_ascii_case("y")
            || !comps[2].eq_ignore_ascii_case("z")
        {
            return (g.clone(), comps.join(","));
        }
        i += comps.len();
    }
    (String::new(), String::new())
}

fn check_duplicates(
    path: &Path,
    columns: &[Column],
    kind: SectionKind,
    names_line: usize,
) -> Result<(), IngestError> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let step = if kind == SectionKind::Markers { 3 } else { 1 };
    for (k, c) in columns.iter().enumerate().step_by(step) {
        let key = if kind == SectionKind::Markers {
            c.group.clone()
        } else {
            format!("{} - {}", c.group, c.component)
        };
        let col = k + 3;
        if let Some(&first) = seen.get(&key) {
            return Err(IngestError::at(
                path,
                names_line,
                col,
                ErrorKind::DuplicateName {
                    name: key,
                    first_column: first,
                },
            ));
        }
        seen.insert(key, col);
    }
    Ok(())
}

/// Frame / sub-frame bookkeeping of a section's rows.
#[derive(Debug)]
struct FrameCheck {
    rows: usize,
    frame0: i64,
    cur_frame: i64,
    in_frame: usize,
    per_frame: Option<usize>,
}

impl FrameCheck {
    fn new(kind: SectionKind) -> Self {
        FrameCheck {
            rows: 0,
            frame0: 0,
            cur_frame: 0,
            in_frame: 0,
            per_frame: (kind == SectionKind::Markers).then_some(1),
        }
    }

    /// Check the next row's frame and sub frame.
    fn next(
        &mut self,
        path: &Path,
        line_no: usize,
        frame: i64,
        sub: i64,
    ) -> Result<(), IngestError> {
        if self.rows == 0 {
            self.frame0 = frame;
            self.cur_frame = frame;
            self.in_frame = 0;
        } else if frame != self.cur_frame {
            let expected = if frame != self.cur_frame + 1 {
                Some(self.cur_frame + 1)
            } else {
                match self.per_frame {
                    None => {
                        self.per_frame = Some(self.in_frame);
                        None
                    }
                    Some(p) if p != self.in_frame => Some(self.cur_frame),
                    Some(_) => None,
                }
            };
            if let Some(expected) = expected {
                return Err(IngestError::at(
                    path,
                    line_no,
                    1,
                    ErrorKind::FrameSequence {
                        previous: self.cur_frame,
                        expected,
                        found: frame,
                    },
                ));
            }
            self.cur_frame = frame;
            self.in_frame = 0;
        }
        let expected_sub = self.in_frame as i64;
        let limit_ok = self.per_frame.is_none_or(|p| self.in_frame < p);
        if sub != expected_sub || !limit_ok {
            return Err(IngestError::at(
                path,
                line_no,
                2,
                ErrorKind::SubFrame {
                    frame,
                    expected: if limit_ok { expected_sub } else { 0 },
                    found: sub,
                    per_frame: self.per_frame.unwrap_or(self.in_frame),
                },
            ));
        }
        self.in_frame += 1;
        self.rows += 1;
        Ok(())
    }

    /// The first error in file order of a block whose parse failed with `e`.
    fn first_error(
        &mut self,
        path: &Path,
        block: &rows::Block,
        layout: &rows::Layout<'_>,
        e: IngestError,
    ) -> IngestError {
        for (no, frame, sub) in block.frames_before(layout, e.line.unwrap_or(usize::MAX)) {
            if let Err(f) = self.next(path, no, frame, sub) {
                return f;
            }
        }
        e
    }

    /// Check a section's rows once all are read; the sub frames per frame.
    fn finish(
        &self,
        path: &Path,
        section: &Section,
        last_line: usize,
    ) -> Result<usize, IngestError> {
        if self.rows == 0 {
            return Err(IngestError::at_line(
                path,
                section.line,
                ErrorKind::NoData {
                    section: section.name.clone(),
                },
            ));
        }
        let per_frame = self.per_frame.unwrap_or(self.in_frame);
        if self.in_frame != per_frame {
            return Err(IngestError::at_line(
                path,
                last_line,
                ErrorKind::Other(format!(
                    "the last camera frame {} of section `{}` has {} of {per_frame} sub frames (truncated file?)",
                    self.cur_frame, section.name, self.in_frame
                )),
            ));
        }
        Ok(per_frame)
    }
}

/// Read a section's data rows into its columns and set its frame counts.
fn read_rows<R: BufRead + Send>(
    lines: &mut LineReader<R>,
    path: &Path,
    d: u8,
    width: usize,
    section: &mut Section,
    size_hint: Option<u64>,
) -> Result<(), IngestError> {
    let (names, factors) = column_names_and_factors(section);
    let layout = rows::Layout {
        delim: d,
        width,
        decimal_comma: d == b';',
        factors: &factors,
        names: &names,
    };
    let mut check = FrameCheck::new(section.kind);
    let last_line = read_blocks(lines, path, &layout, section, &mut check, size_hint)?;
    let per_frame = check.finish(path, section, last_line)?;
    section.first_frame = check.frame0;
    section.per_frame = per_frame;
    section.frames = check.rows / per_frame;
    Ok(())
}

/// The data columns' names (for messages) and factors to SI.
fn column_names_and_factors(section: &Section) -> (Vec<String>, Vec<f64>) {
    let names = section
        .columns
        .iter()
        .map(|c| format!("{} {}", c.group, c.component))
        .collect();
    let factors = section.columns.iter().map(|c| c.unit.to_si).collect();
    (names, factors)
}

/// Read, parse, check and append the rows block by block; the last line read.
fn read_blocks<R: BufRead + Send>(
    lines: &mut LineReader<R>,
    path: &Path,
    layout: &rows::Layout<'_>,
    section: &mut Section,
    check: &mut FrameCheck,
    size_hint: Option<u64>,
) -> Result<usize, IngestError> {
    let d = layout.delim;
    let mut last_line = section.line;
    let io = |e: std::io::Error| IngestError::file(path, ErrorKind::Io(e));
    // Fill a block with lines; false once the section or the file has ended.
    let fill = |block: &mut rows::Block, lines: &mut LineReader<R>| block.fill(lines, d);
    // Three blocks in flight: while this block is parsed (its chunks go to
    // whichever thread is free), the next one is read and the previous one's
    // rows are checked and appended to the columns (the append writes the
    // columns' fresh memory, about a fifth of the time, so it must not wait
    // for the parse). Errors keep file order: the previous block's first,
    // then this block's, then a read error further on.
    let mut prev = rows::Block::default();
    let mut block = rows::Block::default();
    let mut next = rows::Block::default();
    let mut pending: Option<Vec<rows::Parsed>> = None;
    let mut reserved = false;
    let mut more = fill(&mut block, lines).map_err(io)?;
    loop {
        if let Some(k) = block.len().checked_sub(1) {
            last_line = block.line_no(k);
        }
        if !reserved && more {
            reserve_columns(section, size_hint, &block);
            reserved = true;
        }
        let ((read, appended), parsed) = rayon::join(
            || {
                rayon::join(
                    || more.then(|| fill(&mut next, lines)),
                    || match pending.take() {
                        Some(p) => append_rows(path, &prev, p, section, check),
                        None => Ok(()),
                    },
                )
            },
            || block.parse(path, layout),
        );
        appended?;
        let parsed = match parsed {
            Ok(p) => p,
            Err(e) => return Err(check.first_error(path, &block, layout, e)),
        };
        match read {
            None => {
                append_rows(path, &block, parsed, section, check)?;
                break;
            }
            Some(r) => more = r.map_err(io)?,
        }
        pending = Some(parsed);
        // the parsed block waits for its append, the read one is parsed next
        std::mem::swap(&mut prev, &mut block);
        std::mem::swap(&mut block, &mut next);
        next.clear();
    }
    Ok(last_line)
}

/// Size the columns once for the rest of the file, from its length.
fn reserve_columns(section: &mut Section, size_hint: Option<u64>, block: &rows::Block) {
    if let Some(size) = size_hint {
        let rows = (size as f64 / block.bytes_per_line()) as usize;
        for c in section.columns.iter_mut() {
            c.data.reserve(rows.saturating_sub(c.data.len()));
        }
    }
}

/// Check a parsed block's frames and append its values to the columns.
fn append_rows(
    path: &Path,
    block: &rows::Block,
    parsed: Vec<rows::Parsed>,
    section: &mut Section,
    check: &mut FrameCheck,
) -> Result<(), IngestError> {
    let mut k = 0;
    for parsed in parsed {
        for (&frame, &sub) in parsed.frames.iter().zip(&parsed.subs) {
            check.next(path, block.line_no(k), frame, sub)?;
            k += 1;
        }
        for (col, data) in section.columns.iter_mut().zip(parsed.columns) {
            col.data.extend_from_slice(&data);
        }
    }
    Ok(())
}

/// Check every analog section's sub-frame count against the camera rate.
fn check_rates(sections: &[Section], path: &Path) -> Result<(), IngestError> {
    let Some(camera) = sections.iter().find(|s| s.kind == SectionKind::Markers) else {
        return Ok(());
    };
    for s in sections.iter().filter(|s| s.kind == SectionKind::Analog) {
        check_sub_frames(path, s, camera.rate_hz)?;
    }
    Ok(())
}

/// An analog section's sub frames per frame against its rate over the camera rate.
fn check_sub_frames(path: &Path, s: &Section, camera_hz: f64) -> Result<(), IngestError> {
    let ratio = s.rate_hz / camera_hz;
    if s.frames > 1 && (ratio - s.per_frame as f64).abs() > 1e-6 * ratio.max(1.0) {
        return Err(IngestError::at(
            path,
            s.line + 1,
            1,
            ErrorKind::SubFrameRate {
                section: s.name.clone(),
                per_frame: s.per_frame,
                device_hz: s.rate_hz,
                camera_hz,
                ratio,
            },
        ));
    }
    Ok(())
}

impl ViconCsv {
    /// The camera rate: the rate of the first trajectory section, else the first
    /// device rate divided by its sub frames per frame.
    pub fn camera_rate(&self) -> Option<f64> {
        if let Some(m) = self
            .sections
            .iter()
            .find(|s| s.kind == SectionKind::Markers)
        {
            return Some(m.rate_hz);
        }
        self.sections
            .first()
            .map(|s| s.rate_hz / s.per_frame.max(1) as f64)
    }

    /// The marker trajectories (the `Trajectories` section, else the first section
    /// of X/Y/Z groups that is not `Model Outputs`), in metres.
    pub fn markers(&self, path: &Path) -> Result<Option<Markers>, IngestError> {
        let section = self
            .sections
            .iter()
            .find(|s| s.name.eq_ignore_ascii_case("trajectories"))
            .or_else(|| {
                self.sections.iter().find(|s| {
                    s.kind == SectionKind::Markers && !s.name.eq_ignore_ascii_case("model outputs")
                })
            });
        let Some(s) = section else {
            return Ok(None);
        };
        let mut names = Vec::with_capacity(s.columns.len() / 3);
        let mut positions = Vec::with_capacity(s.columns.len() / 3);
        for (k, c) in s.columns.chunks(3).enumerate() {
            for axis in c {
                if axis.unit.quantity != Quantity::Length {
                    return Err(IngestError::at(
                        path,
                        s.line + 4,
                        3 * k + 3,
                        ErrorKind::WrongUnit {
                            unit: axis.unit.declared.clone(),
                            column: format!("{} {}", axis.group, axis.component),
                            expected: "length (m, cm, mm)",
                        },
                    ));
                }
            }
            names.push(c[0].group.clone());
            positions.push(
                (0..c[0].data.len())
                    .map(|f| [c[0].data[f], c[1].data[f], c[2].data[f]])
                    .collect(),
            );
        }
        Ok(Some(Markers {
            descriptions: Vec::new(),
            events: Vec::new(),
            rate_hz: s.rate_hz,
            first_frame: s.first_frame,
            start_s: (s.first_frame - 1) as f64 / s.rate_hz,
            names,
            positions,
        }))
    }

    fn device_index(&self) -> Option<usize> {
        self.sections
            .iter()
            .position(|s| s.name.eq_ignore_ascii_case("devices"))
            .or_else(|| {
                self.sections
                    .iter()
                    .position(|s| s.kind == SectionKind::Analog)
            })
    }

    /// The device channels of the `Devices` section (else the first analog
    /// section), in SI units (a copy; [`ViconCsv::into_parts`] moves them).
    pub fn signal(&self) -> Option<Signal> {
        let s = self.sections[self.device_index()?].clone();
        Some(section_to_signal(s, self.camera_rate()))
    }

    /// Split into the device signal and the trajectories, moving the data.
    pub fn into_parts(
        mut self,
        path: &Path,
    ) -> Result<(Option<Signal>, Option<Markers>), IngestError> {
        let markers = self.markers(path)?;
        let camera = self.camera_rate();
        let signal = self
            .device_index()
            .map(|i| section_to_signal(self.sections.swap_remove(i), camera));
        Ok((signal, markers))
    }
}

/// Device channels are named `<device> - <component>`; the start time is that of
/// the first camera frame.
fn section_to_signal(s: Section, camera_hz: Option<f64>) -> Signal {
    let camera = camera_hz.unwrap_or(s.rate_hz);
    Signal {
        rate_hz: s.rate_hz,
        start_s: (s.first_frame - 1) as f64 / camera,
        channels: s
            .columns
            .into_iter()
            .map(|c| Channel {
                description: String::new(),
                name: if c.component.is_empty() {
                    c.group.clone()
                } else {
                    format!("{} - {}", c.group, c.component)
                },
                component: c.component,
                unit: c.unit,
                data: c.data,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ViconCsv, IngestError> {
        read_from(
            text.as_bytes(),
            Path::new("t.csv"),
            &ViconOptions::default(),
        )
    }

    const TWO_SECTIONS: &str = "\r\n\r\nDevices,,,\r\n1000,,,\r\n,,EMG - Sensor,\r\nFrame,Sub Frame,TES,LES\r\n,,mV,uV\r\n5,0,1.5,2\r\n5,1,1E-3,\r\n6,0,3,4\r\n6,1,5,6\r\n,,,\r\nTrajectories,,,,\r\n500,,,,\r\n,,Sub:T12,,\r\nFrame,Sub Frame,X,Y,Z\r\n,,mm,mm,mm\r\n5,0,1,2,3\r\n6,0,,,\r\n";

    #[test]
    fn reads_two_sections_with_units_and_gaps() {
        let v = parse(TWO_SECTIONS).unwrap();
        assert_eq!(v.sections.len(), 2);
        let dev = &v.sections[0];
        assert_eq!(dev.kind, SectionKind::Analog);
        assert_eq!(dev.per_frame, 2);
        assert_eq!(dev.frames, 2);
        assert_eq!(dev.first_frame, 5);
        assert_eq!(dev.columns[0].data, vec![1.5e-3, 1e-6, 3e-3, 5e-3]);
        assert!(dev.columns[1].data[1].is_nan());
        let m = v.markers(Path::new("t.csv")).unwrap().unwrap();
        assert_eq!(m.names, vec!["T12"]);
        assert_eq!(m.first_frame, 5);
        assert!((m.start_s - 4.0 / 500.0).abs() < 1e-15);
        assert_eq!(m.positions[0][0], [1e-3, 2e-3, 3e-3]);
        assert!(m.positions[0][1][0].is_nan());
        let s = v.signal().unwrap();
        assert_eq!(s.channels[0].name, "EMG - Sensor - TES");
        assert_eq!(s.resolve("LES"), Ok(1));
        assert!((s.start_s - 4.0 / 500.0).abs() < 1e-15);
    }

    #[test]
    fn semicolons_and_decimal_commas() {
        let text = "Trajectories;;;;\n100;;;;\n;;A;;\nFrame;Sub Frame;X;Y;Z\n;;m;m;m\n1;0;1,5;2;3\n2;0;4;5;6\n";
        let v = parse(text).unwrap();
        assert_eq!(v.sections[0].columns[0].data, vec![1.5, 4.0]);
    }

    /// A `;` export whose first rows hold no delimiter (`Devices`, `1000`)
    /// reads as the `,` export of the same numbers, whole and streamed.
    #[test]
    fn semicolons_after_a_bare_first_row() {
        let bare = TWO_SECTIONS
            .replace("Devices,,,\r\n1000,,,", "Devices\r\n1000")
            .replace("Trajectories,,,,\r\n500,,,,", "Trajectories\r\n500");
        let semi = bare.replace(',', ";").replace("1.5", "1,5");
        let want = parse(TWO_SECTIONS).unwrap();
        // (Debug text: the gaps' NaN are equal there, and every value is
        // written with its shortest round-trip digits)
        let text = |v: &ViconCsv| format!("{v:?}");
        assert_eq!(text(&parse(&bare).unwrap()), text(&want));
        assert_eq!(text(&parse(&semi).unwrap()), text(&want));
        let path = std::env::temp_dir().join(format!("spinelab-semi-{}.csv", std::process::id()));
        std::fs::write(&path, &semi).unwrap();
        let mut s = DeviceStream::open(&path, &ViconOptions::default())
            .unwrap()
            .unwrap();
        let block = s.next_block().unwrap().unwrap();
        std::fs::remove_file(&path).unwrap();
        let bits = |c: &[f64]| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let dev = &want.sections[0];
        assert_eq!(block.len(), dev.columns.len());
        for (got, col) in block.iter().zip(&dev.columns) {
            assert_eq!(bits(got), bits(&col.data));
        }
    }

    #[test]
    fn sub_frames_must_match_rates() {
        let text = TWO_SECTIONS.replace("Trajectories,,,,\r\n500", "Trajectories,,,,\r\n250");
        let e = parse(&text).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::SubFrameRate { .. }), "{e}");
        assert_eq!(e.line, Some(4));
    }

    #[test]
    fn prefix_kept_on_request() {
        let v = read_from(
            TWO_SECTIONS.as_bytes(),
            Path::new("t.csv"),
            &ViconOptions {
                keep_subject_prefix: true,
            },
        )
        .unwrap();
        assert_eq!(
            v.markers(Path::new("t.csv")).unwrap().unwrap().names,
            vec!["Sub:T12"]
        );
    }
}
