//! What an analysis produces, as data of its own (as hyperfine keeps its
//! results apart from its exporters): the analysis layer builds these values,
//! `report` renders them to bytes, `run` writes the bytes. Nothing here reads
//! or writes a file.
//!
//! Names are types: a metric or curve is a [`Variable`], a QC entry a
//! [`QcItem`], a failure carries its typed [`Cause`]; paths inside an error
//! are made relative to the session folder only when a failure is rendered
//! ([`Failure::message`]).

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::config::ConfigError;
use crate::model::{Subject, TrialMeta, Variable};
use crate::signal::butterworth::DesignError;
use crate::stats::metrics::MetricRow;
use crate::stats::table::StatsTable;
use crate::stats::{curves, spm};
use crate::{dynamics, emg, ingest, kinematics};

/// Why one trial (or the MVC or static trial of a session) could not be
/// processed, whatever file it came from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrialError {
    /// EMG stage.
    #[error("EMG: {0}")]
    Emg(#[from] emg::EmgError),
    /// The EMG filters cannot be designed at the file's rate, or an MVC
    /// reference cannot be formed.
    #[error("{0}")]
    EmgSetup(emg::EmgError),
    /// The marker low-pass cannot be designed at the file's rate.
    #[error("`markers.lowpass_hz` at {rate_hz} Hz: {source}")]
    MarkerDesign {
        /// The marker rate.
        rate_hz: f64,
        /// Why.
        source: DesignError,
    },
    /// Kinematics stage.
    #[error("kinematics: {0}")]
    Kinematics(#[from] kinematics::KinError),
    /// The kinematics of the static trial.
    #[error("static trial: {0}")]
    Static(kinematics::KinError),
    /// Dynamics stage.
    #[error("dynamics: {0}")]
    Dynamics(#[from] dynamics::DynError),
    /// The file lacks a stream the pipeline needs.
    #[error("the file has no {0}")]
    Missing(&'static str),
    /// The EMG covers none of the trial's cycles (its offset or length on
    /// the markers' clock).
    #[error(
        "the EMG covers none of the cycles: it spans {emg_from_s:.3}–{emg_to_s:.3} s on the markers' clock (emg_offset_s {offset_s}), the cycles {cycles_from_s:.3}–{cycles_to_s:.3} s"
    )]
    NoEmgCoverage {
        /// The EMG's first sample, s.
        emg_from_s: f64,
        /// Its last, s.
        emg_to_s: f64,
        /// The trial's EMG offset, s.
        offset_s: f64,
        /// The first cycle's onset, s.
        cycles_from_s: f64,
        /// The last cycle's end, s.
        cycles_to_s: f64,
    },
    /// `[[trial]] start_s` / `end_s` leave fewer than two marker frames.
    #[error("start_s {from_s} to end_s {to_s} holds fewer than two marker frames of the recording")]
    EmptyWindow {
        /// From, s.
        from_s: f64,
        /// To, s.
        to_s: f64,
    },
    /// An MVC or static trial lacks the stream it is for.
    #[error("the {role} trial has no {what}")]
    MissingIn {
        /// `MVC` or `static`.
        role: &'static str,
        /// What it lacks.
        what: &'static str,
    },
}

/// Why a trial or a whole session failed.
#[derive(Debug, thiserror::Error)]
pub enum Cause {
    /// `session.toml`, or another configuration file.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An input file that cannot be read (it names itself).
    #[error(transparent)]
    Ingest(#[from] ingest::IngestError),
    /// A failure as an earlier run recorded it (read back by `spinelab
    /// stats` from a session's provenance).
    #[error("{0}")]
    Recorded(String),
    /// A stage failed on the data of `file`.
    #[error("{}: {source}", file.display())]
    Stage {
        /// The input file (or `session.toml` for a session-wide problem).
        file: PathBuf,
        /// Why.
        source: TrialError,
    },
}

impl Cause {
    /// A stage error on `file`.
    pub fn stage(file: &Path, source: impl Into<TrialError>) -> Cause {
        Cause::Stage {
            file: file.to_path_buf(),
            source: source.into(),
        }
    }
}

/// Something a run left out or could not use, reported on the console and in
/// `provenance.json` (and an error with `--strict`): nothing is skipped
/// without a word.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Warning {
    /// A subfolder of the study without a `session.toml`.
    NoSessionFile {
        /// The folder's name.
        folder: String,
        /// A file that looks like a misnamed `session.toml`.
        near_miss: Option<String>,
    },
    /// A file of a session folder that is no trial, MVC or static trial.
    UnusedFile {
        /// Session folder name.
        session: String,
        /// The file, relative to it.
        file: PathBuf,
    },
    /// Muscles an MVC trial names that the pipeline does not analyse.
    IgnoredMvcMuscles {
        /// Session (subject id).
        session: String,
        /// The MVC trial, relative to the session folder.
        file: PathBuf,
        /// The muscles left out.
        muscles: Vec<String>,
    },
    /// An MVC trial shorter than the best-window rule's window: its
    /// reference is its mean over its whole length.
    ShortMvc {
        /// Session (subject id).
        session: String,
        /// The MVC trial, relative to the session folder.
        file: PathBuf,
        /// Its envelope's length, s (as written).
        length_s: String,
        /// The window, ms (as written).
        window_ms: String,
    },
    /// A muscle whose best MVC reference is not positive (a flat or dead
    /// channel): its %MVC is left out for the session, the rest is kept.
    FlatMvc {
        /// Session (subject id).
        session: String,
        /// The muscle.
        muscle: String,
        /// The MVC trial with the best (still not positive) reference.
        trial: String,
        /// That reference, V (as written).
        value: String,
    },
    /// Muscles without an MVC trial: their %MVC metrics and curves are left
    /// out; every other metric of the session is kept.
    NoMvc {
        /// Session (subject id).
        session: String,
        /// The muscles.
        muscles: Vec<String>,
    },
    /// A task trial a `[qc]` limit excludes from the tables.
    ExcludedTrial {
        /// Session (subject id).
        session: String,
        /// Trial id.
        trial: String,
        /// The QC note (which limit, by how much).
        reason: String,
    },
    /// Cycles of a trial whose time window the EMG covers only in part:
    /// their EMG metrics are left out (QC `emg_coverage`).
    PartialEmg {
        /// Session (subject id).
        session: String,
        /// Trial id.
        trial: String,
        /// The QC note of each cycle.
        cycles: Vec<String>,
    },
    /// A trial whose markers span an implausible distance (QC
    /// `marker_span_m`): a unit read wrongly.
    ImplausibleMarkers {
        /// Session (subject id).
        session: String,
        /// Trial id.
        trial: String,
        /// The QC note (the span measured, what was expected).
        note: String,
    },
    /// A warning as an earlier run recorded it (read back by `spinelab stats`).
    Recorded(String),
    /// A metric pattern of a statistics table that matches no metric.
    UnmatchedPattern {
        /// The table.
        table: String,
        /// The pattern.
        pattern: String,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::NoSessionFile { folder, near_miss } => {
                write!(
                    f,
                    "folder `{folder}` has no session.toml and is not a session"
                )?;
                if let Some(n) = near_miss {
                    write!(f, " (it has `{n}`: rename it to session.toml)")?;
                }
                Ok(())
            }
            Warning::UnusedFile { session, file } => write!(
                f,
                "{session}: `{}` is not used (it matches no trial, MVC or static rule of session.toml or session.trial_pattern)",
                file.display()
            ),
            Warning::IgnoredMvcMuscles {
                session,
                file,
                muscles,
            } => write!(
                f,
                "{session}: `{}` is an MVC trial of {}, not in emg.muscles: ignored{}",
                file.display(),
                muscles.join(", "),
                if muscles.len() > 1 { " (all)" } else { "" }
            ),
            Warning::ShortMvc { .. } | Warning::FlatMvc { .. } => f.write_str(&self.mvc_text()),
            Warning::NoMvc { session, muscles } => write!(
                f,
                "{session}: no MVC trial for {} {}: %MVC metrics and curves of {} left out (kinematics, torques, peak times and spectra kept)",
                if muscles.len() == 1 {
                    "muscle"
                } else {
                    "muscles"
                },
                muscles.join(", "),
                if muscles.len() == 1 { "it" } else { "them" }
            ),
            Warning::ExcludedTrial {
                session,
                trial,
                reason,
            } => write!(f, "{session}: trial `{trial}` excluded: {reason}"),
            Warning::PartialEmg {
                session,
                trial,
                cycles,
            } => write!(
                f,
                "{session}: trial `{trial}`: the EMG does not cover the whole cycle, its EMG metrics left out: {}",
                cycles.join("; ")
            ),
            Warning::ImplausibleMarkers {
                session,
                trial,
                note,
            } => write!(f, "{session}: trial `{trial}`: {note}"),
            Warning::Recorded(text) => f.write_str(text),
            Warning::UnmatchedPattern { table, pattern } => write!(
                f,
                "table `{table}`: metric pattern `{pattern}` matches no metric (rows and Holm family without it)"
            ),
        }
    }
}

impl Warning {
    /// The words of the MVC warnings that are not about a missing trial.
    fn mvc_text(&self) -> String {
        match self {
            Warning::ShortMvc {
                session,
                file,
                length_s,
                window_ms,
            } => format!(
                "{session}: MVC trial `{}` is {length_s} s long, shorter than the {window_ms} ms window of `emg.mvc`: its reference is its mean over the whole trial",
                file.display()
            ),
            Warning::FlatMvc {
                session,
                muscle,
                trial,
                value,
            } => format!(
                "{session}: the MVC reference of {muscle} is {value} V (trial `{trial}`: a flat or dead channel): %MVC metrics and curves of {muscle} left out for this session, every other metric kept"
            ),
            _ => String::new(),
        }
    }
}

/// A trial or session that failed, and why.
#[derive(Debug, Clone)]
pub struct Failure {
    /// Session (subject id or folder name).
    pub session: String,
    /// Trial id, empty when the whole session failed.
    pub trial: String,
    /// The session folder, as given (paths under it are shortened on output).
    pub folder: PathBuf,
    /// Why.
    pub error: Arc<Cause>,
}

impl Failure {
    /// The error, one line, as the console shows it (paths as given).
    pub fn full(&self) -> String {
        self.error.to_string()
    }

    /// The error with the paths under the session folder made relative to it
    /// (tables, QC files and provenance carry no absolute paths).
    pub fn message(&self) -> String {
        let full = self.full();
        let folder = self.folder.to_string_lossy();
        if folder.is_empty() {
            return full;
        }
        let prefix = format!("{}/", folder.trim_end_matches('/'));
        full.replace(&prefix, "")
    }
}

/// The span of a person's markers, m: the largest distance between two
/// markers' mean positions outside it means the positions' unit was read
/// wrongly (metres read as mm give ~2 mm; mm read as m ~2 km).
pub const MARKER_SPAN_M: (f64, f64) = (0.15, 4.0);

/// What a QC row is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum QcItem {
    /// Point-frames of a marker filled by the spline.
    FilledFrames,
    /// A gap longer than `markers.max_gap_frames` (flag mode).
    UnfilledGap,
    /// Number of cycles found.
    Cycles,
    /// SD of the raw EMG (flat channel flag).
    EmgSdV,
    /// Fraction of samples at the rails (clipping flag).
    EmgClipFraction,
    /// Share of the power at the mains harmonics (line-noise flag).
    EmgLineRatio,
    /// Samples above 100 %MVC.
    Above100Pct,
    /// The share of a cycle's time window the EMG covers (flagged below 1:
    /// the cycle's EMG metrics are left out).
    EmgCoverage,
    /// The largest distance between two markers' mean positions, m
    /// (flagged outside [`MARKER_SPAN_M`]: a unit read wrongly).
    MarkerSpan,
    /// A `[qc]` posture limit exceeded: the trial enters no table.
    Excluded,
    /// The trial failed.
    Failed,
}

impl QcItem {
    /// Every item, in `qc.csv` order.
    pub const ALL: [QcItem; 11] = [
        QcItem::FilledFrames,
        QcItem::UnfilledGap,
        QcItem::Cycles,
        QcItem::EmgSdV,
        QcItem::EmgClipFraction,
        QcItem::EmgLineRatio,
        QcItem::Above100Pct,
        QcItem::EmgCoverage,
        QcItem::MarkerSpan,
        QcItem::Excluded,
        QcItem::Failed,
    ];

    /// The item a `qc.csv` name stands for.
    pub fn from_name(name: &str) -> Option<QcItem> {
        QcItem::ALL.into_iter().find(|i| i.as_str() == name)
    }

    /// The name in `qc.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            QcItem::FilledFrames => "filled_frames",
            QcItem::UnfilledGap => "unfilled_gap",
            QcItem::Cycles => "cycles",
            QcItem::EmgSdV => "emg_sd_v",
            QcItem::EmgClipFraction => "emg_clip_fraction",
            QcItem::EmgLineRatio => "emg_line_ratio",
            QcItem::Above100Pct => "above_100_pct",
            QcItem::EmgCoverage => "emg_coverage",
            QcItem::MarkerSpan => "marker_span_m",
            QcItem::Excluded => "excluded",
            QcItem::Failed => "failed",
        }
    }
}

impl fmt::Display for QcItem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl QcRow {
    /// A flagged [`QcItem::Excluded`] row: its trial enters no table.
    pub fn excludes_trial(&self) -> bool {
        self.flag && self.item == QcItem::Excluded
    }
}

/// The trials a set of QC rows excludes from the tables (a flagged
/// [`QcItem::Excluded`] row).
pub fn excluded_trials<'a>(qc: impl IntoIterator<Item = &'a QcRow>) -> Vec<&'a str> {
    let mut out: Vec<&str> = qc
        .into_iter()
        .filter(|q| q.excludes_trial())
        .map(|q| q.trial.as_str())
        .collect();
    out.dedup();
    out
}

/// The metric rows of one session that the tables read: those of trials no
/// QC row excludes.
pub fn table_rows<'a>(
    rows: impl IntoIterator<Item = &'a MetricRow>,
    qc: impl IntoIterator<Item = &'a QcRow>,
) -> Vec<MetricRow> {
    let excluded = excluded_trials(qc);
    rows.into_iter()
        .filter(|r| !excluded.contains(&r.trial.as_str()))
        .cloned()
        .collect()
}

/// A QC entry of `qc.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct QcRow {
    /// Trial id.
    pub trial: String,
    /// What.
    pub item: QcItem,
    /// Marker, muscle or joint.
    pub name: String,
    /// Its value.
    pub value: f64,
    /// Flagged?
    pub flag: bool,
    /// Words.
    pub note: String,
}

/// A condition whose flagged share of trials reaches this is worth a table
/// note when the other condition's count differs (spinelab's default: one
/// trial in ten).
pub const QC_NOTE_SHARE: f64 = 0.1;

/// How many processed trials of one condition carry a QC flag.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct QcCount {
    /// The QC item.
    #[serde(serialize_with = "item_name")]
    pub item: QcItem,
    /// Muscle or marker.
    pub name: String,
    /// With the exoskeleton.
    pub exo: bool,
    /// Hand load, kg.
    pub load_kg: f64,
    /// Trials with the flag.
    pub flagged: usize,
    /// Trials processed in the condition.
    pub trials: usize,
}

fn item_name<S: serde::Serializer>(item: &QcItem, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(item.as_str())
}

/// Flagged trials per (item, name, exo, load), over the processed trials of
/// that condition; only items flagged at least once appear, in item, name,
/// load, exo order.
pub fn qc_counts(sessions: &[SessionResult]) -> Vec<QcCount> {
    qc_counts_of(
        sessions
            .iter()
            .flat_map(|s| &s.trials)
            .map(|t| (t.meta.exo, t.meta.load_kg, t.qc.as_slice())),
    )
}

/// [`qc_counts`] of processed trials given as (exo, load, QC rows): the same
/// rule for a run and for `spinelab stats`, which reads the rows back.
pub fn qc_counts_of<'a>(
    trials_qc: impl IntoIterator<Item = (bool, f64, &'a [QcRow])>,
) -> Vec<QcCount> {
    let mut trials: BTreeMap<(bool, u64), usize> = BTreeMap::new();
    let mut flagged: BTreeMap<(QcItem, String, u64, bool), usize> = BTreeMap::new();
    for (exo, load_kg, qc) in trials_qc {
        let cond = (exo, load_kg.to_bits());
        *trials.entry(cond).or_default() += 1;
        let mut seen: Vec<(QcItem, &str)> = Vec::new();
        for q in qc.iter().filter(|q| q.flag && q.item != QcItem::Failed) {
            if !seen.contains(&(q.item, q.name.as_str())) {
                seen.push((q.item, q.name.as_str()));
                *flagged
                    .entry((q.item, q.name.clone(), cond.1, cond.0))
                    .or_default() += 1;
            }
        }
    }
    let items: Vec<(QcItem, String, u64)> = {
        let mut v: Vec<_> = flagged
            .keys()
            .map(|(i, n, l, _)| (*i, n.clone(), *l))
            .collect();
        v.dedup();
        v
    };
    let mut out = Vec::new();
    for (item, name, load) in items {
        for exo in [false, true] {
            let n = trials.get(&(exo, load)).copied().unwrap_or(0);
            out.push(QcCount {
                item,
                name: name.clone(),
                exo,
                load_kg: f64::from_bits(load),
                flagged: flagged
                    .get(&(item, name.clone(), load, exo))
                    .copied()
                    .unwrap_or(0),
                trials: n,
            });
        }
    }
    out
}

/// Normalised curves of one trial: `values[variable][cycle][point]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialCurves {
    /// The variables (`lumbar_deg`, `LES_pct_mvc`, `tau_L5_nm`).
    pub variables: Vec<Variable>,
    /// Per variable, per cycle, the normalised curve.
    pub values: Vec<Vec<Vec<f64>>>,
}

/// Full-rate signals of one trial at the marker rate (`--signals`).
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSignals {
    /// Columns in output order, `time_s` first.
    pub columns: Vec<(Variable, Vec<f64>)>,
}

/// Everything a task trial produces.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The trial.
    pub meta: TrialMeta,
    /// Rows of `trials.csv`.
    pub metrics: Vec<MetricRow>,
    /// Rows of `qc.csv`.
    pub qc: Vec<QcRow>,
    /// 101-point curves.
    pub curves: TrialCurves,
    /// Full-rate signals, when asked for.
    pub signals: Option<TrialSignals>,
}

/// The MVC reference of one muscle, with where it came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MvcAudit {
    /// Muscle.
    pub muscle: String,
    /// Reference envelope value, V.
    pub value_v: f64,
    /// MVC trial that gave it.
    pub trial: String,
    /// Time of the peak (or window centre) in that trial, s.
    pub time_s: f64,
}

/// An input file of a session and the sha256 of the bytes that were parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// Relative to the session folder.
    pub file: PathBuf,
    /// Lower-case hex.
    pub sha256: String,
}

/// A processed session.
#[derive(Debug, Clone)]
pub struct SessionResult {
    /// The subject.
    pub subject: Subject,
    /// The session folder, as given.
    pub folder: PathBuf,
    /// The successful task trials, in protocol order.
    pub trials: Vec<TrialResult>,
    /// MVC audit, one entry per muscle.
    pub mvc: Vec<MvcAudit>,
    /// Failed trials.
    pub failures: Vec<Failure>,
    /// Input files with their sha256: session.toml, MVC, task, static trials.
    pub inputs: Vec<Input>,
    /// What the session left out.
    pub warnings: Vec<Warning>,
    /// How it was recorded (`[recording]`).
    pub recording: crate::model::Recording,
}

impl SessionResult {
    /// Every metric row of the session, trial by trial.
    pub fn metrics(&self) -> impl Iterator<Item = &MetricRow> {
        self.trials.iter().flat_map(|t| &t.metrics)
    }

    /// Every QC row of the session, trial by trial.
    pub fn qc(&self) -> impl Iterator<Item = &QcRow> {
        self.trials.iter().flat_map(|t| &t.qc)
    }

    /// The metric rows the tables read (no excluded trial).
    pub fn table_metrics(&self) -> Vec<MetricRow> {
        table_rows(self.metrics(), self.qc())
    }

    /// The session's curve per (variable, load, exo), as its scalar
    /// statistics take a value: each trial no QC row excludes averaged over
    /// its cycles, then those trials (the repetitions) averaged, point by
    /// point. The figures and the curve tests read these.
    pub fn condition_curves(&self) -> BTreeMap<CurveKey, Vec<f64>> {
        let excluded = excluded_trials(self.qc());
        let mut per: BTreeMap<CurveKey, Vec<Vec<f64>>> = BTreeMap::new();
        for t in &self.trials {
            if excluded.contains(&t.meta.id.as_str()) {
                continue;
            }
            let (load, exo) = (t.meta.load_kg.to_bits(), t.meta.exo);
            for (v, cycles) in t.curves.variables.iter().zip(&t.curves.values) {
                if cycles.is_empty() {
                    continue;
                }
                let key = CurveKey {
                    variable: v.clone(),
                    load_bits: load,
                    exo,
                };
                // cycles with no value at all (an EMG curve where the EMG
                // does not cover the cycle) are left out
                let kept: Vec<Vec<f64>> = cycles
                    .iter()
                    .filter(|c| !c.iter().all(|v| v.is_nan()))
                    .cloned()
                    .collect();
                if kept.is_empty() {
                    continue;
                }
                per.entry(key).or_default().push(curves::ensemble(&kept).0);
            }
        }
        per.into_iter()
            .map(|(k, trials)| (k, curves::ensemble(&trials).0))
            .collect()
    }
}

/// A condition's curve: which variable, at which load, with or without the
/// exoskeleton.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct CurveKey {
    /// The curve's variable.
    pub variable: Variable,
    /// The load in kg, as `f64::to_bits` (an exact key).
    pub load_bits: u64,
    /// With the exoskeleton.
    pub exo: bool,
}

/// The paired curve test of one variable at one load: exo − no exo.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveTest {
    /// The variable.
    pub variable: Variable,
    /// The load, kg.
    pub load_kg: f64,
    /// Subjects with both conditions, in session order.
    pub subjects: Vec<String>,
    /// Subjects left out, and why.
    pub left_out: Vec<(String, String)>,
    /// Mean difference, its CI and d_z per point (none below 2 subjects).
    pub effect: Option<spm::Effect>,
    /// Per method of `[spm] methods`, the inference or why there is none.
    pub results: Vec<(spm::Method, Result<spm::Inference, spm::Degenerate>)>,
}

/// A processed study.
#[derive(Debug)]
pub struct StudyResult {
    /// Processed sessions, in folder order.
    pub sessions: Vec<SessionResult>,
    /// Every failure: trials of processed sessions, then whole sessions.
    pub failures: Vec<Failure>,
    /// The statistics tables.
    pub tables: Vec<StatsTable>,
    /// What the run left out, in order.
    pub warnings: Vec<Warning>,
    /// QC flags counted per condition.
    pub qc: Vec<QcCount>,
    /// The curve tests (`[spm]`), per variable and load.
    pub curve_tests: Vec<CurveTest>,
    /// The models that keep the design, per tabulated variable.
    pub models: Vec<crate::stats::models::ModelRow>,
}

impl StudyResult {
    /// Number of task trials processed.
    pub fn trials(&self) -> usize {
        self.sessions.iter().map(|s| s.trials.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_relative_to_the_session_folder() {
        let f = Failure {
            session: "S01".into(),
            trial: "exo_8kg_1".into(),
            folder: PathBuf::from("/data/study/S01"),
            error: Arc::new(Cause::stage(
                Path::new("/data/study/S01/exo_8kg_1.csv"),
                TrialError::Missing("marker trajectories"),
            )),
        };
        assert_eq!(
            f.full(),
            "/data/study/S01/exo_8kg_1.csv: the file has no marker trajectories"
        );
        assert_eq!(
            f.message(),
            "exo_8kg_1.csv: the file has no marker trajectories"
        );
    }

    #[test]
    fn qc_items_have_their_file_names() {
        assert_eq!(QcItem::FilledFrames.to_string(), "filled_frames");
        assert_eq!(QcItem::Above100Pct.to_string(), "above_100_pct");
    }
}
