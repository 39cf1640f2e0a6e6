//! File access of a run: every input is read once, its sha256 taken from the
//! bytes that are then parsed; every output is written through a temporary
//! file and a rename.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use sha2::{Digest, Sha256};

use super::RunError;
use crate::analysis::{Parts, Source};
use crate::ingest::{self, ErrorKind, IngestCfg, IngestError};
use crate::outcome::Input;
use crate::report::OutputFile;

/// Lower-case hex sha256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Read a whole file, the error naming it.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, IngestError> {
    std::fs::read(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))
}

/// The files of one session folder, read on demand, each once, with the
/// sha256 of what was read kept for the provenance.
#[derive(Debug)]
pub struct SessionFiles<'a> {
    dir: &'a Path,
    cfg: &'a IngestCfg,
    hashes: Mutex<BTreeMap<PathBuf, String>>,
}

impl<'a> SessionFiles<'a> {
    /// Serve the files of `dir`.
    pub fn new(dir: &'a Path, cfg: &'a IngestCfg) -> SessionFiles<'a> {
        SessionFiles {
            dir,
            cfg,
            hashes: Mutex::default(),
        }
    }

    /// Record the hash of a file read elsewhere (`session.toml`).
    pub fn record(&self, file: &Path, bytes: &[u8]) {
        self.hashes
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(file.to_path_buf(), sha256_hex(bytes));
    }

    /// The inputs in the given order, those that were read.
    pub fn inputs<'f>(&self, order: impl IntoIterator<Item = &'f Path>) -> Vec<Input> {
        let hashes = self.hashes.lock().unwrap_or_else(PoisonError::into_inner);
        order
            .into_iter()
            .filter_map(|f| {
                hashes.get(f).map(|h| Input {
                    file: f.to_path_buf(),
                    sha256: h.clone(),
                })
            })
            .collect()
    }
}

impl Source for SessionFiles<'_> {
    fn read(&self, file: &Path) -> Result<Parts, IngestError> {
        let path = self.dir.join(file);
        let bytes = read_bytes(&path)?;
        self.record(file, &bytes);
        ingest::parse_parts(&path, &bytes, self.cfg)
    }
}

/// Refuse to write `output` when it is `input` (the same file, whatever the
/// spelling) or, unless `force`, when it exists.
pub fn check_output_file(output: &Path, input: Option<&Path>, force: bool) -> Result<(), RunError> {
    let refuse = |why: &str| {
        Err(RunError::Refused {
            path: output.to_path_buf(),
            why: why.into(),
        })
    };
    if let (Some(i), Ok(o)) = (input, std::fs::canonicalize(output))
        && std::fs::canonicalize(i).is_ok_and(|i| i == o)
    {
        return refuse("is the input file; write the conversion to another file");
    }
    if output.exists() && !force {
        return refuse("exists; use --force to replace it");
    }
    Ok(())
}

/// Refuse to write into `dir` when it exists and is not empty, unless `force`
/// (a folder of the user's own, such as a real study, is never written over
/// by accident).
pub fn check_target_dir(dir: &Path, force: bool) -> Result<(), RunError> {
    let non_empty = std::fs::read_dir(dir).is_ok_and(|mut e| e.next().is_some());
    if non_empty && !force {
        return Err(RunError::Refused {
            path: dir.to_path_buf(),
            why: "exists and is not empty; use --force to write into it".into(),
        });
    }
    if dir.exists() && !dir.is_dir() {
        return Err(RunError::Refused {
            path: dir.to_path_buf(),
            why: "is a file, not a folder".into(),
        });
    }
    Ok(())
}

/// The temporary file beside `path` that an output is written into before
/// it is renamed over `path` (hidden, named by the process).
pub(crate) fn staging_path(path: &Path) -> std::path::PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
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
    let tmp = staging_path(path);
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        RunError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// What an output folder of `spinelab run` may hold; a folder with anything
/// else is not replaced (it may be the user's own).
pub const OUTPUT_ENTRIES: [&str; 5] = [
    "sessions",
    "tables",
    "figures",
    "METHODS.md",
    "provenance.json",
];

/// Refuse an output folder that holds anything but a previous run's outputs.
pub fn check_output_dir(out: &Path) -> Result<(), RunError> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(()); // absent (or unreadable: the write will say so)
    };
    let foreign: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !OUTPUT_ENTRIES.contains(&n.as_str()))
        .collect();
    if foreign.is_empty() {
        return Ok(());
    }
    let mut shown = foreign.clone();
    shown.sort();
    shown.truncate(5);
    Err(RunError::Refused {
        path: out.to_path_buf(),
        why: format!(
            "holds files that are not spinelab outputs ({}{}); choose another --out",
            shown.join(", "),
            if foreign.len() > 5 { ", ..." } else { "" }
        ),
    })
}

/// Make `dir` hold exactly `files` (paths relative to `dir`): they are
/// written into a fresh sibling folder, which then takes the place of `dir`
/// (the previous one is removed). Nothing of an earlier run survives beside
/// the new files, and a failure while writing leaves `dir` as it was.
pub fn replace_dir(dir: &Path, files: &[OutputFile]) -> Result<(), RunError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RunError::Io { path, source }
    };
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io(parent))?;
    let fresh = parent.join(format!(".{name}.new-{}", std::process::id()));
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&fresh);
    std::fs::create_dir_all(&fresh).map_err(io(&fresh))?;
    for f in files {
        if let Err(e) = write_atomic(&fresh.join(&f.path), &f.bytes) {
            let _ = std::fs::remove_dir_all(&fresh);
            return Err(e);
        }
    }
    if dir.exists() {
        std::fs::rename(dir, &old).map_err(io(dir))?;
    }
    if let Err(source) = std::fs::rename(&fresh, dir) {
        let _ = std::fs::rename(&old, dir);
        return Err(RunError::Io {
            path: dir.to_path_buf(),
            source,
        });
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// Write files (paths relative to `dir`).
pub fn write_files(dir: &Path, files: &[(PathBuf, Vec<u8>)]) -> Result<(), RunError> {
    for (path, bytes) in files {
        write_atomic(&dir.join(path), bytes)?;
    }
    Ok(())
}

/// A temporary output beside `path`, renamed over it by [`Staged::commit`],
/// removed when dropped uncommitted.
pub(super) struct Staged {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl Staged {
    pub(super) fn create(path: &Path) -> Result<Staged, RunError> {
        let io = |source| RunError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(io)?;
        }
        let tmp = staging_path(path);
        let file = std::fs::File::create(&tmp).map_err(io)?;
        Ok(Staged {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 20, file)),
        })
    }

    pub(super) fn write(&mut self, text: &str) -> Result<(), RunError> {
        let f = self.file.as_mut().expect("open until committed");
        f.write_all(text.as_bytes()).map_err(|source| RunError::Io {
            path: self.path.clone(),
            source,
        })
    }

    /// The file being written.
    pub(super) fn file(&mut self) -> &mut std::io::BufWriter<std::fs::File> {
        self.file.as_mut().expect("open until committed")
    }

    pub(super) fn commit(mut self) -> Result<(), RunError> {
        let io = |source| RunError::Io {
            path: self.path.clone(),
            source,
        };
        let f = self.file.take().expect("open until committed");
        f.into_inner()
            .map_err(|e| io(e.into_error()))?
            .sync_all()
            .map_err(io)?;
        std::fs::rename(&self.tmp, &self.path).map_err(io)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_text() {
        // FIPS 180-2, appendix B.1
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn a_file_read_through_the_source_is_hashed_once_as_read() {
        let dir = std::env::temp_dir().join(format!("spinelab-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("t.csv"), "time,a\n0,1\n0.5,2\n").unwrap();
        let cfg = IngestCfg::default();
        let files = SessionFiles::new(&dir, &cfg);
        let (signal, _) = files.read(Path::new("t.csv")).unwrap();
        assert_eq!(signal.unwrap().channels[0].data, vec![1.0, 2.0]);
        let inputs = files.inputs([Path::new("t.csv"), Path::new("never.csv")]);
        assert_eq!(inputs.len(), 1);
        assert_eq!(inputs[0].sha256, sha256_hex(b"time,a\n0,1\n0.5,2\n"));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
