//! `spinelab inspect`: what a file holds, as text or as one JSON object.
//!
//! JSON shape (stable, for scripts):
//! ```json
//! {"format": "vicon-csv",
//!  "sections": [{"name": "Trajectories", "kind": "markers", "rate_hz": 100.0,
//!                "frames": 580, "first_frame": 1, "duration_s": 5.8,
//!                "channels": [{"name": "ASISr", "unit": "m", "file_unit": "mm",
//!                              "gap_frames": 0}]}]}
//! ```
//! `kind` is `markers` or `analog`; for analog sections `frames` counts samples
//! and `gap_frames` counts empty cells.

use std::path::Path;

use serde::Serialize;

use super::IngestCfg;
use super::error::{ErrorKind, IngestError};
use super::mcap::McapInfo;
use super::vicon_csv::{SectionKind, ViconOptions};
use super::{Format, detect, tidy_csv};

/// One channel or marker.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ChannelInfo {
    /// Marker name, or device channel `<device> - <component>`.
    pub name: String,
    /// Unit of the values as read (SI).
    pub unit: String,
    /// Unit declared in the file.
    pub file_unit: String,
    /// Gap frames (markers) or empty samples (analog).
    pub gap_frames: usize,
}

/// One section.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SectionInfo {
    /// Section name.
    pub name: String,
    /// `markers` or `analog`.
    pub kind: &'static str,
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Frames (markers) or samples (analog).
    pub frames: usize,
    /// First camera frame.
    pub first_frame: i64,
    /// Duration, s.
    pub duration_s: f64,
    /// Channels or markers.
    pub channels: Vec<ChannelInfo>,
}

/// What `inspect` reports.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FileInfo {
    /// `vicon-csv` or `tidy-csv`.
    pub format: &'static str,
    /// Sections in file order.
    pub sections: Vec<SectionInfo>,
    /// A C3D file's events in time order (left out of the JSON when there
    /// are none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<crate::model::Event>,
    /// Channels the file has and spinelab does not read, and why (a Delsys
    /// export's link devices; left out of the JSON when there are none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unread: Vec<UnreadInfo>,
    /// What the reader assumed or left unused, in words (a Delsys export's
    /// assumed units and `Collection Length`; left out when there is none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// A channel not read.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct UnreadInfo {
    /// As the file names it.
    pub name: String,
    /// Its filled cells.
    pub samples: usize,
    /// Why it was not read.
    pub why: String,
}

/// What `inspect` reports: the sections of a CSV file, or the records of an
/// MCAP file (see [`crate::ingest::mcap`] for its JSON shape).
#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Inspection {
    /// Vicon or tidy CSV.
    Sections(FileInfo),
    /// MCAP.
    Mcap(McapInfo),
}

impl Inspection {
    /// A human-readable report.
    pub fn to_text(&self) -> String {
        match self {
            Inspection::Sections(f) => f.to_text(),
            Inspection::Mcap(m) => m.to_text(),
        }
    }
}

/// Inspect a file.
pub fn inspect(path: &Path, cfg: &IngestCfg) -> Result<Inspection, IngestError> {
    let format = detect(path)?;
    if format == Format::Mcap {
        return super::mcap::inspect(path).map(Inspection::Mcap);
    }
    inspect_sections(path, format, cfg).map(Inspection::Sections)
}

/// Inspect a CSV or C3D file.
fn inspect_sections(path: &Path, format: Format, cfg: &IngestCfg) -> Result<FileInfo, IngestError> {
    let info = |sections| FileInfo {
        format: format.name(),
        sections,
        events: Vec::new(),
        unread: Vec::new(),
        notes: Vec::new(),
    };
    match format {
        Format::ViconCsv => Ok(info(vicon_sections(path, cfg)?)),
        Format::TidyCsv => {
            let t = tidy_csv::read(path, &super::tidy_options(cfg, None))?;
            Ok(info(parts_sections(
                t.markers.as_ref(),
                t.signal.as_ref(),
                "",
                None,
            )))
        }
        Format::C3d => {
            let c = super::c3d::read(path, cfg.keep_subject_prefix)?;
            let first = Some(c.first_frame);
            // events in time order (a C3D stores them in the order the lab
            // marked them); ties keep the file's order
            let mut events = c.events.clone();
            events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
            Ok(FileInfo {
                events,
                ..info(parts_sections(
                    c.markers.as_ref(),
                    c.analog.as_ref(),
                    &c.point_unit,
                    first,
                ))
            })
        }
        Format::DelsysDiscover | Format::DelsysEmgWorks => {
            let e = super::delsys::read(path)?;
            Ok(FileInfo {
                unread: e
                    .unread
                    .iter()
                    .map(|(name, samples, why)| UnreadInfo {
                        name: name.clone(),
                        samples: *samples,
                        why: why.to_string(),
                    })
                    .collect(),
                notes: delsys_notes(&e),
                ..info(delsys_sections(&e))
            })
        }
        Format::Mcap => Err(IngestError::file(
            path,
            ErrorKind::Other("an MCAP file, not a CSV file".into()),
        )),
    }
}

/// The sections of a Vicon Nexus CSV export.
fn vicon_sections(path: &Path, cfg: &IngestCfg) -> Result<Vec<SectionInfo>, IngestError> {
    let opts = ViconOptions {
        keep_subject_prefix: cfg.keep_subject_prefix,
    };
    let v = super::vicon_csv::read(path, &opts)?;
    Ok(v.sections.iter().map(vicon_section).collect())
}

/// One section of a Vicon export: markers as X/Y/Z triples, or channels.
fn vicon_section(s: &super::vicon_csv::Section) -> SectionInfo {
    let channels = match s.kind {
        SectionKind::Markers => s
            .columns
            .chunks(3)
            .map(|c| ChannelInfo {
                name: c[0].group.clone(),
                unit: c[0].unit.si_name().to_string(),
                file_unit: c[0].unit.declared.clone(),
                gap_frames: (0..c[0].data.len())
                    .filter(|&f| c.iter().any(|a| a.data[f].is_nan()))
                    .count(),
            })
            .collect(),
        SectionKind::Analog => s
            .columns
            .iter()
            .map(|c| ChannelInfo {
                name: format!("{} - {}", c.group, c.component),
                unit: c.unit.si_name().to_string(),
                file_unit: c.unit.declared.clone(),
                gap_frames: c.data.iter().filter(|v| v.is_nan()).count(),
            })
            .collect(),
    };
    let samples = s.samples();
    SectionInfo {
        name: s.name.clone(),
        kind: match s.kind {
            SectionKind::Markers => "markers",
            SectionKind::Analog => "analog",
        },
        rate_hz: s.rate_hz,
        frames: samples,
        first_frame: s.first_frame,
        duration_s: samples as f64 / s.rate_hz,
        channels,
    }
}

/// The application, the header's collection length, and each unit assumed
/// with the number of channels it was assumed for.
fn delsys_notes(e: &super::delsys::Export) -> Vec<String> {
    let mut notes = vec![format!("written by {}", e.application)];
    if let Some(l) = e.collection_length_s {
        notes.push(format!(
            "Collection Length {l} s in the header; not used to cut channels"
        ));
    }
    let mut assumed: Vec<(String, usize)> = Vec::new();
    for c in e.signals.iter().flat_map(|s| &s.channels) {
        if c.description.is_empty() {
            continue;
        }
        match assumed.iter_mut().find(|(d, _)| *d == c.description) {
            Some((_, n)) => *n += 1,
            None => assumed.push((c.description.clone(), 1)),
        }
    }
    notes.extend(assumed.into_iter().map(|(d, n)| {
        let s = if n == 1 { "" } else { "s" };
        format!("{d} ({n} channel{s})")
    }));
    notes
}

/// One section per signal of a Delsys export; the trial's EMG is named so.
fn delsys_sections(e: &super::delsys::Export) -> Vec<SectionInfo> {
    let emg = e.emg_index();
    e.signals
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let name = if Some(i) == emg {
                format!("signal {} (the trial's EMG)", i + 1)
            } else {
                format!("signal {}", i + 1)
            };
            analog_section(name, s, None)
        })
        .collect()
}

/// The sections of a file read straight into the trial model: its markers
/// (declared in `marker_unit`) and its analog channels (whose first camera
/// frame is `analog_first`, else told from their start time).
fn parts_sections(
    markers: Option<&crate::model::Markers>,
    signal: Option<&crate::model::Signal>,
    marker_unit: &str,
    analog_first: Option<i64>,
) -> Vec<SectionInfo> {
    let mut out = Vec::new();
    if let Some(m) = markers {
        out.push(SectionInfo {
            name: "markers".into(),
            kind: "markers",
            rate_hz: m.rate_hz,
            frames: m.frames(),
            first_frame: m.first_frame,
            duration_s: m.frames() as f64 / m.rate_hz,
            channels: (0..m.names.len())
                .map(|i| ChannelInfo {
                    name: m.names[i].clone(),
                    unit: "m".into(),
                    file_unit: marker_unit.to_string(),
                    gap_frames: m.gap_frames(i),
                })
                .collect(),
        });
    }
    if let Some(s) = signal {
        out.push(analog_section("channels".into(), s, analog_first));
    }
    out
}

/// The section of one analog signal.
fn analog_section(
    name: String,
    s: &crate::model::Signal,
    analog_first: Option<i64>,
) -> SectionInfo {
    SectionInfo {
        name,
        kind: "analog",
        rate_hz: s.rate_hz,
        frames: s.len(),
        first_frame: analog_first.unwrap_or(1 + (s.start_s * s.rate_hz).round() as i64),
        duration_s: s.duration_s(),
        channels: s
            .channels
            .iter()
            .map(|c| ChannelInfo {
                name: c.name.clone(),
                unit: c.unit.si_name().to_string(),
                file_unit: c.unit.declared.clone(),
                gap_frames: c.data.iter().filter(|v| v.is_nan()).count(),
            })
            .collect(),
    }
}

impl FileInfo {
    /// A human-readable report.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(out, "format: {}", self.format);
        for s in &self.sections {
            let _ = writeln!(
                out,
                "\n[{}] {} @ {} Hz: {} {}, first frame {}, {:.3} s",
                s.name,
                s.kind,
                s.rate_hz,
                s.frames,
                if s.kind == "markers" {
                    "frames"
                } else {
                    "samples"
                },
                s.first_frame,
                s.duration_s
            );
            let gaps: usize = s.channels.iter().map(|c| c.gap_frames).sum();
            let _ = writeln!(
                out,
                "  {} {}, {} gap {}",
                s.channels.len(),
                if s.kind == "markers" {
                    "markers"
                } else {
                    "channels"
                },
                gaps,
                if s.kind == "markers" {
                    "point-frames"
                } else {
                    "samples"
                }
            );
            let w = s
                .channels
                .iter()
                .map(|c| c.name.len())
                .max()
                .unwrap_or(4)
                .max(4);
            let _ = writeln!(
                out,
                "  {:<w$}  {:>6}  {:>9}  {:>5}",
                "name", "unit", "file unit", "gaps"
            );
            for c in &s.channels {
                let _ = writeln!(
                    out,
                    "  {:<w$}  {:>6}  {:>9}  {:>5}",
                    c.name, c.unit, c.file_unit, c.gap_frames
                );
            }
        }
        for n in &self.notes {
            let _ = writeln!(out, "note: {n}");
        }
        if !self.unread.is_empty() {
            let _ = writeln!(out, "\n[not read] {} channels", self.unread.len());
            for u in &self.unread {
                let _ = writeln!(out, "  {} ({} samples): {}", u.name, u.samples, u.why);
            }
        }
        if !self.events.is_empty() {
            let _ = writeln!(out, "\n[events] {}", self.events.len());
            for e in &self.events {
                let what = format!("{} {}", e.context, e.label);
                let _ = writeln!(out, "  {:>9.4} s  {}", e.time_s, what.trim());
            }
        }
        out
    }
}
