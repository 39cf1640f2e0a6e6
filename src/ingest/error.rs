//! Typed ingest errors: every one names the file and, where there is one, the line
//! and column (both 1-based, as an editor or spreadsheet shows them).

use std::fmt;
use std::path::PathBuf;

/// An input file that could not be read into the trial model.
#[derive(Debug)]
pub struct IngestError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, when the problem is on one line.
    pub line: Option<usize>,
    /// 1-based column (cell), when the problem is in one cell.
    pub column: Option<usize>,
    /// What is wrong.
    pub kind: ErrorKind,
}

impl IngestError {
    /// An error about the whole file.
    pub fn file(path: impl Into<PathBuf>, kind: ErrorKind) -> Self {
        IngestError {
            path: path.into(),
            line: None,
            column: None,
            kind,
        }
    }

    /// An error on one line.
    pub fn at_line(path: impl Into<PathBuf>, line: usize, kind: ErrorKind) -> Self {
        IngestError {
            path: path.into(),
            line: Some(line),
            column: None,
            kind,
        }
    }

    /// An error in one cell.
    pub fn at(path: impl Into<PathBuf>, line: usize, column: usize, kind: ErrorKind) -> Self {
        IngestError {
            path: path.into(),
            line: Some(line),
            column: Some(column),
            kind,
        }
    }
}

impl IngestError {
    /// A cell beyond the header's columns (1-based `column`).
    pub fn too_wide(
        path: &std::path::Path,
        line: usize,
        column: usize,
        width: usize,
        cell: &[u8],
    ) -> Self {
        IngestError::at(
            path,
            line,
            column,
            ErrorKind::TooWide {
                expected: width,
                found: String::from_utf8_lossy(cell).into_owned(),
            },
        )
    }

    /// A row with `found` of `width` cells; `last` marks a final line without a
    /// line end (a truncated file).
    pub fn too_short(
        path: &std::path::Path,
        line: usize,
        found: usize,
        width: usize,
        last: bool,
    ) -> Self {
        IngestError::at(
            path,
            line,
            found + 1,
            ErrorKind::TooShort {
                expected: width,
                found,
                hint: if last { " (truncated file?)" } else { "" },
            },
        )
    }

    /// A cell that is not a number.
    pub fn non_numeric(
        path: &std::path::Path,
        line: usize,
        column: usize,
        cell: &[u8],
        name: String,
    ) -> Self {
        IngestError::at(
            path,
            line,
            column,
            ErrorKind::NonNumeric {
                found: String::from_utf8_lossy(cell).into_owned(),
                column: name,
            },
        )
    }
}

impl fmt::Display for IngestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        write!(f, ": {}", self.kind)
    }
}

impl std::error::Error for IngestError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// What is wrong with an input file.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    /// An MCAP file that is truncated or corrupt.
    #[error("MCAP data truncated or corrupt at byte {offset} of {size}: {message}")]
    McapCorrupt {
        /// Bytes read when the problem was met.
        offset: u64,
        /// File size.
        size: u64,
        /// What the reader found.
        message: String,
    },
    /// A stream of an MCAP file that breaks the reading rules.
    #[error("topic `{topic}` at t = {time_s:.6} s: {message}")]
    McapStream {
        /// Topic.
        topic: String,
        /// Time of the message, s from the trial's time origin.
        time_s: f64,
        /// What is wrong.
        message: String,
    },
    /// A channel whose schema is not one spinelab reads.
    #[error(
        "topic `{topic}` has schema `{schema}` with message encoding `{encoding}`; spinelab reads `spinelab.Markers` / `spinelab.EmgBlock` (json) and `mocap4r2_msgs/msg/Markers` (cdr)"
    )]
    McapSchema {
        /// Topic.
        topic: String,
        /// Schema name.
        schema: String,
        /// Message encoding.
        encoding: String,
    },
    /// A C3D file that is truncated, corrupt or not C3D.
    #[error("C3D file unreadable at byte {offset} of {size}: {message}")]
    C3d {
        /// Where the problem is.
        offset: u64,
        /// File size.
        size: u64,
        /// What was expected there.
        message: String,
    },
    /// The operating system refused to read it.
    #[error("{}", io_text(.0))]
    Io(#[from] std::io::Error),
    /// Nothing but blank lines.
    #[error("the file is empty (expected a section name such as `Trajectories` or `Devices`)")]
    Empty,
    /// The file type could not be told from its name or content.
    #[error(
        "unknown file type (expected a Vicon Nexus CSV export, a tidy CSV, a Delsys CSV export, MCAP or C3D)"
    )]
    UnknownFormat,
    /// A header row is missing or malformed.
    #[error("expected the {expected}, found `{}`", crate::format::echo(found))]
    MissingHeader {
        /// Which row was expected.
        expected: &'static str,
        /// What the line held instead.
        found: String,
    },
    /// A rate that is not a positive number.
    #[error(
        "the rate must be a number > 0 Hz, found `{}`",
        crate::format::echo(found)
    )]
    BadRate {
        /// The cell.
        found: String,
    },
    /// A data cell that is not a number.
    #[error(
        "`{}` is not a number in column `{}` (expected a number, or an empty cell for a gap)",
        crate::format::echo(found),
        crate::format::echo(column)
    )]
    NonNumeric {
        /// The cell text.
        found: String,
        /// The column's name.
        column: String,
    },
    /// A frame or sub-frame cell that is not an integer.
    #[error(
        "`{}` is not an integer in column `{column}`",
        crate::format::echo(found)
    )]
    NotInteger {
        /// The cell text.
        found: String,
        /// `Frame` or `Sub Frame`.
        column: &'static str,
    },
    /// More values than header columns.
    #[error(
        "the row has a value `{}` beyond the header's {}",
        crate::format::echo(found),
        crate::format::count(*expected, "column", "columns")
    )]
    TooWide {
        /// Number of header columns.
        expected: usize,
        /// The first extra cell.
        found: String,
    },
    /// Fewer cells than header columns.
    #[error("the row ends after {found} of {expected} columns{hint}")]
    TooShort {
        /// Number of header columns.
        expected: usize,
        /// Number of cells on the row.
        found: usize,
        /// `" (truncated file?)"` on the last line.
        hint: &'static str,
    },
    /// A unit spinelab does not know.
    #[error("unknown unit `{unit}` for column `{column}` (expected {expected})")]
    UnknownUnit {
        /// The unit text.
        unit: String,
        /// The column's name.
        column: String,
        /// The accepted spellings.
        expected: String,
    },
    /// A unit of the wrong kind (e.g. `V` for a marker coordinate).
    #[error("unit `{unit}` of column `{column}` is not a {expected}")]
    WrongUnit {
        /// The unit text.
        unit: String,
        /// The column's name.
        column: String,
        /// e.g. `length (m, cm, mm)`.
        expected: &'static str,
    },
    /// Frame numbers that do not count up by one.
    #[error("frame {found} follows frame {previous} (expected {expected})")]
    FrameSequence {
        /// The frame before.
        previous: i64,
        /// The frame expected.
        expected: i64,
        /// The frame found.
        found: i64,
    },
    /// A sub-frame out of sequence.
    #[error(
        "sub frame {found} in frame {frame} (expected {expected}; {per_frame} sub frames per camera frame)"
    )]
    SubFrame {
        /// Camera frame.
        frame: i64,
        /// Expected sub-frame index.
        expected: i64,
        /// The cell.
        found: i64,
        /// Samples per camera frame in this section.
        per_frame: usize,
    },
    /// Sub-frame count that disagrees with the rates.
    #[error(
        "section `{section}` has {per_frame} sub frames per camera frame, but its rate {device_hz} Hz / camera rate {camera_hz} Hz = {ratio}"
    )]
    SubFrameRate {
        /// Section name.
        section: String,
        /// Sub-frames seen per camera frame.
        per_frame: usize,
        /// Device rate.
        device_hz: f64,
        /// Camera rate.
        camera_hz: f64,
        /// Their ratio.
        ratio: f64,
    },
    /// Two columns with one name.
    #[error(
        "duplicate name `{}` (first at column {first_column})",
        crate::format::echo(name)
    )]
    DuplicateName {
        /// The name.
        name: String,
        /// Column of the first occurrence.
        first_column: usize,
    },
    /// A data column without a name in the names row.
    #[error("column {column} has no marker or device name in the names row")]
    Unnamed {
        /// The column.
        column: usize,
    },
    /// Trajectories whose components are not X, Y, Z.
    #[error(
        "marker `{}` has components `{}` (expected X,Y,Z)",
        crate::format::echo(marker),
        crate::format::echo(found)
    )]
    NotXyz {
        /// Marker name.
        marker: String,
        /// The components found.
        found: String,
    },
    /// A section with a header and no data rows.
    #[error("section `{section}` has no data rows")]
    NoData {
        /// Section name.
        section: String,
    },
    /// Tidy CSV: time column not uniformly sampled.
    #[error(
        "time {found} s is not on the uniform grid t0 + i/rate (expected {expected} s at {rate_hz} Hz)"
    )]
    Jitter {
        /// Time found.
        found: f64,
        /// Time expected.
        expected: f64,
        /// Estimated rate.
        rate_hz: f64,
    },
    /// Tidy CSV: no time column and no rate given.
    #[error(
        "no `time` column and no sample rate given (add a `time` column in seconds or pass the rate)"
    )]
    NoTime,
    /// Tidy CSV: marker columns without all of _x, _y, _z.
    #[error("marker `{marker}` lacks column `{missing}`")]
    PartialMarker {
        /// Marker name.
        marker: String,
        /// The missing column.
        missing: String,
    },
    /// Anything else, said in words.
    #[error("{0}")]
    Other(String),
}

/// An I/O error in words: a folder given where a file was expected is said
/// so (the system's words are "Is a directory").
fn io_text(e: &std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::IsADirectory {
        "is a folder, not a file".into()
    } else {
        format!("cannot read the file: {e}")
    }
}
