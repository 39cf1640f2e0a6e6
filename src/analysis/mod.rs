//! The analysis of a session: MVC references, the static reference, then
//! every task trial in parallel, into a [`SessionResult`].
//!
//! Pure with respect to the file system: trials come from a [`Source`]
//! (`run` reads each file once and hashes the bytes it parses; a test can
//! serve trials from memory), filters from a shared [`Planner`]. A trial that
//! fails is recorded as a [`Failure`] and the others go on; an MVC or static
//! trial that fails fails the session (every trial depends on it).

pub mod mvc;
pub mod planner;
pub mod qc;
pub mod sensitivity;
pub mod spm;
pub mod trial;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;

pub use planner::Planner;

use crate::emg::EmgError;
use crate::ingest::IngestError;
use crate::kinematics::{self, StandingRef};
use crate::model::{Markers, Session, Signal, TrialKind, TrialMeta};
use crate::outcome::{Cause, Failure, MvcAudit, SessionResult, TrialError, TrialResult, Warning};
use crate::pipeline::Pipeline;
use mvc::MvcBest;
use trial::{Designs, emg_envelopes, process_trial};

/// The EMG/analog signal and the markers of a file.
pub type Parts = (Option<Signal>, Option<Markers>);

/// Where the analysis gets the data of a session's files.
pub trait Source: Sync {
    /// The signal and markers of `file` (relative to the session folder).
    fn read(&self, file: &Path) -> Result<Parts, IngestError>;
}

/// Analyse one session. `Err` when the session as a whole cannot be
/// analysed (its MVC or static trial); failing task trials are in the
/// result's `failures`. `inputs` is left for the caller, who read the files.
pub fn analyse_session(
    session: &Session,
    p: &Pipeline,
    planner: &Planner,
    source: &dyn Source,
    want_signals: bool,
) -> Result<SessionResult, Cause> {
    let References { audit, warnings } = mvc_references(session, p, planner, source)?;
    let refs: Vec<Option<f64>> = audit
        .iter()
        .map(|a| a.as_ref().map(|a| a.value_v))
        .collect();
    let zero = static_reference(session, p, planner, source)?;
    let results: Vec<(&TrialMeta, Result<TrialResult, Cause>)> = session
        .trials
        .par_iter()
        .map(|meta| {
            let r = one_trial(
                session,
                meta,
                p,
                planner,
                source,
                &refs,
                zero.as_ref(),
                want_signals,
            );
            (meta, r)
        })
        .collect();
    let mut out = SessionResult {
        subject: session.subject.clone(),
        folder: session.dir.clone(),
        trials: Vec::new(),
        mvc: audit.into_iter().flatten().collect(),
        failures: Vec::new(),
        inputs: Vec::new(),
        warnings,
        recording: session.recording.clone(),
    };
    for (meta, r) in results {
        match r {
            Ok(t) => out.trials.push(t),
            Err(e) => out.failures.push(Failure {
                session: session.subject.id.clone(),
                trial: meta.id.clone(),
                folder: session.dir.clone(),
                error: Arc::new(e),
            }),
        }
    }
    let flagged = qc_warnings(&out, &session.subject.id);
    out.warnings.extend(flagged);
    Ok(out)
}

/// The warnings a session's flagged QC rows call for: a trial a `[qc]`
/// limit excludes, markers of an implausible span, and per trial the
/// cycles its EMG covers only in part.
fn qc_warnings(out: &SessionResult, sid: &str) -> Vec<Warning> {
    use crate::outcome::QcItem;
    let mut warnings = Vec::new();
    for q in out.qc().filter(|q| q.flag) {
        let (session, trial, note) = (sid.to_string(), q.trial.clone(), q.note.clone());
        match q.item {
            QcItem::Excluded => warnings.push(Warning::ExcludedTrial {
                session,
                trial,
                reason: note,
            }),
            QcItem::MarkerSpan => warnings.push(Warning::ImplausibleMarkers {
                session,
                trial,
                note,
            }),
            _ => {}
        }
    }
    for t in &out.trials {
        let cycles: Vec<String> =
            t.qc.iter()
                .filter(|q| q.flag && q.item == QcItem::EmgCoverage)
                .map(|q| q.note.clone())
                .collect();
        if !cycles.is_empty() {
            warnings.push(Warning::PartialEmg {
                session: sid.to_string(),
                trial: t.meta.id.clone(),
                cycles,
            });
        }
    }
    warnings
}

fn one_trial(
    session: &Session,
    meta: &TrialMeta,
    p: &Pipeline,
    planner: &Planner,
    source: &dyn Source,
    refs: &[Option<f64>],
    zero: Option<&StandingRef>,
    want_signals: bool,
) -> Result<TrialResult, Cause> {
    let file = session.dir.join(&meta.file);
    let stage = |e: TrialError| Cause::stage(&file, e);
    let (mut emg, markers) = source.read(&meta.file)?;
    if let Some((emg_file, offset)) = &meta.emg {
        // the paired export's channels, on the markers' clock (whatever the
        // marker file itself holds of analog channels is left aside)
        emg = source.read(emg_file)?.0.map(|mut s| {
            s.start_s += offset;
            s
        });
    }
    let (emg, markers) = match meta.window_s {
        Some((from, to)) => {
            let emg = emg.map(|s| s.crop(from, to));
            let markers = markers.map(|m| m.crop(from, to));
            if markers.as_ref().is_some_and(|m| m.frames() < 2) {
                return Err(stage(TrialError::EmptyWindow {
                    from_s: from,
                    to_s: to,
                }));
            }
            (emg, markers)
        }
        None => (emg, markers),
    };
    let trial = crate::model::Trial {
        meta: meta.clone(),
        emg,
        markers,
    };
    let emg_rate = trial.emg.as_ref().map_or(0.0, |s| s.rate_hz);
    let marker_rate = trial.markers.as_ref().map_or(0.0, |m| m.rate_hz);
    let emg = planner
        .emg(emg_rate)
        .map_err(|e| stage(TrialError::EmgSetup(e)))?;
    let markers = planner.markers(marker_rate).map_err(|source| {
        stage(TrialError::MarkerDesign {
            rate_hz: marker_rate,
            source,
        })
    })?;
    let d = Designs {
        emg: &emg,
        markers: &markers,
    };
    process_trial(&trial, &session.subject, p, d, refs, zero, want_signals).map_err(stage)
}

/// The MVC references of a session, one per muscle of the pipeline (`None`
/// for a muscle no MVC trial serves), and what was left out.
struct References {
    audit: Vec<Option<MvcAudit>>,
    warnings: Vec<Warning>,
}

/// One reference per muscle from the session's MVC trials. Muscles an MVC
/// trial names that the pipeline does not analyse are left out, and a muscle
/// without MVC, or with a reference that is not positive (a flat channel),
/// loses only its %MVC values (each said in a warning).
fn mvc_references(
    session: &Session,
    p: &Pipeline,
    planner: &Planner,
    source: &dyn Source,
) -> Result<References, Cause> {
    let sid = &session.subject.id;
    let mut best = MvcBest::new(&p.emg.muscles);
    let mut warnings = Vec::new();
    for meta in &session.mvc {
        let TrialKind::Mvc { muscles } = &meta.kind else {
            continue;
        };
        // the muscles the pipeline does not analyse are left out; the plan
        // has said so (`ignored_mvc` in the runner), before anything is read
        let known: Vec<String> = muscles
            .iter()
            .filter(|m| p.emg.muscles.contains(m))
            .cloned()
            .collect();
        if !known.is_empty() {
            let len_s = mvc_trial(session, meta, &known, p, planner, source, &mut best)?;
            if let Some(length_s) = len_s {
                warnings.push(Warning::ShortMvc {
                    session: sid.clone(),
                    file: meta.file.clone(),
                    length_s: crate::format::fixed(length_s, 3),
                    window_ms: format!("{}", p.emg.mvc.window_ms),
                });
            }
        }
    }
    // a flat MVC channel loses that muscle's %MVC for the session (said),
    // not the session
    let (audit, flat) = best.finish_dropping_flat();
    let flat_muscles: Vec<String> = flat.iter().map(|b| b.muscle.clone()).collect();
    for b in flat {
        warnings.push(Warning::FlatMvc {
            session: sid.clone(),
            muscle: b.muscle,
            trial: b.trial,
            value: crate::format::num(b.value_v),
        });
    }
    let missing: Vec<String> = p
        .emg
        .muscles
        .iter()
        .zip(&audit)
        .filter(|(m, a)| a.is_none() && !flat_muscles.contains(m))
        .map(|(m, _)| m.clone())
        .collect();
    if !missing.is_empty() {
        warnings.push(Warning::NoMvc {
            session: sid.clone(),
            muscles: missing,
        });
    }
    Ok(References { audit, warnings })
}

/// Fold one MVC trial (its `muscles` of the pipeline) into `best`; its
/// length in s when it is shorter than the MVC window.
fn mvc_trial(
    session: &Session,
    meta: &TrialMeta,
    muscles: &[String],
    p: &Pipeline,
    planner: &Planner,
    source: &dyn Source,
    best: &mut MvcBest,
) -> Result<Option<f64>, Cause> {
    let file = session.dir.join(&meta.file);
    let emg_err = |e: EmgError| Cause::stage(&file, TrialError::EmgSetup(e));
    let (signal, _) = source.read(&meta.file)?;
    let signal = signal.ok_or_else(|| {
        Cause::stage(
            &file,
            TrialError::MissingIn {
                role: "MVC",
                what: "EMG/analog section",
            },
        )
    })?;
    let d = planner.emg(signal.rate_hz).map_err(emg_err)?;
    let (e, _) = emg_envelopes(&signal, muscles, &p.emg, &d, false).map_err(emg_err)?;
    best.add(&meta.id, muscles, &e, &d);
    let len = e.envelope.len();
    Ok(crate::emg::shorter_than_mvc_window(len, &d).then(|| len as f64 / e.envelope.rate_hz))
}

/// The standing reference of the session's static trial, if it has one.
fn static_reference(
    session: &Session,
    p: &Pipeline,
    planner: &Planner,
    source: &dyn Source,
) -> Result<Option<StandingRef>, Cause> {
    let Some(file) = &session.static_trial else {
        return Ok(None);
    };
    let path: PathBuf = session.dir.join(file);
    let (_, markers) = source.read(file)?;
    let markers = markers.ok_or_else(|| {
        Cause::stage(
            &path,
            TrialError::MissingIn {
                role: "static",
                what: "marker trajectories",
            },
        )
    })?;
    let lowpass = planner.markers(markers.rate_hz).map_err(|source| {
        Cause::stage(
            &path,
            TrialError::MarkerDesign {
                rate_hz: markers.rate_hz,
                source,
            },
        )
    })?;
    kinematics::static_reference(&markers, p.kinematics(), &lowpass)
        .map(Some)
        .map_err(|e| Cause::stage(&path, TrialError::Static(e)))
}
