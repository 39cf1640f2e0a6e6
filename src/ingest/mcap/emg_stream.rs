//! The EMG stream of an MCAP file (spinelab JSON profile) read a block at a
//! time, so that a recording of any length is processed in bounded memory
//! (`spinelab emg --stream`).
//!
//! Two streaming passes over the records, each holding one chunk and one
//! batch of messages at a time:
//! 1. [`EmgStream::open`] finds the time origin as the whole-file reader
//!    sets it: the `spinelab.trial` record's `time_origin_ns`, else the
//!    earliest time stamp of the streams (only the EMG blocks' `t0_ns`
//!    fields and the ROS 2 marker stamps are read for it); and the first
//!    EMG block, decoded whole, for the signal's channels and units. With
//!    the trial record before the messages, as spinelab writes it, the pass
//!    ends at the first EMG block; else it reads the whole file.
//! 2. [`EmgStream::for_each_block`] takes in the schemas and channels again
//!    (refused as the whole-file reader refuses them), decodes the EMG blocks
//!    in parallel batches of ~4 MB and hands them on in file order, each
//!    checked to follow the one before (same rate, channels and units;
//!    starting within half a sample of where the last ended). A later trial
//!    record that moves the origin is an error at the end.
//!
//! The values are those of the whole-file reader, bit for bit (the same
//! decoder and the same factor to SI). What the stream asks beyond it: the
//! blocks in time order in the file, as a recorder writes them (the
//! whole-file reader sorts them first), else an error that says so. What it
//! does not check: the marker frames (their order and jitter), which the
//! EMG does not need.

use std::path::{Path, PathBuf};

use ::mcap::records::Record;

use super::profile::{self, Decoded, EmgBlock, Pending, Reading};
use super::{Role, scan};
use crate::ingest::error::{ErrorKind, IngestError};
use crate::model::Signal;

/// An MCAP file's EMG stream after the first pass.
pub struct EmgStream {
    path: PathBuf,
    /// The EMG stream's topic.
    topic: String,
    /// The first block in the file, without samples.
    first: EmgBlock,
    origin: i128,
    header: Signal,
    scale: Vec<f64>,
    /// The marker stream's topic, when the first pass saw it declared.
    markers: Option<String>,
}

impl std::fmt::Debug for EmgStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmgStream")
            .field("path", &self.path)
            .field("origin", &self.origin)
            .field("header", &self.header)
            .finish_non_exhaustive()
    }
}

/// How the first pass stops once it knows enough (never shown).
const SURVEYED: &str = "surveyed";

/// What the first pass finds of the messages.
#[derive(Default)]
struct Survey {
    first_ns: Option<i128>,
    first_emg: Option<EmgBlock>,
}

impl Survey {
    fn time(&mut self, t: i128) {
        self.first_ns = Some(self.first_ns.map_or(t, |f| f.min(t)));
    }

    /// A message of a marker or EMG channel: its time stamp.
    fn message(&mut self, path: &Path, p: Pending) -> Result<(), IngestError> {
        match p.role {
            Role::Markers => self.time(i128::from(p.t)),
            Role::Emg if self.first_emg.is_some() => match super::json::emg_t0(&p.data) {
                Ok(t0) => self.time(i128::from(t0)),
                // the full decoder names what is wrong, as in memory
                Err(_) => return profile::decode(path, &p).map(|_| ()),
            },
            _ => match profile::decode(path, &p)? {
                Decoded::Markers(_, t, _) => self.time(t),
                Decoded::Emg(mut b) => {
                    self.time(i128::from(b.t0_ns));
                    b.samples.iter_mut().for_each(Vec::clear);
                    self.first_emg = Some(b);
                }
            },
        }
        Ok(())
    }
}

impl EmgStream {
    /// The first pass over `path`; `None` when it has no EMG stream. It ends
    /// early once the trial record has given the time origin and the first
    /// EMG block has been read (the order spinelab writes).
    pub fn open(path: &Path) -> Result<Option<EmgStream>, IngestError> {
        let mut reading = Reading::default();
        let mut survey = Survey::default();
        let enough = |r: &Reading, s: &Survey| {
            s.first_emg.is_some() && r.metadata().contains_key("time_origin_ns")
        };
        let scanned = scan::for_each_record(path, |r| {
            match r {
                Record::Message { header, data } => {
                    if let Some(p) = reading.pending(header, data) {
                        survey.message(path, p)?;
                    }
                }
                other => reading.record(path, other)?,
            }
            if enough(&reading, &survey) {
                return Err(IngestError::file(path, ErrorKind::Other(SURVEYED.into())));
            }
            Ok(())
        });
        match scanned {
            Err(e) if !enough(&reading, &survey) => return Err(e),
            _ => {}
        }
        let Some(first) = survey.first_emg else {
            return Ok(None);
        };
        let origin = profile::origin_of(path, reading.metadata(), survey.first_ns)?;
        let (header, scale) = profile::emg_header(path, reading.emg_topic(), &first, origin)?;
        Ok(Some(EmgStream {
            path: path.to_path_buf(),
            topic: reading.emg_topic().to_string(),
            first,
            origin,
            header,
            scale,
            markers: reading.marker_topic().map(str::to_string),
        }))
    }

    /// The channels without samples, their rate and start time.
    pub fn header(&self) -> &Signal {
        &self.header
    }

    /// The topic of the marker stream the first pass saw declared (the
    /// stream does not read it; [`EmgStream::for_each_block`] tells the
    /// whole file's).
    pub fn marker_topic(&self) -> Option<&str> {
        self.markers.as_deref()
    }

    /// The second pass: `f` gets every block's samples per channel, SI, in
    /// time order. An error of `f` stops the pass and is returned. Gives the
    /// topic of the file's marker stream, which it reads past.
    pub fn for_each_block<E: From<IngestError>>(
        &self,
        mut f: impl FnMut(Vec<Vec<f64>>) -> Result<(), E>,
    ) -> Result<Option<String>, E> {
        let path = self.path.as_path();
        let mut done = 0usize;
        let mut batch: Vec<Pending> = Vec::new();
        let mut bytes = 0usize;
        let mut failed: Option<E> = None;
        let mut take = |batch: Vec<Pending>, failed: &mut Option<E>| -> Result<(), IngestError> {
            for b in self.decode(batch)? {
                self.check(&b, done)?;
                done += b.samples.first().map_or(0, Vec::len);
                if let Err(e) = f(self.scaled(b)) {
                    *failed = Some(e);
                    return Err(IngestError::file(path, ErrorKind::Other("stopped".into())));
                }
            }
            Ok(())
        };
        // the records are taken in again (the first pass may have stopped
        // early): every channel checked, every trial record seen
        let mut reading = Reading::default();
        let scanned = scan::for_each_record(path, |r| {
            let Record::Message { header, data } = r else {
                return reading.record(path, r);
            };
            let Some(p) = reading
                .pending(header, data)
                .filter(|p| p.role == Role::Emg)
            else {
                return Ok(());
            };
            bytes += p.data.len();
            batch.push(p);
            if bytes >= profile::PENDING_BYTES {
                bytes = 0;
                take(std::mem::take(&mut batch), &mut failed)?;
            }
            Ok(())
        })
        .and_then(|_| take(batch, &mut failed))
        .and_then(|_| self.same_origin(&reading));
        match (failed, scanned) {
            (Some(e), _) => Err(e),
            (None, r) => r
                .map(|_| reading.marker_topic().map(str::to_string))
                .map_err(E::from),
        }
    }

    /// The time origin of the whole file is the one the first pass took (a
    /// second trial record further on would move it; then the rows' times
    /// written are wrong, and this is the error).
    fn same_origin(&self, whole: &Reading) -> Result<(), IngestError> {
        if !whole.metadata().contains_key("time_origin_ns") {
            return Ok(());
        }
        let origin = profile::origin_of(&self.path, whole.metadata(), None)?;
        if origin == self.origin {
            return Ok(());
        }
        let why = format!(
            "a later `{}` record moves the time origin from {} to {origin} ns: read the file without --stream",
            profile::TRIAL_METADATA,
            self.origin
        );
        Err(IngestError::file(&self.path, ErrorKind::Other(why)))
    }

    /// Decode a batch of EMG messages in parallel, in file order.
    fn decode(&self, batch: Vec<Pending>) -> Result<Vec<EmgBlock>, IngestError> {
        use rayon::prelude::*;
        let decoded: Vec<Result<Decoded, IngestError>> = batch
            .par_iter()
            .map(|p| profile::decode(&self.path, p))
            .collect();
        decoded
            .into_iter()
            .map(|d| match d? {
                Decoded::Emg(b) => Ok(b),
                Decoded::Markers(..) => unreachable!("only EMG messages are queued"),
            })
            .collect()
    }

    /// A block that does not follow the last is an error at its time.
    fn check(&self, b: &EmgBlock, done: usize) -> Result<(), IngestError> {
        let start = self.first.t0_ns;
        profile::follows(&self.first, (start, done), b).map_err(|e| {
            let time_s = (i128::from(b.t0_ns) - self.origin) as f64 * 1e-9;
            let message =
                format!("{e} (--stream reads the blocks in file order, which must be time order)");
            profile::stream_err(&self.path, &self.topic, time_s, message)
        })
    }

    /// A block's samples, each channel times its factor to SI.
    fn scaled(&self, b: EmgBlock) -> Vec<Vec<f64>> {
        b.samples
            .into_iter()
            .zip(&self.scale)
            .map(|(mut d, &k)| {
                if k != 1.0 {
                    d.iter_mut().for_each(|v| *v *= k);
                }
                d
            })
            .collect()
    }
}
