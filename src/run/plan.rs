//! The plan of a run, made before any trial is processed: the pipeline
//! (given, or `study.toml`'s, or the default), the session folders, and every
//! `session.toml` read and resolved, so that a duplicate subject id is found
//! before the work starts, naming both folders.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::RunError;
use super::files::{read_bytes, sha256_hex};
use crate::config::ConfigError;
use crate::ingest::{self, IngestError, session};
use crate::model::Session;
use crate::outcome::{Cause, Warning};
use crate::pipeline::Pipeline;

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
    /// How the study was recorded (a session's `[recording]` overrides it).
    #[serde(default)]
    pub recording: crate::model::Recording,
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

/// The pipelines shipped with spinelab, usable by name (`--pipeline
/// lumbar-exo`): the files of `pipelines/`, built into the binary.
pub const BUILTIN: [(&str, &str); 2] = [
    (
        "lumbar-exo",
        include_str!("../../pipelines/lumbar-exo.toml"),
    ),
    (
        "gordon-spine",
        include_str!("../../pipelines/gordon-spine.toml"),
    ),
];

/// A built-in pipeline by name.
pub fn builtin(name: &str) -> Option<Result<Pipeline, ConfigError>> {
    let (n, text) = BUILTIN.iter().find(|(n, _)| *n == name)?;
    let path = PathBuf::from(format!("pipelines/{n}.toml"));
    Some(Pipeline::from_toml(text, &path))
}

/// Read, parse strictly and validate a pipeline file, or a built-in pipeline
/// by name when no such file exists.
pub fn read_pipeline(path: &Path) -> Result<Pipeline, ConfigError> {
    if !path.exists()
        && let Some(p) = path.to_str().and_then(builtin)
    {
        return p;
    }
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Pipeline::from_toml(&text, path)
}

/// The pipeline of a run: the given file, else the study's `study.toml`
/// `pipeline`, else the default (`pipelines/lumbar-exo.toml`'s values).
pub fn resolve_pipeline(given: Option<&Path>, study: Option<&Path>) -> Result<Pipeline, RunError> {
    if let Some(path) = given {
        return Ok(read_pipeline(path)?);
    }
    if let Some(dir) = study {
        let s = load_study(dir)?;
        if let Some(p) = s.pipeline {
            return Ok(read_pipeline(&dir.join(p))?);
        }
    }
    Ok(Pipeline::default())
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

/// The subfolders of a study that are not sessions (hidden ones aside), each
/// with a file that looks like a misnamed `session.toml` if it has one.
pub fn not_sessions(study: &Path) -> Vec<Warning> {
    let Ok(entries) = std::fs::read_dir(study) else {
        return Vec::new();
    };
    let mut out: Vec<Warning> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|d| d.is_dir() && !d.join("session.toml").is_file())
        .filter(|d| !folder_name(d).starts_with('.'))
        .map(|d| Warning::NoSessionFile {
            folder: folder_name(&d),
            near_miss: near_miss(&d),
        })
        .collect();
    out.sort();
    out
}

/// A file named like `session.toml` but not quite (`Session.toml`,
/// `session.tml`, `session.toml.txt`).
fn near_miss(dir: &Path) -> Option<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            let l = n.to_ascii_lowercase();
            l.starts_with("session")
                && (l.contains(".tom") || l.contains(".tml") || l.ends_with(".toml"))
        })
        .collect();
    names.sort();
    names.into_iter().next()
}

/// The muscles an MVC trial names that the pipeline does not analyse: the
/// analysis leaves them out, said here, before any file is read.
pub fn ignored_mvc(s: &Session, p: &Pipeline) -> Vec<Warning> {
    s.mvc
        .iter()
        .filter_map(|meta| {
            let crate::model::TrialKind::Mvc { muscles } = &meta.kind else {
                return None;
            };
            let unknown: Vec<String> = muscles
                .iter()
                .filter(|m| !p.emg.muscles.contains(m))
                .cloned()
                .collect();
            (!unknown.is_empty()).then(|| Warning::IgnoredMvcMuscles {
                session: s.subject.id.clone(),
                file: meta.file.clone(),
                muscles: unknown,
            })
        })
        .collect()
}

/// The entries of a session folder that the session does not use (hidden
/// files aside): an entry is used when a trial, MVC or static file, or
/// `session.toml`, is it or lies under it.
pub fn unused_files(s: &Session) -> Vec<Warning> {
    let used: Vec<&Path> = s
        .trials
        .iter()
        .chain(&s.mvc)
        .flat_map(crate::model::TrialMeta::files)
        .chain(s.static_trial.as_deref())
        .chain([Path::new("session.toml")])
        .collect();
    let Ok(entries) = std::fs::read_dir(&s.dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .filter(|n| {
            !used.iter().any(|u| {
                u.components()
                    .next()
                    .is_some_and(|c| c.as_os_str() == n.as_str())
            })
        })
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|n| Warning::UnusedFile {
            session: folder_name(&s.dir),
            file: PathBuf::from(n),
        })
        .collect()
}

/// A session folder whose `session.toml` was read.
#[derive(Debug)]
pub struct Planned {
    /// The folder.
    pub dir: PathBuf,
    /// The resolved session, or why it cannot be.
    pub session: Result<Session, Cause>,
    /// The bytes of `session.toml` that were parsed (for their hash).
    pub toml_sha256: Option<String>,
    /// What the plan already knows the session leaves out: the folder's
    /// entries it does not use ([`unused_files`]) and the MVC muscles the
    /// pipeline does not analyse ([`ignored_mvc`]), so that `--strict`
    /// refuses them before anything is processed.
    pub unused: Vec<Warning>,
}

impl Planned {
    /// The folder's name.
    pub fn name(&self) -> String {
        folder_name(&self.dir)
    }
}

/// The last component of a folder, for messages.
pub fn folder_name(dir: &Path) -> String {
    dir.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

/// Read and resolve the `session.toml` of a folder (read once, hashed).
pub fn plan_session(dir: &Path, p: &Pipeline) -> Planned {
    let path = dir.join("session.toml");
    let read = read_bytes(&path).map_err(Cause::from).and_then(|bytes| {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let mut s = session::parse_session(&text, dir, &path, &p.session_rules())?;
        if let Some(study) = dir.parent() {
            let study = load_study(study)?;
            s.recording = std::mem::take(&mut s.recording).over(&study.recording);
        }
        Ok((s, sha256_hex(&bytes)))
    });
    match read {
        Ok((s, sha)) => Planned {
            dir: dir.to_path_buf(),
            unused: unused_files(&s)
                .into_iter()
                .chain(ignored_mvc(&s, p))
                .collect(),
            session: Ok(s),
            toml_sha256: Some(sha),
        },
        Err(e) => Planned {
            dir: dir.to_path_buf(),
            session: Err(e),
            toml_sha256: None,
            unused: Vec::new(),
        },
    }
}

/// The sessions of a study and what the study folder holds besides them.
#[derive(Debug)]
pub struct StudyPlan {
    /// The session folders, in order.
    pub sessions: Vec<Planned>,
    /// Folders that are not sessions, and files the sessions do not use.
    pub warnings: Vec<Warning>,
}

/// Every session of a study, planned, with what it leaves out; a subject id
/// used by two folders is an error naming both, before anything is processed.
pub fn plan_study(study: &Path, p: &Pipeline) -> Result<StudyPlan, RunError> {
    let plans: Vec<Planned> = session_dirs(study)?
        .iter()
        .map(|d| plan_session(d, p))
        .collect();
    let mut ids: Vec<(&str, &Path)> = plans
        .iter()
        .filter_map(|pl| {
            pl.session
                .as_ref()
                .ok()
                .map(|s| (s.subject.id.as_str(), pl.dir.as_path()))
        })
        .collect();
    ids.sort();
    if let Some(w) = ids.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(RunError::Config(ConfigError::invalid(
            study,
            "subject",
            format!(
                "subject id `{}` is used by two session folders ({} and {})",
                w[0].0,
                folder_name(w[0].1),
                folder_name(w[1].1)
            ),
        )));
    }
    let mut warnings = not_sessions(study);
    for pl in &plans {
        warnings.extend(pl.unused.iter().cloned());
    }
    Ok(StudyPlan {
        sessions: plans,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_seed_pipeline_is_the_default() {
        let p = builtin("lumbar-exo").unwrap().unwrap();
        assert_eq!(p, Pipeline::default());
        assert!(builtin("gordon-spine").unwrap().is_ok());
        assert!(builtin("nope").is_none());
    }
}
