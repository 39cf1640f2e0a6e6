//! The runner: the only place that reads input folders and writes outputs.
//!
//! ```text
//! <out>/provenance.json               version, resolved pipeline, input sha256s, MVC audit, QC counts
//! <out>/sessions/<subject>/trials.csv long metrics
//! <out>/sessions/<subject>/mvc.csv    MVC reference per muscle with its source
//! <out>/sessions/<subject>/qc.csv     gaps filled, flags, warnings
//! <out>/sessions/<subject>/curves/<trial>.csv   101-point curves per cycle
//! <out>/sessions/<subject>/signals/<trial>.csv  full-rate signals (--signals)
//! <out>/tables/*.csv, *.md, metrics.parquet
//! <out>/figures/*.svg
//! <out>/METHODS.md
//! ```
//! Every file is written to a temporary name and renamed into place; the files of
//! a session are written only once the whole session has been computed, so a
//! failure leaves no half-written table. Sessions and trials run in parallel;
//! results are collected in a fixed order, so outputs are byte-identical across
//! runs and thread counts (no timestamps, no absolute paths).

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Deserialize;
use sha2::{Digest, Sha256};

use super::config::Pipeline;
use super::error::ConfigError;
use super::trial::{Designs, QcRow, TrialCurves, TrialError, emg_envelopes, process_trial};
use crate::emg::{self, EmgDesign, EmgError};
use crate::ingest::{self, IngestError, session::load_session};
use crate::model::{Session, Subject, TrialKind, TrialMeta};
use crate::report;
use crate::report::format::{field, num};
use crate::signal::butterworth::{Band, butter};
use crate::stats::metrics::{self, MetricRow, MetricsError};
use crate::stats::{aggregate, table};

/// Why a run could not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A configuration file.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An input file.
    #[error(transparent)]
    Ingest(#[from] IngestError),
    /// The EMG of an MVC trial.
    #[error("{}: {source}", file.display())]
    Emg {
        /// The file.
        file: PathBuf,
        /// Why.
        source: EmgError,
    },
    /// A marker low-pass that cannot be designed at a file's rate.
    #[error("{}: `markers.lowpass_hz` at {rate_hz} Hz: {source}", file.display())]
    MarkerFilter {
        /// The file.
        file: PathBuf,
        /// The marker rate.
        rate_hz: f64,
        /// Why.
        source: crate::signal::butterworth::DesignError,
    },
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
        !matches!(self, RunError::Io { .. })
    }
}

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Also write full-rate signals.
    pub signals: bool,
    /// Show progress on stderr (a bar when it is a terminal, lines otherwise).
    pub progress: bool,
    /// Base folder that input paths in the provenance are made relative to.
    pub base: Option<PathBuf>,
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

/// A trial that failed, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Failure {
    /// Session (subject id or folder).
    pub session: String,
    /// Trial id, empty when the whole session failed.
    pub trial: String,
    /// The error, one line.
    pub error: String,
}

/// A processed session, before anything is written.
#[derive(Debug, Clone)]
pub struct SessionOutput {
    /// The subject.
    pub subject: Subject,
    /// Long metrics of the successful trials.
    pub metrics: Vec<MetricRow>,
    /// MVC audit.
    pub mvc: Vec<MvcAudit>,
    /// QC rows.
    pub qc: Vec<QcRow>,
    /// Curves per successful trial.
    pub curves: Vec<(TrialMeta, TrialCurves)>,
    /// Full-rate signals per trial (when asked).
    pub signals: Vec<(String, Vec<String>, Vec<Vec<f64>>)>,
    /// Failed trials.
    pub failures: Vec<Failure>,
    /// Input files (relative to the session folder) with their sha256.
    pub inputs: Vec<(PathBuf, String)>,
}

fn sha256_file(path: &Path) -> Result<String, IngestError> {
    // streamed through a small buffer: no fresh file-sized allocation
    let io = |e| IngestError::file(path, ingest::ErrorKind::Io(e));
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = match std::io::Read::read(&mut file, &mut buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => r.map_err(io)?,
        };
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Read and process one session folder (nothing is written).
pub fn process_session(
    dir: &Path,
    p: &Pipeline,
    opts: &RunOptions,
) -> Result<SessionOutput, RunError> {
    let session = load_session(dir, p)?;
    let sid = session.subject.id.clone();
    // the files are hashed in parallel (in the listed order)
    let files: Vec<PathBuf> = std::iter::once(PathBuf::from("session.toml"))
        .chain(
            session
                .mvc
                .iter()
                .chain(&session.trials)
                .map(|t| t.file.clone()),
        )
        .collect();
    let mut inputs = files
        .into_par_iter()
        .map(|f| sha256_file(&dir.join(&f)).map(|h| (f, h)))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?; // the first failure in order
    let mut designs: BTreeMap<u64, EmgDesign> = BTreeMap::new();
    let (refs, audit) = mvc_references(&session, p, &mut designs)?;
    let zero = static_reference(&session, p)?;
    if let Some(file) = &session.static_trial {
        inputs.push((file.clone(), sha256_file(&dir.join(file))?));
    }
    let results: Vec<(TrialMeta, Result<super::trial::TrialOutput, String>)> = session
        .trials
        .par_iter()
        .map(|meta| {
            let r = run_one(&session, meta, p, &refs, zero.as_ref(), opts.signals);
            (meta.clone(), r)
        })
        .collect();
    let mut out = SessionOutput {
        subject: session.subject.clone(),
        metrics: Vec::new(),
        mvc: audit,
        qc: Vec::new(),
        curves: Vec::new(),
        signals: Vec::new(),
        failures: Vec::new(),
        inputs,
    };
    for (meta, r) in results {
        match r {
            Ok(t) => {
                out.metrics.extend(t.metrics);
                out.qc.extend(t.qc);
                if let Some((names, cols)) = t.signals {
                    out.signals.push((meta.id.clone(), names, cols));
                }
                out.curves.push((meta, t.curves));
            }
            Err(e) => out.failures.push(Failure {
                session: sid.clone(),
                trial: meta.id.clone(),
                error: e,
            }),
        }
    }
    Ok(out)
}

fn rate_key(rate: f64) -> u64 {
    rate.to_bits()
}

/// One trial, its error as a line naming the file.
fn run_one(
    session: &Session,
    meta: &TrialMeta,
    p: &Pipeline,
    refs: &[f64],
    zero: Option<&crate::kinematics::StandingRef>,
    signals: bool,
) -> Result<super::trial::TrialOutput, String> {
    let path = session.dir.join(&meta.file);
    let trial = ingest::read_trial(&session.dir, meta, &p.ingest).map_err(|e| e.to_string())?;
    let emg_rate = trial.emg.as_ref().map_or(0.0, |s| s.rate_hz);
    let marker_rate = trial.markers.as_ref().map_or(0.0, |m| m.rate_hz);
    let emg = EmgDesign::new(&p.emg, emg_rate).map_err(|e| format!("{}: {e}", path.display()))?;
    let markers = butter(
        p.markers.lowpass_order,
        Band::Lowpass(p.markers.lowpass_hz),
        marker_rate,
    )
    .map_err(|e| {
        format!(
            "{}: `markers.lowpass_hz` at {marker_rate} Hz: {e}",
            path.display()
        )
    })?;
    let d = Designs { emg, markers };
    process_trial(&trial, &session.subject, p, &d, refs, zero, signals)
        .map_err(|e: TrialError| format!("{}: {e}", path.display()))
}

/// The standing reference of the session's static trial, if it has one.
fn static_reference(
    session: &Session,
    p: &Pipeline,
) -> Result<Option<crate::kinematics::StandingRef>, RunError> {
    let Some(file) = &session.static_trial else {
        return Ok(None);
    };
    let path = session.dir.join(file);
    let (_, markers) = ingest::read_parts(&path, &p.ingest)?;
    let Some(markers) = markers else {
        return Err(RunError::Ingest(IngestError::file(
            &path,
            ingest::ErrorKind::Other("the static trial has no marker trajectories".into()),
        )));
    };
    let lowpass = butter(
        p.markers.lowpass_order,
        Band::Lowpass(p.markers.lowpass_hz),
        markers.rate_hz,
    )
    .map_err(|source| RunError::MarkerFilter {
        file: path.clone(),
        rate_hz: markers.rate_hz,
        source,
    })?;
    crate::kinematics::static_reference(&markers, p, &lowpass)
        .map(Some)
        .map_err(|e| {
            RunError::Ingest(IngestError::file(
                &path,
                ingest::ErrorKind::Other(format!("static trial: {e}")),
            ))
        })
}

/// One reference per muscle from its MVC trials.
fn mvc_references(
    session: &Session,
    p: &Pipeline,
    designs: &mut BTreeMap<u64, EmgDesign>,
) -> Result<(Vec<f64>, Vec<MvcAudit>), RunError> {
    let sid = &session.subject.id;
    let mut best: Vec<Option<MvcAudit>> = vec![None; p.emg.muscles.len()];
    for meta in &session.mvc {
        let TrialKind::Mvc { muscles } = &meta.kind else {
            continue;
        };
        let path = session.dir.join(&meta.file);
        let trial = ingest::read_trial(&session.dir, meta, &p.ingest)?;
        let Some(signal) = trial.emg else {
            return Err(RunError::Ingest(IngestError::file(
                &path,
                ingest::ErrorKind::Other("the MVC trial has no EMG/analog section".into()),
            )));
        };
        let key = rate_key(signal.rate_hz);
        if let std::collections::btree_map::Entry::Vacant(e) = designs.entry(key) {
            let d = EmgDesign::new(&p.emg, signal.rate_hz).map_err(|source| RunError::Emg {
                file: path.clone(),
                source,
            })?;
            e.insert(d);
        }
        let d = &designs[&key];
        // only the muscles this trial serves
        let mut sub = p.clone();
        sub.emg.muscles = muscles.clone();
        let (e, _) = emg_envelopes(&signal, &sub, d, false).map_err(|source| RunError::Emg {
            file: path.clone(),
            source,
        })?;
        let env = &e.envelope;
        for ((m, ch), pk) in muscles.iter().zip(&env.channels).zip(&e.peaks) {
            let k = p
                .emg
                .muscles
                .iter()
                .position(|x| x == m)
                .expect("muscles were validated");
            let (value, time) = emg::mvc_reference(&ch.data, *pk, env.rate_hz, env.start_s, d);
            if best[k].as_ref().is_none_or(|b| value > b.value_v) {
                best[k] = Some(MvcAudit {
                    muscle: m.clone(),
                    value_v: value,
                    trial: meta.id.clone(),
                    time_s: time,
                });
            }
        }
    }
    let mut refs = Vec::new();
    let mut audit = Vec::new();
    for (k, b) in best.into_iter().enumerate() {
        let m = &p.emg.muscles[k];
        let Some(b) = b else {
            return Err(RunError::Emg {
                file: session.dir.join("session.toml"),
                source: EmgError::NoMvc {
                    session: sid.clone(),
                    muscle: m.clone(),
                },
            });
        };
        if !(b.value_v > 0.0) {
            return Err(RunError::Emg {
                file: session.dir.join(&b.trial),
                source: EmgError::ZeroReference {
                    session: sid.clone(),
                    muscle: m.clone(),
                    trial: b.trial.clone(),
                    value: b.value_v,
                },
            });
        }
        refs.push(b.value_v);
        audit.push(b);
    }
    Ok((refs, audit))
}

/// Write `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    let io = |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        RunError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Render a session's files (relative paths under `sessions/<subject>/`).
pub fn session_files(s: &SessionOutput) -> Vec<(PathBuf, Vec<u8>)> {
    let base = PathBuf::from("sessions").join(&s.subject.id);
    let mut files = vec![(
        base.join("trials.csv"),
        metrics::to_csv(&s.metrics).into_bytes(),
    )];
    let mut mvc = String::from("muscle,value_v,trial,time_s\n");
    for a in &s.mvc {
        mvc.push_str(&format!(
            "{},{},{},{}\n",
            field(&a.muscle),
            num(a.value_v),
            field(&a.trial),
            num(a.time_s)
        ));
    }
    files.push((base.join("mvc.csv"), mvc.into_bytes()));
    let mut qc = String::from("trial,item,name,value,flag,note\n");
    for r in &s.qc {
        qc.push_str(&format!(
            "{},{},{},{},{},{}\n",
            field(&r.trial),
            r.item,
            field(&r.name),
            num(r.value),
            r.flag,
            field(&r.note)
        ));
    }
    for f in &s.failures {
        qc.push_str(&format!(
            "{},failed,,NaN,true,{}\n",
            field(&f.trial),
            field(&f.error_relative())
        ));
    }
    files.push((base.join("qc.csv"), qc.into_bytes()));
    for (meta, c) in &s.curves {
        let mut text = format!("cycle,pct,{}\n", c.variables.join(","));
        let ncycles = c.values.first().map_or(0, Vec::len);
        for cyc in 0..ncycles {
            let points = c.values[0][cyc].len();
            for k in 0..points {
                let pct = 100.0 * k as f64 / (points - 1) as f64;
                text.push_str(&format!("{},{}", cyc + 1, num(pct)));
                for v in &c.values {
                    text.push(',');
                    text.push_str(&num(v[cyc][k]));
                }
                text.push('\n');
            }
        }
        files.push((
            base.join("curves").join(format!("{}.csv", meta.id)),
            text.into_bytes(),
        ));
    }
    for (id, names, cols) in &s.signals {
        let mut text = names.join(",");
        text.push('\n');
        let n = cols.first().map_or(0, Vec::len);
        for f in 0..n {
            let row: Vec<String> = cols.iter().map(|c| num(c[f])).collect();
            text.push_str(&row.join(","));
            text.push('\n');
        }
        files.push((
            base.join("signals").join(format!("{id}.csv")),
            text.into_bytes(),
        ));
    }
    files
}

impl Failure {
    /// The error text with absolute paths shortened to file names (tables and
    /// QC files carry no absolute paths).
    pub fn error_relative(&self) -> String {
        self.error
            .split(' ')
            .map(|w| {
                if w.starts_with('/') && w.contains(':') {
                    let (path, rest) = w.split_once(':').unwrap_or((w, ""));
                    let name = Path::new(path)
                        .file_name()
                        .map_or_else(|| path.to_string(), |n| n.to_string_lossy().into_owned());
                    format!("{name}:{rest}")
                } else {
                    w.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// `study.toml`.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Study name.
    #[serde(default)]
    pub name: Option<String>,
    /// Default pipeline file, relative to the study folder.
    #[serde(default)]
    pub pipeline: Option<PathBuf>,
}

/// Read `study.toml` if present.
pub fn load_study(dir: &Path) -> Result<StudyFile, ConfigError> {
    let path = dir.join("study.toml");
    if !path.is_file() {
        return Ok(StudyFile::default());
    }
    let text = std::fs::read_to_string(&path).map_err(|source| ConfigError::Io {
        path: path.clone(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| ConfigError::from_toml(&path, &text, &e))
}

/// Session folders of a study: subfolders with a `session.toml`, sorted.
pub fn session_dirs(study: &Path) -> Result<Vec<PathBuf>, RunError> {
    let entries =
        std::fs::read_dir(study).map_err(|e| IngestError::file(study, ingest::ErrorKind::Io(e)))?;
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.join("session.toml").is_file())
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(RunError::NoSessions(study.to_path_buf()));
    }
    Ok(dirs)
}

/// What a study run produced.
#[derive(Debug)]
pub struct StudyOutput {
    /// Processed sessions.
    pub sessions: Vec<SessionOutput>,
    /// Sessions or trials that failed.
    pub failures: Vec<Failure>,
    /// The statistics tables.
    pub tables: Vec<table::StatsTable>,
}

/// A progress reporter: an indicatif bar on a terminal, plain lines otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
}

impl Progress {
    fn new(total: usize, enabled: bool) -> Progress {
        if !enabled {
            return Progress {
                bar: None,
                plain: false,
            };
        }
        if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} sessions {msg}",
                )
                .expect("valid template"),
            );
            Progress {
                bar: Some(bar),
                plain: false,
            }
        } else {
            Progress {
                bar: None,
                plain: true,
            }
        }
    }

    fn done(&self, name: &str, detail: &str) {
        if let Some(b) = &self.bar {
            b.set_message(name.to_string());
            b.inc(1);
        } else if self.plain {
            eprintln!("spinelab: {name}: {detail}");
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Process every session of a study and write everything; failures of single
/// sessions or trials are collected, the rest is written.
pub fn run_study(study: &Path, p: &Pipeline, opts: &RunOptions) -> Result<StudyOutput, RunError> {
    let dirs = session_dirs(study)?;
    let progress = Progress::new(dirs.len(), opts.progress);
    let results: Vec<(PathBuf, Result<SessionOutput, RunError>)> = dirs
        .par_iter()
        .map(|d| {
            let r = process_session(d, p, opts);
            let name = d
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            match &r {
                Ok(s) => progress.done(
                    &name,
                    &format!("{} trials, {} failed", s.curves.len(), s.failures.len()),
                ),
                Err(e) => progress.done(&name, &format!("failed: {e}")),
            }
            (d.clone(), r)
        })
        .collect();
    progress.finish();
    let mut sessions = Vec::new();
    let mut failures = Vec::new();
    for (d, r) in results {
        match r {
            Ok(s) => {
                failures.extend(s.failures.iter().cloned());
                sessions.push(s);
            }
            Err(e) => failures.push(Failure {
                session: d
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                trial: String::new(),
                error: e.to_string(),
            }),
        }
    }
    // duplicate subject ids across folders would mix their data
    let mut ids: Vec<&str> = sessions.iter().map(|s| s.subject.id.as_str()).collect();
    ids.sort();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(RunError::Config(ConfigError::invalid(
            study,
            "subject",
            format!("subject id `{}` is used by two session folders", w[0]),
        )));
    }
    for s in &sessions {
        for (path, bytes) in session_files(s) {
            write_atomic(&opts.out.join(path), &bytes)?;
        }
    }
    let all: Vec<MetricRow> = sessions
        .iter()
        .flat_map(|s| s.metrics.iter().cloned())
        .collect();
    let tables = write_tables(&opts.out, &all, p)?;
    let figures = report::figures::study_figures(&sessions, p);
    for (name, svg) in &figures {
        write_atomic(&opts.out.join("figures").join(name), svg.as_bytes())?;
    }
    write_atomic(
        &opts.out.join("METHODS.md"),
        report::methods::methods(p, &sessions, &failures).as_bytes(),
    )?;
    let base = opts.base.clone().unwrap_or_else(|| study.to_path_buf());
    let prov = report::provenance::provenance(p, &sessions, &failures, study, &base);
    write_atomic(&opts.out.join("provenance.json"), prov.as_bytes())?;
    Ok(StudyOutput {
        sessions,
        failures,
        tables,
    })
}

/// Build the tables from the long metrics and write `tables/`.
pub fn write_tables(
    out: &Path,
    rows: &[MetricRow],
    p: &Pipeline,
) -> Result<Vec<table::StatsTable>, RunError> {
    let means = aggregate::subject_means(rows);
    let tables = table::build_tables(&means, &p.stats);
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for t in &tables {
        files.push((
            out.join("tables").join(format!("{}.csv", t.name)),
            report::tables::to_csv(t).into_bytes(),
        ));
        files.push((
            out.join("tables").join(format!("{}.md", t.name)),
            report::tables::to_markdown(t, p.stats.alpha, p.stats.ci_level).into_bytes(),
        ));
    }
    #[cfg(feature = "tables")]
    {
        let parquet = metrics_parquet(rows).map_err(|e| RunError::Io {
            path: out.join("tables/metrics.parquet"),
            source: std::io::Error::other(e.to_string()),
        })?;
        files.push((out.join("tables").join("metrics.parquet"), parquet));
    }
    for (path, bytes) in files {
        write_atomic(&path, &bytes)?;
    }
    Ok(tables)
}

#[cfg(feature = "tables")]
fn metrics_parquet(rows: &[MetricRow]) -> polars::prelude::PolarsResult<Vec<u8>> {
    use polars::prelude::*;
    let mut df = aggregate::metrics_frame(rows)?;
    let mut buf = Vec::new();
    ParquetWriter::new(&mut buf).finish(&mut df)?;
    Ok(buf)
}

/// `spinelab stats OUT`: regenerate `OUT/tables/` from `OUT/sessions/*/trials.csv`.
pub fn stats_from_out(out: &Path, p: &Pipeline) -> Result<Vec<table::StatsTable>, RunError> {
    let dir = out.join("sessions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| IngestError::file(&dir, ingest::ErrorKind::Io(e)))?
        .filter_map(Result::ok)
        .map(|e| e.path().join("trials.csv"))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(RunError::NoSessions(dir));
    }
    let mut rows = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f)
            .map_err(|e| IngestError::file(f, ingest::ErrorKind::Io(e)))?;
        rows.extend(metrics::parse_csv(&text, f)?);
    }
    write_tables(out, &rows, p)
}

/// `spinelab process SESSION`: one session's files and its provenance.
pub fn run_session(dir: &Path, p: &Pipeline, opts: &RunOptions) -> Result<SessionOutput, RunError> {
    let s = process_session(dir, p, opts)?;
    for (path, bytes) in session_files(&s) {
        write_atomic(&opts.out.join(path), &bytes)?;
    }
    let base = opts.base.clone().unwrap_or_else(|| {
        dir.parent()
            .map_or_else(|| dir.to_path_buf(), Path::to_path_buf)
    });
    let sessions = vec![s];
    let prov = report::provenance::provenance(p, &sessions, &sessions[0].failures, dir, &base);
    write_atomic(
        &opts
            .out
            .join("sessions")
            .join(&sessions[0].subject.id)
            .join("provenance.json"),
        prov.as_bytes(),
    )?;
    Ok(sessions.into_iter().next().expect("one session"))
}

/// Write generated files under `dir` (for `spinelab synth`).
pub fn write_files(dir: &Path, files: &[(PathBuf, Vec<u8>)]) -> Result<(), RunError> {
    for (path, bytes) in files {
        write_atomic(&dir.join(path), bytes)?;
    }
    Ok(())
}

/// The pipeline of a run: the given file, else the study's `study.toml`
/// `pipeline`, else the default (`pipelines/lumbar-exo.toml`'s values).
pub fn resolve_pipeline(given: Option<&Path>, study: Option<&Path>) -> Result<Pipeline, RunError> {
    if let Some(path) = given {
        return Ok(Pipeline::from_file(path)?);
    }
    if let Some(dir) = study {
        let s = load_study(dir)?;
        if let Some(p) = s.pipeline {
            return Ok(Pipeline::from_file(&dir.join(p))?);
        }
    }
    Ok(Pipeline::default())
}

/// A summary line of the failures of a run, or `None`.
pub fn failure_summary(failures: &[Failure]) -> Option<String> {
    if failures.is_empty() {
        return None;
    }
    let mut s = format!("{} failure(s):", failures.len());
    for f in failures {
        if f.trial.is_empty() {
            s.push_str(&format!("\n  session {}: {}", f.session, f.error));
        } else {
            s.push_str(&format!("\n  {} / {}: {}", f.session, f.trial, f.error));
        }
    }
    Some(s)
}

/// `spinelab demo`: synthesise a study into `dir/study`, run it into `dir/out`.
pub fn demo(
    dir: &Path,
    opts: &crate::synth::SynthOptions,
    progress: bool,
) -> Result<(StudyOutput, PathBuf), RunError> {
    let study = dir.join("study");
    let out = dir.join("out");
    let s = crate::synth::synthesize(opts);
    write_files(&study, &s.files)?;
    let p = Pipeline::default();
    let run = RunOptions {
        out: out.clone(),
        signals: false,
        progress,
        base: Some(study.clone()),
    };
    let r = run_study(&study, &p, &run)?;
    Ok((r, out))
}
