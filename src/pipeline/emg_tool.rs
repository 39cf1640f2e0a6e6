//! `spinelab emg`: the EMG chain on a tidy CSV, one stage out.
//!
//! Input: a tidy CSV (optional `t`/`time` column in s, one column per channel,
//! values in any unit). Output: `t` (when given) and one column per channel at
//! the chosen stage, in the input's unit (`%MVC` for `pct-mvc`), every value with
//! its shortest round-trip representation. The MVC reference of `--mvc` is the
//! peak of the MVC file's envelope per channel (matched by column name).

use std::path::{Path, PathBuf};

use super::config::{EmgCfg, EnvelopeKind, MvcMethod};
use super::runner::{RunError, write_atomic};
use crate::emg::{self, EmgDesign, EmgError, Stage};
use crate::ingest::{self, IngestError, tidy_csv};
use crate::model::Signal;
use crate::report::format::{field, num};

/// What `spinelab emg` was asked.
#[derive(Debug, Clone)]
pub struct EmgArgs {
    /// Input tidy CSV.
    pub input: PathBuf,
    /// Sample rate, Hz (required when the file has no time column).
    pub fs: Option<f64>,
    /// Band edges, Hz.
    pub band: [f64; 2],
    /// Butterworth order N.
    pub order: usize,
    /// RMS window, ms.
    pub rms_ms: f64,
    /// MVC tidy CSV.
    pub mvc: Option<PathBuf>,
    /// Output stage (default: pct-mvc with --mvc, else rms).
    pub stage: Option<OutStage>,
    /// Output CSV.
    pub out: PathBuf,
}

/// Output stage of `spinelab emg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OutStage {
    /// Band-passed.
    Bandpass,
    /// Band-passed and rectified.
    Rectified,
    /// Moving RMS envelope.
    Rms,
    /// Envelope in % of the MVC reference.
    PctMvc,
}

fn read(path: &Path, fs: Option<f64>) -> Result<(tidy_csv::Tidy, Signal), RunError> {
    let opts = tidy_csv::TidyOptions {
        rate_hz: fs,
        ..tidy_csv::TidyOptions::default()
    };
    let t = tidy_csv::read(path, &opts)?;
    let s = t.signal.clone().ok_or_else(|| {
        RunError::Ingest(IngestError::file(
            path,
            ingest::ErrorKind::Other("no channel columns".into()),
        ))
    })?;
    Ok((t, s))
}

/// Per channel: the largest envelope sample and its first index.
type Peaks = Vec<(f64, usize)>;

/// Every channel of `s` to `stage`, with the envelope's peaks when the stage is
/// the envelope (empty otherwise).
fn envelope_of(
    path: &Path,
    s: &Signal,
    cfg: &EmgCfg,
    stage: Stage,
) -> Result<(Signal, Peaks, EmgDesign), RunError> {
    let err = |source| RunError::Emg {
        file: path.to_path_buf(),
        source,
    };
    let d = EmgDesign::new(cfg, s.rate_hz).map_err(err)?;
    let idx: Vec<usize> = (0..s.channels.len()).collect();
    let names: Vec<String> = s.channels.iter().map(|c| c.name.clone()).collect();
    if stage == Stage::Envelope {
        let e = emg::envelopes(s, &idx, &names, &d, false).map_err(err)?;
        return Ok((e.envelope, e.peaks, d));
    }
    let f = emg::bandpass(s, &idx, &names, &d).map_err(err)?;
    let e = emg::envelope(f, &d, stage).map_err(err)?;
    Ok((e, Vec::new(), d))
}

/// Run the command; returns the number of rows written.
pub fn run(a: &EmgArgs) -> Result<usize, RunError> {
    let cfg = EmgCfg {
        muscles: vec!["x".into()],
        bandpass_hz: a.band,
        order: a.order,
        rms_window_ms: a.rms_ms,
        envelope: EnvelopeKind::Rms,
        mvc: super::config::MvcCfg {
            method: MvcMethod::Peak,
            window_ms: 500.0,
        },
        ..EmgCfg::default()
    };
    cfg.validate_here(&a.input)?;
    let stage = a.stage.unwrap_or(if a.mvc.is_some() {
        OutStage::PctMvc
    } else {
        OutStage::Rms
    });
    if stage == OutStage::PctMvc && a.mvc.is_none() {
        return Err(RunError::Config(super::ConfigError::invalid(
            &a.input,
            "--stage pct-mvc",
            "needs --mvc MVC.csv",
        )));
    }
    let (tidy, s) = read(&a.input, a.fs)?;
    let inner = match stage {
        OutStage::Bandpass => Stage::Bandpass,
        OutStage::Rectified => Stage::Rectified,
        OutStage::Rms | OutStage::PctMvc => Stage::Envelope,
    };
    let (mut out, _, _) = envelope_of(&a.input, &s, &cfg, inner)?;
    if stage == OutStage::PctMvc {
        let mvc_path = a.mvc.as_ref().expect("checked above");
        let (_, ms) = read(mvc_path, a.fs)?;
        let (menv, mpeaks, d) = envelope_of(mvc_path, &ms, &cfg, Stage::Envelope)?;
        let mut refs = Vec::new();
        for c in &out.channels {
            let j = menv
                .channels
                .iter()
                .position(|m| m.name == c.name)
                .ok_or_else(|| RunError::Emg {
                    file: mvc_path.clone(),
                    source: EmgError::MissingChannel {
                        muscle: c.name.clone(),
                        label: c.name.clone(),
                        available: menv
                            .channels
                            .iter()
                            .map(|m| m.name.clone())
                            .collect::<Vec<_>>()
                            .join(", "),
                    },
                })?;
            let (v, _) = emg::mvc_reference(
                &menv.channels[j].data,
                mpeaks[j],
                menv.rate_hz,
                menv.start_s,
                &d,
            );
            if !(v > 0.0) {
                return Err(RunError::Emg {
                    file: mvc_path.clone(),
                    source: EmgError::ZeroReference {
                        session: "--mvc".into(),
                        muscle: c.name.clone(),
                        trial: mvc_path.display().to_string(),
                        value: v,
                    },
                });
            }
            refs.push(v);
        }
        out = emg::normalise(out, &refs).0;
    } else {
        // back to the input's unit
        for (c, orig) in out.channels.iter_mut().zip(&s.channels) {
            let f = orig.unit.to_si;
            for v in c.data.iter_mut() {
                *v /= f;
            }
        }
    }
    let mut text = String::new();
    let mut header: Vec<String> = Vec::new();
    if tidy.time.is_some() {
        header.push("t".into());
    }
    header.extend(out.channels.iter().map(|c| field(&c.name)));
    text.push_str(&header.join(","));
    text.push('\n');
    let n = out.len();
    for i in 0..n {
        let mut row: Vec<String> = Vec::with_capacity(header.len());
        if let Some(t) = &tidy.time {
            row.push(num(t[i]));
        }
        row.extend(out.channels.iter().map(|c| num(c.data[i])));
        text.push_str(&row.join(","));
        text.push('\n');
    }
    write_atomic(&a.out, text.as_bytes())?;
    Ok(n)
}

impl EmgCfg {
    /// Validate the EMG settings of a command line (the same rules as a pipeline).
    pub fn validate_here(&self, path: &Path) -> Result<(), RunError> {
        let p = super::Pipeline {
            emg: self.clone(),
            ..super::Pipeline::default()
        };
        p.validate(path).map_err(RunError::Config)
    }
}
