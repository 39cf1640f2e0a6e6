//! Reports: pure functions from results to bytes (as hyperfine's exporters):
//! the per-session CSVs, the statistics tables, the figures, the methods text
//! and the provenance. Nothing here touches the file system; `run` writes the
//! [`OutputFile`]s this module returns, each to its path under the output
//! folder.

pub mod figures;
pub mod methods;
pub mod models;
pub mod provenance;
pub mod session;
pub mod spm;
pub mod tables;

use std::path::{Path, PathBuf};

use crate::outcome::{SessionResult, StudyResult};
use crate::pipeline::Pipeline;
use crate::stats::frames::FrameError;
use crate::stats::metrics::MetricRow;
use crate::stats::table::StatsTable;

/// One file of the outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputFile {
    /// Relative to the output folder.
    pub path: PathBuf,
    /// Its content.
    pub bytes: Vec<u8>,
}

impl OutputFile {
    /// A file at `path` (relative to the output folder).
    pub fn new(path: impl Into<PathBuf>, bytes: impl Into<Vec<u8>>) -> OutputFile {
        OutputFile {
            path: path.into(),
            bytes: bytes.into(),
        }
    }
}

/// A report that cannot be rendered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// The polars tables layer failed.
    #[error(transparent)]
    Frames(#[from] FrameError),
}

/// Every output of a study run: each session's files (with its own
/// provenance) and the
/// study's summary ([`render_summary`]). Input paths are made relative to
/// `base`.
pub fn render_study(
    r: &StudyResult,
    rows: &[MetricRow],
    p: &Pipeline,
    base: &Path,
) -> Result<Vec<OutputFile>, ReportError> {
    use rayon::prelude::*;
    // each session's files and the summary are independent: rendered side by
    // side, collected in the sessions' order
    let (sessions, summary) = rayon::join(
        || {
            r.sessions
                .par_iter()
                .map(|s| render_session(s, p, base))
                .collect::<Result<Vec<_>, _>>()
        },
        || render_summary(r, rows, p, base),
    );
    let mut files: Vec<OutputFile> = sessions?.into_iter().flatten().collect();
    files.extend(summary?);
    Ok(files)
}

/// The study's own outputs, from its sessions' results: the tables, the
/// figures, METHODS.md and provenance.json (what `spinelab stats` rewrites).
pub fn render_summary(
    r: &StudyResult,
    rows: &[MetricRow],
    p: &Pipeline,
    base: &Path,
) -> Result<Vec<OutputFile>, ReportError> {
    let mut files = render_tables(&r.tables, &r.models, rows, p)?;
    if p.spm.enabled {
        let dir = Path::new("tables");
        let t = &r.curve_tests;
        files.push(OutputFile::new(
            dir.join("spm.csv"),
            spm::spm_csv(t, &p.spm),
        ));
        files.push(OutputFile::new(
            dir.join("spm_curves.csv"),
            spm::curves_csv(t),
        ));
        files.push(OutputFile::new(
            dir.join("spm_clusters.md"),
            spm::clusters_md(t, &p.spm, p.stats.ci_level),
        ));
    }
    for (name, svg) in figures::study_figures(&r.sessions, &r.curve_tests, p) {
        files.push(OutputFile::new(Path::new("figures").join(name), svg));
    }
    files.push(OutputFile::new(
        "METHODS.md",
        methods::methods(p, &r.sessions, &r.failures),
    ));
    files.push(OutputFile::new(
        "provenance.json",
        provenance::provenance(p, &r.sessions, &r.failures, &r.warnings, &r.qc, base),
    ));
    Ok(files)
}

/// `tables/`: each table as CSV and Markdown, the models of the design
/// (`models.csv`, `models.md`), and the long metrics as Parquet (with the
/// `tables` feature).
pub fn render_tables(
    tables: &[StatsTable],
    models: &[crate::stats::models::ModelRow],
    rows: &[MetricRow],
    p: &Pipeline,
) -> Result<Vec<OutputFile>, ReportError> {
    let dir = Path::new("tables");
    let mut files = Vec::new();
    for t in tables {
        files.push(OutputFile::new(
            dir.join(format!("{}.csv", t.name)),
            tables::to_csv(t)?,
        ));
        files.push(OutputFile::new(
            dir.join(format!("{}.md", t.name)),
            tables::to_markdown(t, &p.stats),
        ));
    }
    files.push(OutputFile::new(
        dir.join("models.csv"),
        models::models_csv(models),
    ));
    files.push(OutputFile::new(
        dir.join("models.md"),
        models::models_md(models, p.stats.ci_level, p.stats.lmm),
    ));
    #[cfg(feature = "tables")]
    files.push(OutputFile::new(
        dir.join("metrics.parquet"),
        crate::stats::frames::metrics_parquet(rows)?,
    ));
    #[cfg(not(feature = "tables"))]
    let _ = rows;
    Ok(files)
}

/// One session's files and its provenance beside them (`spinelab process`
/// writes these; `spinelab run` writes them for every session). With the
/// `tables` feature the session's long metrics are also written as
/// `metrics.parquet`, so that `sessions/*/metrics.parquet` is the cohort as
/// one dataset partitioned by session (the same rows as
/// `tables/metrics.parquet`, whichever way the sessions were processed).
pub fn render_session(
    s: &SessionResult,
    p: &Pipeline,
    base: &Path,
) -> Result<Vec<OutputFile>, ReportError> {
    let mut files = session::files(s);
    #[cfg(feature = "tables")]
    files.push(OutputFile::new(
        session::folder(s).join("metrics.parquet"),
        crate::stats::frames::metrics_parquet(&s.metrics().cloned().collect::<Vec<_>>())?,
    ));
    let sessions = std::slice::from_ref(s);
    let qc = crate::outcome::qc_counts(sessions);
    files.push(OutputFile::new(
        session::folder(s).join("provenance.json"),
        provenance::provenance(p, sessions, &s.failures, &s.warnings, &qc, base),
    ));
    Ok(files)
}
