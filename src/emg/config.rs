//! `[emg]`: the EMG section of a pipeline, owned and validated here.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::config::Problems;
use crate::signal::PadType;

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

/// The window of a trial the spectral indicators (and the line-noise flag)
/// are taken over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpectrumWindow {
    /// Each cycle on its own (rows per cycle, averaged over cycles as every
    /// per-cycle metric is); the flag pools all cycles.
    Cycle,
    /// All cycles of a trial pooled into one spectrum (one row per trial).
    Active,
    /// The whole trial, standing included (one row per trial).
    Trial,
}

impl SpectrumWindow {
    /// The pipeline spelling.
    pub fn name(self) -> &'static str {
        match self {
            SpectrumWindow::Cycle => "cycle",
            SpectrumWindow::Active => "active",
            SpectrumWindow::Trial => "trial",
        }
    }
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
            method: MvcMethod::BestWindow,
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
    /// Window of the spectra: `cycle`, `active` or `trial`.
    pub spectrum_window: SpectrumWindow,
    /// Mains frequency, Hz: its harmonics are removed from the spectral
    /// indicators and measured by the line-noise flag.
    pub line_hz: f64,
    /// Half width of the band removed around each harmonic, Hz.
    pub line_bw_hz: f64,
    /// Flag a channel as flat below this standard deviation, V.
    pub flat_sd_v: f64,
    /// Flag clipping above this fraction of samples at the rails.
    pub clip_fraction: f64,
    /// Flag line noise above this fraction of the power within `line_bw_hz`
    /// of each harmonic of `line_hz` (up to Nyquist).
    pub line_ratio_max: f64,
    /// Muscle pairs whose co-contraction is reported (`[antagonist,
    /// agonist]`, e.g. `["RA", "LES"]`): Winter's CCI and Rudolph's index
    /// per cycle, Rudolph's index as a curve ([`crate::emg::cocontraction`]).
    pub cocontraction: Vec<[String; 2]>,
    /// Flexion–relaxation of the erectors ([`crate::emg::relaxation`]).
    pub flexion_relaxation: crate::emg::relaxation::RelaxationCfg,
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
            spectrum_window: SpectrumWindow::Cycle,
            line_hz: 50.0,
            line_bw_hz: 8.0,
            flat_sd_v: 1e-7,
            clip_fraction: 0.01,
            line_ratio_max: 0.25,
            // none unless asked: the pairs name muscles of the pipeline's
            // own list (the seed pipeline asks for RA against each erector)
            cocontraction: Vec::new(),
            flexion_relaxation: Default::default(),
        }
    }
}

impl EmgCfg {
    /// The channel label of a muscle.
    pub fn channel_of<'a>(&'a self, muscle: &'a str) -> &'a str {
        self.channels.get(muscle).map_or(muscle, String::as_str)
    }
}

impl EmgCfg {
    /// Check everything that can be checked without data (the band edges
    /// against Nyquist are checked when the filters are designed).
    pub fn validate(&self, p: &mut Problems<'_>) {
        p.require(!self.muscles.is_empty(), "emg.muscles", || {
            "at least one muscle is needed".into()
        });
        for (i, m) in self.muscles.iter().enumerate() {
            if self.muscles[..i].contains(m) {
                p.bad("emg.muscles", format!("muscle `{m}` is listed twice"));
            }
        }
        for m in self.channels.keys() {
            if !self.muscles.contains(m) {
                p.bad(
                    format!("emg.channels.{m}"),
                    format!("`{m}` is not one of emg.muscles {:?}", self.muscles),
                );
            }
        }
        let [lo, hi] = self.bandpass_hz;
        p.require(
            lo > 0.0 && hi > lo && hi.is_finite(),
            "emg.bandpass_hz",
            || format!("need 0 < low < high, got [{lo}, {hi}] Hz"),
        );
        p.require((1..=12).contains(&self.order), "emg.order", || {
            format!("must be 1..=12, got {}", self.order)
        });
        let w = self.rms_window_ms;
        p.require(w > 0.0 && w.is_finite(), "emg.rms_window_ms", || {
            format!("must be > 0 ms, got {w}")
        });
        p.require(
            self.linear_lowpass_hz > 0.0,
            "emg.linear_lowpass_hz",
            || format!("must be > 0 Hz, got {}", self.linear_lowpass_hz),
        );
        p.require(
            (1..=12).contains(&self.linear_order),
            "emg.linear_order",
            || format!("must be 1..=12, got {}", self.linear_order),
        );
        p.require(self.mvc.window_ms > 0.0, "emg.mvc.window_ms", || {
            format!("must be > 0 ms, got {}", self.mvc.window_ms)
        });
        for (i, [a, b]) in self.cocontraction.iter().enumerate() {
            for m in [a, b] {
                if !self.muscles.contains(m) {
                    p.bad(
                        format!("emg.cocontraction[{i}]"),
                        format!("`{m}` is not one of emg.muscles {:?}", self.muscles),
                    );
                }
            }
            if a == b {
                p.bad(
                    format!("emg.cocontraction[{i}]"),
                    format!("`{a}` is paired with itself"),
                );
            }
        }
        self.flexion_relaxation.validate(&self.muscles, p);
        self.validate_spectra(p);
    }

    fn validate_spectra(&self, p: &mut Problems<'_>) {
        p.require(self.welch_nperseg >= 8, "emg.welch_nperseg", || {
            format!("must be >= 8 samples, got {}", self.welch_nperseg)
        });
        if let Some(o) = self.welch_noverlap {
            p.require(o < self.welch_nperseg, "emg.welch_noverlap", || {
                format!("must be < welch_nperseg = {}, got {o}", self.welch_nperseg)
            });
        }
        p.require(self.line_hz > 0.0, "emg.line_hz", || {
            format!("must be > 0 Hz, got {}", self.line_hz)
        });
        let bw = self.line_bw_hz;
        p.require(
            bw >= 0.0 && bw < self.line_hz / 2.0,
            "emg.line_bw_hz",
            || {
                format!(
                    "must be in [0, line_hz / 2) = [0, {}) Hz, got {bw}",
                    self.line_hz / 2.0
                )
            },
        );
        p.require(
            (0.0..=1.0).contains(&self.clip_fraction),
            "emg.clip_fraction",
            || format!("must be in [0, 1], got {}", self.clip_fraction),
        );
    }
}
