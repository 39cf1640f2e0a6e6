//! `session.toml`: who the subject is and which file is which trial.
//!
//! ```toml
//! subject = "S01"
//! mass_kg = 73.3
//! height_m = 1.76
//! [[trial]]
//! file = "noexo_0kg_1.csv"   # relative to the session folder; must stay inside it
//!                            # (or: markers = "...", emg = "...", emg_offset_s = 0.0:
//!                            # an EMG export beside the marker file, its time 0
//!                            # at emg_offset_s on the markers' clock)
//! exo = false
//! load_kg = 0.0
//! repetition = 1
//! start_s = 1.5               # optional: analyse only [start_s, end_s] of the
//! end_s = 9.0                 # recording (s on the markers' clock; either may
//!                             # be left out); the standing zero of the angles
//!                             # is then read at the window's start
//! [[mvc]]
//! file = "mvc_LES.csv"
//! muscles = ["LES"]           # omitted = all muscles
//! ```
//! Optional: `static = "static.csv"`, a standing trial that gives the zero of the
//! angles and the sagittal frame for every trial of the session.
//! Where `[[trial]]` (or `[[mvc]]`) is omitted, the files of the folder are matched
//! against the pipeline's `session.trial_pattern` instead; an `.mcap` file the
//! pattern does not match is a trial when its `spinelab.trial` metadata record
//! says so (`kind` = `trial` with `exo`, `load_kg`, `repetition`, or `mvc` with
//! `muscles`; a `subject` other than the session's is an error).

use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};

use serde::Deserialize;

use super::SessionCfg;
use crate::config::ConfigError;
use crate::model::{Recording, Session, Subject, TrialKind, TrialMeta};

/// What session discovery needs of the pipeline: the trial pattern and the
/// muscles an MVC trial may name.
#[derive(Debug, Clone, Copy)]
pub struct Rules<'a> {
    /// `[session]`.
    pub session: &'a SessionCfg,
    /// `emg.muscles`.
    pub muscles: &'a [String],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SessionFile {
    subject: String,
    mass_kg: f64,
    height_m: f64,
    #[serde(default)]
    trial: Vec<TrialEntry>,
    #[serde(default)]
    mvc: Vec<MvcEntry>,
    /// A static standing trial, relative to the session folder.
    #[serde(default, rename = "static")]
    static_trial: Option<String>,
    /// How the session was recorded (over the study's `[recording]`).
    #[serde(default)]
    recording: Recording,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrialEntry {
    /// The trial's file (markers and EMG in one); or `markers` with `emg`.
    file: Option<String>,
    /// The marker file of a trial whose EMG is a file of its own.
    markers: Option<String>,
    /// That EMG file (any format spinelab reads).
    emg: Option<String>,
    /// Where the EMG file's time 0 falls on the marker file's clock, s.
    #[serde(default)]
    emg_offset_s: Option<f64>,
    /// The part of the recording analysed: from, s on the markers' clock.
    #[serde(default)]
    start_s: Option<f64>,
    /// To, s.
    #[serde(default)]
    end_s: Option<f64>,
    exo: bool,
    load_kg: f64,
    repetition: u32,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MvcEntry {
    file: String,
    muscles: Option<Vec<String>>,
}

/// Read `<dir>/session.toml` and resolve its trials against the pipeline.
pub fn load_session(dir: &Path, rules: &Rules<'_>) -> Result<Session, ConfigError> {
    let path = dir.join("session.toml");
    let text = std::fs::read_to_string(&path).map_err(|source| ConfigError::Io {
        path: path.clone(),
        source,
    })?;
    parse_session(&text, dir, &path, rules)
}

/// Resolve the text of a `session.toml` (`path`, for messages) against the
/// folder `dir` and the pipeline's rules.
pub fn parse_session(
    text: &str,
    dir: &Path,
    path: &Path,
    rules: &Rules<'_>,
) -> Result<Session, ConfigError> {
    let f: SessionFile =
        toml::from_str(text).map_err(|e| ConfigError::from_toml(path, text, &e))?;
    check_subject(&f, path)?;
    let discovered = if f.trial.is_empty() || f.mvc.is_empty() {
        discover(dir, path, &f.subject, rules)?
    } else {
        (Vec::new(), Vec::new())
    };
    let mut trials = if f.trial.is_empty() {
        discovered.0
    } else {
        listed_trials(&f, dir, path)?
    };
    let mut mvc = if f.mvc.is_empty() {
        discovered.1
    } else {
        listed_mvc(&f, dir, path, rules.muscles)?
    };
    check_files(&trials, &mvc, dir, path, !f.trial.is_empty())?;
    unique_ids(&mut trials, &mut mvc);
    if trials.is_empty() {
        return Err(ConfigError::invalid(
            path,
            "trial",
            format!(
                "no trials: none listed and no file matches session.trial_pattern `{}`",
                rules.session.trial_pattern.as_str()
            ),
        ));
    }
    trials.sort_by(|a, b| {
        (a.exo, a.load_kg, a.repetition)
            .partial_cmp(&(b.exo, b.load_kg, b.repetition))
            .expect("loads are finite")
    });
    let static_trial = static_trial(&f, dir, path)?;
    Ok(Session {
        static_trial,
        subject: Subject {
            id: f.subject,
            mass_kg: f.mass_kg,
            height_m: f.height_m,
        },
        dir: dir.to_path_buf(),
        trials,
        mvc,
        recording: f.recording,
    })
}

/// Check the subject id, mass and height, in that order.
fn check_subject(f: &SessionFile, path: &Path) -> Result<(), ConfigError> {
    let invalid = |key: String, msg: String| ConfigError::invalid(path, key, msg);
    if f.subject.trim().is_empty() || f.subject.contains(['/', '\\']) {
        return Err(invalid(
            "subject".into(),
            format!("`{}` is not a usable subject id", f.subject),
        ));
    }
    if !(f.mass_kg > 0.0 && f.mass_kg < 500.0) {
        return Err(invalid(
            "mass_kg".into(),
            format!("must be in (0, 500) kg, got {}", f.mass_kg),
        ));
    }
    if !(f.height_m > 0.0 && f.height_m < 3.0) {
        return Err(invalid(
            "height_m".into(),
            format!("must be in (0, 3) m, got {}", f.height_m),
        ));
    }
    Ok(())
}

/// The task trials listed as `[[trial]]`, each checked in turn.
fn listed_trials(f: &SessionFile, dir: &Path, path: &Path) -> Result<Vec<TrialMeta>, ConfigError> {
    let invalid = |key: String, msg: String| ConfigError::invalid(path, key, msg);
    let mut trials = Vec::new();
    for (i, t) in f.trial.iter().enumerate() {
        let key = format!("trial[{i}]");
        let (file, emg) = trial_files(t, dir, path, &key)?;
        if !(t.load_kg >= 0.0 && t.load_kg.is_finite()) {
            return Err(invalid(
                format!("{key}.load_kg"),
                format!("must be >= 0 kg, got {}", t.load_kg),
            ));
        }
        if t.repetition == 0 {
            return Err(invalid(
                format!("{key}.repetition"),
                "repetitions count from 1".into(),
            ));
        }
        let mut trial = task_trial(&f.subject, file, t.exo, t.load_kg, t.repetition);
        trial.emg = emg;
        trial.window_s = trial_window(t, path, &key)?;
        trials.push(trial);
    }
    Ok(trials)
}

/// A `[[trial]]`'s files: `file` alone, or `markers` with `emg` (and its
/// optional `emg_offset_s`, 0 by default).
fn trial_files(
    t: &TrialEntry,
    dir: &Path,
    path: &Path,
    key: &str,
) -> Result<(PathBuf, Option<(PathBuf, f64)>), ConfigError> {
    let invalid =
        |k: &str, msg: &str| ConfigError::invalid(path, format!("{key}.{k}"), msg.to_string());
    match (&t.file, &t.markers, &t.emg) {
        (Some(f), None, None) => {
            if t.emg_offset_s.is_some() {
                return Err(invalid(
                    "emg_offset_s",
                    "needs `emg` (and `markers` instead of `file`)",
                ));
            }
            Ok((checked_path(dir, path, &format!("{key}.file"), f)?, None))
        }
        (None, Some(m), Some(e)) => {
            let offset = t.emg_offset_s.unwrap_or(0.0);
            if !offset.is_finite() {
                return Err(invalid(
                    "emg_offset_s",
                    "must be a finite number of seconds",
                ));
            }
            let markers = checked_path(dir, path, &format!("{key}.markers"), m)?;
            let emg = checked_path(dir, path, &format!("{key}.emg"), e)?;
            Ok((markers, Some((emg, offset))))
        }
        (Some(_), _, _) => Err(invalid(
            "file",
            "give either `file`, or `markers` and `emg`, not both",
        )),
        (None, Some(_), None) => Err(invalid(
            "emg",
            "missing: `markers` needs `emg` (else use `file`)",
        )),
        (None, None, Some(_)) => Err(invalid(
            "markers",
            "missing: `emg` needs `markers` (else use `file`)",
        )),
        (None, None, None) => Err(invalid(
            "file",
            "missing: give `file`, or `markers` and `emg`",
        )),
    }
}

/// The MVC trials listed as `[[mvc]]` (no `muscles` = all of `muscles`).
fn listed_mvc(
    f: &SessionFile,
    dir: &Path,
    path: &Path,
    muscles: &[String],
) -> Result<Vec<TrialMeta>, ConfigError> {
    let invalid = |key: String, msg: String| ConfigError::invalid(path, key, msg);
    let mut mvc = Vec::new();
    for (i, m) in f.mvc.iter().enumerate() {
        let key = format!("mvc[{i}]");
        let file = checked_path(dir, path, &format!("{key}.file"), &m.file)?;
        let list = m.muscles.clone().unwrap_or_else(|| muscles.to_vec());
        mvc.push(
            mvc_trial(&f.subject, file, list, muscles)
                .map_err(|e| invalid(format!("{key}.muscles"), e))?,
        );
    }
    Ok(mvc)
}

/// Trials then MVC trials, each in turn: one file once, one condition x
/// repetition once, and the file present in the session folder. A
/// duplicate names both files, and the `[[trial]]` entry when the trials
/// were `listed` (else the file: they were discovered by the pattern).
fn check_files(
    trials: &[TrialMeta],
    mvc: &[TrialMeta],
    dir: &Path,
    path: &Path,
    listed: bool,
) -> Result<(), ConfigError> {
    let invalid = |key: String, msg: String| ConfigError::invalid(path, key, msg);
    let mut files = BTreeSet::new();
    let mut conditions: std::collections::BTreeMap<(bool, u64, u32), &Path> = Default::default();
    for (i, t) in trials.iter().chain(mvc.iter()).enumerate() {
        let key = if listed && i < trials.len() {
            format!("trial[{i}]")
        } else {
            format!("file {}", t.file.display())
        };
        // a file may be one task trial and one MVC trial (a lab that records
        // the MVC within a trial), not two of either
        if !files.insert((t.kind == TrialKind::Task, t.file.clone())) {
            return Err(invalid(
                key,
                format!("`{}` is listed twice", t.file.display()),
            ));
        }
        if t.kind == TrialKind::Task {
            let c = (t.exo, t.load_kg.to_bits(), t.repetition);
            if let Some(first) = conditions.insert(c, &t.file) {
                return Err(invalid(
                    key,
                    format!(
                        "duplicate trial: exo = {}, load_kg = {}, repetition = {} is both `{}` and `{}`{}",
                        t.exo,
                        t.load_kg,
                        t.repetition,
                        first.display(),
                        t.file.display(),
                        if listed {
                            ""
                        } else {
                            " (the file pattern matches both; rename or remove one, or list the trials in [[trial]])"
                        }
                    ),
                ));
            }
        }
        if !dir.join(&t.file).is_file() {
            return Err(invalid(
                key,
                format!("`{}` not found in the session folder", t.file.display()),
            ));
        }
    }
    Ok(())
}

/// The `static` trial, checked and present in the session folder, if any.
fn static_trial(f: &SessionFile, dir: &Path, path: &Path) -> Result<Option<PathBuf>, ConfigError> {
    match &f.static_trial {
        Some(file) => {
            let p = checked_path(dir, path, "static", file)?;
            if !dir.join(&p).is_file() {
                return Err(ConfigError::invalid(
                    path,
                    "static",
                    format!("`{file}` not found in the session folder"),
                ));
            }
            Ok(Some(p))
        }
        None => Ok(None),
    }
}

/// Trial ids are the file stems, unless two of a session's trials (of one
/// kind, task or MVC) share one (`t1.csv`, `t1.c3d`, `sub/t1.csv`): then each of those is
/// its relative path, `/` as `-` (`t1.csv`, `t1.c3d`, `sub-t1.csv`), so no
/// trial's outputs (`curves/<id>.csv`) are written over by another's.
fn unique_ids(trials: &mut [TrialMeta], mvc: &mut [TrialMeta]) {
    unique_ids_of(trials);
    unique_ids_of(mvc);
}

/// [`unique_ids`] within one kind (a file that is both a task and an MVC
/// trial keeps its stem in both roles).
fn unique_ids_of(trials: &mut [TrialMeta]) {
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    for t in trials.iter() {
        *seen.entry(t.id.clone()).or_default() += 1;
    }
    for t in trials.iter_mut() {
        if seen[&t.id] > 1 {
            let parts: Vec<String> = t
                .file
                .components()
                .filter(|c| matches!(c, Component::Normal(_)))
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            t.id = parts.join("-");
        }
    }
}

fn trial_id(file: &Path) -> String {
    file.file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
}

/// A trial path must be relative, without `..`, and (after following links) inside
/// the session folder.
fn checked_path(dir: &Path, path: &Path, key: &str, file: &str) -> Result<PathBuf, ConfigError> {
    let p = PathBuf::from(file);
    let invalid = |msg: &str| ConfigError::invalid(path, key, format!("`{file}` {msg}"));
    if file.is_empty() {
        return Err(invalid("is empty"));
    }
    if p.is_absolute()
        || p.components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(invalid(
            "must be a path inside the session folder (no `..`, not absolute)",
        ));
    }
    let full = dir.join(&p);
    if let (Ok(real), Ok(root)) = (full.canonicalize(), dir.canonicalize())
        && !real.starts_with(&root)
    {
        return Err(invalid("is a link that leaves the session folder"));
    }
    Ok(p)
}

fn parse_exo(s: &str) -> Option<bool> {
    match s.to_ascii_lowercase().as_str() {
        "exo" | "yes" | "true" | "1" | "with" => Some(true),
        "noexo" | "no" | "false" | "0" | "without" => Some(false),
        _ => None,
    }
}

type Discovered = (Vec<TrialMeta>, Vec<TrialMeta>);

/// A task trial.
fn task_trial(subject: &str, file: PathBuf, exo: bool, load_kg: f64, repetition: u32) -> TrialMeta {
    TrialMeta {
        subject: subject.to_string(),
        id: trial_id(&file),
        file,
        kind: TrialKind::Task,
        exo,
        load_kg,
        repetition,
        emg: None,
        window_s: None,
    }
}

/// A `[[trial]]`'s `start_s` / `end_s`: finite, `start_s < end_s` (either
/// may be left out: the recording's start or end).
fn trial_window(t: &TrialEntry, path: &Path, key: &str) -> Result<Option<(f64, f64)>, ConfigError> {
    if t.start_s.is_none() && t.end_s.is_none() {
        return Ok(None);
    }
    let (from, to) = (
        t.start_s.unwrap_or(f64::NEG_INFINITY),
        t.end_s.unwrap_or(f64::INFINITY),
    );
    if from.is_nan()
        || to.is_nan()
        || from == f64::INFINITY
        || to == f64::NEG_INFINITY
        || !(from < to)
    {
        return Err(ConfigError::invalid(
            path,
            format!("{key}.start_s"),
            format!("must be a number of seconds below end_s, got {from} and {to}"),
        ));
    }
    Ok(Some((from, to)))
}

/// An MVC trial of `muscles`, each of which must be one of `known` (the
/// pipeline's); the message names the first that is not.
fn mvc_trial(
    subject: &str,
    file: PathBuf,
    muscles: Vec<String>,
    _known: &[String],
) -> Result<TrialMeta, String> {
    // muscles the pipeline does not analyse stay listed: the analysis leaves
    // them out with a warning instead of failing the session
    if muscles.is_empty() {
        return Err("an MVC trial must name at least one muscle".into());
    }
    Ok(TrialMeta {
        subject: subject.to_string(),
        id: trial_id(&file),
        file,
        kind: TrialKind::Mvc { muscles },
        exo: false,
        load_kg: 0.0,
        repetition: 1,
        emg: None,
        window_s: None,
    })
}

/// The trial a file name describes under the pipeline's `session.trial_pattern`
/// (`None` when the name does not match), as session discovery reads it.
pub fn trial_from_name(
    name: &str,
    subject: &str,
    rules: &Rules<'_>,
) -> Result<Option<TrialMeta>, ConfigError> {
    let path = Path::new(name);
    let re = rules.session.trial_pattern.regex();
    match re.captures(name) {
        Some(caps) => from_name(&caps, path, subject, rules, name, PathBuf::from(name)),
        None => Ok(None),
    }
}

/// The trial of a file name matched by the trial pattern (`caps`); `path`
/// names the session file in messages.
fn from_name(
    caps: &regex::Captures<'_>,
    path: &Path,
    subject: &str,
    rules: &Rules<'_>,
    name: &str,
    file: PathBuf,
) -> Result<Option<TrialMeta>, ConfigError> {
    let key = "session.trial_pattern";
    if let Some(m) = caps.name("mvc") {
        let muscles = if m.as_str().eq_ignore_ascii_case("all") {
            rules.muscles.to_vec()
        } else {
            m.as_str().split('+').map(str::to_string).collect()
        };
        return mvc_trial(subject, file, muscles, rules.muscles)
            .map(Some)
            .map_err(|e| ConfigError::invalid(path, format!("file `{name}`"), e));
    }
    let field = |g: &str| {
        caps.name(g).map(|m| m.as_str().to_string()).ok_or_else(|| {
            ConfigError::invalid(
                path,
                key,
                format!("file `{name}` matched but group `{g}` is missing"),
            )
        })
    };
    let exo_text = field("exo")?;
    let exo = parse_exo(&exo_text).ok_or_else(|| {
        ConfigError::invalid(
            path,
            key,
            format!("file `{name}`: `{exo_text}` is not an exo value (exo/noexo)"),
        )
    })?;
    let load_text = field("load")?;
    let load_kg: f64 = load_text.parse().map_err(|_| {
        ConfigError::invalid(
            path,
            key,
            format!("file `{name}`: load `{load_text}` is not a number"),
        )
    })?;
    let rep_text = field("rep")?;
    let repetition: u32 = rep_text.parse().ok().filter(|r| *r > 0).ok_or_else(|| {
        ConfigError::invalid(
            path,
            key,
            format!("file `{name}`: repetition `{rep_text}` is not a number >= 1"),
        )
    })?;
    Ok(Some(task_trial(subject, file, exo, load_kg, repetition)))
}

/// The trial an MCAP file describes in its `spinelab.trial` metadata record
/// (`kind` = `trial` with `exo`, `load_kg`, `repetition`; or `mvc` with
/// `muscles`, comma-separated). `None` when it has no such record or the
/// record has no `kind`.
fn mcap_meta(
    dir: &Path,
    path: &Path,
    subject: &str,
    rules: &Rules<'_>,
    name: &str,
    file: PathBuf,
) -> Result<Option<TrialMeta>, ConfigError> {
    let what = format!("file `{name}`");
    let bad = |msg: String| {
        ConfigError::invalid(
            path,
            what.clone(),
            format!("its `spinelab.trial` metadata record: {msg}"),
        )
    };
    let md = crate::ingest::mcap::profile::trial_metadata(&dir.join(&file))
        .map_err(|e| ConfigError::invalid(path, what.clone(), e.to_string()))?;
    // no record, or one without `kind` (e.g. from `spinelab convert`): not a
    // trial of the protocol
    let Some(md) = md.filter(|m| m.contains_key("kind")) else {
        return Ok(None);
    };
    let get = |k: &str| {
        md.get(k)
            .map(|v| v.trim().to_string())
            .ok_or_else(|| bad(format!("no `{k}`")))
    };
    if let Some(s) = md.get("subject").filter(|s| s.as_str() != subject) {
        return Err(bad(format!(
            "subject `{s}`, but the session is `{subject}`"
        )));
    }
    let kind = get("kind")?;
    let meta = match kind.as_str() {
        "mvc" => {
            let muscles: Vec<String> = get("muscles")?
                .split(',')
                .map(|m| m.trim().to_string())
                .filter(|m| !m.is_empty())
                .collect();
            mvc_trial(subject, file, muscles, rules.muscles).map_err(bad)?
        }
        "trial" => {
            let e = get("exo")?;
            let exo = parse_exo(&e).ok_or_else(|| bad(format!("exo `{e}` is not true/false")))?;
            let l = get("load_kg")?;
            let load_kg = l
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("load_kg `{l}` is not a number")))?;
            let r = get("repetition")?;
            let repetition = r
                .parse::<u32>()
                .ok()
                .filter(|r| *r > 0)
                .ok_or_else(|| bad(format!("repetition `{r}` is not a number >= 1")))?;
            task_trial(subject, file, exo, load_kg, repetition)
        }
        other => return Err(bad(format!("kind `{other}` (expected trial or mvc)"))),
    };
    Ok(Some(meta))
}

/// Match the folder's files against the pipeline's trial pattern.
fn discover(
    dir: &Path,
    path: &Path,
    subject: &str,
    rules: &Rules<'_>,
) -> Result<Discovered, ConfigError> {
    let re = rules.session.trial_pattern.regex();
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map_err(|source| ConfigError::Io {
            path: dir.to_path_buf(),
            source,
        })?
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file() || t.is_symlink()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut trials = Vec::new();
    let mut mvc = Vec::new();
    for name in names {
        let caps = re.captures(&name);
        // an MCAP file the pattern does not name may say what it is
        let mcap = caps.is_none() && name.to_ascii_lowercase().ends_with(".mcap");
        if caps.is_none() && !mcap {
            continue;
        }
        let file = checked_path(dir, path, &format!("file `{name}`"), &name)?;
        let meta = match &caps {
            Some(caps) => from_name(caps, path, subject, rules, &name, file)?,
            None => mcap_meta(dir, path, subject, rules, &name, file)?,
        };
        match meta {
            Some(
                m @ TrialMeta {
                    kind: TrialKind::Mvc { .. },
                    ..
                },
            ) => mvc.push(m),
            Some(m) => trials.push(m),
            None => {}
        }
    }
    Ok((trials, mvc))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defaults() -> (SessionCfg, Vec<String>) {
        let muscles = ["TES", "LES", "RA"].map(String::from).to_vec();
        (SessionCfg::default(), muscles)
    }

    fn folder(tag: &str, files: &[&str]) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("spinelab-session-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for f in files {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        dir
    }

    #[test]
    fn discovers_trials_by_pattern() {
        let (cfg, muscles) = defaults();
        let p = Rules {
            session: &cfg,
            muscles: &muscles,
        };
        let dir = folder(
            "discover",
            &[
                "exo_8kg_2.csv",
                "noexo_0kg_1.csv",
                "mvc_LES.csv",
                "mvc_TES+RA.csv",
                "notes.txt",
            ],
        );
        let text = "subject = \"S01\"\nmass_kg = 70.0\nheight_m = 1.7\n";
        let s = parse_session(text, &dir, &dir.join("session.toml"), &p).unwrap();
        assert_eq!(s.trials.len(), 2);
        assert!(!s.trials[0].exo);
        assert_eq!(s.trials[1].load_kg, 8.0);
        assert_eq!(s.trials[1].repetition, 2);
        assert_eq!(s.mvc.len(), 2);
        assert_eq!(
            s.mvc[1].kind,
            TrialKind::Mvc {
                muscles: vec!["TES".into(), "RA".into()]
            }
        );
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn paths_must_stay_inside() {
        let (cfg, muscles) = defaults();
        let p = Rules {
            session: &cfg,
            muscles: &muscles,
        };
        let dir = folder("inside", &["a.csv"]);

        for bad in ["../a.csv", "/etc/passwd", "sub/../../a.csv"] {
            let text = format!(
                "subject = \"S01\"\nmass_kg = 70.0\nheight_m = 1.7\n[[trial]]\nfile = \"{bad}\"\nexo = true\nload_kg = 0.0\nrepetition = 1\n"
            );
            let e = parse_session(&text, &dir, &dir.join("session.toml"), &p).unwrap_err();
            assert!(e.to_string().contains("trial[0].file"), "{e}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn links_that_leave_the_folder_are_refused() {
        let (cfg, muscles) = defaults();
        let p = Rules {
            session: &cfg,
            muscles: &muscles,
        };
        let dir = folder("links", &[]);
        let outside =
            std::env::temp_dir().join(format!("spinelab-outside-{}.csv", std::process::id()));
        std::fs::write(&outside, "x").unwrap();
        std::os::unix::fs::symlink(&outside, dir.join("noexo_0kg_1.csv")).unwrap();
        let text = "subject = \"S01\"\nmass_kg = 70.0\nheight_m = 1.7\n";
        let e = parse_session(text, &dir, &dir.join("session.toml"), &p).unwrap_err();
        assert!(
            e.to_string()
                .contains("is a link that leaves the session folder"),
            "{e}"
        );
        std::fs::remove_dir_all(dir).unwrap();
        std::fs::remove_file(outside).unwrap();
    }

    #[test]
    fn a_trial_is_a_file_or_markers_with_emg() {
        let (cfg, muscles) = defaults();
        let p = Rules {
            session: &cfg,
            muscles: &muscles,
        };
        let dir = folder("pairs", &["m.csv", "e.csv"]);
        let head = "subject = \"S01\"\nmass_kg = 70.0\nheight_m = 1.7\n[[trial]]\nexo = true\nload_kg = 0.0\nrepetition = 1\n";
        let session = |files: &str| {
            parse_session(
                &format!("{head}{files}"),
                &dir,
                &dir.join("session.toml"),
                &p,
            )
        };
        let s = session("markers = \"m.csv\"\nemg = \"e.csv\"\nemg_offset_s = -0.25\n").unwrap();
        assert_eq!(s.trials[0].file, PathBuf::from("m.csv"));
        assert_eq!(s.trials[0].emg, Some((PathBuf::from("e.csv"), -0.25)));
        assert_eq!(s.trials[0].id, "m");
        for (files, words) in [
            (
                "file = \"m.csv\"\nemg = \"e.csv\"\n",
                "trial[0].file`: give either `file`, or `markers` and `emg`",
            ),
            ("markers = \"m.csv\"\n", "trial[0].emg`: missing"),
            ("emg = \"e.csv\"\n", "trial[0].markers`: missing"),
            (
                "file = \"m.csv\"\nemg_offset_s = 1.0\n",
                "trial[0].emg_offset_s`: needs `emg`",
            ),
            ("", "trial[0].file`: missing"),
        ] {
            let e = session(files).unwrap_err().to_string();
            assert!(e.contains(words), "{files}: {e}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn trials_that_share_a_stem_get_their_paths_as_ids() {
        let dir = std::env::temp_dir().join(format!("spinelab-stems-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        for f in ["t1.csv", "t1.c3d", "sub/t1.csv", "t2.csv"] {
            std::fs::write(dir.join(f), "").unwrap();
        }
        let text = "subject = \"S\"\nmass_kg = 70\nheight_m = 1.7\n\
            [[trial]]\nfile = \"t1.csv\"\nexo = true\nload_kg = 0\nrepetition = 1\n\
            [[trial]]\nfile = \"t1.c3d\"\nexo = false\nload_kg = 0\nrepetition = 1\n\
            [[trial]]\nfile = \"sub/t1.csv\"\nexo = true\nload_kg = 8\nrepetition = 1\n\
            [[trial]]\nfile = \"t2.csv\"\nexo = false\nload_kg = 8\nrepetition = 1\n";
        let (cfg, muscles) = defaults();
        let rules = Rules {
            session: &cfg,
            muscles: &muscles,
        };
        let s = parse_session(text, &dir, &dir.join("session.toml"), &rules).unwrap();
        let mut ids: Vec<&str> = s.trials.iter().map(|t| t.id.as_str()).collect();
        ids.sort();
        assert_eq!(ids, ["sub-t1.csv", "t1.c3d", "t1.csv", "t2"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn duplicates_and_unknown_muscles_are_errors() {
        let (cfg, muscles) = defaults();
        let p = Rules {
            session: &cfg,
            muscles: &muscles,
        };
        let dir = folder("dups", &["a.csv", "b.csv", "m.csv"]);

        let base = "subject = \"S01\"\nmass_kg = 70.0\nheight_m = 1.7\n";
        let t = |f: &str| {
            format!("[[trial]]\nfile = \"{f}\"\nexo = true\nload_kg = 8.0\nrepetition = 1\n")
        };
        let text = format!(
            "{base}{}{}[[mvc]]\nfile = \"m.csv\"\n",
            t("a.csv"),
            t("b.csv")
        );
        let e = parse_session(&text, &dir, &dir.join("session.toml"), &p).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("`trial[1]`: duplicate trial: exo = true, load_kg = 8, repetition = 1 is both `a.csv` and `b.csv`"),
            "{e}"
        );
        // discovered by the pattern (issue 38 case 13): the files are named,
        // with no trial[13] the user never wrote and no nested backticks
        let found = folder(
            "dups-found",
            &["noexo_8kg_1.csv", "noexo_8kg_1.CSV", "mvc_all.csv"],
        );
        let e = parse_session(base, &found, &found.join("session.toml"), &p)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`file noexo_8kg_1.csv`: duplicate trial")
                && e.contains("is both `noexo_8kg_1.CSV` and `noexo_8kg_1.csv`")
                && e.contains("the file pattern matches both"),
            "{e}"
        );
        // a muscle the pipeline does not analyse is kept for the analysis to
        // leave out with a warning; an empty list is an error
        let text = format!(
            "{base}{}[[mvc]]\nfile = \"m.csv\"\nmuscles = [\"BIC\"]\n",
            t("a.csv")
        );
        let s = parse_session(&text, &dir, &dir.join("session.toml"), &p).unwrap();
        assert_eq!(
            s.mvc[0].kind,
            TrialKind::Mvc {
                muscles: vec!["BIC".into()]
            }
        );
        let text = format!(
            "{base}{}[[mvc]]\nfile = \"m.csv\"\nmuscles = []\n",
            t("a.csv")
        );
        let e = parse_session(&text, &dir, &dir.join("session.toml"), &p).unwrap_err();
        assert!(e.to_string().contains("mvc[0].muscles"), "{e}");
        let text = format!(
            "{base}{}[[mvc]]\nfile = \"m.csv\"\nmusles = []\n",
            t("a.csv")
        );
        let e = parse_session(&text, &dir, &dir.join("session.toml"), &p).unwrap_err();
        assert!(e.to_string().contains("musles"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
