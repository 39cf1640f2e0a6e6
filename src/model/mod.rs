//! The typed trial model every reader produces and every stage consumes.
//!
//! Conventions, fixed here once:
//! - Values are SI: lengths in metres, EMG in volts, angles in radians, forces in
//!   newtons, moments in newton metres. Readers convert from the file's declared
//!   units exactly once ([`crate::units`]).
//! - A [`Signal`] carries its sample rate and the time of its first sample; sample
//!   `i` is at `start_s + i / rate_hz`.
//! - [`Markers`] hold one trajectory per marker, one `[x, y, z]` per camera frame,
//!   in the lab frame of the file (Vicon: Z up). A gap is `NaN` in all three
//!   coordinates, never 0.
//! - Times are seconds from the start of the capture: camera frame `f` (1-based, as
//!   Vicon numbers them) is at `(f - 1) / rate_hz`.

pub mod recording;
pub mod variable;

pub use recording::Recording;
pub use variable::Variable;

use std::path::PathBuf;

use crate::units::Unit;

/// One named channel of a [`Signal`], values already converted to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Full name, e.g. `Delsys - Sensor 1 - EMG1` or `LES`.
    pub name: String,
    /// The component alone (for Vicon device channels), used for short look-ups.
    pub component: String,
    /// The unit the file declared (`declared`, e.g. `N mm`), with its factor
    /// to SI; the values are already in SI (`si_name`). Writers give the
    /// declared unit back (C3D) or carry it (MCAP), so conversions keep it.
    pub unit: Unit,
    /// What the file says the channel is (C3D `ANALOG:DESCRIPTIONS`); empty
    /// when the format has no such field.
    pub description: String,
    /// Samples.
    pub data: Vec<f64>,
}

/// Uniformly sampled multi-channel data (EMG, analog devices).
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    /// Sampling rate in Hz (> 0).
    pub rate_hz: f64,
    /// Time of sample 0 in seconds.
    pub start_s: f64,
    /// The channels, all of the same length.
    pub channels: Vec<Channel>,
}

impl Signal {
    /// Number of samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.data.len())
    }

    /// The samples whose times lie in `[from_s, to_s]`, the start moved to
    /// the first of them.
    pub fn crop(mut self, from_s: f64, to_s: f64) -> Signal {
        let r = window(self.len(), self.rate_hz, self.start_s, from_s, to_s);
        for c in &mut self.channels {
            c.data = c.data[r.clone()].to_vec();
        }
        self.start_s += r.start as f64 / self.rate_hz;
        self
    }

    /// True when the signal has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Duration covered by the samples, `len / rate`.
    pub fn duration_s(&self) -> f64 {
        self.len() as f64 / self.rate_hz
    }

    /// Time of sample `i`.
    pub fn time_of(&self, i: usize) -> f64 {
        self.start_s + i as f64 / self.rate_hz
    }

    /// The samples in blocks of `len` (the last one shorter), each block
    /// one column per channel, as the streamed readers give them.
    pub fn blocks(&self, len: usize) -> impl Iterator<Item = Vec<Vec<f64>>> + '_ {
        let len = len.max(1);
        (0..self.len()).step_by(len).map(move |at| {
            let end = (at + len).min(self.len());
            self.channels
                .iter()
                .map(|c| c.data[at..end].to_vec())
                .collect()
        })
    }

    /// Resolve a channel label once: an exact full name wins; otherwise the label
    /// must match exactly one channel's component (or the text after the last
    /// ` - `). Returns the index, or why it could not be resolved.
    pub fn resolve(&self, label: &str) -> Result<usize, Resolve> {
        if let Some(i) = self.channels.iter().position(|c| c.name == label) {
            return Ok(i);
        }
        let hits: Vec<usize> = self
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.component == label)
            .map(|(i, _)| i)
            .collect();
        match hits.len() {
            1 => Ok(hits[0]),
            0 => Err(Resolve::Missing),
            _ => Err(Resolve::Ambiguous(
                hits.iter()
                    .map(|&i| self.channels[i].name.clone())
                    .collect(),
            )),
        }
    }
}

/// Why a channel or marker label did not resolve.
#[derive(Debug, Clone, PartialEq)]
pub enum Resolve {
    /// No channel has this name or component.
    Missing,
    /// Several channels share the component; their full names.
    Ambiguous(Vec<String>),
}

/// Marker trajectories sampled at the camera rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    /// Camera rate in Hz.
    pub rate_hz: f64,
    /// Number of the first frame in the file (Vicon numbering, usually 1).
    pub first_frame: i64,
    /// Time of the first frame in seconds.
    pub start_s: f64,
    /// Marker names (subject prefixes stripped unless asked to keep them).
    pub names: Vec<String>,
    /// One description per marker (C3D `POINT:DESCRIPTIONS`), or empty when
    /// the format has none.
    pub descriptions: Vec<String>,
    /// The events the lab marked on the capture's clock (C3D), in the
    /// file's order; empty when the file has none.
    pub events: Vec<Event>,
    /// `positions[m][f]` = marker `m` at frame `f`, metres; NaN = gap.
    pub positions: Vec<Vec<[f64; 3]>>,
}

impl Markers {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.positions.first().map_or(0, Vec::len)
    }

    /// The frames whose times lie in `[from_s, to_s]` (the first frame's
    /// number and time moved with them), and the events inside the window.
    pub fn crop(mut self, from_s: f64, to_s: f64) -> Markers {
        let r = window(self.frames(), self.rate_hz, self.start_s, from_s, to_s);
        for p in &mut self.positions {
            *p = p[r.clone()].to_vec();
        }
        self.first_frame += r.start as i64;
        self.start_s += r.start as f64 / self.rate_hz;
        self.events
            .retain(|e| e.time_s >= from_s && e.time_s <= to_s);
        self
    }

    /// Index of a marker by exact name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Time of frame index `i` (0-based within the file).
    pub fn time_of(&self, i: usize) -> f64 {
        self.start_s + i as f64 / self.rate_hz
    }

    /// Number of gap frames (any coordinate NaN) of marker `m`.
    pub fn gap_frames(&self, m: usize) -> usize {
        self.positions[m]
            .iter()
            .filter(|p| p.iter().any(|v| v.is_nan()))
            .count()
    }
}

/// A moment a lab marked in a recording (C3D `EVENT` parameters or the
/// header's event block: foot strike, movement start...).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Event {
    /// Where it applies (`Left`, `Right`, `General`; empty when not given).
    pub context: String,
    /// What happened (`Foot Strike`, `Start`...).
    pub label: String,
    /// Seconds from the start of the capture (the file's own clock).
    pub time_s: f64,
}

/// What a recording is for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrialKind {
    /// A stooping/lifting trial of the protocol.
    Task,
    /// A maximum voluntary contraction trial for the listed muscles.
    Mvc {
        /// Muscles this MVC trial serves (pipeline muscle names).
        muscles: Vec<String>,
    },
}

/// Metadata of one trial file of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialMeta {
    /// Subject id of the session.
    pub subject: String,
    /// Trial id: the file name without its extension.
    pub id: String,
    /// The file, as given in the session (relative to the session folder).
    pub file: PathBuf,
    /// Task or MVC.
    pub kind: TrialKind,
    /// With the exoskeleton (task trials).
    pub exo: bool,
    /// Hand load in kg (task trials).
    pub load_kg: f64,
    /// Repetition number, from 1.
    pub repetition: u32,
    /// An EMG export recorded beside `file` (which then gives the markers),
    /// and the time of the EMG's own zero on the markers' clock, s.
    pub emg: Option<(PathBuf, f64)>,
    /// The part of the recording analysed, `[from, to]` s on the markers'
    /// clock (`[[trial]] start_s`, `end_s`); the whole recording when `None`.
    pub window_s: Option<(f64, f64)>,
}

impl TrialMeta {
    /// The files the trial reads: `file`, and its paired EMG export.
    pub fn files(&self) -> impl Iterator<Item = &std::path::Path> {
        std::iter::once(self.file.as_path()).chain(self.emg.as_ref().map(|(e, _)| e.as_path()))
    }
}

/// The indices `i` of `n` samples at `rate_hz` from `start_s` whose times
/// `start_s + i / rate_hz` lie in `[from_s, to_s]` (empty when none does).
pub fn window(
    n: usize,
    rate_hz: f64,
    start_s: f64,
    from_s: f64,
    to_s: f64,
) -> std::ops::Range<usize> {
    let first = ((from_s - start_s) * rate_hz - 1e-9).ceil().max(0.0);
    let last = ((to_s - start_s) * rate_hz + 1e-9).floor();
    if !(last >= first) || first >= n as f64 {
        return 0..0;
    }
    first as usize..(last as usize + 1).min(n)
}

/// The data of one trial: EMG and markers as the file holds them.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Where the trial sits in the protocol.
    pub meta: TrialMeta,
    /// Analog/EMG channels, if the file has any.
    pub emg: Option<Signal>,
    /// Marker trajectories, if the file has any.
    pub markers: Option<Markers>,
}

/// Anthropometry of the subject, from `session.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct Subject {
    /// Subject id (e.g. `S01`).
    pub id: String,
    /// Body mass in kg.
    pub mass_kg: f64,
    /// Body height in m.
    pub height_m: f64,
}

/// A subject's session: who, where, and which trials.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    /// The subject.
    pub subject: Subject,
    /// The session folder.
    pub dir: PathBuf,
    /// Task trials in protocol order.
    pub trials: Vec<TrialMeta>,
    /// MVC trials.
    pub mvc: Vec<TrialMeta>,
    /// A static (standing) trial: when given, the zero of the angles and the
    /// sagittal frame come from it instead of each trial's first seconds.
    pub static_trial: Option<PathBuf>,
    /// How it was recorded (`[recording]` of session.toml over study.toml's).
    pub recording: Recording,
}
