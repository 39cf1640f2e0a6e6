//! Inputs read a block at a time, for the streamed commands (`emg --stream`,
//! `convert --stream`): the analog channels of a Vicon Nexus CSV (its
//! device section), a C3D file, an MCAP file (its EMG stream) or a tidy CSV,
//! each with its channels (names, units, descriptions, rate) known before
//! the first block and its start time known with it.
//!
//! A stream reads the analog channels only. What else the file holds
//! (trajectories, C3D points, an MCAP marker stream, tidy marker columns) is
//! read past; [`Others::Refuse`] makes that an error for a command that must
//! not drop it (convert): up front where the file's head says so, else (an
//! MCAP file whose marker channel comes after its first EMG block) when the
//! pass ends, before anything is committed.

use std::path::Path;

use super::RunError;
use super::emg_tool::no_analog;
use crate::ingest::tidy_csv::{self, TidyBlock, TidyOptions, TidyStream};
use crate::ingest::{ErrorKind, Format, IngestError, c3d, mcap, vicon_csv};
use crate::model::Signal;

/// The blocks' consumer: each block's samples per channel (SI) with the
/// time of the input's first sample.
pub(super) type Blocks<'a> = &'a mut dyn FnMut(Vec<Vec<f64>>, f64) -> Result<(), RunError>;

/// Reads the blocks, in order, into the consumer it is given.
pub(super) type Feed = Box<dyn FnOnce(Blocks<'_>) -> Result<(), RunError> + Send>;

/// An input opened for streaming.
pub(super) struct Source {
    /// The channels without samples; the start time is the first block's.
    pub header: Signal,
    pub feed: Feed,
}

/// What a stream does with what the file holds besides analog channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Others {
    /// Read past it (the EMG chain needs the channels only).
    Skip,
    /// Refuse the file (a conversion would lose it).
    Refuse,
}

/// A file that holds `what` besides its analog channels, refused.
fn holds(path: &Path, what: String) -> RunError {
    let why = format!(
        "holds {what} besides its analog channels, and --stream reads the analog channels only; convert it without --stream to keep them"
    );
    RunError::Ingest(IngestError::file(path, ErrorKind::Other(why)))
}

/// `n` and the noun in its number.
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Open `path`, of the detected `format`, for streaming; `tidy` are the
/// options of a tidy CSV (the rate is then estimated from the time column
/// as in memory, or taken from `rate_hz`). The Delsys exports are refused
/// in one line.
pub(super) fn open(
    path: &Path,
    format: Format,
    tidy: &TidyOptions,
    others: Others,
) -> Result<Source, RunError> {
    let refuse = others == Others::Refuse;
    match format {
        Format::TidyCsv => open_tidy(path, tidy, refuse),
        Format::ViconCsv => {
            let s = vicon_csv::DeviceStream::open(path, &vicon_csv::ViconOptions::default())?;
            let mut s = s.ok_or_else(|| no_analog(path))?;
            if refuse && s.has_trajectories() {
                return Err(holds(path, "a trajectories (marker) section".into()));
            }
            let header = s.header();
            let feed: Feed = Box::new(move |f: Blocks<'_>| {
                while let Some(b) = s.next_block()? {
                    f(b, s.start_s())?;
                }
                Ok(())
            });
            Ok(Source { header, feed })
        }
        Format::C3d => {
            let mut s = c3d::AnalogStream::open(path)?.ok_or_else(|| no_analog(path))?;
            if refuse && s.points() > 0 {
                let what = count(s.points(), "point (marker)", "points (markers)");
                return Err(holds(path, what));
            }
            let header = s.header().clone();
            let start = header.start_s;
            let feed: Feed = Box::new(move |f: Blocks<'_>| {
                while let Some(b) = s.next_block()? {
                    f(b, start)?;
                }
                Ok(())
            });
            Ok(Source { header, feed })
        }
        Format::Mcap => open_mcap(path, refuse),
        other => Err(RunError::Config(crate::config::ConfigError::invalid(
            path,
            "--stream",
            format!(
                "reads tidy CSV, Vicon Nexus CSV, C3D and MCAP files; this {} file is read whole (without --stream)",
                other.name()
            ),
        ))),
    }
}

fn open_mcap(path: &Path, refuse: bool) -> Result<Source, RunError> {
    let s = mcap::EmgStream::open(path)?.ok_or_else(|| no_analog(path))?;
    let markers = |path: &Path, topic: &str| holds(path, format!("a marker stream (`{topic}`)"));
    if let (true, Some(t)) = (refuse, s.marker_topic()) {
        return Err(markers(path, t));
    }
    let header = s.header().clone();
    let start = header.start_s;
    let path = path.to_path_buf();
    let feed: Feed = Box::new(move |f: Blocks<'_>| {
        let topic = s.for_each_block(|b| f(b, start))?;
        match topic {
            Some(t) if refuse => Err(markers(&path, &t)),
            _ => Ok(()),
        }
    });
    Ok(Source { header, feed })
}

/// The rate a tidy CSV's time column gives, as the in-memory reader
/// estimates it ([`tidy_csv::TimeSpan::rate`], a pass over the time cells);
/// `None` without a time column.
pub(super) fn time_column_rate(path: &Path, opts: &TidyOptions) -> Result<Option<f64>, RunError> {
    let span = TidyStream::open(path, opts)?.time_span()?;
    Ok(span.map(|s| s.rate(path)).transpose()?)
}

/// The rate of a tidy CSV as the in-memory reader takes it: `rate_hz` when
/// given (the grid is then not checked, as in memory), else estimated from
/// the time column.
fn tidy_rate(path: &Path, opts: &TidyOptions) -> Result<f64, RunError> {
    match opts.rate_hz {
        Some(fs) => Ok(fs),
        None => time_column_rate(path, opts)?
            .ok_or_else(|| IngestError::file(path, ErrorKind::NoTime).into()),
    }
}

/// A tidy CSV's time column checked block by block: each time within half a
/// sample of the grid that starts at the first one, as in memory (no grid
/// when the rate is given: the in-memory reader takes it as it is).
pub(super) struct TidyClock {
    column: Option<usize>,
    /// The rate of the grid, when it is checked.
    grid_hz: Option<f64>,
    /// The first time (0 without a time column), s.
    pub t0: f64,
    taken: usize,
}

impl TidyClock {
    /// The clock of `s`'s time column; `grid_hz` the rate to check against.
    pub(super) fn new<R: std::io::BufRead>(s: &TidyStream<R>, grid_hz: Option<f64>) -> TidyClock {
        TidyClock {
            column: s.time_column(),
            grid_hz,
            t0: 0.0,
            taken: 0,
        }
    }

    /// Check the next block's times.
    pub(super) fn check(&mut self, path: &Path, b: &TidyBlock) -> Result<(), IngestError> {
        if let Some(col) = self.column {
            if self.taken == 0 {
                self.t0 = b.time[0];
            }
            if let Some(hz) = self.grid_hz {
                tidy_csv::on_grid_from(path, (self.t0, self.taken), &b.time, &b.lines, col, hz)?;
            }
        }
        self.taken += b.channels.first().map_or(0, Vec::len);
        Ok(())
    }
}

/// A tidy CSV: the rate first (a pass over the time column), then the
/// blocks, every time checked against the grid as in memory; the start is
/// the first time (0 without a time column).
fn open_tidy(path: &Path, opts: &TidyOptions, refuse: bool) -> Result<Source, RunError> {
    let rate = tidy_rate(path, opts)?;
    let mut s = TidyStream::open(path, opts)?;
    if refuse && !s.marker_names().is_empty() {
        let what = count(s.marker_names().len(), "marker", "markers");
        return Err(holds(path, format!("{what} (`_x/_y/_z` columns)")));
    }
    let (names, units) = s.channels();
    if names.is_empty() {
        return Err(no_analog(path));
    }
    let mut header = super::emg_stream::header_signal(names, units);
    header.rate_hz = rate;
    let mut clock = TidyClock::new(&s, opts.rate_hz.is_none().then_some(rate));
    let path = path.to_path_buf();
    let feed: Feed = Box::new(move |f: Blocks<'_>| {
        while let Some(b) = s.next_block(super::emg_stream::BLOCK)? {
            clock.check(&path, &b)?;
            f(b.channels, clock.t0)?;
        }
        Ok(())
    });
    Ok(Source { header, feed })
}

/// Run `feed` on a thread of its own, two blocks ahead at most, while
/// `consume` takes the blocks on this one. An error of either side stops
/// both; the consumer's comes first (it is about blocks the reader had
/// passed).
pub(super) fn pipe<T>(
    path: &Path,
    feed: Feed,
    consume: impl FnOnce(&mut dyn Iterator<Item = (Vec<Vec<f64>>, f64)>) -> Result<T, RunError>,
) -> Result<T, RunError> {
    let stopped = || {
        RunError::Ingest(IngestError::file(
            path,
            ErrorKind::Other("reading stopped".into()),
        ))
    };
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(Vec<Vec<f64>>, f64)>(2);
        let producer =
            scope.spawn(move || feed(&mut |b, start| tx.send((b, start)).map_err(|_| stopped())));
        let consumed = consume(&mut rx.iter());
        drop(rx);
        let produced = producer.join().expect("the reading thread panicked");
        match (consumed, produced) {
            (Err(e), _) => Err(e),
            (Ok(_), Err(e)) => Err(e),
            (Ok(t), Ok(())) => Ok(t),
        }
    })
}
