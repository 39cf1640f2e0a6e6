//! The device section of a Vicon Nexus CSV export read block by block, so
//! that a recording of any length is processed in bounded memory
//! (`spinelab emg --stream`).
//!
//! Two passes over the file. The first reads every section's five header
//! rows, checked as the whole-file reader checks them, and steps over their
//! data rows: it finds the device section (`Devices`, else the first analog
//! section, as [`super::ViconCsv::signal`]) and the camera rate (the first
//! trajectory section's). The second reads the device section's rows in the
//! whole-file reader's blocks (~4 MB of lines, parsed in parallel chunks),
//! checks their frames and sub frames as they come, and at the section's end
//! checks the last frame's sub frames and the sub frames per frame against
//! the two rates. Values are in SI units, as the whole-file reader gives
//! them; the time origin is that of the first camera frame.
//!
//! What the stream does not do: the data rows of the other sections are not
//! parsed, so a bad cell among the trajectories, which the whole-file reader
//! refuses, is not reported; without a trajectory section the camera rate
//! is the device rate over its sub frames, which needs the device section to
//! be the file's first (else the stream refuses the file).

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use super::{
    FrameCheck, Section, SectionKind, ViconOptions, append_rows, check_sub_frames,
    column_names_and_factors, head_delimiter, next_section, section_header, section_to_signal,
};
use crate::ingest::error::{ErrorKind, IngestError};
use crate::ingest::lines::{LineReader, header_cells};
use crate::ingest::rows;
use crate::model::Signal;

/// An export's device section, read a block of rows at a time.
#[derive(Debug)]
pub struct DeviceStream<R> {
    path: PathBuf,
    lines: LineReader<R>,
    delim: u8,
    /// Header cells, Frame and Sub Frame included.
    width: usize,
    /// The section: its columns hold one block's values at a time.
    section: Section,
    names: Vec<String>,
    factors: Vec<f64>,
    check: FrameCheck,
    /// The first trajectory section's rate.
    camera_hz: Option<f64>,
    block: rows::Block,
    last_line: usize,
    done: bool,
}

fn open_file(path: &Path) -> Result<BufReader<File>, IngestError> {
    let file = File::open(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
    Ok(BufReader::with_capacity(1 << 16, file))
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> IngestError + '_ {
    move |e| IngestError::file(path, ErrorKind::Io(e))
}

impl DeviceStream<BufReader<File>> {
    /// Open `path`: the first pass ([`section_heads`]), then the device
    /// section's header rows. `None` when the file has no device section.
    pub fn open(path: &Path, opts: &ViconOptions) -> Result<Option<Self>, IngestError> {
        let (heads, delim) = section_heads(open_file(path)?, path, opts)?;
        let device = heads
            .iter()
            .position(|s| s.name.eq_ignore_ascii_case("devices"))
            .or_else(|| heads.iter().position(|s| s.kind == SectionKind::Analog));
        let Some(k) = device else {
            return Ok(None);
        };
        let camera_hz = heads
            .iter()
            .find(|s| s.kind == SectionKind::Markers)
            .map(|s| s.rate_hz);
        if camera_hz.is_none() && k > 0 {
            let why = format!(
                "the stream takes the camera rate from the trajectories, or from the device section `{}` when it is the file's first; this file has neither (read it without --stream)",
                heads[k].name
            );
            return Err(IngestError::at_line(
                path,
                heads[k].line,
                ErrorKind::Other(why),
            ));
        }
        let name_line = heads[k].line;
        let mut lines = LineReader::new(open_file(path)?);
        let cells = loop {
            match lines.next_line().map_err(io(path))? {
                Some(l) if l.no == name_line => break header_cells(l.text, delim),
                Some(_) => {}
                None => {
                    return Err(IngestError::file(
                        path,
                        ErrorKind::Other("the file changed while it was read".into()),
                    ));
                }
            }
        };
        let (section, width) = section_header(&mut lines, path, opts, delim, &cells, name_line)?;
        let (names, factors) = column_names_and_factors(&section);
        Ok(Some(DeviceStream {
            path: path.to_path_buf(),
            lines,
            delim,
            width,
            check: FrameCheck::new(section.kind),
            last_line: section.line,
            section,
            names,
            factors,
            camera_hz,
            block: rows::Block::default(),
            done: false,
        }))
    }
}

impl<R: BufRead + Send> DeviceStream<R> {
    /// The device channels without samples, named as the whole-file reader
    /// names them; the rate is the section's, the start time is known once
    /// the first block is read ([`DeviceStream::start_s`]).
    pub fn header(&self) -> Signal {
        let mut s = self.section.clone();
        for c in s.columns.iter_mut() {
            c.data = Vec::new();
        }
        section_to_signal(s, self.camera_hz)
    }

    /// Whether the file has a trajectories (marker) section, which the
    /// stream does not read.
    pub fn has_trajectories(&self) -> bool {
        self.camera_hz.is_some()
    }

    /// The time of the first sample, s: the first camera frame's (frame − 1)
    /// over the camera rate. Meaningful once a block has been read.
    pub fn start_s(&self) -> f64 {
        let camera = self.camera_hz.unwrap_or_else(|| {
            let per_frame = self.check.per_frame.unwrap_or(self.check.in_frame);
            self.section.rate_hz / per_frame.max(1) as f64
        });
        (self.check.frame0 - 1) as f64 / camera
    }

    /// The next block's values per channel, SI; `None` after the last. The
    /// section's end checks run with the last block.
    pub fn next_block(&mut self) -> Result<Option<Vec<Vec<f64>>>, IngestError> {
        if self.done {
            return Ok(None);
        }
        self.block.clear();
        let more = self
            .block
            .fill(&mut self.lines, self.delim)
            .map_err(io(&self.path))?;
        let out = if self.block.is_empty() {
            None
        } else {
            self.last_line = self.block.line_no(self.block.len() - 1);
            Some(self.parse_block()?)
        };
        if !more {
            self.done = true;
            self.finish()?;
        }
        Ok(out)
    }

    /// Parse the block, check its frames, hand over its values.
    fn parse_block(&mut self) -> Result<Vec<Vec<f64>>, IngestError> {
        let layout = rows::Layout {
            delim: self.delim,
            width: self.width,
            decimal_comma: self.delim == b';',
            factors: &self.factors,
            names: &self.names,
        };
        let parsed = match self.block.parse(&self.path, &layout) {
            Ok(p) => p,
            Err(e) => return Err(self.check.first_error(&self.path, &self.block, &layout, e)),
        };
        append_rows(
            &self.path,
            &self.block,
            parsed,
            &mut self.section,
            &mut self.check,
        )?;
        Ok(self
            .section
            .columns
            .iter_mut()
            .map(|c| std::mem::take(&mut c.data))
            .collect())
    }

    /// The section's end: its last frame whole, its sub frames per frame
    /// those of the two rates.
    fn finish(&mut self) -> Result<(), IngestError> {
        let per_frame = self
            .check
            .finish(&self.path, &self.section, self.last_line)?;
        self.section.first_frame = self.check.frame0;
        self.section.per_frame = per_frame;
        self.section.frames = self.check.rows / per_frame;
        match self.camera_hz {
            Some(camera) => check_sub_frames(&self.path, &self.section, camera),
            None => Ok(()),
        }
    }
}

/// The first pass: every section's header (checked; its columns without
/// data) in file order, and the file's delimiter.
fn section_heads<R: BufRead + Send>(
    reader: R,
    path: &Path,
    opts: &ViconOptions,
) -> Result<(Vec<Section>, u8), IngestError> {
    let mut reader = reader;
    let mut delim = head_delimiter(&mut reader, path)?;
    let mut lines = LineReader::new(reader);
    let mut heads = Vec::new();
    let mut skip = rows::Block::default();
    while let Some((cells, no, d)) = next_section(&mut lines, &mut delim, path)? {
        let (section, _) = section_header(&mut lines, path, opts, d, &cells, no)?;
        heads.push(section);
        // step over the data rows, to the blank line that ends the section
        loop {
            skip.clear();
            if !skip.fill(&mut lines, d).map_err(io(path))? {
                break;
            }
        }
    }
    match delim {
        Some(d) if !heads.is_empty() => Ok((heads, d)),
        _ => Err(IngestError::file(path, ErrorKind::Empty)),
    }
}
