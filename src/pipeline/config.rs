//! The pipeline file: every parameter that changes a result.
//!
//! Parsed strictly (unknown keys are errors), validated completely by
//! [`Pipeline::validate`] before any heavy work, and written back fully resolved
//! (defaults filled in) into `provenance.json`. [`Pipeline::default`] is the seed
//! study's pipeline; `pipelines/lumbar-exo.toml` spells the same values out.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::ConfigError;

/// A whole pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Pipeline {
    /// A name for the reports.
    pub name: String,
    /// How trials are found in a session folder.
    pub session: SessionCfg,
    /// Reader options.
    pub ingest: IngestCfg,
    /// EMG processing.
    pub emg: EmgCfg,
    /// Marker processing.
    pub markers: MarkersCfg,
    /// The sagittal plane.
    pub plane: PlaneCfg,
    /// Joint and segment angles by name.
    pub angles: BTreeMap<String, AngleDef>,
    /// Flexion-extension cycles and time normalisation.
    pub cycles: CyclesCfg,
    /// The Gordon chain.
    pub chain: ChainCfg,
    /// Statistics.
    pub stats: StatsCfg,
}

/// `[session]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SessionCfg {
    /// Regex on file names, used where `session.toml` lists no trials. Named groups:
    /// `exo` (`exo`/`noexo`, `yes`/`no`, `true`/`false`, `1`/`0`), `load` (kg),
    /// `rep` (repetition), `mvc` (muscles joined by `+`, or `all`).
    pub trial_pattern: String,
}

impl Default for SessionCfg {
    fn default() -> Self {
        SessionCfg {
            trial_pattern: r"^(?:mvc_(?P<mvc>[A-Za-z0-9+]+)|(?P<exo>exo|noexo)_(?P<load>[0-9]+(?:\.[0-9]+)?)kg_(?P<rep>[0-9]+))\.(?:csv|CSV|mcap|MCAP|c3d|C3D)$".into(),
        }
    }
}

/// `[ingest]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IngestCfg {
    /// Keep `Subject:` prefixes of Vicon marker names (default false: strip).
    pub keep_subject_prefix: bool,
    /// Unit of tidy-CSV marker columns without a `[unit]` suffix.
    pub tidy_marker_unit: String,
    /// Unit of tidy-CSV channel columns without a `[unit]` suffix.
    pub tidy_channel_unit: String,
}

impl Default for IngestCfg {
    fn default() -> Self {
        IngestCfg {
            keep_subject_prefix: false,
            tidy_marker_unit: "mm".into(),
            tidy_channel_unit: "V".into(),
        }
    }
}

/// Padding of the zero-phase filter (`scipy.signal.sosfiltfilt` `padtype`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PadType {
    /// Odd extension (scipy's default).
    Odd,
    /// Even extension.
    Even,
    /// Constant extension.
    Constant,
    /// No padding.
    None,
}

/// How the EMG envelope is formed after rectification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvelopeKind {
    /// Centred moving RMS (the seed study).
    Rms,
    /// Zero-phase low-pass of the rectified signal.
    Linear,
}

/// How the MVC reference is taken from the MVC trials' envelopes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MvcMethod {
    /// The maximum of the envelope.
    Peak,
    /// The largest mean of the envelope over `window_ms`.
    BestWindow,
}

/// `[emg.mvc]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MvcCfg {
    /// `peak` or `best-window`.
    pub method: MvcMethod,
    /// Window of `best-window`, ms.
    pub window_ms: f64,
}

impl Default for MvcCfg {
    fn default() -> Self {
        MvcCfg {
            method: MvcMethod::Peak,
            window_ms: 500.0,
        }
    }
}

/// `[emg]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EmgCfg {
    /// Muscles in report order.
    pub muscles: Vec<String>,
    /// Muscle -> channel label in the files (full name or component); a muscle
    /// not listed is looked up under its own name.
    pub channels: BTreeMap<String, String>,
    /// Band-pass edges, Hz.
    pub bandpass_hz: [f64; 2],
    /// N as in `butter(N, [lo, hi])`: the band-pass has 2N poles.
    pub order: usize,
    /// Forward-backward filtering (`sosfiltfilt`); false = one forward pass.
    pub zero_phase: bool,
    /// Padding of the zero-phase filter.
    pub padtype: PadType,
    /// Padding length in samples; absent = scipy's default `3 * ntaps`.
    pub padlen: Option<usize>,
    /// `rms` (moving RMS) or `linear` (low-pass of the rectified signal).
    pub envelope: EnvelopeKind,
    /// Window of the centred moving RMS, ms: L = 2h+1 samples, h = floor(W fs/2000 + 0.5).
    pub rms_window_ms: f64,
    /// Cut-off of the linear envelope, Hz.
    pub linear_lowpass_hz: f64,
    /// Order of the linear envelope's low-pass (per pass).
    pub linear_order: usize,
    /// MVC reference.
    pub mvc: MvcCfg,
    /// Welch segment length, samples.
    pub welch_nperseg: usize,
    /// Welch overlap, samples (absent = half a segment).
    pub welch_noverlap: Option<usize>,
    /// Mains frequency for the line-noise flag, Hz.
    pub line_hz: f64,
    /// Flag a channel as flat below this standard deviation, V.
    pub flat_sd_v: f64,
    /// Flag clipping above this fraction of samples at the rails.
    pub clip_fraction: f64,
    /// Flag line noise above this fraction of the power within ±1 Hz of each
    /// harmonic of `line_hz` (up to the band-pass upper edge).
    pub line_ratio_max: f64,
}

impl Default for EmgCfg {
    fn default() -> Self {
        EmgCfg {
            muscles: vec!["TES".into(), "LES".into(), "RA".into()],
            channels: BTreeMap::new(),
            bandpass_hz: [20.0, 450.0],
            order: 4,
            zero_phase: true,
            padtype: PadType::Odd,
            padlen: None,
            envelope: EnvelopeKind::Rms,
            rms_window_ms: 50.0,
            linear_lowpass_hz: 6.0,
            linear_order: 4,
            mvc: MvcCfg::default(),
            welch_nperseg: 512,
            welch_noverlap: None,
            line_hz: 50.0,
            flat_sd_v: 1e-7,
            clip_fraction: 0.01,
            line_ratio_max: 0.25,
        }
    }
}

impl EmgCfg {
    /// The channel label of a muscle.
    pub fn channel_of<'a>(&'a self, muscle: &'a str) -> &'a str {
        self.channels.get(muscle).map_or(muscle, String::as_str)
    }
}

/// What to do with a gap longer than `max_gap_frames`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LongGap {
    /// Fail the trial (default).
    Fail,
    /// Flag the trial and leave out the metrics that need the marker.
    Flag,
}

/// `[markers]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MarkersCfg {
    /// Pipeline marker name -> label in the files, where they differ.
    pub labels: BTreeMap<String, String>,
    /// Virtual markers: name -> the markers whose midpoint it is.
    #[serde(rename = "virtual")]
    pub virtual_markers: BTreeMap<String, Vec<String>>,
    /// Low-pass cut-off of the trajectories, Hz.
    pub lowpass_hz: f64,
    /// Order per pass of the zero-phase low-pass.
    pub lowpass_order: usize,
    /// Longest gap filled by cubic spline, frames.
    pub max_gap_frames: usize,
    /// `fail` or `flag`.
    pub on_long_gap: LongGap,
}

impl Default for MarkersCfg {
    fn default() -> Self {
        MarkersCfg {
            labels: BTreeMap::new(),
            virtual_markers: BTreeMap::new(),
            lowpass_hz: 6.0,
            lowpass_order: 2,
            max_gap_frames: 20,
            on_long_gap: LongGap::Fail,
        }
    }
}

/// `[plane]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlaneCfg {
    /// Lab up axis: `x`, `y`, `z`, optionally signed (`-y`).
    pub up: String,
    /// Anterior axis: `auto` (from the pelvis markers) or a lab axis such as `x`.
    pub anterior: String,
    /// The two markers whose horizontal direction (first -> second) is anterior.
    pub pelvis: [String; 2],
    /// Standing phase at the start of each trial, s: zero of the angles, segment
    /// lengths, anterior direction.
    pub standing_s: f64,
}

impl Default for PlaneCfg {
    fn default() -> Self {
        PlaneCfg {
            up: "z".into(),
            anterior: "auto".into(),
            pelvis: ["PSIS".into(), "ASIS".into()],
            standing_s: 0.5,
        }
    }
}

/// One angle: the inclination of `segment` (proximal -> distal marker) from the
/// vertical in the sagittal plane, minus that of `relative_to` when given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleDef {
    /// Two markers.
    pub segment: [String; 2],
    /// Two markers, optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_to: Option<[String; 2]>,
    /// Flip the sign so that flexion is positive.
    #[serde(default)]
    pub flip: bool,
}

/// Time normalisation of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Warp {
    /// Onset -> max flexion = 0-50 %, max flexion -> end = 50-100 %.
    Piecewise,
    /// Onset -> end = 0-100 % linearly.
    Linear,
}

/// `[cycles]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CyclesCfg {
    /// The angle that defines the cycles.
    pub signal: String,
    /// Onset when the angle rises above this, degrees; the end when it falls back.
    pub onset_deg: f64,
    /// Shorter excursions are not cycles, s.
    pub min_duration_s: f64,
    /// `piecewise` or `linear`.
    pub warp: Warp,
    /// Points of a normalised curve (101 = every 1 %).
    pub points: usize,
}

impl Default for CyclesCfg {
    fn default() -> Self {
        CyclesCfg {
            signal: "trunk".into(),
            onset_deg: 5.0,
            min_duration_s: 1.0,
            warp: Warp::Piecewise,
            points: 101,
        }
    }
}

/// Where the trial's hand load acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LoadAt {
    /// At the distal end of the chain.
    Tip,
    /// Not applied.
    None,
}

/// `[[chain.segment]]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentCfg {
    /// Name (for messages and outputs).
    pub name: String,
    /// Mass, kg (scaled by subject mass / `reference_mass_kg` when that is given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// Mass as a fraction of body mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_fraction: Option<f64>,
    /// Central moment of inertia about the sagittal axis, kg m^2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_kgm2: Option<f64>,
    /// Radius of gyration about the COM as a fraction of segment length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_of_gyration: Option<f64>,
    /// Proximal-to-COM distance / segment length (may exceed 1 for lumped masses).
    pub com_fraction: f64,
}

/// `[chain]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChainCfg {
    /// Markers proximal -> distal: n + 1 points for n segments.
    pub points: Vec<String>,
    /// Names of the n joints in outputs (`tau_<joint>_nm`); empty = the first n
    /// points. Joint i is at point i, between segment i-1 (the base for i = 0) and
    /// segment i.
    pub joints: Vec<String>,
    /// Where the hand load acts: `tip` or `none`.
    pub load_at: LoadAt,
    /// Include the inertial force m a of the load.
    pub load_inertia: bool,
    /// Reference body mass of the `mass_kg` values, kg.
    pub reference_mass_kg: Option<f64>,
    /// Gravitational acceleration, m/s^2.
    pub gravity: f64,
    /// Include the measured acceleration of the base point (effective gravity).
    pub base_acceleration: bool,
    /// The segments.
    pub segment: Vec<SegmentCfg>,
}

impl Default for ChainCfg {
    fn default() -> Self {
        // Seed 000 markers S1-T12-T7. Mass fractions of body mass from Dempster as
        // tabulated by Winter (2009, Table 4.1): abdomen 0.139 for S1-T12; above
        // T12 the thorax 0.216 + head and neck 0.081 + both arms 2 x 0.050 = 0.397,
        // lumped on the T12-T7 segment with its COM 1.6 segment lengths above T12
        // (about 20 cm, the HAT COM in the same table); radii of gyration are the
        // same table's trunk value 0.5 of the segment length, scaled to the lumped
        // segment (a documented approximation).
        ChainCfg {
            points: vec!["S1".into(), "T12".into(), "T7".into()],
            // the S1 marker sits at the L5/S1 joint
            joints: vec!["L5".into(), "T12".into()],
            load_at: LoadAt::Tip,
            load_inertia: true,
            reference_mass_kg: None,
            gravity: 9.81,
            base_acceleration: true,
            segment: vec![
                SegmentCfg {
                    name: "lumbar".into(),
                    mass_kg: None,
                    mass_fraction: Some(0.139),
                    inertia_kgm2: None,
                    radius_of_gyration: Some(0.5),
                    com_fraction: 0.5,
                },
                SegmentCfg {
                    name: "thorax_hat".into(),
                    mass_kg: None,
                    mass_fraction: Some(0.397),
                    inertia_kgm2: None,
                    radius_of_gyration: Some(1.2),
                    com_fraction: 1.6,
                },
            ],
        }
    }
}

/// `[[stats.table]]`: one table, one family for the Holm adjustment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableCfg {
    /// File stem in `tables/`.
    pub name: String,
    /// Title in the Markdown table.
    pub title: String,
    /// Variable names as in `trials.csv`; `*` matches any text.
    pub metrics: Vec<String>,
}

/// `[stats]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StatsCfg {
    /// Significance level of the paired t-test and of the normality tests.
    pub alpha: f64,
    /// Confidence level of the interval of the mean difference.
    pub ci_level: f64,
    /// The within-subject factor compared (only `exo`).
    pub compare: String,
    /// The tables, in report order.
    pub table: Vec<TableCfg>,
}

impl Default for StatsCfg {
    fn default() -> Self {
        let t = |name: &str, title: &str, metrics: &[&str]| TableCfg {
            name: name.into(),
            title: title.into(),
            metrics: metrics.iter().map(|m| m.to_string()).collect(),
        };
        StatsCfg {
            alpha: 0.05,
            ci_level: 0.95,
            compare: "exo".into(),
            table: vec![
                t(
                    "emg_peak",
                    "Peak EMG (%MVC), exoskeleton vs none (seed Figure 9)",
                    &["peak_pct_mvc_*"],
                ),
                t("emg_mean", "Mean EMG (%MVC)", &["mean_pct_mvc_*"]),
                t(
                    "kinematics",
                    "Peak joint angles (deg)",
                    &[
                        "peak_trunk_deg",
                        "peak_lumbar_deg",
                        "peak_hip_deg",
                        "peak_knee_deg",
                    ],
                ),
                t(
                    "dynamics",
                    "Peak extensor torque (N m) and cumulative low-back load (N m s)",
                    &["peak_tau_*_nm", "clbl_*_nms"],
                ),
                t(
                    "emg_spectrum",
                    "EMG median and mean power frequency (Hz)",
                    &["mdf_hz_*", "mnf_hz_*"],
                ),
            ],
        }
    }
}

impl Default for Pipeline {
    fn default() -> Self {
        let angle = |a: &str, b: &str, rel: Option<(&str, &str)>, flip: bool| AngleDef {
            segment: [a.into(), b.into()],
            relative_to: rel.map(|(c, d)| [c.into(), d.into()]),
            flip,
        };
        let mut angles = BTreeMap::new();
        angles.insert("trunk".into(), angle("S1", "T7", None, false));
        angles.insert(
            "lumbar".into(),
            angle("S1", "T12", Some(("PSIS", "ASIS")), false),
        );
        angles.insert(
            "hip".into(),
            angle("PSIS", "ASIS", Some(("HIP", "KNEE")), false),
        );
        angles.insert(
            "knee".into(),
            angle("HIP", "KNEE", Some(("KNEE", "ANKLE")), true),
        );
        Pipeline {
            name: "lumbar-exo".into(),
            session: SessionCfg::default(),
            ingest: IngestCfg::default(),
            emg: EmgCfg::default(),
            markers: MarkersCfg::default(),
            plane: PlaneCfg::default(),
            angles,
            cycles: CyclesCfg::default(),
            chain: ChainCfg::default(),
            stats: StatsCfg::default(),
        }
    }
}

/// The seed 000 marker names the default pipeline uses.
pub const SEED_MARKERS: [&str; 11] = [
    "T7", "T12", "S1", "PSIS", "ASIS", "HIP", "THIGH", "KNEE", "SHANK", "ANKLE", "TOE",
];

impl ChainCfg {
    /// Joint names in outputs.
    pub fn joint_names(&self) -> Vec<String> {
        if self.joints.is_empty() {
            self.points
                .iter()
                .take(self.segment.len())
                .cloned()
                .collect()
        } else {
            self.joints.clone()
        }
    }
}

impl Pipeline {
    /// Read, parse strictly and validate a pipeline file.
    pub fn from_file(path: &Path) -> Result<Pipeline, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Pipeline::from_toml(&text, path)
    }

    /// Parse strictly and validate pipeline text; `path` is used in messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Pipeline, ConfigError> {
        let p: Pipeline =
            toml::from_str(text).map_err(|e| ConfigError::from_toml(path, text, &e))?;
        p.validate(path)?;
        Ok(p)
    }

    /// The resolved pipeline as TOML (every default written out).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a pipeline always serialises")
    }

    /// Check everything that can be checked without data. Checks that need the
    /// sample rate (band edges below Nyquist) run when the filters are designed,
    /// before any trial is processed.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, msg: String| Err(ConfigError::invalid(path, key, msg));
        let e = &self.emg;
        if e.muscles.is_empty() {
            return bad("emg.muscles", "at least one muscle is needed".into());
        }
        for (i, m) in e.muscles.iter().enumerate() {
            if e.muscles[..i].contains(m) {
                return bad("emg.muscles", format!("muscle `{m}` is listed twice"));
            }
        }
        for m in e.channels.keys() {
            if !e.muscles.contains(m) {
                return bad(
                    &format!("emg.channels.{m}"),
                    format!("`{m}` is not one of emg.muscles {:?}", e.muscles),
                );
            }
        }
        let [lo, hi] = e.bandpass_hz;
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return bad(
                "emg.bandpass_hz",
                format!("need 0 < low < high, got [{lo}, {hi}] Hz"),
            );
        }
        if !(1..=12).contains(&e.order) {
            return bad("emg.order", format!("must be 1..=12, got {}", e.order));
        }
        if !(e.rms_window_ms > 0.0 && e.rms_window_ms.is_finite()) {
            return bad(
                "emg.rms_window_ms",
                format!("must be > 0 ms, got {}", e.rms_window_ms),
            );
        }
        if !(e.linear_lowpass_hz > 0.0) {
            return bad(
                "emg.linear_lowpass_hz",
                format!("must be > 0 Hz, got {}", e.linear_lowpass_hz),
            );
        }
        if !(1..=12).contains(&e.linear_order) {
            return bad(
                "emg.linear_order",
                format!("must be 1..=12, got {}", e.linear_order),
            );
        }
        if !(e.mvc.window_ms > 0.0) {
            return bad(
                "emg.mvc.window_ms",
                format!("must be > 0 ms, got {}", e.mvc.window_ms),
            );
        }
        if e.welch_nperseg < 8 {
            return bad(
                "emg.welch_nperseg",
                format!("must be >= 8 samples, got {}", e.welch_nperseg),
            );
        }
        if let Some(o) = e.welch_noverlap
            && o >= e.welch_nperseg
        {
            return bad(
                "emg.welch_noverlap",
                format!("must be < welch_nperseg = {}, got {o}", e.welch_nperseg),
            );
        }
        if !(e.line_hz > 0.0) {
            return bad("emg.line_hz", format!("must be > 0 Hz, got {}", e.line_hz));
        }
        if !(0.0..=1.0).contains(&e.clip_fraction) {
            return bad(
                "emg.clip_fraction",
                format!("must be in [0, 1], got {}", e.clip_fraction),
            );
        }
        let m = &self.markers;
        if !(m.lowpass_hz > 0.0) {
            return bad(
                "markers.lowpass_hz",
                format!("must be > 0 Hz, got {}", m.lowpass_hz),
            );
        }
        if !(1..=12).contains(&m.lowpass_order) {
            return bad(
                "markers.lowpass_order",
                format!("must be 1..=12, got {}", m.lowpass_order),
            );
        }
        for (name, parts) in &m.virtual_markers {
            if parts.len() < 2 {
                return bad(
                    &format!("markers.virtual.{name}"),
                    format!("needs at least two markers, got {parts:?}"),
                );
            }
        }
        parse_axis(&self.plane.up).map_err(|msg| ConfigError::invalid(path, "plane.up", msg))?;
        if self.plane.anterior != "auto" {
            let a = parse_axis(&self.plane.anterior)
                .map_err(|msg| ConfigError::invalid(path, "plane.anterior", msg))?;
            let u = parse_axis(&self.plane.up).expect("checked above");
            let dot: f64 = a.iter().zip(u.iter()).map(|(x, y)| x * y).sum();
            if dot != 0.0 {
                return bad("plane.anterior", "must be perpendicular to plane.up".into());
            }
        }
        if !(self.plane.standing_s > 0.0) {
            return bad(
                "plane.standing_s",
                format!("must be > 0 s, got {}", self.plane.standing_s),
            );
        }
        if !self.angles.contains_key(&self.cycles.signal) {
            return bad(
                "cycles.signal",
                format!(
                    "`{}` is not one of the angles {:?}",
                    self.cycles.signal,
                    self.angles.keys().collect::<Vec<_>>()
                ),
            );
        }
        if !(self.cycles.onset_deg > 0.0) {
            return bad(
                "cycles.onset_deg",
                format!("must be > 0, got {}", self.cycles.onset_deg),
            );
        }
        if self.cycles.points < 3 {
            return bad(
                "cycles.points",
                format!("must be >= 3, got {}", self.cycles.points),
            );
        }
        let c = &self.chain;
        if !c.points.is_empty() || !c.segment.is_empty() {
            if c.points.len() != c.segment.len() + 1 {
                return bad(
                    "chain.points",
                    format!(
                        "{} points for {} segments (need segments + 1)",
                        c.points.len(),
                        c.segment.len()
                    ),
                );
            }
            if !c.joints.is_empty() && c.joints.len() != c.segment.len() {
                return bad(
                    "chain.joints",
                    format!(
                        "{} joint names for {} segments",
                        c.joints.len(),
                        c.segment.len()
                    ),
                );
            }
            if c.segment.len() > 12 {
                return bad(
                    "chain.segment",
                    format!("at most 12 segments, got {}", c.segment.len()),
                );
            }
            for (i, s) in c.segment.iter().enumerate() {
                let key = format!("chain.segment[{i}]");
                match (s.mass_kg, s.mass_fraction) {
                    (Some(m), None) if m >= 0.0 => {}
                    (None, Some(f)) if (0.0..=1.0).contains(&f) => {}
                    _ => {
                        return bad(
                            &key,
                            format!(
                                "`{}` needs exactly one of mass_kg (>= 0) or mass_fraction (0..1)",
                                s.name
                            ),
                        );
                    }
                }
                match (s.inertia_kgm2, s.radius_of_gyration) {
                    (Some(i), None) if i >= 0.0 => {}
                    (None, Some(r)) if r >= 0.0 => {}
                    _ => {
                        return bad(
                            &key,
                            format!(
                                "`{}` needs exactly one of inertia_kgm2 or radius_of_gyration (>= 0)",
                                s.name
                            ),
                        );
                    }
                }
                if !(s.com_fraction.is_finite()) {
                    return bad(&key, format!("`{}`: com_fraction must be finite", s.name));
                }
            }
            if let Some(r) = c.reference_mass_kg
                && !(r > 0.0)
            {
                return bad(
                    "chain.reference_mass_kg",
                    format!("must be > 0 kg, got {r}"),
                );
            }
            if !(c.gravity > 0.0) {
                return bad("chain.gravity", format!("must be > 0, got {}", c.gravity));
            }
        }
        let s = &self.stats;
        if !(s.alpha > 0.0 && s.alpha < 1.0) {
            return bad("stats.alpha", format!("must be in (0, 1), got {}", s.alpha));
        }
        if !(s.ci_level > 0.0 && s.ci_level < 1.0) {
            return bad(
                "stats.ci_level",
                format!("must be in (0, 1), got {}", s.ci_level),
            );
        }
        if s.compare != "exo" {
            return bad(
                "stats.compare",
                format!("only `exo` is supported, got `{}`", s.compare),
            );
        }
        for (i, t) in s.table.iter().enumerate() {
            if t.name.is_empty() || t.name.contains(['/', '\\', '.']) {
                return bad(
                    &format!("stats.table[{i}].name"),
                    format!("`{}` is not a plain file stem", t.name),
                );
            }
            if s.table[..i].iter().any(|o| o.name == t.name) {
                return bad(
                    &format!("stats.table[{i}].name"),
                    format!("table `{}` is defined twice", t.name),
                );
            }
        }
        regex::Regex::new(&self.session.trial_pattern).map_err(|e| {
            ConfigError::invalid(
                path,
                "session.trial_pattern",
                e.to_string().replace('\n', " "),
            )
        })?;
        for u in [
            &self.ingest.tidy_marker_unit,
            &self.ingest.tidy_channel_unit,
        ] {
            if crate::units::parse_unit(u).is_none() {
                return bad("ingest", format!("unknown unit `{u}`"));
            }
        }
        Ok(())
    }
}

/// `z`, `-y`, `+x` -> a unit lab axis.
pub fn parse_axis(s: &str) -> Result<[f64; 3], String> {
    let (sign, name) = match s.strip_prefix('-') {
        Some(rest) => (-1.0, rest),
        None => (1.0, s.strip_prefix('+').unwrap_or(s)),
    };
    let i = match name {
        "x" | "X" => 0,
        "y" | "Y" => 1,
        "z" | "Z" => 2,
        _ => return Err(format!("expected an axis such as `z` or `-y`, got `{s}`")),
    };
    let mut a = [0.0; 3];
    a[i] = sign;
    Ok(a)
}

/// Does a variable name match a pattern with `*` wildcards?
pub fn matches_pattern(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let mut rest = name;
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            let Some(r) = rest.strip_prefix(part) else {
                return false;
            };
            rest = r;
        } else if i == parts.len() - 1 {
            return rest.ends_with(part);
        } else {
            match rest.find(part) {
                Some(k) => rest = &rest[k + part.len()..],
                None => return false,
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_pipeline_is_valid_and_round_trips() {
        let p = Pipeline::default();
        p.validate(Path::new("default")).unwrap();
        let back = Pipeline::from_toml(&p.to_toml(), Path::new("x")).unwrap();
        assert_eq!(p, back);
    }

    #[test]
    fn unknown_keys_are_errors_with_position() {
        let e = Pipeline::from_toml("[emg]\nbandpas_hz = [1.0, 2.0]\n", Path::new("p.toml"))
            .unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("p.toml:2:"), "{msg}");
        assert!(msg.contains("bandpas_hz"), "{msg}");
    }

    #[test]
    fn invalid_values_name_the_key() {
        let e = Pipeline::from_toml("[emg]\nbandpass_hz = [450.0, 20.0]\n", Path::new("p.toml"))
            .unwrap_err();
        assert!(e.to_string().contains("`emg.bandpass_hz`"), "{e}");
        let e = Pipeline::from_toml("[stats]\nalpha = 1.5\n", Path::new("p.toml")).unwrap_err();
        assert!(e.to_string().contains("stats.alpha"), "{e}");
        let e =
            Pipeline::from_toml("[cycles]\nsignal = \"elbow\"\n", Path::new("p.toml")).unwrap_err();
        assert!(e.to_string().contains("cycles.signal"), "{e}");
    }

    #[test]
    fn wildcards() {
        assert!(matches_pattern("peak_pct_mvc_*", "peak_pct_mvc_LES"));
        assert!(matches_pattern("peak_tau_*_nm", "peak_tau_L5_nm"));
        assert!(!matches_pattern("peak_tau_*_nm", "peak_tau_L5_nms"));
        assert!(matches_pattern("clbl_*_nms", "clbl_S1_nms"));
        assert!(!matches_pattern("peak_lumbar_deg", "peak_lumbar_deg2"));
    }
}
