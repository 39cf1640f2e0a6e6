//! Ingest: files -> the typed trial model ([`crate::model`]).
//!
//! Readers: [`vicon_csv`] (Vicon Nexus CSV exports), [`tidy_csv`] (one header
//! row), and [`session`] (`session.toml`). The format of a file is told from its
//! extension and first bytes by [`detect`]. [`mcap`] reads MCAP trials (the
//! spinelab JSON profile, ROS 2 Markers). [`c3d`] reads C3D files (points and
//! analogs; Intel, DEC and MIPS encodings). [`delsys`] reads the CSV exports
//! of Delsys Trigno Discover and EMGworks.

pub mod c3d;
pub mod config;
pub mod delsys;
pub mod error;
pub mod inspect;
pub mod lines;
pub mod mcap;
pub mod number;
pub mod rows;
pub mod session;
pub mod tidy_csv;
pub mod vicon_csv;

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

pub use error::{ErrorKind, IngestError};

use crate::model::{Markers, Signal, Trial, TrialMeta};
pub use config::{IngestCfg, SessionCfg};

/// File formats spinelab can tell apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Vicon Nexus CSV export (stacked sections).
    ViconCsv,
    /// Tidy CSV (one header row).
    TidyCsv,
    /// MCAP container.
    Mcap,
    /// C3D file.
    C3d,
    /// Delsys Trigno Discover CSV export.
    DelsysDiscover,
    /// Delsys EMGworks CSV export.
    DelsysEmgWorks,
}

impl Format {
    /// The name used by `inspect --json`.
    pub fn name(self) -> &'static str {
        match self {
            Format::ViconCsv => "vicon-csv",
            Format::TidyCsv => "tidy-csv",
            Format::Mcap => "mcap",
            Format::C3d => "c3d",
            Format::DelsysDiscover => "delsys-discover",
            Format::DelsysEmgWorks => "delsys-emgworks",
        }
    }
}

/// Tell the format from the first bytes (MCAP magic), the extension, and for CSV
/// the first two non-blank lines: a Vicon export starts with a lone section name
/// followed by a rate.
pub fn detect(path: &Path) -> Result<Format, IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    let mut file = File::open(path).map_err(io)?;
    let mut head = [0u8; 8];
    let n = file.read(&mut head).map_err(io)?;
    let file = File::open(path).map_err(io)?;
    detect_in(path, &head[..n], BufReader::new(file))
}

/// [`detect`] on the bytes of a file already read.
pub fn detect_bytes(path: &Path, bytes: &[u8]) -> Result<Format, IngestError> {
    detect_in(path, &bytes[..bytes.len().min(8)], bytes)
}

/// The rule of [`detect`]: `head` is the first bytes, `text` the whole file
/// from its start (only its first lines are read).
fn detect_in<R: BufRead>(path: &Path, head: &[u8], text: R) -> Result<Format, IngestError> {
    if head.len() >= 5 && &head[..5] == b"\x89MCAP" {
        return Ok(Format::Mcap);
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "mcap" => return Ok(Format::Mcap),
        "c3d" => return Ok(Format::C3d),
        _ => {}
    }
    if head.starts_with(&[0xFF, 0xFE]) || head.starts_with(&[0xFE, 0xFF]) {
        // a spreadsheet's "Unicode text": every other byte is 0
        return Err(IngestError::file(
            path,
            ErrorKind::Other("the file is UTF-16 text, which is not read; save it as UTF-8".into()),
        ));
    }
    let mut lines = lines::LineReader::new(text);
    let mut first: Option<Vec<String>> = None;
    while let Some(l) = lines
        .next_line()
        .map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?
    {
        let line = l.text;
        if lines::is_blank_any(line) {
            continue;
        }
        let d = lines::sniff_delimiter(line);
        let cells = lines::header_cells(line, d);
        let Some(f) = &first else {
            match delsys::Layout::of(&cells) {
                Some(delsys::Layout::Discover) => return Ok(Format::DelsysDiscover),
                Some(delsys::Layout::EmgWorks) => return Ok(Format::DelsysEmgWorks),
                None => {}
            }
            first = Some(cells);
            continue;
        };
        let lone = lines::width_without_padding(f) == 1;
        let rate = number::parse_f64(cells[0].as_bytes(), d == b';').is_some()
            && lines::width_without_padding(&cells) == 1;
        return if lone && rate {
            Ok(Format::ViconCsv)
        } else if ext == "csv" || ext == "txt" || ext == "tsv" {
            Ok(Format::TidyCsv)
        } else {
            Err(IngestError::file(path, ErrorKind::UnknownFormat))
        };
    }
    match first {
        None => Err(IngestError::file(path, ErrorKind::Empty)),
        Some(_) if ext == "csv" => Ok(Format::TidyCsv),
        Some(_) => Err(IngestError::file(path, ErrorKind::UnknownFormat)),
    }
}

/// The EMG/analog signal and the markers of a file already read into memory
/// (`path` names it in messages and gives its extension).
pub fn parse_parts(
    path: &Path,
    bytes: &[u8],
    cfg: &IngestCfg,
) -> Result<(Option<Signal>, Option<Markers>), IngestError> {
    match detect_bytes(path, bytes)? {
        Format::ViconCsv => vicon_csv::parse(bytes, path, &vicon_options(cfg))?.into_parts(path),
        Format::TidyCsv => {
            let t = tidy_csv::read_from(bytes, path, &tidy_options(cfg, None))?;
            Ok((t.signal, t.markers))
        }
        Format::Mcap => {
            let t = mcap::profile::read_in(bytes, bytes.len() as u64, path)?;
            Ok((t.signal, t.markers))
        }
        Format::C3d => {
            let c = c3d::from_bytes(path, bytes, cfg.keep_subject_prefix)?;
            Ok((c.analog, c.markers))
        }
        Format::DelsysDiscover | Format::DelsysEmgWorks => {
            Ok(delsys::read_from(bytes, path)?.into_parts())
        }
    }
}

fn vicon_options(cfg: &IngestCfg) -> vicon_csv::ViconOptions {
    vicon_csv::ViconOptions {
        keep_subject_prefix: cfg.keep_subject_prefix,
    }
}

/// Read the EMG/analog signal and the markers of one file. The same dispatch
/// as [`parse_parts`], through the streaming path readers, so that `inspect`
/// and `convert` need not hold the whole file beside its parsed trial (a
/// study run reads each file into memory once, to hash what it parses).
pub fn read_parts(
    path: &Path,
    cfg: &IngestCfg,
) -> Result<(Option<Signal>, Option<Markers>), IngestError> {
    match detect(path)? {
        Format::ViconCsv => vicon_csv::read(path, &vicon_options(cfg))?.into_parts(path),
        Format::TidyCsv => {
            let t = tidy_csv::read(path, &tidy_options(cfg, None))?;
            Ok((t.signal, t.markers))
        }
        Format::Mcap => {
            let t = mcap::profile::read(path)?;
            Ok((t.signal, t.markers))
        }
        Format::C3d => {
            let c = c3d::read(path, cfg.keep_subject_prefix)?;
            Ok((c.analog, c.markers))
        }
        Format::DelsysDiscover | Format::DelsysEmgWorks => Ok(delsys::read(path)?.into_parts()),
    }
}

/// Tidy-CSV options from the pipeline's `[ingest]` section.
pub fn tidy_options(cfg: &IngestCfg, rate_hz: Option<f64>) -> tidy_csv::TidyOptions {
    tidy_csv::TidyOptions {
        rate_hz,
        marker_unit: cfg.tidy_marker_unit.clone(),
        channel_unit: cfg.tidy_channel_unit.clone(),
    }
}

/// Read one trial of a session.
pub fn read_trial(dir: &Path, meta: &TrialMeta, cfg: &IngestCfg) -> Result<Trial, IngestError> {
    let path = dir.join(&meta.file);
    let (emg, markers) = read_parts(&path, cfg)?;
    Ok(Trial {
        meta: meta.clone(),
        emg,
        markers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_formats() {
        let dir = std::env::temp_dir().join(format!("spinelab-detect-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let v = dir.join("v.csv");
        std::fs::write(&v, "\n\nDevices,,\n2000,,\n").unwrap();
        assert_eq!(detect(&v).unwrap(), Format::ViconCsv);
        let t = dir.join("t.csv");
        std::fs::write(&t, "time,a\n0,1\n").unwrap();
        assert_eq!(detect(&t).unwrap(), Format::TidyCsv);
        let m = dir.join("m.bin");
        std::fs::write(&m, b"\x89MCAP0\r\n").unwrap();
        assert_eq!(detect(&m).unwrap(), Format::Mcap);
        let e = dir.join("e.csv");
        std::fs::write(&e, "\n,,\n").unwrap();
        assert!(matches!(detect(&e).unwrap_err().kind, ErrorKind::Empty));
        for f in [&v, &t, &m] {
            let bytes = std::fs::read(f).unwrap();
            assert_eq!(detect_bytes(f, &bytes).unwrap(), detect(f).unwrap());
        }
        std::fs::remove_dir_all(dir).unwrap();
    }
}
