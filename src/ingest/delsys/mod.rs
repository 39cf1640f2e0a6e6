//! Delsys CSV exports: Trigno Discover (1.4 to 1.7, with or without time
//! series) and EMGworks. [`header`] reads the header rows; this module reads
//! the samples and groups the channels.
//!
//! Conventions, as the files have them:
//! - Row `n` holds sample `n` of every channel, whatever its rate (the time
//!   columns of a "with Time Series" export show it: row 3 is EMG at
//!   1.04 ms and ACC at 27 ms). A channel ends at its last filled cell; an
//!   empty cell before that is a gap (NaN). Discover's `Collection Length`
//!   is reported, not used to cut channels (the shared test files were cut
//!   to their first rows, so their slow channels run past it).
//! - Rates are the Trigno frame's ([`header::trigno_rate`]): from the rate
//!   row, the label (`EMG 1 (1259Hz)`, Discover 1.4) or, for EMGworks and
//!   time-series exports, checked against the time column (every time within
//!   half a sample of `t0 + i / rate`), whose first value is the channel's
//!   start; a Discover export without time columns starts at 0 s.
//! - Names are `sensor: signal` as the file writes them
//!   (`EMG 01 04498 (54717): EMG 1`, `Avanti sensor 1: EMG 1`); the signal
//!   (`EMG 1`) is the component a pipeline may name when it is unique.
//! - Units: as declared (`mV` becomes V once, on reading). Where the file
//!   gives none they are assumed by the kind of signal, and each channel's
//!   description says so: Discover 1.4 as 1.5 and later declare them (EMG
//!   and EKG mV, ACC G, GYRO deg/s, Analog V; its EMG has the magnitude of
//!   1.5's in mV, 0.002-0.1 RMS); EMGworks EMG, EKG and Analog in V (its
//!   EMG is ~1e-5 RMS: the same microvolts), ACC g, GYRO deg/s. Anything
//!   else, and units spinelab does not convert (`G`, `deg/s`, `%`), is kept
//!   as written; only volts are read as EMG downstream.
//! - Channels of one rate, start and length form one [`Signal`]. The trial's
//!   EMG is the signal with the most EMG channels (the first on a tie):
//!   wireless EMG sensors of one kind share a rate, while accelerometers,
//!   analog inputs and other sensors' EMG (Quattro at 2222 Hz beside Trigno
//!   at 1259 Hz) are other signals, which `inspect` lists and `spinelab emg
//!   --channels` can pick.
//! - Link devices (VO2 Master, HR strap: rate `-1 Hz`) are sampled at
//!   irregular times; they are not read and are listed as such.

mod header;

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

pub use header::trigno_rate;

use super::error::{ErrorKind, IngestError};
use super::lines::{LineReader, header_cells, is_blank, is_blank_any, trim};
use super::number::parse_f64;
use crate::model::{Channel, Markers, Signal};
use crate::units::Unit;

/// The two layouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Trigno Discover: `Application:, Trigno Discover (...)` and sensor rows.
    Discover,
    /// EMGworks: a time column `X[s]` before every signal.
    EmgWorks,
}

impl Layout {
    /// The layout a first line announces.
    pub fn of(first: &[String]) -> Option<Layout> {
        let cell = |i: usize| first.get(i).map_or("", |c| c.trim());
        if cell(0) == "Application:" && cell(1).starts_with("Trigno") {
            return Some(Layout::Discover);
        }
        (cell(0) == "X[s]" && first.iter().filter(|c| c.trim() == "X[s]").count() > 1)
            .then_some(Layout::EmgWorks)
    }
}

/// One column of the header.
pub(super) enum Column {
    /// The times of the signal in the next column.
    Time {
        /// The signal's label.
        component: String,
    },
    /// A signal.
    Value {
        /// `sensor: signal`.
        name: String,
        /// `signal`.
        component: String,
        /// Declared or assumed.
        unit: Unit,
        /// Empty, or how the unit was assumed.
        description: String,
        /// Where its rate comes from.
        timing: Timing,
    },
}

/// How a signal is timed.
#[derive(Debug, Clone, Copy)]
pub(super) enum Timing {
    /// A rate from the header; `timed` when a time column precedes it.
    Rate { hz: f64, timed: bool },
    /// The rate from its time column (EMGworks).
    FromTimes,
    /// `-1 Hz`: a link device's irregular samples.
    Irregular,
}

/// Why a channel was not read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unread {
    /// A link device (rate `-1 Hz`) sampled at irregular times.
    Irregular,
    /// The column has no samples.
    Empty,
}

impl std::fmt::Display for Unread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Unread::Irregular => "a link device sampled at irregular times (rate -1 Hz)",
            Unread::Empty => "no samples",
        })
    }
}

/// A Delsys export as read.
#[derive(Debug, Clone, PartialEq)]
pub struct Export {
    /// Which layout.
    pub layout: Layout,
    /// The application as written (`Trigno Discover (1.6.4)`, `EMGworks`).
    pub application: String,
    /// Discover's `Collection Length (seconds)`.
    pub collection_length_s: Option<f64>,
    /// One signal per rate, start and length, in the order of their first
    /// channel in the file.
    pub signals: Vec<Signal>,
    /// The channels not read: name, samples in the file, why.
    pub unread: Vec<(String, usize, Unread)>,
}

impl Export {
    /// Index in [`Export::signals`] of the trial's EMG: the signal with the
    /// most EMG channels, the first on a tie; the first signal when none has
    /// EMG.
    pub fn emg_index(&self) -> Option<usize> {
        let emg = |s: &Signal| {
            s.channels
                .iter()
                .filter(|c| c.component.to_ascii_uppercase().starts_with("EMG"))
                .count()
        };
        (0..self.signals.len()).max_by_key(|&i| (emg(&self.signals[i]), usize::MAX - i))
    }

    /// The trial's EMG signal (a Delsys export has no markers).
    pub fn into_parts(mut self) -> (Option<Signal>, Option<Markers>) {
        let i = self.emg_index();
        (i.map(|i| self.signals.swap_remove(i)), None)
    }

    /// `1925.926 Hz: 8 channels; 74.074 Hz: 24 channels`.
    pub fn rates_text(&self) -> String {
        self.signals
            .iter()
            .map(|s| {
                let n = s.channels.len();
                let plural = if n == 1 { "" } else { "s" };
                format!("{:.3} Hz: {n} channel{plural}", s.rate_hz)
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// Read a Delsys export file.
pub fn read(path: &Path) -> Result<Export, IngestError> {
    let file = File::open(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
    read_from(BufReader::with_capacity(1 << 16, file), path)
}

/// Read a Delsys export from any buffered reader; `path` names it in messages.
pub fn read_from<R: BufRead>(reader: R, path: &Path) -> Result<Export, IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    let mut lines = LineReader::new(reader);
    let (no, first) = loop {
        let Some(l) = lines.next_line().map_err(io)? else {
            return Err(IngestError::file(path, ErrorKind::Empty));
        };
        if !is_blank_any(l.text) {
            break (l.no, header_cells(l.text, b','));
        }
    };
    let layout = Layout::of(&first).ok_or_else(|| {
        IngestError::at_line(
            path,
            no,
            ErrorKind::MissingHeader {
                expected: "Delsys header (`Application:, Trigno Discover` or `X[s],...`)",
                found: first.join(","),
            },
        )
    })?;
    let mut h = match layout {
        Layout::Discover => header::discover(&mut lines, &first, path)?,
        Layout::EmgWorks => header::emgworks(&first, no, path)?,
    };
    let mut body = Body::new(h.columns.len());
    if let Some((no, text, newline)) = h.first_row.take() {
        body.row(no, &text, newline, &h.columns, path)?;
    }
    while let Some(l) = lines.next_line().map_err(io)? {
        if !is_blank(l.text, b',') {
            body.row(l.no, l.text, l.has_newline, &h.columns, path)?;
        }
    }
    let (signals, unread) = assemble(&h.columns, body, path)?;
    Ok(Export {
        layout,
        application: h.application,
        collection_length_s: h.collection_length_s,
        signals,
        unread,
    })
}

/// The cells of every column, NaN for an empty one, and the line of each row.
struct Body {
    cols: Vec<Vec<f64>>,
    lines: Vec<usize>,
}

/// A column's name in messages.
fn column_name(columns: &[Column], j: usize) -> String {
    match &columns[j] {
        Column::Value { name, .. } => name.clone(),
        Column::Time { component } => format!("{component} Time Series"),
    }
}

impl Body {
    fn new(width: usize) -> Body {
        Body {
            cols: vec![Vec::new(); width],
            lines: Vec::new(),
        }
    }

    /// One data row. A row may end early (its last channels have ended),
    /// unless it is a last line cut off without its line end.
    fn row(
        &mut self,
        no: usize,
        text: &[u8],
        newline: bool,
        columns: &[Column],
        path: &Path,
    ) -> Result<(), IngestError> {
        let width = self.cols.len();
        let mut j = 0usize;
        for raw in text.split(|&b| b == b',') {
            let cell = trim(raw);
            if j >= width {
                if !cell.is_empty() {
                    return Err(IngestError::too_wide(path, no, j + 1, width, cell));
                }
            } else if cell.is_empty() {
                self.cols[j].push(f64::NAN);
            } else {
                let v = parse_f64(cell, false).ok_or_else(|| {
                    IngestError::non_numeric(path, no, j + 1, cell, column_name(columns, j))
                })?;
                self.cols[j].push(v);
            }
            j += 1;
        }
        if j < width && !newline {
            return Err(IngestError::too_short(path, no, j, width, true));
        }
        for c in self.cols.iter_mut().skip(j) {
            c.push(f64::NAN);
        }
        self.lines.push(no);
        Ok(())
    }

    /// Column `j` up to its last filled cell.
    fn take(&mut self, j: usize) -> Vec<f64> {
        let mut v = std::mem::take(&mut self.cols[j]);
        let n = v.iter().rposition(|x| !x.is_nan()).map_or(0, |i| i + 1);
        v.truncate(n);
        v
    }
}

/// One signal column, read: its channel, rate and start.
struct Read {
    channel: Channel,
    rate_hz: f64,
    start_s: f64,
}

/// The signals (grouped by rate, start and length) and the unread channels.
type Assembled = (Vec<Signal>, Vec<(String, usize, Unread)>);

fn assemble(columns: &[Column], mut body: Body, path: &Path) -> Result<Assembled, IngestError> {
    let mut signals: Vec<Signal> = Vec::new();
    let mut unread = Vec::new();
    for j in 0..columns.len() {
        let Column::Value {
            name,
            component,
            unit,
            description,
            timing,
        } = &columns[j]
        else {
            continue;
        };
        let data = body.take(j);
        if matches!(timing, Timing::Irregular) || data.is_empty() {
            let why = if data.is_empty() {
                Unread::Empty
            } else {
                Unread::Irregular
            };
            unread.push((name.clone(), data.len(), why));
            continue;
        }
        let (rate_hz, start_s) = timing_of(*timing, j, &data, &mut body, name, path)?;
        let r = Read {
            channel: Channel {
                name: name.clone(),
                component: component.clone(),
                data: data.iter().map(|v| v * unit.to_si).collect(),
                unit: unit.clone(),
                description: description.clone(),
            },
            rate_hz,
            start_s,
        };
        place(&mut signals, r);
    }
    Ok((signals, unread))
}

/// Add a channel to the signal of its rate, start and length (a new one when
/// there is none yet).
fn place(signals: &mut Vec<Signal>, r: Read) {
    let same = |s: &Signal| {
        s.rate_hz == r.rate_hz && s.start_s == r.start_s && s.len() == r.channel.data.len()
    };
    match signals.iter_mut().find(|s| same(s)) {
        Some(s) => s.channels.push(r.channel),
        None => signals.push(Signal {
            rate_hz: r.rate_hz,
            start_s: r.start_s,
            channels: vec![r.channel],
        }),
    }
}

/// The rate and start of the signal in column `j`: from the header, checked
/// against its time column (column `j - 1`) when it has one.
fn timing_of(
    timing: Timing,
    j: usize,
    data: &[f64],
    body: &mut Body,
    name: &str,
    path: &Path,
) -> Result<(f64, f64), IngestError> {
    let (hz, timed) = match timing {
        Timing::Rate { hz, timed } => (Some(hz), timed),
        Timing::FromTimes => (None, true),
        Timing::Irregular => unreachable!("irregular channels are not read"),
    };
    if !timed {
        return Ok((hz.unwrap_or(f64::NAN), 0.0));
    }
    let times = body.take(j - 1);
    if times.len() != data.len() || times.iter().any(|t| t.is_nan()) {
        return Err(IngestError::file(
            path,
            ErrorKind::Other(format!(
                "`{name}` has {} samples but its time column {} times",
                data.len(),
                times.iter().filter(|t| !t.is_nan()).count()
            )),
        ));
    }
    let hz = match hz {
        Some(hz) => hz,
        None => trigno_rate(rate_from(&times, body.lines[times.len() - 1], path)?),
    };
    // the time column is `j - 1`, 0-based: its 1-based number is `j`
    super::tidy_csv::on_grid(path, &times, &body.lines, j, hz)?;
    Ok((hz, times[0]))
}

/// `(n - 1) / (t_last - t_0)` of a time column.
fn rate_from(times: &[f64], last_line: usize, path: &Path) -> Result<f64, IngestError> {
    let n = times.len();
    let span = times[n - 1] - times[0];
    if n < 2 || !(span > 0.0) {
        return Err(IngestError::at_line(
            path,
            last_line,
            ErrorKind::Other(format!(
                "a time column needs two increasing times to give a rate ({n} times over {span} s)"
            )),
        ));
    }
    Ok((n - 1) as f64 / span)
}

#[cfg(test)]
mod tests;
