//! What `spinelab stats` reads back from a run's `sessions/` folder: the long
//! metrics (`trials.csv`) and the QC rows (`qc.csv`) of every session, so that
//! its tables carry the same QC notes as the run's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::RunError;
use crate::ingest::{ErrorKind, IngestError};
use crate::outcome::{QcItem, QcRow};
use crate::stats::metrics::{self, MetricRow, split_csv};

/// The metrics and the per-trial QC of one session folder.
#[derive(Debug, Default)]
pub struct ReadBack {
    /// Rows of `trials.csv`.
    pub rows: Vec<MetricRow>,
    /// (exo, load, QC rows) per processed trial.
    pub trials: Vec<(bool, f64, Vec<QcRow>)>,
}

fn read_text(path: &Path) -> Result<String, RunError> {
    std::fs::read_to_string(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)).into())
}

/// The QC rows of a `qc.csv` (the `failed` rows of failed trials left out).
pub fn parse_qc(text: &str, path: &Path) -> Result<Vec<QcRow>, RunError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let bad = |what: String| IngestError::at_line(path, i + 1, ErrorKind::Other(what));
        let c = split_csv(line);
        if c.len() != 6 {
            return Err(bad(format!("expected 6 fields, found {}", c.len())).into());
        }
        let item =
            QcItem::from_name(&c[1]).ok_or_else(|| bad(format!("unknown QC item `{}`", c[1])))?;
        if item == QcItem::Failed {
            continue;
        }
        out.push(QcRow {
            trial: c[0].clone(),
            item,
            name: c[2].clone(),
            value: c[3].parse().unwrap_or(f64::NAN),
            flag: c[4] == "true",
            note: c[5].clone(),
        });
    }
    Ok(out)
}

/// Read `sessions/<id>/trials.csv` and `qc.csv` of a session folder.
pub fn session(dir: &Path) -> Result<ReadBack, RunError> {
    let trials_csv = dir.join("trials.csv");
    let rows = metrics::parse_csv(&read_text(&trials_csv)?, &trials_csv)?;
    let qc_csv = dir.join("qc.csv");
    let qc = if qc_csv.is_file() {
        parse_qc(&read_text(&qc_csv)?, &qc_csv)?
    } else {
        Vec::new()
    };
    let mut conditions: Vec<(String, bool, f64)> = Vec::new();
    for r in &rows {
        if !conditions.iter().any(|(t, _, _)| *t == r.trial) {
            conditions.push((r.trial.clone(), r.exo, r.load_kg));
        }
    }
    let mut by_trial: BTreeMap<&str, Vec<QcRow>> = BTreeMap::new();
    for q in &qc {
        by_trial
            .entry(q.trial.as_str())
            .or_default()
            .push(q.clone());
    }
    let trials = conditions
        .iter()
        .map(|(t, exo, load)| (*exo, *load, by_trial.remove(t.as_str()).unwrap_or_default()))
        .collect();
    Ok(ReadBack { rows, trials })
}

/// The session folders of `out/sessions/` that hold a `trials.csv`, sorted.
pub fn session_folders(out: &Path) -> Result<Vec<PathBuf>, RunError> {
    let dir = out.join("sessions");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| IngestError::file(&dir, ErrorKind::Io(e)))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.join("trials.csv").is_file())
        .collect();
    found.sort();
    if found.is_empty() {
        return Err(RunError::NoSessions(dir));
    }
    Ok(found)
}
