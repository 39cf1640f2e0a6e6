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
    /// A file named twice (a task trial that is also the MVC) is listed once.
    pub fn inputs<'f>(&self, order: impl IntoIterator<Item = &'f Path>) -> Vec<Input> {
        let hashes = self.hashes.lock().unwrap_or_else(PoisonError::into_inner);
        let mut seen = std::collections::BTreeSet::new();
        order
            .into_iter()
            .filter(|f| seen.insert(*f))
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
    staged(path, |f| {
        use std::io::Write;
        f.write_all(bytes)
    })
}

/// Write the `n` parts that `fill(i, buffer)` appends to an empty buffer,
/// one after the other, to `path` through a temporary file and a rename
/// (removed on a failed write). The parts are made on the pool a window at
/// a time while the window before is written, so a large table is neither
/// joined into one buffer nor waited for whole; the buffers of two windows
/// are kept and filled again, so the memory touched is theirs, not the
/// table's (on a virtual machine every first touch of a page is a fault
/// that costs microseconds).
pub fn write_atomic_made<F>(path: &Path, n: usize, fill: F) -> Result<(), RunError>
where
    F: Fn(usize, &mut String) + Sync,
{
    staged(path, |f| write_made(f, n, &fill))
}

/// `write` into the staging file of `path`, then renamed over `path`; the
/// staging file is removed when either fails.
fn staged<W>(path: &Path, write: W) -> Result<(), RunError>
where
    W: FnOnce(&mut std::fs::File) -> std::io::Result<()>,
{
    let io = |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    let tmp = staging_path(path);
    let written = std::fs::File::create(&tmp).and_then(|mut f| write(&mut f));
    written
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|source| {
            let _ = std::fs::remove_file(&tmp);
            io(source)
        })
}

/// [`write_atomic_made`]'s loop: window `w + 1` made while window `w` is
/// written, into the buffers window `w - 1` was made in.
fn write_made<F>(f: &mut std::fs::File, n: usize, fill: &F) -> std::io::Result<()>
where
    F: Fn(usize, &mut String) + Sync,
{
    use rayon::prelude::*;
    use std::io::Write;
    let window = 2 * rayon::current_num_threads();
    let make = |w: usize, bufs: &mut Vec<String>| {
        let parts = (w * window).min(n)..((w + 1) * window).min(n);
        bufs.resize_with(parts.len(), String::new);
        bufs.par_iter_mut().zip(parts).for_each(|(b, i)| {
            b.clear();
            fill(i, b);
        });
    };
    let (mut ready, mut next) = (Vec::new(), Vec::new());
    make(0, &mut ready);
    for w in 1..=n.div_ceil(window) {
        let write = || ready.iter().try_for_each(|p| f.write_all(p.as_bytes()));
        let ((), written) = rayon::join(|| make(w, &mut next), write);
        written?;
        std::mem::swap(&mut ready, &mut next);
    }
    f.flush()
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

    /// Parts made a window at a time land in order, for counts below, at
    /// and past the window; a write that cannot land leaves no staging file.
    #[test]
    fn made_parts_are_written_in_order() {
        let dir = std::env::temp_dir().join(format!("spinelab-made-{}", std::process::id()));
        let window = 2 * rayon::current_num_threads();
        for n in [0, 1, window - 1, window, 5 * window + 3] {
            let path = dir.join(format!("{n}.txt"));
            write_atomic_made(&path, n, |i, s| s.push_str(&format!("{i};"))).unwrap();
            let want: String = (0..n).map(|i| format!("{i};")).collect();
            assert_eq!(std::fs::read_to_string(&path).unwrap(), want);
        }
        // a folder where the file should go: the rename fails
        let blocked = dir.join("blocked");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        assert!(write_atomic_made(&blocked, 3, |_, s| s.push('x')).is_err());
        assert!(!staging_path(&blocked).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
