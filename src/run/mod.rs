//! The runner: the only layer that reads input folders and writes outputs.
//!
//! ```text
//! <out>/provenance.json               version, resolved pipeline, input sha256s, MVC audit, QC counts
//! <out>/sessions/<subject>/trials.csv long metrics
//! <out>/sessions/<subject>/mvc.csv    MVC reference per muscle with its source
//! <out>/sessions/<subject>/qc.csv     gaps filled, flags, warnings
//! <out>/sessions/<subject>/curves/<trial>.csv   101-point curves per cycle
//! <out>/sessions/<subject>/signals/<trial>.csv  signals at the marker rate (--signals)
//! <out>/tables/*.csv, *.md, metrics.parquet
//! <out>/figures/*.svg
//! <out>/METHODS.md
//! ```
//! A run is: plan (study.toml, every session.toml, the duplicate-subject
//! check) → load and analyse the sessions in parallel (each input read once,
//! hashed as read) → the statistics → render (pure, [`crate::report`]) →
//! write. Every file is written to a temporary name and renamed into place,
//! and only once everything has been computed, so a failure leaves no
//! half-written table. Results are collected in a fixed order, so outputs are
//! byte-identical across runs and thread counts (no timestamps, no absolute
//! paths).

pub mod convert;
pub mod emg_stream;
pub mod emg_tool;
pub mod files;
pub mod outdir;
pub mod plan;
pub mod readback;
mod sources;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;

pub use files::{write_atomic, write_atomic_made, write_files};
pub use plan::{load_study, read_pipeline, resolve_pipeline, session_dirs};

use crate::analysis::{self, Planner};
use crate::config::ConfigError;
use crate::ingest::IngestError;
use crate::outcome::{Cause, Failure, SessionResult, StudyResult, Warning};
use crate::pipeline::Pipeline;
use crate::report::{self, OutputFile};
use crate::stats::metrics::{MetricRow, MetricsError};
use crate::stats::table::StatsTable;
use files::SessionFiles;
use outdir::{Hold, OutDir, Scope};
use plan::Planned;

/// Why a run could not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A configuration file.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An input file.
    #[error(transparent)]
    Ingest(#[from] IngestError),
    /// A session that cannot be analysed (`spinelab process`).
    #[error(transparent)]
    Session(#[from] Cause),
    /// Writing an output.
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A metrics file.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
    /// Rendering the outputs.
    #[error(transparent)]
    Report(#[from] report::ReportError),
    /// An output that would overwrite data or cannot be written as asked.
    #[error("{}: {why}", path.display())]
    Refused {
        /// The output.
        path: PathBuf,
        /// Why, and what to do.
        why: String,
    },
    /// `--strict`: the run would leave something out.
    #[error("{}", .0.iter().map(|w| format!("--strict: {w}")).collect::<Vec<_>>().join("\n"))]
    Strict(Vec<Warning>),
    /// No sessions found.
    #[error("{}: no session folders (subfolders with a session.toml)", .0.display())]
    NoSessions(PathBuf),
    /// Some sessions or trials failed; the rest were written.
    #[error("{0}")]
    Incomplete(String),
}

impl RunError {
    /// Bad input (a file or configuration that cannot be used), as opposed to a
    /// failure of the machine.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, RunError::Io { .. } | RunError::Report(_))
    }
}

/// What a run reports as it goes (the command line shows a bar or lines; the
/// library itself prints nothing).
pub trait Progress: Sync {
    /// `total` sessions are about to be processed.
    fn start(&self, total: usize);
    /// A session is done; `detail` says how it went.
    fn session(&self, name: &str, detail: &str);
    /// Everything is done.
    fn finish(&self);
}

/// No progress output.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Progress for Quiet {
    fn start(&self, _: usize) {}
    fn session(&self, _: &str, _: &str) {}
    fn finish(&self) {}
}

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Also write the signals at the marker rate (EMG envelopes sampled at the frames).
    pub signals: bool,
    /// Base folder that input paths in the provenance are made relative to.
    pub base: Option<PathBuf>,
    /// Refuse to leave anything out: every warning is an error.
    pub strict: bool,
    /// Replace files in `out` that spinelab has no record of writing, and
    /// write into a folder of other files ([`outdir`]).
    pub force: bool,
}

/// `Err` with every warning under `--strict`.
fn strict(warnings: &[Warning], opts: &RunOptions) -> Result<(), RunError> {
    if opts.strict && !warnings.is_empty() {
        return Err(RunError::Strict(warnings.to_vec()));
    }
    Ok(())
}

/// Load and analyse one planned session (nothing is written).
fn analyse(
    planned: Planned,
    p: &Pipeline,
    planner: &Planner,
    signals: bool,
) -> Result<SessionResult, Cause> {
    let session = planned.session?;
    let files = SessionFiles::new(&session.dir, &p.ingest);
    let mut result = analysis::analyse_session(&session, p, planner, &files, signals)?;
    if let Some(sha256) = planned.toml_sha256 {
        let file = PathBuf::from("session.toml");
        result.inputs.push(crate::outcome::Input { file, sha256 });
    }
    let read_order = session
        .mvc
        .iter()
        .chain(&session.trials)
        .flat_map(crate::model::TrialMeta::files)
        .chain(session.static_trial.as_deref());
    result.inputs.extend(files.inputs(read_order));
    result.warnings.splice(0..0, planned.unused);
    Ok(result)
}

/// Analyse every session of a study, in parallel; failed sessions become
/// failures, in folder order after the failed trials of the others.
fn analyse_study(
    plans: Vec<Planned>,
    p: &Pipeline,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> (Vec<SessionResult>, Vec<Failure>) {
    let planner = Planner::new(&p.emg, &p.markers);
    progress.start(plans.len());
    let results: Vec<(String, PathBuf, Result<SessionResult, Cause>)> = plans
        .into_par_iter()
        .map(|pl| {
            let (name, dir) = (pl.name(), pl.dir.clone());
            let r = analyse(pl, p, &planner, opts.signals);
            let detail = match &r {
                Ok(s) => format!(
                    "{}, {} failed",
                    crate::format::count(s.trials.len(), "trial", "trials"),
                    s.failures.len()
                ),
                Err(e) => format!("failed: {e}"),
            };
            progress.session(&name, &detail);
            (name, dir, r)
        })
        .collect();
    progress.finish();
    let mut sessions = Vec::new();
    let mut failures = Vec::new();
    for (name, dir, r) in results {
        match r {
            Ok(s) => {
                failures.extend(s.failures.iter().cloned());
                sessions.push(s);
            }
            Err(e) => failures.push(Failure {
                session: name,
                trial: String::new(),
                folder: dir,
                error: Arc::new(e),
            }),
        }
    }
    (sessions, failures)
}

/// The statistics tables of the long metrics (those of excluded trials already
/// left out: [`crate::outcome::table_rows`]), and a warning for each metric
/// pattern that matches nothing.
pub fn study_tables(
    rows: &[MetricRow],
    p: &Pipeline,
) -> Result<(Vec<StatsTable>, Vec<Warning>), RunError> {
    let means = crate::stats::aggregate::subject_means(rows).map_err(report::ReportError::from)?;
    let unmatched = crate::stats::table::unmatched_patterns(&means, &p.stats)
        .into_iter()
        .map(|(table, pattern)| Warning::UnmatchedPattern { table, pattern })
        .collect();
    Ok((
        crate::stats::table::build_tables(&means, &p.stats),
        unmatched,
    ))
}

/// The models of the design on the metric rows the tables read, for every
/// variable of a `[[stats.table]]`.
pub fn study_models(in_tables: &[MetricRow], p: &Pipeline) -> Vec<crate::stats::models::ModelRow> {
    let patterns: Vec<String> = p
        .stats
        .table
        .iter()
        .flat_map(|t| t.metrics.clone())
        .collect();
    crate::stats::models::study_models(in_tables, &patterns, p.stats.ci_level, p.stats.lmm)
}

/// Process every session of a study and write everything; failures of single
/// sessions or trials are collected, the rest is written.
pub fn run_study(
    study: &Path,
    p: &Pipeline,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<StudyResult, RunError> {
    let out = OutDir::open(&opts.out, Hold::Alone, opts.force)?;
    let plan = plan::plan_study(study, p)?;
    strict(&plan.warnings, opts)?;
    let mut warnings: Vec<Warning> = plan
        .warnings
        .into_iter()
        .filter(|w| matches!(w, Warning::NoSessionFile { .. }))
        .collect();
    let (sessions, failures) = analyse_study(plan.sessions, p, opts, progress);
    if sessions.iter().all(|s| s.trials.is_empty()) {
        // nothing to report: the previous outputs stay as they were
        let summary = failure_summary(&failures).unwrap_or_default();
        let what = if sessions.is_empty() {
            "every session failed"
        } else {
            "no trial of any session could be processed"
        };
        return Err(RunError::Incomplete(format!(
            "{what}; {} left unchanged\n{summary}",
            opts.out.display()
        )));
    }
    let rows: Vec<MetricRow> = sessions.iter().flat_map(|s| s.metrics().cloned()).collect();
    let in_tables: Vec<MetricRow> = sessions.iter().flat_map(|s| s.table_metrics()).collect();
    // the tables, the models and the curve tests read the same sessions and
    // nothing of each other: side by side on the pool
    let ((tables, models), curve_tests) = rayon::join(
        || {
            rayon::join(
                || study_tables(&in_tables, p),
                || study_models(&in_tables, p),
            )
        },
        || analysis::spm::curve_tests(&sessions, &p.spm, p.stats.ci_level),
    );
    let (mut tables, unmatched) = tables?;
    let qc = crate::outcome::qc_counts(&sessions);
    analysis::qc::annotate(&mut tables, &qc);
    analysis::sensitivity::annotate(&mut tables, &rows);
    warnings.extend(sessions.iter().flat_map(|s| s.warnings.iter().cloned()));
    warnings.extend(unmatched);
    strict(&warnings, opts)?;
    let result = StudyResult {
        sessions,
        failures,
        tables,
        warnings,
        qc,
        curve_tests,
        models,
    };
    let base = opts.base.clone().unwrap_or_else(|| study.to_path_buf());
    let files = report::render_study(&result, &rows, p, &base)?;
    out.publish(&files, &Scope::All)?;
    Ok(result)
}

/// What `spinelab stats` rebuilt.
#[derive(Debug)]
pub struct Restated {
    /// The tables.
    pub tables: Vec<StatsTable>,
    /// Sessions read back whole (with their provenance): then METHODS.md,
    /// figures/ and provenance.json were rewritten too.
    pub sessions: usize,
    /// Whether only tables/ could be rebuilt (sessions without provenance).
    pub tables_only: bool,
    /// The failures the sessions' provenance records (trials that failed
    /// when the sessions were processed); none when only tables/ was rebuilt.
    pub failures: Vec<Failure>,
}

/// `spinelab stats OUT`: rebuild the study's outputs from `OUT/sessions/*/`.
/// Where every session folder has its provenance (as `run` and `process`
/// write them), the tables, figures, METHODS.md and provenance.json are
/// rendered from the sessions read back, the bytes `run` writes for the same
/// sessions; a pipeline whose processing sections differ from the ones a
/// session was processed with is refused unless `force`. Otherwise (session
/// folders of trials.csv files alone) only `tables/` is rebuilt.
pub fn stats_from_out(out: &Path, p: &Pipeline, force: bool) -> Result<Restated, RunError> {
    let folders = readback::session_folders(out)?;
    let held = OutDir::open(out, Hold::Alone, force)?;
    if !folders.iter().all(|d| d.join("provenance.json").is_file()) {
        return tables_only(&held, &folders, p);
    }
    let mut sessions = Vec::new();
    for dir in &folders {
        let (s, recorded) = readback::session_result(dir)?;
        if !force {
            same_processing(&dir.join("provenance.json"), &recorded, p)?;
        }
        sessions.push(s);
    }
    let rows: Vec<MetricRow> = sessions.iter().flat_map(|s| s.metrics().cloned()).collect();
    let in_tables: Vec<MetricRow> = sessions.iter().flat_map(|s| s.table_metrics()).collect();
    let (mut tables, unmatched) = study_tables(&in_tables, p)?;
    let qc = crate::outcome::qc_counts(&sessions);
    analysis::qc::annotate(&mut tables, &qc);
    analysis::sensitivity::annotate(&mut tables, &rows);
    let failures = sessions
        .iter()
        .flat_map(|s| s.failures.iter().cloned())
        .collect();
    let mut warnings: Vec<Warning> = sessions
        .iter()
        .flat_map(|s| s.warnings.iter().cloned())
        .collect();
    warnings.extend(unmatched);
    let n = sessions.len();
    let curve_tests = analysis::spm::curve_tests(&sessions, &p.spm, p.stats.ci_level);
    let r = StudyResult {
        sessions,
        failures,
        tables,
        warnings,
        qc,
        curve_tests,
        models: study_models(&in_tables, p),
    };
    let files = report::render_summary(&r, &rows, p, Path::new(""))?;
    held.publish(&files, &summary_scope(&files))?;
    Ok(Restated {
        tables: r.tables,
        sessions: n,
        tables_only: false,
        failures: r.failures,
    })
}

/// What `stats` owns of an output folder: `tables/`, `figures/` and the
/// summary's files at the top (`METHODS.md`, `provenance.json`), those it
/// writes; never `sessions/`.
fn summary_scope(files: &[OutputFile]) -> Scope {
    let mut parts: Vec<PathBuf> = vec!["tables".into()];
    if files.iter().any(|f| f.path.starts_with("figures")) {
        parts.push("figures".into());
    }
    parts.extend(
        files
            .iter()
            .filter(|f| f.path.components().count() == 1)
            .map(|f| f.path.clone()),
    );
    Scope::Under(parts)
}

/// Refuse a pipeline whose processing sections (everything but `name`,
/// `[stats]` and `[spm]`, which only read the results) differ from those a
/// session was processed with.
fn same_processing(
    prov: &Path,
    recorded: &serde_json::Value,
    p: &Pipeline,
) -> Result<(), RunError> {
    let now = serde_json::to_value(p).expect("a pipeline serialises");
    let differ: Vec<String> = now
        .as_object()
        .into_iter()
        .flatten()
        .filter(|(k, _)| !["name", "stats", "spm"].contains(&k.as_str()))
        .filter(|(k, v)| recorded.get(k.as_str()) != Some(*v))
        .map(|(k, _)| format!("[{k}]"))
        .collect();
    if differ.is_empty() {
        return Ok(());
    }
    Err(RunError::Refused {
        path: prov.to_path_buf(),
        why: format!(
            "the session was processed with other {} settings than this pipeline's; rerun the sessions, or use --force to build the statistics anyway",
            differ.join(", ")
        ),
    })
}

/// Only `tables/`, from `trials.csv` and `qc.csv` of each folder.
fn tables_only(out: &OutDir, folders: &[PathBuf], p: &Pipeline) -> Result<Restated, RunError> {
    let mut rows = Vec::new();
    let mut in_tables = Vec::new();
    let mut trials_qc = Vec::new();
    for dir in folders {
        let r = readback::session(dir)?;
        in_tables.extend(crate::outcome::table_rows(
            &r.rows,
            r.trials.iter().flat_map(|(_, _, q)| q),
        ));
        rows.extend(r.rows);
        trials_qc.extend(r.trials);
    }
    let (mut tables, _) = study_tables(&in_tables, p)?;
    let qc = crate::outcome::qc_counts_of(trials_qc.iter().map(|(e, l, q)| (*e, *l, q.as_slice())));
    analysis::qc::annotate(&mut tables, &qc);
    analysis::sensitivity::annotate(&mut tables, &rows);
    let files = report::render_tables(&tables, &study_models(&in_tables, p), &rows, p)?;
    out.publish(&files, &Scope::Under(vec!["tables".into()]))?;
    Ok(Restated {
        tables,
        sessions: folders.len(),
        tables_only: true,
        failures: Vec::new(),
    })
}

/// `spinelab process SESSION`: one session's files and its provenance.
pub fn run_session(dir: &Path, p: &Pipeline, opts: &RunOptions) -> Result<SessionResult, RunError> {
    let out = OutDir::open(&opts.out, Hold::Shared, opts.force)?;
    let planner = Planner::new(&p.emg, &p.markers);
    let s = analyse(plan::plan_session(dir, p), p, &planner, opts.signals)?;
    strict(&s.warnings, opts)?;
    let base = opts.base.clone().unwrap_or_else(|| {
        dir.parent()
            .map_or_else(|| dir.to_path_buf(), Path::to_path_buf)
    });
    let folder = report::session::folder(&s);
    out.publish(
        &report::render_session(&s, p, &base)?,
        &Scope::Under(vec![folder]),
    )?;
    Ok(s)
}

/// A summary of the failures of a run, or `None`: one line per distinct
/// reason (the failing file's own name left out), with the trials it hit, so
/// that 48 trials failing alike give one line, not 48.
pub fn failure_summary(failures: &[Failure]) -> Option<String> {
    if failures.is_empty() {
        return None;
    }
    // (reason, who, the first failure's full text)
    let mut groups: Vec<(String, Vec<String>, String)> = Vec::new();
    for f in failures {
        let who = if f.trial.is_empty() {
            format!("session {}", f.session)
        } else {
            format!("{} / {}", f.session, f.trial)
        };
        // a stage error groups by its reason alone (the file differs per trial)
        let reason = match &*f.error {
            Cause::Stage { source, .. } if !f.trial.is_empty() => source.to_string(),
            _ => f.full(),
        };
        match groups.iter_mut().find(|(r, _, _)| *r == reason) {
            Some((_, list, _)) => list.push(who),
            None => groups.push((reason, vec![who], f.full())),
        }
    }
    let mut s = crate::format::count(failures.len(), "failure:", "failures:");
    for (reason, who, full) in &groups {
        if who.len() == 1 {
            s.push_str(&format!("\n  {}: {full}", who[0]));
            continue;
        }
        let shown: Vec<&str> = who.iter().take(3).map(String::as_str).collect();
        let more = if who.len() > 3 { ", ..." } else { "" };
        s.push_str(&format!(
            "\n  {} ({}{more}): {reason}",
            crate::format::count(who.len(), "failure", "failures"),
            shown.join(", ")
        ));
    }
    Some(s)
}

/// `spinelab synth DIR`: write a synthetic study; `DIR` must be new or empty
/// unless `force`.
pub fn synth(dir: &Path, files: &[(PathBuf, Vec<u8>)], force: bool) -> Result<(), RunError> {
    files::check_target_dir(dir, force)?;
    write_study(dir, files)
}

/// A synthetic study written into `dir` (checked by the caller) as its
/// outputs: the files of an earlier synthetic study there that this one
/// does not write (a subject fewer) are removed, any other file is left.
fn write_study(dir: &Path, files: &[(PathBuf, Vec<u8>)]) -> Result<(), RunError> {
    let files: Vec<OutputFile> = files
        .iter()
        .map(|(p, b)| OutputFile::new(p.clone(), b.clone()))
        .collect();
    OutDir::open(dir, Hold::Alone, true)?.publish(&files, &Scope::All)
}

/// `spinelab demo`: synthesise a study into `dir/study`, run it into `dir/out`;
/// `dir` must be new or empty unless `force`.
pub fn demo(
    dir: &Path,
    opts: &crate::synth::SynthOptions,
    progress: &dyn Progress,
    force: bool,
) -> Result<(StudyResult, PathBuf), RunError> {
    files::check_target_dir(dir, force)?;
    let study = dir.join("study");
    let out = dir.join("out");
    let s = crate::synth::synthesize(opts);
    write_study(&study, &s.files)?;
    let p = Pipeline::default();
    let run = RunOptions {
        out: out.clone(),
        signals: false,
        base: Some(study.clone()),
        strict: false,
        force,
    };
    let r = run_study(&study, &p, &run, progress)?;
    Ok((r, out))
}
