//! EMG: band-pass -> full-wave rectification -> envelope -> %MVC -> metrics.
//!
//! The seed study (000, §3.3) names a 4th-order Butterworth band-pass (N = 4
//! in `butter(N, [lo, hi])`, so 8 poles), full-wave rectification, RMS and
//! normalisation to the subject's MVC; the edges (20–450 Hz), the zero phase
//! (forward-backward: twice the attenuation, so −3 dB at 22.1 and 418.4 Hz
//! rather than the nominal edges, where it is −6 dB), the RMS window and the
//! MVC rule are spinelab's defaults. Rectification is skipped before an RMS
//! envelope (RMS of |x| is RMS of x). Filter semantics are `scipy.signal`'s
//! ([`crate::signal`]).
//!
//! - One MVC reference per muscle and session, from that muscle's MVC trials
//!   processed exactly like the task trials: by default (`best-window`) the
//!   largest mean of the envelope over `window_ms` = 500 ms
//!   (round(window_ms·fs/1000) samples, full windows only; an MVC trial shorter
//!   than the window is one window of its own length; Konrad 2005, The
//!   ABC of EMG, p. 31), or (`peak`) the envelope's maximum — a maximum of
//!   noise that sits ~25 % above the plateau for a 50 ms RMS, so %MVC reads
//!   low.
//! - %MVC = 100 × envelope / reference; samples above 100 % are counted.
//! - Spectra come from the band-passed signal (before rectification), by
//!   Welch over the window `spectrum_window` names (each cycle by default,
//!   onset to end as every per-cycle metric; `active` pools the cycles, `trial`
//!   is the whole recording with standing), with the mains bins (`line_hz`
//!   and its harmonics up to Nyquist, ± `line_bw_hz`) replaced by
//!   interpolation between their neighbours before the median and mean
//!   frequency: a fixed-amplitude line otherwise pulls them towards 50 Hz
//!   whenever the muscle is quieter. The line-noise flag is the share of the
//!   power those bins hold above the interpolation, over the same window (all
//!   cycles pooled for `cycle`). No notch or comb filter touches the signal itself,
//!   and there is no ECG removal.

pub mod cocontraction;
pub mod config;
pub mod relaxation;

pub use config::{EmgCfg, EnvelopeKind, MvcCfg, MvcMethod, SpectrumWindow};

use crate::model::{Channel, Resolve, Signal};
use crate::signal::butterworth::{Band, DesignError, Sos, butter};
use crate::signal::chain::{sosfiltfilt_rms_from, sosfiltfilt_rms_in_place};
use crate::signal::envelope::{half_window, moving_rms_in_place, rectify};
use crate::signal::filtfilt::{
    self, FilterError, Padding, sosfilt, sosfiltfilt_from, sosfiltfilt_many,
};
use crate::signal::spectrum::{LineBins, Welch, mean_frequency, median_frequency};
use crate::units::{Quantity, Unit};

/// An EMG stage that cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmgError {
    /// A filter of the pipeline cannot be designed at this rate.
    #[error("`{key}` at {fs_hz} Hz: {source}")]
    Design {
        /// Pipeline key.
        key: &'static str,
        /// Sample rate.
        fs_hz: f64,
        /// Why.
        source: DesignError,
    },
    /// A channel cannot be filtered.
    #[error("channel `{channel}`: {source}{}", time_s.map_or_else(String::new, |t| format!(" (t = {t:.4} s)")))]
    Filter {
        /// Channel name.
        channel: String,
        /// Time of the bad sample, when there is one.
        time_s: Option<f64>,
        /// Why.
        source: FilterError,
    },
    /// A muscle's channel is not in the file.
    #[error("muscle `{muscle}`: no channel `{label}` in the file (channels: {available})")]
    MissingChannel {
        /// Muscle.
        muscle: String,
        /// Label looked up.
        label: String,
        /// What the file has.
        available: String,
    },
    /// A label matches several channels.
    #[error(
        "muscle `{muscle}`: label `{label}` matches several channels: {matches} (give the full name in emg.channels)"
    )]
    Ambiguous {
        /// Muscle.
        muscle: String,
        /// Label.
        label: String,
        /// Matching names.
        matches: String,
    },
    /// A channel that is not a voltage.
    #[error("muscle `{muscle}`: channel `{channel}` is in `{unit}`, not a voltage (V, mV, uV)")]
    NotVolts {
        /// Muscle.
        muscle: String,
        /// Channel.
        channel: String,
        /// Its unit.
        unit: String,
    },
    /// No MVC trial serves a muscle.
    #[error("session `{session}`: no MVC trial for muscle `{muscle}`")]
    NoMvc {
        /// Session (subject id).
        session: String,
        /// Muscle.
        muscle: String,
    },
    /// The MVC reference is zero.
    #[error(
        "session `{session}`: the MVC reference of muscle `{muscle}` is {value} (flat MVC trial `{trial}`?)"
    )]
    ZeroReference {
        /// Session.
        session: String,
        /// Muscle.
        muscle: String,
        /// Trial that gave it.
        trial: String,
        /// The value.
        value: f64,
    },
}

/// The filters of the EMG chain for one sample rate.
#[derive(Debug, Clone, PartialEq)]
pub struct EmgDesign {
    /// Sample rate, Hz.
    pub fs: f64,
    /// Band-pass sections.
    pub bandpass: Sos,
    /// Forward-backward or one pass.
    pub zero_phase: bool,
    /// Padding of the zero-phase filter.
    pub pad: Padding,
    /// Envelope.
    pub envelope: EnvelopeDesign,
    /// `best-window` length in samples (0 for `peak`).
    pub mvc_window: usize,
    /// MVC method.
    pub mvc: MvcMethod,
    /// Welch estimator of the spectra.
    pub welch: Welch,
    /// Mains bins (harmonics up to Nyquist).
    pub line: LineBins,
}

/// The envelope after rectification.
#[derive(Debug, Clone, PartialEq)]
pub enum EnvelopeDesign {
    /// Centred moving RMS with half window h.
    Rms {
        /// Half window, samples.
        h: usize,
    },
    /// Zero-phase low-pass of the rectified signal.
    Linear {
        /// Low-pass sections.
        sos: Sos,
    },
}

impl EmgDesign {
    /// Design the chain of `cfg` at `fs`; every band edge is checked against
    /// Nyquist here, before any data is touched.
    pub fn new(cfg: &EmgCfg, fs: f64) -> Result<EmgDesign, EmgError> {
        let [lo, hi] = cfg.bandpass_hz;
        let bandpass =
            butter(cfg.order, Band::Bandpass(lo, hi), fs).map_err(|source| EmgError::Design {
                key: "emg.bandpass_hz",
                fs_hz: fs,
                source,
            })?;
        let envelope = match cfg.envelope {
            EnvelopeKind::Rms => EnvelopeDesign::Rms {
                h: half_window(cfg.rms_window_ms, fs),
            },
            EnvelopeKind::Linear => EnvelopeDesign::Linear {
                sos: butter(cfg.linear_order, Band::Lowpass(cfg.linear_lowpass_hz), fs).map_err(
                    |source| EmgError::Design {
                        key: "emg.linear_lowpass_hz",
                        fs_hz: fs,
                        source,
                    },
                )?,
            },
        };
        Ok(EmgDesign {
            fs,
            bandpass,
            zero_phase: cfg.zero_phase,
            pad: Padding {
                kind: cfg.padtype,
                len: cfg.padlen,
            },
            envelope,
            mvc_window: match cfg.mvc.method {
                MvcMethod::Peak => 0,
                MvcMethod::BestWindow => {
                    (cfg.mvc.window_ms * fs / 1000.0).round().max(1.0) as usize
                }
            },
            mvc: cfg.mvc.method,
            welch: Welch::new(cfg.welch_nperseg, cfg.welch_noverlap),
            line: LineBins {
                line_hz: cfg.line_hz,
                half_width_hz: cfg.line_bw_hz,
                up_to_hz: fs / 2.0,
            },
        })
    }
}

/// Where the chain stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// After the band-pass.
    Bandpass,
    /// After rectification.
    Rectified,
    /// The envelope (RMS or linear).
    Envelope,
}

/// Resolve `muscles` (pipeline names, labels through `cfg.channels`) to
/// channel indices of `signal`, once.
pub fn resolve_muscles(
    signal: &Signal,
    muscles: &[String],
    cfg: &EmgCfg,
) -> Result<Vec<usize>, EmgError> {
    muscles
        .iter()
        .map(|m| {
            let label = cfg.channel_of(m);
            let i = signal.resolve(label).map_err(|r| match r {
                Resolve::Missing => EmgError::MissingChannel {
                    muscle: m.clone(),
                    label: label.to_string(),
                    available: signal
                        .channels
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                },
                Resolve::Ambiguous(names) => EmgError::Ambiguous {
                    muscle: m.clone(),
                    label: label.to_string(),
                    matches: names.join(", "),
                },
            })?;
            let c = &signal.channels[i];
            if c.unit.quantity != Quantity::Voltage {
                return Err(EmgError::NotVolts {
                    muscle: m.clone(),
                    channel: c.name.clone(),
                    unit: c.unit.declared.clone(),
                });
            }
            Ok(i)
        })
        .collect()
}

/// The error of channel `c` of `channels` (indices into `signal`).
fn filter_error(signal: &Signal, channels: &[usize], c: usize, source: FilterError) -> EmgError {
    EmgError::Filter {
        channel: signal.channels[channels[c]].name.clone(),
        time_s: match source {
            FilterError::NotFinite { index } => Some(signal.time_of(index)),
            FilterError::TooShort { .. } => None,
        },
        source,
    }
}

/// The samples of the channels `channels` of `signal`.
fn selected<'a>(signal: &'a Signal, channels: &[usize]) -> Vec<&'a [f64]> {
    channels
        .iter()
        .map(|&i| &signal.channels[i].data[..])
        .collect()
}

/// Volt channels named `names` at the rate and start of `like`.
fn volt_signal(like: &Signal, names: &[String], data: Vec<Vec<f64>>) -> Signal {
    Signal {
        rate_hz: like.rate_hz,
        start_s: like.start_s,
        channels: names
            .iter()
            .zip(data)
            .map(|(n, data)| Channel {
                description: String::new(),
                name: n.clone(),
                component: n.clone(),
                unit: Unit::volt(),
                data,
            })
            .collect(),
    }
}

/// Band-pass the selected channels (named `names` in the result).
pub fn bandpass(
    signal: &Signal,
    channels: &[usize],
    names: &[String],
    d: &EmgDesign,
) -> Result<Signal, EmgError> {
    let raw = selected(signal, channels);
    let data = if d.zero_phase {
        sosfiltfilt_from(&d.bandpass, &raw, d.pad)
            .map_err(|(c, e)| filter_error(signal, channels, c, e))?
    } else {
        let mut data = Vec::with_capacity(raw.len());
        for (c, x) in raw.iter().enumerate() {
            if let Some(index) = x.iter().position(|v| !v.is_finite()) {
                return Err(filter_error(
                    signal,
                    channels,
                    c,
                    FilterError::NotFinite { index },
                ));
            }
            data.push(sosfilt(&d.bandpass, x));
        }
        data
    };
    Ok(volt_signal(signal, names, data))
}

/// The envelopes of the selected channels, each one's largest sample (value
/// and first index, as [`peak`]), and the band-passed signal when
/// `keep_filtered` (for the spectra and quality flags).
#[derive(Debug, Clone, PartialEq)]
pub struct Envelopes {
    /// Band-passed channels, when asked for.
    pub filtered: Option<Signal>,
    /// The envelope of each channel (RMS or linear).
    pub envelope: Signal,
    /// Per channel: the largest envelope sample and its first index.
    pub peaks: Vec<(f64, usize)>,
}

/// Band-pass, rectify and form the envelope of the selected channels (named
/// `names` in the result). The same numbers as [`bandpass`] then [`envelope`];
/// with the zero-phase RMS envelope both run as one kernel
/// ([`crate::signal::chain`]), which reads and writes the signal fewer times.
pub fn envelopes(
    signal: &Signal,
    channels: &[usize],
    names: &[String],
    d: &EmgDesign,
    keep_filtered: bool,
) -> Result<Envelopes, EmgError> {
    if let (true, EnvelopeDesign::Rms { h }) = (d.zero_phase, &d.envelope) {
        let r = sosfiltfilt_rms_from(
            &d.bandpass,
            &selected(signal, channels),
            d.pad,
            *h,
            keep_filtered,
        )
        .map_err(|(c, e)| filter_error(signal, channels, c, e))?;
        return Ok(Envelopes {
            filtered: r.filtered.map(|f| volt_signal(signal, names, f)),
            envelope: volt_signal(signal, names, r.envelope),
            peaks: r.peaks,
        });
    }
    let filtered = bandpass(signal, channels, names, d)?;
    let (filtered, env) = if keep_filtered {
        (
            Some(filtered.clone()),
            envelope(filtered, d, Stage::Envelope)?,
        )
    } else {
        (None, envelope(filtered, d, Stage::Envelope)?)
    };
    Ok(Envelopes {
        filtered,
        peaks: env.channels.iter().map(|c| peak(&c.data)).collect(),
        envelope: env,
    })
}

/// [`envelopes`] of every channel of a signal the caller gives up: the
/// zero-phase RMS envelope is formed over the samples themselves (the same
/// bits, without a second copy of the signal in fresh memory); any other
/// design goes through [`envelopes`].
pub fn envelopes_in_place(
    mut signal: Signal,
    names: &[String],
    d: &EmgDesign,
) -> Result<Envelopes, EmgError> {
    let all: Vec<usize> = (0..signal.channels.len()).collect();
    let (true, EnvelopeDesign::Rms { h }) = (d.zero_phase, &d.envelope) else {
        return envelopes(&signal, &all, names, d, false);
    };
    let mut data: Vec<Vec<f64>> = signal
        .channels
        .iter_mut()
        .map(|c| std::mem::take(&mut c.data))
        .collect();
    let peaks = sosfiltfilt_rms_in_place(&d.bandpass, &mut data, d.pad, *h)
        .map_err(|(c, e)| filter_error(&signal, &all, c, e))?;
    Ok(Envelopes {
        filtered: None,
        envelope: volt_signal(&signal, names, data),
        peaks,
    })
}

/// Rectify and form the envelope of a band-passed signal, stopping at `stage`.
pub fn envelope(mut filtered: Signal, d: &EmgDesign, stage: Stage) -> Result<Signal, EmgError> {
    if stage == Stage::Bandpass {
        return Ok(filtered);
    }
    if stage == Stage::Rectified {
        for c in filtered.channels.iter_mut() {
            rectify(&mut c.data);
        }
        return Ok(filtered);
    }
    match &d.envelope {
        EnvelopeDesign::Rms { h } => {
            // |x|² = x²: the RMS needs no rectified copy
            let mut data: Vec<Vec<f64>> = filtered
                .channels
                .iter_mut()
                .map(|c| std::mem::take(&mut c.data))
                .collect();
            moving_rms_in_place(&mut data, *h);
            for (c, e) in filtered.channels.iter_mut().zip(data) {
                c.data = e;
            }
        }
        EnvelopeDesign::Linear { sos } => {
            let mut data: Vec<Vec<f64>> = filtered
                .channels
                .iter_mut()
                .map(|c| {
                    rectify(&mut c.data);
                    std::mem::take(&mut c.data)
                })
                .collect();
            sosfiltfilt_many(sos, &mut data, d.pad).map_err(|(c, source)| EmgError::Filter {
                channel: filtered.channels[c].name.clone(),
                time_s: None,
                source,
            })?;
            for (c, x) in filtered.channels.iter_mut().zip(data) {
                c.data = x;
            }
        }
    }
    Ok(filtered)
}

/// Whether an envelope of `len` samples is shorter than the best-window
/// MVC rule's window (then its reference is its mean over its whole
/// length, which the caller says).
pub fn shorter_than_mvc_window(len: usize, d: &EmgDesign) -> bool {
    d.mvc == MvcMethod::BestWindow && len < d.mvc_window
}

/// The largest mean of `x` over `w` consecutive samples (full windows only).
pub fn best_window_mean(x: &[f64], w: usize) -> f64 {
    best_window(x, w).0
}

/// Value and start index of the best window.
fn best_window(x: &[f64], w: usize) -> (f64, usize) {
    let w = w.clamp(1, x.len().max(1));
    if x.len() < w {
        return (f64::NAN, 0);
    }
    // prefix sums in double-double would be overkill: windows are short
    let mut best = (f64::NEG_INFINITY, 0);
    let mut sum: f64 = x[..w].iter().sum();
    for start in 0..=x.len() - w {
        if start > 0 {
            // recompute every window directly from time to time to bound drift
            if start % 4096 == 0 {
                sum = x[start..start + w].iter().sum();
            } else {
                sum += x[start + w - 1] - x[start - 1];
            }
        }
        let m = sum / w as f64;
        if m > best.0 {
            best = (m, start);
        }
    }
    best
}

/// The largest sample of `x` (no NaN) and the index of its first occurrence;
/// `(-inf, 0)` when empty. The maximum is taken over eight interleaved running
/// maxima (one vector register), then its first index is searched for.
pub fn peak(x: &[f64]) -> (f64, usize) {
    let mut lanes = [f64::NEG_INFINITY; 8];
    let mut chunks = x.chunks_exact(8);
    for c in chunks.by_ref() {
        for (m, v) in lanes.iter_mut().zip(c) {
            *m = if *v > *m { *v } else { *m };
        }
    }
    let m = chunks
        .remainder()
        .iter()
        .chain(&lanes)
        .fold(f64::NEG_INFINITY, |m, v| if *v > m { *v } else { m });
    (m, x.iter().position(|v| *v == m).unwrap_or(0))
}

/// The MVC reference of one envelope channel, whose [`peak`] is `peak`:
/// (value, time of the peak or of the window's centre).
pub fn mvc_reference(
    env: &[f64],
    peak: (f64, usize),
    rate_hz: f64,
    start_s: f64,
    d: &EmgDesign,
) -> (f64, f64) {
    match d.mvc {
        MvcMethod::Peak => {
            let (v, i) = peak;
            (v, start_s + i as f64 / rate_hz)
        }
        MvcMethod::BestWindow => {
            // a trial shorter than the window is one window of its length:
            // its time is that window's centre, inside the trial
            let w = d.mvc_window.clamp(1, env.len().max(1));
            let (v, i) = best_window(env, w);
            (v, start_s + (i as f64 + (w as f64 - 1.0) / 2.0) / rate_hz)
        }
    }
}

/// %MVC: `100 × envelope / reference` per channel, and the count of samples above
/// 100 % per channel.
pub fn normalise(env: Signal, references: &[f64]) -> (Signal, Vec<usize>) {
    let mut out = env;
    let mut above = Vec::with_capacity(references.len());
    for (c, r) in out.channels.iter_mut().zip(references) {
        let mut n = 0;
        for v in c.data.iter_mut() {
            *v = 100.0 * *v / r;
            if *v > 100.0 {
                n += 1;
            }
        }
        above.push(n);
        c.unit = Unit {
            quantity: Quantity::Other,
            declared: "%MVC".into(),
            to_si: 1.0,
        };
    }
    (out, above)
}

/// Quality of one raw channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quality {
    /// Standard deviation of the raw signal, V.
    pub sd_v: f64,
    /// Fraction of samples within 0.1 % of the largest magnitude (the rails).
    pub clip_fraction: f64,
    /// Fraction of the band-passed power in the mains bins, over the spectrum
    /// window ([`Spectrum::line_ratio`]).
    pub line_ratio: f64,
    /// SD below the pipeline's `flat_sd_v`.
    pub flat: bool,
    /// Clip fraction above the pipeline's `clip_fraction`.
    pub clipping: bool,
    /// Line ratio above the pipeline's `line_ratio_max`.
    pub line_noise: bool,
}

/// Quality flags of a raw channel (`raw`, the whole recording) with the line
/// share of its band-passed spectrum.
pub fn quality(raw: &[f64], line_ratio: f64, cfg: &EmgCfg) -> Quality {
    let sd_v = crate::stats::describe::sd(raw);
    let max = raw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let at_rail = if max > 0.0 {
        raw.iter().filter(|v| v.abs() >= 0.999 * max).count()
    } else {
        0
    };
    let clip_fraction = at_rail as f64 / raw.len().max(1) as f64;
    Quality {
        sd_v,
        clip_fraction,
        line_ratio,
        flat: !(sd_v >= cfg.flat_sd_v),
        clipping: clip_fraction > cfg.clip_fraction && max > 0.0,
        line_noise: line_ratio > cfg.line_ratio_max,
    }
}

/// The spectral indicators of a band-passed channel over one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spectrum {
    /// Median power frequency without the mains bins, Hz.
    pub mdf_hz: f64,
    /// Mean power frequency without the mains bins, Hz.
    pub mnf_hz: f64,
    /// Share of the power in the mains bins.
    pub line_ratio: f64,
}

/// The spectrum of `filtered` pooled over the sample `ranges` (Welch
/// segments inside each range), with the mains bins removed from the median
/// and mean frequency. All NaN when no segment fits in the window.
pub fn spectrum(filtered: &[f64], d: &EmgDesign, ranges: &[std::ops::Range<usize>]) -> Spectrum {
    match d.welch.pooled(filtered, d.fs, ranges) {
        None => Spectrum {
            mdf_hz: f64::NAN,
            mnf_hz: f64::NAN,
            line_ratio: f64::NAN,
        },
        Some(psd) => {
            let (clean, line_ratio) = d.line.interpolate(&psd);
            Spectrum {
                mdf_hz: median_frequency(&clean),
                mnf_hz: mean_frequency(&clean),
                line_ratio,
            }
        }
    }
}

/// Peak (value, time) and mean of `x[from..to]`.
pub fn peak_and_mean(
    x: &[f64],
    rate_hz: f64,
    start_s: f64,
    from: usize,
    to: usize,
) -> (f64, f64, f64) {
    let to = to.min(x.len());
    if from >= to {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let (i, v) = x[from..to]
        .iter()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |b, (i, v)| if *v > b.1 { (i, *v) } else { b },
        );
    let mean = x[from..to].iter().sum::<f64>() / (to - from) as f64;
    (v, start_s + (from + i) as f64 / rate_hz, mean)
}

/// The padding length the band-pass uses (for the provenance and methods text).
pub fn padding_samples(d: &EmgDesign) -> usize {
    filtfilt::padlen(&d.bandpass, d.pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_is_the_first_largest_sample() {
        // against the plain scan, with ties (the first wins) at every offset
        // modulo the eight lanes and in the tail
        assert_eq!(peak(&[]), (f64::NEG_INFINITY, 0));
        for n in 1..40 {
            for at in 0..n {
                let mut x: Vec<f64> = (0..n).map(|i| ((i * 7 % 5) as f64) * 0.1).collect();
                x[at] = 2.0;
                if at + 9 < n {
                    x[at + 9] = 2.0;
                }
                let naive = x
                    .iter()
                    .enumerate()
                    .fold(
                        (f64::NEG_INFINITY, 0),
                        |b, (i, v)| {
                            if *v > b.0 { (*v, i) } else { b }
                        },
                    );
                assert_eq!(peak(&x), naive, "n={n} at={at}");
            }
        }
    }

    #[test]
    fn best_window_finds_the_plateau() {
        let mut x = vec![1.0; 1000];
        for v in x.iter_mut().skip(300).take(100) {
            *v = 5.0;
        }
        let (v, i) = best_window(&x, 100);
        assert_eq!((v, i), (5.0, 300));
        assert_eq!(best_window_mean(&x, 200), 3.0);
    }

    #[test]
    fn design_rejects_edges_above_nyquist_with_numbers() {
        let cfg = EmgCfg::default();
        let e = EmgDesign::new(&cfg, 800.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "`emg.bandpass_hz` at 800 Hz: cut-off 450 Hz must lie strictly between 0 and the Nyquist frequency 400 Hz (sample rate 800 Hz)"
        );
    }

    #[test]
    fn a_nan_names_the_channel_the_sample_and_its_time() {
        let mut data = vec![0.0; 500];
        data[123] = f64::NAN;
        let s = Signal {
            rate_hz: 2000.0,
            start_s: 1.0,
            channels: vec![Channel {
                description: String::new(),
                name: "EMG - LES".into(),
                component: "LES".into(),
                unit: Unit::volt(),
                data,
            }],
        };
        let d = EmgDesign::new(&EmgCfg::default(), 2000.0).unwrap();
        let e = bandpass(&s, &[0], &["LES".into()], &d).unwrap_err();
        assert_eq!(
            e.to_string(),
            "channel `EMG - LES`: sample 123 is not a finite number (t = 1.0615 s)"
        );
        let e = envelopes_in_place(s.clone(), &["LES".into()], &d).unwrap_err();
        assert_eq!(
            e.to_string(),
            "channel `EMG - LES`: sample 123 is not a finite number (t = 1.0615 s)"
        );
        let short = Signal {
            channels: vec![Channel {
                description: String::new(),
                data: vec![0.0; 27],
                ..s.channels[0].clone()
            }],
            ..s.clone()
        };
        let e = bandpass(&short, &[0], &["LES".into()], &d).unwrap_err();
        assert_eq!(
            e.to_string(),
            "channel `EMG - LES`: the signal has 27 samples, not more than the filter padding of 27 samples"
        );
    }

    #[test]
    fn envelopes_in_place_are_the_envelopes() {
        let s = Signal {
            rate_hz: 2000.0,
            start_s: 0.5,
            channels: (0..11)
                .map(|c| Channel {
                    description: String::new(),
                    name: format!("ch{c}"),
                    component: format!("ch{c}"),
                    unit: Unit::volt(),
                    data: (0..3000)
                        .map(|i| ((i * (7 + c)) % 31) as f64 * 1e-4 + (i as f64 * 0.2).sin() * 1e-3)
                        .collect(),
                })
                .collect(),
        };
        let names: Vec<String> = (0..11).map(|c| format!("m{c}")).collect();
        let all: Vec<usize> = (0..11).collect();
        let rms = EmgCfg::default();
        let linear = EmgCfg {
            envelope: crate::emg::config::EnvelopeKind::Linear,
            ..EmgCfg::default()
        };
        for cfg in [rms, linear] {
            let d = EmgDesign::new(&cfg, 2000.0).unwrap();
            let want = envelopes(&s, &all, &names, &d, false).unwrap();
            assert_eq!(envelopes_in_place(s.clone(), &names, &d).unwrap(), want);
        }
    }

    #[test]
    fn normalise_counts_samples_above_100() {
        let env = Signal {
            rate_hz: 10.0,
            start_s: 0.0,
            channels: vec![Channel {
                description: String::new(),
                name: "LES".into(),
                component: "LES".into(),
                unit: Unit::volt(),
                data: vec![0.5, 1.0, 1.5],
            }],
        };
        let (pct, above) = normalise(env, &[1.0]);
        assert_eq!(pct.channels[0].data, vec![50.0, 100.0, 150.0]);
        assert_eq!(above, vec![1]);
    }
}
