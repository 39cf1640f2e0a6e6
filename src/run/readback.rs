//! What `spinelab stats` reads back from a run's `sessions/` folder: per
//! session its provenance, long metrics (`trials.csv`), QC rows (`qc.csv`),
//! MVC audit and curves, so that the tables, figures, METHODS.md and
//! provenance it renders are those `spinelab run` renders for the same
//! sessions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use std::sync::Arc;

use super::RunError;
use crate::ingest::{ErrorKind, IngestError};
use crate::model::{Subject, TrialKind, TrialMeta, Variable};
use crate::outcome::{
    Cause, Failure, Input, MvcAudit, QcItem, QcRow, SessionResult, TrialCurves, TrialResult,
    Warning,
};
use crate::pipeline::Pipeline;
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
            value: c[3]
                .parse()
                .map_err(|_| bad(format!("value `{}` is not a number", c[3])))?,
            flag: c[4] == "true",
            note: c[5].clone(),
        });
    }
    Ok(out)
}

/// Read `sessions/<id>/trials.csv` and `qc.csv` of a session folder.
pub fn session(dir: &Path) -> Result<ReadBack, RunError> {
    let (rows, qc) = metrics_and_qc(dir)?;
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

/// The rows of a session folder's `trials.csv` and `qc.csv` (none without one).
fn metrics_and_qc(dir: &Path) -> Result<(Vec<MetricRow>, Vec<QcRow>), RunError> {
    let trials_csv = dir.join("trials.csv");
    let rows = metrics::parse_csv(&read_text(&trials_csv)?, &trials_csv)?;
    let qc_csv = dir.join("qc.csv");
    let qc = if qc_csv.is_file() {
        parse_qc(&read_text(&qc_csv)?, &qc_csv)?
    } else {
        Vec::new()
    };
    Ok((rows, qc))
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

/// A processed session rebuilt from its folder of a run's outputs: its own
/// `provenance.json` (subject, inputs, failures, warnings, the pipeline it
/// was processed with), `trials.csv`, `qc.csv`, `mvc.csv` and `curves/`.
/// Numbers read back exactly (every CSV number is written shortest
/// round-trip), so tables, figures, METHODS.md and provenance rendered from
/// it are the bytes the run rendered.
pub fn session_result(dir: &Path) -> Result<(SessionResult, serde_json::Value), RunError> {
    let prov_path = dir.join("provenance.json");
    let doc: serde_json::Value = serde_json::from_str(&read_text(&prov_path)?).map_err(|e| {
        IngestError::file(
            &prov_path,
            ErrorKind::Other(format!("not a spinelab provenance: {e}")),
        )
    })?;
    let bad = |what: &str| IngestError::file(&prov_path, ErrorKind::Other(format!("no {what}")));
    let s = &doc["subjects"][0];
    let subject = Subject {
        id: s["subject"]
            .as_str()
            .ok_or_else(|| bad("subject"))?
            .to_string(),
        mass_kg: s["mass_kg"].as_f64().ok_or_else(|| bad("mass_kg"))?,
        height_m: s["height_m"].as_f64().ok_or_else(|| bad("height_m"))?,
    };
    let (rows, qc) = metrics_and_qc(dir)?;
    let mvc_csv = dir.join("mvc.csv");
    let mvc = parse_mvc(&read_text(&mvc_csv)?, &mvc_csv)?;
    let trials = trials_of(dir, &subject.id, rows, &qc)?;
    let text = |v: &serde_json::Value| v.as_str().unwrap_or_default().to_string();
    let inputs = doc["inputs"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|i| Input {
            file: PathBuf::from(text(&i["file"])),
            sha256: text(&i["sha256"]),
        })
        .collect();
    let failures = doc["failures"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|f| Failure {
            session: text(&f["session"]),
            trial: text(&f["trial"]),
            folder: PathBuf::new(),
            error: Arc::new(Cause::Recorded(text(&f["error"]))),
        })
        .collect();
    let warnings = doc["warnings"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|w| Warning::Recorded(text(w)))
        .collect();
    let recording = match s.get("recording") {
        Some(v) => serde_json::from_value(v.clone())
            .map_err(|e| bad(&format!("readable recording ({e})")))?,
        None => crate::model::Recording::default(),
    };
    let result = SessionResult {
        recording,
        subject,
        folder: PathBuf::new(),
        trials,
        mvc,
        failures,
        inputs,
        warnings,
    };
    Ok((result, doc["pipeline"].clone()))
}

/// The trials of a session, in the order of `trials.csv`, each with its QC
/// rows and curves.
fn trials_of(
    dir: &Path,
    subject: &str,
    rows: Vec<MetricRow>,
    qc: &[QcRow],
) -> Result<Vec<TrialResult>, RunError> {
    let mut trials: Vec<TrialResult> = Vec::new();
    for r in rows {
        if trials.last().is_none_or(|t| t.meta.id != r.trial) {
            let curves_csv = dir.join("curves").join(format!("{}.csv", r.trial));
            let curves = parse_curves(&read_text(&curves_csv)?, &curves_csv)?;
            trials.push(TrialResult {
                meta: TrialMeta {
                    subject: subject.to_string(),
                    id: r.trial.clone(),
                    file: PathBuf::from(&r.trial),
                    kind: TrialKind::Task,
                    exo: r.exo,
                    load_kg: r.load_kg,
                    repetition: r.repetition,
                    emg: None,
                    window_s: None,
                },
                metrics: Vec::new(),
                qc: qc.iter().filter(|q| q.trial == r.trial).cloned().collect(),
                curves,
                signals: None,
            });
        }
        trials.last_mut().expect("pushed above").metrics.push(r);
    }
    Ok(trials)
}

/// `mvc.csv`: muscle, value_v, trial, time_s.
fn parse_mvc(text: &str, path: &Path) -> Result<Vec<MvcAudit>, RunError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let c = split_csv(line);
        let bad = || {
            IngestError::at_line(
                path,
                i + 1,
                ErrorKind::Other("expected muscle,value_v,trial,time_s".into()),
            )
        };
        if c.len() != 4 {
            return Err(bad().into());
        }
        let num = |s: &str| s.parse::<f64>().map_err(|_| bad());
        out.push(MvcAudit {
            muscle: c[0].clone(),
            value_v: num(&c[1])?,
            trial: c[2].clone(),
            time_s: num(&c[3])?,
        });
    }
    Ok(out)
}

/// `curves/<trial>.csv`: cycle, pct, then one column per variable.
fn parse_curves(text: &str, path: &Path) -> Result<TrialCurves, RunError> {
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| split_csv(l)).unwrap_or_default();
    let bad = |line: usize, what: String| IngestError::at_line(path, line, ErrorKind::Other(what));
    let variables = header
        .iter()
        .skip(2)
        .map(|h| h.parse::<Variable>().map_err(|e| bad(1, e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let mut values: Vec<Vec<Vec<f64>>> = vec![Vec::new(); variables.len()];
    for (i, line) in lines {
        let c = split_csv(line);
        if c.len() != variables.len() + 2 {
            return Err(bad(
                i + 1,
                format!("expected {} fields, found {}", variables.len() + 2, c.len()),
            )
            .into());
        }
        let cycle: usize = c[0]
            .parse()
            .map_err(|_| bad(i + 1, format!("cycle `{}`", c[0])))?;
        for (k, v) in c[2..].iter().enumerate() {
            let v: f64 = v
                .parse()
                .map_err(|_| bad(i + 1, format!("`{v}` is not a number")))?;
            if values[k].len() < cycle {
                values[k].resize(cycle, Vec::new());
            }
            values[k][cycle - 1].push(v);
        }
    }
    Ok(TrialCurves { variables, values })
}

/// The pipeline a run's outputs were made with: the one in `OUT/provenance.json`,
/// else in the first session's (a folder `process` wrote into), else the
/// default.
pub fn recorded_pipeline(out: &Path) -> Result<Pipeline, RunError> {
    let mut candidates = vec![out.join("provenance.json")];
    if let Ok(folders) = session_folders(out) {
        candidates.extend(folders.into_iter().map(|d| d.join("provenance.json")));
    }
    let Some(path) = candidates.into_iter().find(|p| p.is_file()) else {
        return Ok(Pipeline::default());
    };
    let bad = |what: String| IngestError::file(&path, ErrorKind::Other(what));
    let doc: serde_json::Value = serde_json::from_str(&read_text(&path)?)
        .map_err(|e| bad(format!("not a spinelab provenance: {e}")))?;
    let p: Pipeline = serde_json::from_value(doc["pipeline"].clone())
        .map_err(|e| bad(format!("the recorded pipeline: {e}")))?;
    p.validate(&path)?;
    Ok(p)
}
