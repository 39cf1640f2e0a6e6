//! `spinelab convert IN OUT.mcap|OUT.c3d`: any trial spinelab reads, written as
//! the spinelab JSON profile of MCAP (`ingest::mcap::profile`) or as C3D
//! (`ingest::c3d::write`), and the same conversions for a synthetic study's
//! files (`synth --format mcap|c3d`).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use super::{RunError, write_atomic};
use crate::ingest::IngestCfg;
use crate::ingest::c3d::write as c3d_write;
use crate::ingest::mcap::profile::{self, WriteMeta};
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
) -> Result<Vec<u8>, profile::WriteError> {
    let mut out = Cursor::new(Vec::new());
    let meta = WriteMeta {
        trial,
        block: EMG_BLOCK,
    };
    profile::write(&mut out, signal, markers, &meta)?;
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
    let source = input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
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
