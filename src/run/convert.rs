//! `spinelab convert IN OUT.mcap|OUT.c3d`: any trial spinelab reads, written as
//! the spinelab JSON profile of MCAP (`ingest::mcap::profile`) or as C3D
//! (`ingest::c3d::write`), and the same conversions for a synthetic study's
//! files (`synth --format mcap|c3d`). `convert --stream` ([`convert_stream`])
//! writes the analog channels of a recording of any length.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use super::{RunError, sources, write_atomic};
use crate::ingest::IngestCfg;
use crate::ingest::c3d::write::{self as c3d_write, AnalogWriter};
use crate::ingest::mcap::profile;
use crate::ingest::mcap::write::{self as mcap_write, EmgWriter, WriteMeta};
use crate::ingest::session;
use crate::ingest::vicon_csv::{self, ViconOptions};
use crate::ingest::{self, ErrorKind, IngestError};
use crate::model::{Markers, Signal};
use crate::pipeline::Pipeline;

/// Samples per EMG block written (0.5 s at 2000 Hz).
pub const EMG_BLOCK: usize = 1000;

/// What was converted.
#[derive(Debug, Clone, PartialEq)]
pub struct Converted {
    /// Analog channels (EMG and any other) and samples per channel.
    pub emg: Option<(usize, usize)>,
    /// Markers and frames.
    pub markers: Option<(usize, usize)>,
}

/// The bytes of an MCAP trial holding `signal` and `markers`.
pub fn to_mcap(
    signal: Option<&Signal>,
    markers: Option<&Markers>,
    trial: BTreeMap<String, String>,
) -> Result<Vec<u8>, mcap_write::WriteError> {
    let mut out = Cursor::new(Vec::new());
    let meta = WriteMeta {
        trial,
        block: EMG_BLOCK,
    };
    mcap_write::write(&mut out, signal, markers, &meta)?;
    Ok(out.into_inner())
}

/// The formats `convert` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The spinelab JSON profile of MCAP.
    Mcap,
    /// C3D (Intel, float samples, points in mm).
    C3d,
}

impl Target {
    /// The format an output name asks for: `.mcap` or `.c3d` (any case);
    /// anything else is refused rather than guessed.
    pub fn of(output: &Path) -> Result<Target, RunError> {
        let ext = output
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("mcap") => Ok(Target::Mcap),
            Some("c3d") => Ok(Target::C3d),
            _ => Err(RunError::Refused {
                path: output.to_path_buf(),
                why: "the output format is taken from its extension: `.mcap` or `.c3d`".into(),
            }),
        }
    }
}

/// A Delsys export whose channels come at several rates: the C3D and MCAP
/// trials spinelab writes hold one analog rate, so converting would drop
/// all but the EMG signal; refused, naming the rates.
fn refuse_several_rates(input: &Path) -> Result<(), RunError> {
    if !matches!(
        ingest::detect(input)?,
        ingest::Format::DelsysDiscover | ingest::Format::DelsysEmgWorks
    ) {
        return Ok(());
    }
    let e = ingest::delsys::read(input)?;
    if e.signals.len() <= 1 {
        return Ok(());
    }
    Err(RunError::Refused {
        path: input.to_path_buf(),
        why: format!(
            "holds channels at {} rates ({}), and a converted trial holds one; \
             `spinelab emg --channels` reads the channels of one rate",
            e.signals.len(),
            e.rates_text()
        ),
    })
}

/// Convert one file to the format its output name asks for ([`Target::of`]);
/// the output is written atomically. An existing output is refused unless
/// `force`, and the output may never be the input itself.
pub fn convert(
    input: &Path,
    output: &Path,
    cfg: &IngestCfg,
    force: bool,
) -> Result<Converted, RunError> {
    let target = Target::of(output)?;
    super::files::check_output_file(output, Some(input), force)?;
    refuse_several_rates(input)?;
    let (signal, markers) = ingest::read_parts(input, cfg)?;
    let source = source_name(input);
    let bytes = if target == Target::C3d {
        c3d_write::to_c3d(signal.as_ref(), markers.as_ref()).map_err(|e| {
            RunError::Ingest(IngestError::file(
                input,
                ErrorKind::Other(format!("as C3D: {e}")),
            ))
        })?
    } else {
        to_mcap(
            signal.as_ref(),
            markers.as_ref(),
            BTreeMap::from([("source".to_string(), source)]),
        )
        .map_err(|e| {
            RunError::Ingest(IngestError::file(
                input,
                ErrorKind::Other(format!("as MCAP: {e}")),
            ))
        })?
    };
    write_atomic(output, &bytes)?;
    Ok(Converted {
        emg: signal.map(|s| (s.channels.len(), s.len())),
        markers: markers.map(|m| (m.names.len(), m.frames())),
    })
}

/// [`convert`] a block at a time, for recordings of any length: the analog
/// channels of a tidy CSV, a Vicon Nexus CSV, a C3D or an MCAP file
/// ([`super::sources`]) written as MCAP ([`EmgWriter`]) or C3D
/// ([`AnalogWriter`]) in memory bounded by a block (and the MCAP chunk),
/// the file the same bytes as [`convert`] writes for the same channels. A
/// file that also holds markers is refused (the stream reads the analog
/// channels only; [`convert`] keeps both). The output is staged beside its
/// name and renamed over it at the end; an error removes it.
pub fn convert_stream(
    input: &Path,
    output: &Path,
    cfg: &IngestCfg,
    force: bool,
) -> Result<Converted, RunError> {
    let target = Target::of(output)?;
    super::files::check_output_file(output, Some(input), force)?;
    let tidy = ingest::tidy_options(cfg, None);
    let format = ingest::detect(input)?;
    let source = sources::open(input, format, &tidy, sources::Others::Refuse)?;
    let (header, feed) = (source.header, source.feed);
    let meta = WriteMeta {
        trial: BTreeMap::from([("source".to_string(), source_name(input))]),
        block: EMG_BLOCK,
    };
    let mut staged = super::files::Staged::create(output)?;
    let at = (input, output);
    // the start is the first block's (a Vicon export's comes with its rows)
    let samples = sources::pipe(input, feed, |blocks| {
        let first = blocks.next();
        let start_s = first.as_ref().map_or(header.start_s, |b| b.1);
        let h = Signal {
            start_s,
            ..header.clone()
        };
        let out = staged.file();
        let mut w = match target {
            Target::Mcap => Blocks::Mcap(Box::new(
                EmgWriter::create(out, &h, &meta).map_err(mcap_err(at))?,
            )),
            Target::C3d => Blocks::C3d(AnalogWriter::create(out, &h).map_err(c3d_err(at))?),
        };
        for (b, _) in first.into_iter().chain(blocks) {
            w.push(&b, at)?;
        }
        w.finish(at)
    })?;
    staged.commit()?;
    Ok(Converted {
        emg: Some((header.channels.len(), samples)),
        markers: None,
    })
}

/// The streamed output's writer.
enum Blocks<W: std::io::Write + std::io::Seek> {
    Mcap(Box<EmgWriter<W>>),
    C3d(AnalogWriter<W>),
}

/// The input and output paths, for errors.
type At<'a> = (&'a Path, &'a Path);

impl<W: std::io::Write + std::io::Seek> Blocks<W> {
    fn push(&mut self, b: &[Vec<f64>], at: At<'_>) -> Result<(), RunError> {
        match self {
            Blocks::Mcap(w) => w.push(b).map_err(mcap_err(at)),
            Blocks::C3d(w) => w.push(b).map_err(c3d_err(at)),
        }
    }

    /// The samples written per channel.
    fn finish(self, at: At<'_>) -> Result<usize, RunError> {
        match self {
            Blocks::Mcap(w) => w.finish().map_err(mcap_err(at)),
            Blocks::C3d(w) => w.finish().map_err(c3d_err(at)),
        }
    }
}

/// A writer's error: the output's when it failed, else what the format
/// cannot hold, on the input (as [`convert`] names it).
fn mcap_err((input, output): At<'_>) -> impl Fn(mcap_write::WriteError) -> RunError + '_ {
    move |e| match e {
        mcap_write::WriteError::Mcap(::mcap::McapError::Io(source)) => RunError::Io {
            path: output.to_path_buf(),
            source,
        },
        e => other(input, format!("as MCAP: {e}")),
    }
}

fn c3d_err((input, output): At<'_>) -> impl Fn(c3d_write::StreamError) -> RunError + '_ {
    move |e| match e {
        c3d_write::StreamError::Io(source) => RunError::Io {
            path: output.to_path_buf(),
            source,
        },
        c3d_write::StreamError::Format(e) => other(input, format!("as C3D: {e}")),
    }
}

/// The input's file name, for the trial record's `source`.
fn source_name(input: &Path) -> String {
    input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// A synthetic study's files with every Vicon CSV trial turned into MCAP
/// (same names, `.mcap`); `session.toml`, `study.toml` and `truth.json` stay.
pub fn study_to_mcap(files: Vec<(PathBuf, Vec<u8>)>) -> Result<Vec<(PathBuf, Vec<u8>)>, RunError> {
    let default = Pipeline::default();
    convert_trials(files, "mcap", |path, out, signal, markers| {
        let subject = path
            .parent()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        // the trial the name stands for, read as session discovery reads it
        let record = match session::trial_from_name(&name, &subject, &default.session_rules())? {
            Some(t) => profile::trial_record(&t),
            None => BTreeMap::from([("subject".to_string(), subject.clone())]),
        };
        to_mcap(signal, markers, record).map_err(|e| other(out, e.to_string()))
    })
}

/// A synthetic study's files with every Vicon CSV trial turned into C3D (same
/// names, `.c3d`; samples as 32-bit floats); `session.toml`, `study.toml` and
/// `truth.json` stay.
pub fn study_to_c3d(files: Vec<(PathBuf, Vec<u8>)>) -> Result<Vec<(PathBuf, Vec<u8>)>, RunError> {
    convert_trials(files, "c3d", |_, out, signal, markers| {
        c3d_write::to_c3d(signal, markers).map_err(|e| other(out, e.to_string()))
    })
}

fn other(path: &Path, message: String) -> RunError {
    RunError::Ingest(IngestError::file(path, ErrorKind::Other(message)))
}

/// Every Vicon CSV file of `files` read and written by `write` (given the
/// input and output paths) under the same name with extension `ext`; the
/// other files unchanged.
fn convert_trials(
    files: Vec<(PathBuf, Vec<u8>)>,
    ext: &str,
    write: impl Fn(&Path, &Path, Option<&Signal>, Option<&Markers>) -> Result<Vec<u8>, RunError>,
) -> Result<Vec<(PathBuf, Vec<u8>)>, RunError> {
    files
        .into_iter()
        .map(|(path, bytes)| {
            if path.extension().is_none_or(|e| e != "csv") {
                return Ok((path, bytes));
            }
            let v = vicon_csv::read_from(&bytes[..], &path, &ViconOptions::default())?;
            let (signal, markers) = v.into_parts(&path)?;
            let out = path.with_extension(ext);
            let bytes = write(&path, &out, signal.as_ref(), markers.as_ref())?;
            Ok((out, bytes))
        })
        .collect()
}
