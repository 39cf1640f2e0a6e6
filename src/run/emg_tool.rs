//! `spinelab emg`: the EMG chain on one file, one stage out.
//!
//! Input: any format spinelab reads. A tidy CSV (optional `t`/`time` column in
//! s, one column per channel, values in any unit), or the analog channels of
//! a Vicon Nexus CSV (Devices), a C3D file or an MCAP `/emg` stream, at the
//! file's own rate. `--channels` keeps the named ones, by full name or
//! component. Every output column's header carries its unit (`LES [mV]`,
//! `LES [%MVC]`), so tables of two files in other units cannot be mixed up. A Delsys export gives the trial's EMG signal, or with
//! `--channels` the signal of the rate those channels share. Output: `t` and one column per channel at the chosen stage,
//! in the input's unit (`%MVC` for `pct-mvc`), every value with its shortest
//! round-trip representation. `t` is the file's own time in s: the tidy
//! CSV's column (none without one), else `start + i / rate`. The MVC
//! reference of `--mvc` (a file in any format) is taken per channel, matched
//! by name, by the `--mvc-rule` (the best 500 ms window by default, as the
//! pipelines).

use std::path::{Path, PathBuf};

use super::{RunError, write_atomic_made};
use crate::analysis::mvc::{MvcBest, MvcProblem};
use crate::config::{ConfigError, Problems};
use crate::emg::{self, EmgCfg, EmgDesign, EmgError, EnvelopeKind, MvcCfg, MvcMethod, Stage};
use crate::format::{NumericCsv, field};
use crate::ingest::{self, IngestError, tidy_csv};
use crate::model::Signal;
use crate::outcome::{Cause, TrialError};

/// What `spinelab emg` was asked.
#[derive(Debug, Clone)]
pub struct EmgArgs {
    /// Input: any format spinelab reads.
    pub input: PathBuf,
    /// The channels to process (names or components); all when `None`.
    pub channels: Option<Vec<String>>,
    /// Sample rate, Hz (required when the file has no time column).
    pub fs: Option<f64>,
    /// Use `fs` even where the file's time column gives another rate.
    pub force_rate: bool,
    /// Read a tidy CSV block by block ([`super::emg_stream`]).
    pub stream: bool,
    /// Band edges, Hz.
    pub band: [f64; 2],
    /// Butterworth order N.
    pub order: usize,
    /// RMS window, ms.
    pub rms_ms: f64,
    /// MVC tidy CSV.
    pub mvc: Option<PathBuf>,
    /// How the MVC reference is read off its envelope.
    pub mvc_rule: MvcRule,
    /// Window of `best-window`, ms.
    pub mvc_window_ms: f64,
    /// Output stage (default: pct-mvc with --mvc, else rms).
    pub stage: Option<OutStage>,
    /// Output CSV.
    pub out: PathBuf,
    /// Replace `out` if it exists (never an input).
    pub force: bool,
}

/// The MVC reference of `spinelab emg`, as `[emg.mvc] method` of a pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MvcRule {
    /// The largest mean of the envelope over the window (the default, as
    /// the pipelines').
    BestWindow,
    /// The envelope's maximum.
    Peak,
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

/// The rate a time column gives: (n − 1) / (t_last − t_0).
fn column_rate(time: &[f64]) -> Option<f64> {
    let (first, last) = (time.first()?, time.last()?);
    (time.len() > 1 && last > first).then(|| (time.len() - 1) as f64 / (last - first))
}

/// An input's channels and, where it has them, the times of its samples.
struct Input {
    signal: Signal,
    /// Seconds: the tidy CSV's time column, or `start + i / rate` of a
    /// format with its own time base; `None` for a tidy CSV without one.
    time: Option<Vec<f64>>,
}

/// Read `path` in whatever format it is, keep the `channels` named (all
/// when `None`), and check `--fs` against the file's own rate.
fn read(
    path: &Path,
    fs: Option<f64>,
    force_rate: bool,
    channels: Option<&[String]>,
) -> Result<Input, RunError> {
    let input = match ingest::detect(path)? {
        ingest::Format::TidyCsv => read_tidy(path, fs, force_rate)?,
        ingest::Format::DelsysDiscover | ingest::Format::DelsysEmgWorks => {
            let signal = delsys_signal(path, channels)?;
            timed(path, signal, fs, force_rate)?
        }
        _ => read_other(path, fs, force_rate)?,
    };
    match channels {
        Some(names) => pick(path, input, names),
        None => Ok(input),
    }
}

/// `--fs` against the rate the file gives (`what` names where it comes from).
pub(super) fn check_rate(
    path: &Path,
    fs: f64,
    file: f64,
    what: &str,
    force: bool,
) -> Result<(), RunError> {
    if (file - fs).abs() <= 1e-6 * fs || force {
        return Ok(());
    }
    Err(RunError::Config(ConfigError::invalid(
        path,
        "--fs",
        format!(
            "{fs} Hz, but the file's {what} gives {file} Hz; leave --fs out to use the file's rate, or add --force-rate"
        ),
    )))
}

fn read_tidy(path: &Path, fs: Option<f64>, force_rate: bool) -> Result<Input, RunError> {
    let opts = tidy_csv::TidyOptions {
        rate_hz: fs,
        ..tidy_csv::TidyOptions::default()
    };
    let t = tidy_csv::read(path, &opts)?;
    if let (Some(fs), Some(file)) = (fs, t.time.as_deref().and_then(column_rate)) {
        check_rate(path, fs, file, "time column", force_rate)?;
    }
    let signal = t.signal.ok_or_else(|| {
        RunError::Ingest(IngestError::file(
            path,
            ingest::ErrorKind::Other("no channel columns".into()),
        ))
    })?;
    Ok(Input {
        signal,
        time: t.time,
    })
}

/// Vicon CSV devices, C3D analogs, MCAP `/emg`: the file's analog channels
/// at its own rate, timed from its own start.
fn read_other(path: &Path, fs: Option<f64>, force_rate: bool) -> Result<Input, RunError> {
    let (signal, _) = ingest::read_parts(path, &crate::ingest::IngestCfg::default())?;
    timed(path, signal, fs, force_rate)
}

/// A Delsys export's signal that holds the `channels` named (which must
/// share a rate), or without names the trial's EMG signal.
fn delsys_signal(path: &Path, channels: Option<&[String]>) -> Result<Option<Signal>, RunError> {
    let mut e = ingest::delsys::read(path)?;
    let Some(names) = channels.filter(|n| !n.is_empty()) else {
        return Ok(e.into_parts().0);
    };
    let home = |n: &String| e.signals.iter().position(|s| s.resolve(n).is_ok());
    let Some(i) = home(&names[0]) else {
        return Ok(e.into_parts().0); // `pick` says what the file has
    };
    if let Some(other) = names.iter().find(|n| home(n).is_some_and(|j| j != i)) {
        let rate = |n: &String| e.signals[home(n).unwrap_or(i)].rate_hz;
        return Err(RunError::Config(ConfigError::invalid(
            path,
            "--channels",
            format!(
                "`{}` is sampled at {:.4} Hz and `{other}` at {:.4} Hz; one run takes channels of one rate",
                names[0],
                rate(&names[0]),
                rate(other)
            ),
        )));
    }
    Ok(Some(e.signals.swap_remove(i)))
}

/// A signal of a format with its own time base: `start + i / rate`, the
/// rate checked against `--fs`.
fn timed(
    path: &Path,
    signal: Option<Signal>,
    fs: Option<f64>,
    force_rate: bool,
) -> Result<Input, RunError> {
    let mut signal = signal
        .filter(|s| !s.channels.is_empty())
        .ok_or_else(|| no_analog(path))?;
    if let Some(fs) = fs {
        check_rate(path, fs, signal.rate_hz, "analog rate", force_rate)?;
        signal.rate_hz = fs;
    }
    let time = (0..signal.len()).map(|i| signal.time_of(i)).collect();
    Ok(Input {
        signal,
        time: Some(time),
    })
}

/// A file without the analog channels the command reads.
pub(super) fn no_analog(path: &Path) -> RunError {
    RunError::Ingest(IngestError::file(
        path,
        ingest::ErrorKind::Other("no analog (EMG) channels in the file".into()),
    ))
}

/// The channels `names` (full names or components, as a pipeline's EMG
/// labels), in that order; a name that is missing or ambiguous is an error
/// listing what the file has.
fn pick(path: &Path, mut input: Input, names: &[String]) -> Result<Input, RunError> {
    let kept = picked(path, &input.signal, names)?;
    let s = &input.signal;
    input.signal.channels = kept.iter().map(|&i| s.channels[i].clone()).collect();
    Ok(input)
}

/// The indices of the channels `names` picks (by full name or component).
pub(super) fn picked(path: &Path, s: &Signal, names: &[String]) -> Result<Vec<usize>, RunError> {
    let mut kept = Vec::with_capacity(names.len());
    for name in names {
        let why = match s.resolve(name) {
            Ok(i) => {
                kept.push(i);
                continue;
            }
            Err(crate::model::Resolve::Missing) => {
                let all: Vec<&str> = s.channels.iter().map(|c| c.name.as_str()).collect();
                format!(
                    "`{name}` is not a channel of the file (it has {})",
                    all.join(", ")
                )
            }
            Err(crate::model::Resolve::Ambiguous(all)) => {
                format!(
                    "`{name}` names several channels ({}): give the full name",
                    all.join(", ")
                )
            }
        };
        return Err(RunError::Config(ConfigError::invalid(
            path,
            "--channels",
            why,
        )));
    }
    Ok(kept)
}

pub(super) fn emg_error(path: &Path, source: EmgError) -> RunError {
    // a filter design names the option it came from, as typed
    let source = match source {
        EmgError::Design { key, fs_hz, source } => EmgError::Design {
            key: flag_of(key).unwrap_or(key),
            fs_hz,
            source,
        },
        other => other,
    };
    RunError::Session(Cause::stage(path, TrialError::EmgSetup(source)))
}

/// Every channel of `s` to `stage` (the envelope's peaks come with
/// [`Stage::Envelope`]).
fn envelope_of(
    path: &Path,
    s: Signal,
    cfg: &EmgCfg,
    stage: Stage,
) -> Result<(emg::Envelopes, Vec<String>, EmgDesign), RunError> {
    let err = |source| emg_error(path, source);
    let d = EmgDesign::new(cfg, s.rate_hz).map_err(err)?;
    let names: Vec<String> = s.channels.iter().map(|c| c.name.clone()).collect();
    if stage == Stage::Envelope {
        // the input is not needed after: the envelope is formed over it
        let e = emg::envelopes_in_place(s, &names, &d).map_err(err)?;
        return Ok((e, names, d));
    }
    let idx: Vec<usize> = (0..s.channels.len()).collect();
    let f = emg::bandpass(&s, &idx, &names, &d).map_err(err)?;
    let envelope = emg::envelope(f, &d, stage).map_err(err)?;
    let e = emg::Envelopes {
        filtered: None,
        envelope,
        peaks: Vec::new(),
    };
    Ok((e, names, d))
}

/// The MVC reference of each output channel, from the MVC file's channel of
/// the same name (the rule of [`crate::analysis::mvc`]).
pub(super) fn references(
    wanted: &[String],
    mvc_path: &Path,
    fs: Option<f64>,
    cfg: &EmgCfg,
) -> Result<Vec<f64>, RunError> {
    let ms = read(mvc_path, fs, true, None)?.signal;
    let (menv, served, d) = envelope_of(mvc_path, ms, cfg, Stage::Envelope)?;
    let len = menv.envelope.len();
    if emg::shorter_than_mvc_window(len, &d) {
        return Err(RunError::Refused {
            path: mvc_path.to_path_buf(),
            why: format!(
                "the MVC recording is {:.3} s long, shorter than --mvc-window-ms {}: give a shorter window, or --mvc-rule peak",
                len as f64 / menv.envelope.rate_hz,
                cfg.mvc.window_ms
            ),
        });
    }
    let mut best = MvcBest::new(wanted);
    best.add(&mvc_path.display().to_string(), &served, &menv, &d);
    let audit = best.finish().map_err(|problem| {
        let source = match problem {
            MvcProblem::Missing(name) => EmgError::MissingChannel {
                muscle: name.clone(),
                label: name,
                available: served.join(", "),
            },
            MvcProblem::Zero(a) => EmgError::ZeroReference {
                session: "--mvc".into(),
                muscle: a.muscle,
                trial: a.trial,
                value: a.value_v,
            },
        };
        emg_error(mvc_path, source)
    })?;
    Ok(audit.iter().map(|a| a.value_v).collect())
}

/// The EMG settings of the command line, checked by the rules of a pipeline.
pub(super) fn settings(a: &EmgArgs) -> Result<EmgCfg, RunError> {
    let cfg = EmgCfg {
        muscles: vec!["x".into()],
        bandpass_hz: a.band,
        order: a.order,
        rms_window_ms: a.rms_ms,
        envelope: EnvelopeKind::Rms,
        mvc: MvcCfg {
            method: match a.mvc_rule {
                MvcRule::BestWindow => MvcMethod::BestWindow,
                MvcRule::Peak => MvcMethod::Peak,
            },
            window_ms: a.mvc_window_ms,
        },
        ..EmgCfg::default()
    };
    let mut problems = Problems::new(&a.input);
    cfg.validate(&mut problems);
    problems.finish().map_err(flag_names)?;
    Ok(cfg)
}

/// The option of `spinelab emg` that sets a pipeline key of the EMG section.
fn flag_of(key: &str) -> Option<&'static str> {
    match key {
        "emg.bandpass_hz" => Some("--band"),
        "emg.order" => Some("--order"),
        "emg.rms_window_ms" => Some("--rms-ms"),
        "emg.mvc.window_ms" => Some("--mvc-window-ms"),
        _ => None,
    }
}

/// A settings error with the pipeline keys spelled as the command line's options.
fn flag_names(e: ConfigError) -> ConfigError {
    match e {
        ConfigError::Invalid { path, key, message } => ConfigError::Invalid {
            path,
            key: flag_of(&key).map_or(key, str::to_string),
            message,
        },
        ConfigError::Many(list) => ConfigError::Many(list.into_iter().map(flag_names).collect()),
        other => other,
    }
}

/// The stage to write: the one asked, else pct-mvc with `--mvc`, else rms.
pub(super) fn stage_of(a: &EmgArgs) -> Result<OutStage, RunError> {
    let stage = a.stage.unwrap_or(if a.mvc.is_some() {
        OutStage::PctMvc
    } else {
        OutStage::Rms
    });
    if stage == OutStage::PctMvc && a.mvc.is_none() {
        return Err(RunError::Config(ConfigError::invalid(
            &a.input,
            "--stage pct-mvc",
            "needs --mvc MVC.csv",
        )));
    }
    Ok(stage)
}

/// What `spinelab emg` did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmgDone {
    /// Rows written.
    pub rows: usize,
    /// `--stream` was asked of a format that is read whole (a Delsys
    /// export): why it was read whole.
    pub read_whole: Option<String>,
}

/// Run the command.
pub fn run(a: &EmgArgs) -> Result<EmgDone, RunError> {
    let cfg = settings(a)?;
    let stage = stage_of(a)?;
    check_out(a)?;
    let mut read_whole = None;
    if a.stream {
        let format = ingest::detect(&a.input)?;
        if matches!(
            format,
            ingest::Format::DelsysDiscover | ingest::Format::DelsysEmgWorks
        ) {
            read_whole = Some(format!(
                "{}: a {} export is read whole (its sections are not streamed); --stream ignored",
                a.input.display(),
                format.name()
            ));
        } else {
            let rows = super::emg_stream::run(a, &cfg, stage)?;
            return Ok(EmgDone {
                rows,
                read_whole: None,
            });
        }
    }
    let Input { signal: s, time } = read(&a.input, a.fs, a.force_rate, a.channels.as_deref())?;
    let inner = match stage {
        OutStage::Bandpass => Stage::Bandpass,
        OutStage::Rectified => Stage::Rectified,
        OutStage::Rms | OutStage::PctMvc => Stage::Envelope,
    };
    let to_si: Vec<f64> = s.channels.iter().map(|c| c.unit.to_si).collect();
    let mut units: Vec<String> = s.channels.iter().map(|c| c.unit.declared.clone()).collect();
    let mut out = envelope_of(&a.input, s, &cfg, inner)?.0.envelope;
    if stage == OutStage::PctMvc {
        let mvc_path = a.mvc.as_ref().expect("checked by stage_of");
        let wanted: Vec<String> = out.channels.iter().map(|c| c.name.clone()).collect();
        let refs = references(&wanted, mvc_path, a.fs, &cfg)?;
        out = emg::normalise(out, &refs).0;
        units = vec![PCT_MVC.to_string(); out.channels.len()];
    } else {
        // back to the input's unit
        for (c, &f) in out.channels.iter_mut().zip(&to_si) {
            for v in c.data.iter_mut() {
                *v /= f;
            }
        }
    }
    let (header, columns) = table(&out, &units, time.as_deref());
    let csv = NumericCsv {
        header: &header,
        columns: &columns,
    };
    write_atomic_made(&a.out, csv.parts(), |i, s| csv.push_part(i, s))?;
    Ok(EmgDone {
        rows: out.len(),
        read_whole,
    })
}

/// The output is a `.csv` that is neither input and, unless `force`, new:
/// a table is never written over a recording (`--out x.c3d`) or a file of
/// the user's.
fn check_out(a: &EmgArgs) -> Result<(), RunError> {
    let csv = a
        .out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if !csv {
        return Err(RunError::Refused {
            path: a.out.clone(),
            why: "spinelab emg writes a CSV table: give --out a `.csv` name".into(),
        });
    }
    if let Some(mvc) = &a.mvc {
        super::files::check_output_file(&a.out, Some(mvc), true)?;
    }
    super::files::check_output_file(&a.out, Some(&a.input), a.force)
}

/// The unit of a `pct-mvc` output column.
pub(super) const PCT_MVC: &str = "%MVC";

/// A column's header: `name [unit]`, the unit the values are in (the
/// input's own, or `%MVC`), as the tidy CSV reader reads it back; the bare
/// name where the input declared none.
pub(super) fn column_name(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        field(name)
    } else {
        field(&format!("{name} [{unit}]"))
    }
}

/// The output table's header and columns: `t` when the input had one, then
/// one column per channel with its unit.
fn table<'a>(
    out: &'a Signal,
    units: &[String],
    time: Option<&'a [f64]>,
) -> (String, Vec<&'a [f64]>) {
    let mut header: Vec<String> = Vec::new();
    let mut columns: Vec<&[f64]> = Vec::new();
    if let Some(t) = time {
        header.push("t".into());
        columns.push(t);
    }
    header.extend(
        out.channels
            .iter()
            .zip(units)
            .map(|(c, u)| column_name(&c.name, u)),
    );
    columns.extend(out.channels.iter().map(|c| c.data.as_slice()));
    (header.join(","), columns)
}
