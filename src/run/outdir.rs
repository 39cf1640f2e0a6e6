//! Output folders that lose nothing.
//!
//! Every folder spinelab writes a set of files into (`run --out`,
//! `process --out`, `stats OUT`, `synth DIR`, the demo's two folders)
//! records what it wrote in `.spinelab-out` at its top: one path a line,
//! relative to the folder, `/`-separated, sorted. A command replaces or
//! removes only recorded files, and only those under its own [`Scope`]
//! (`process` owns `sessions/<subject>/`, `stats` its summary files, `run`
//! and `synth` everything): a file of the user's own in any subfolder
//! (`tables/notes.md`) is left where it is, and a file spinelab would write
//! over that it has no record of writing is refused, named, unless `--force`.
//! A folder without the record that holds anything but spinelab's output
//! names is not an output folder and is refused (`thesis.docx`).
//!
//! Publishing is all or nothing: every file is first written to a hidden
//! staging file beside its target; only when all of them are on disk are
//! they renamed into place, each replaced file kept aside until every rename
//! has succeeded (a failed rename puts the previous files back). Then the
//! recorded files of the scope that this publication did not write are
//! removed, with the folders they leave empty, and the record is rewritten.
//!
//! Locks (advisory `flock`s, released by the system when a process ends, so
//! a crashed run leaves none): `.spinelab-lock` is held exclusively by a
//! command that owns the whole folder and shared by `process` (the
//! sessions of a Slurm array write into one folder side by side), so that
//! two runs into one folder, or a run beside a `process`, are refused at
//! once instead of the last one silently winning. The record itself is read,
//! updated and rewritten under `.spinelab-out.lock`.

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Component, Path, PathBuf};

use super::RunError;
use super::files::OUTPUT_ENTRIES;
use crate::report::OutputFile;

/// The record of what spinelab wrote into a folder.
pub const MANIFEST: &str = ".spinelab-out";
/// Held while a command writes into the folder.
const LOCK: &str = ".spinelab-lock";
/// Held while the record is read and rewritten.
const MANIFEST_LOCK: &str = ".spinelab-out.lock";
const HEADER: &str = "# Files spinelab wrote into this folder; a later spinelab command replaces or removes these, and only these.\n";

/// The recorded files a command owns: those it replaces, and removes when
/// it no longer writes them.
#[derive(Debug, Clone, PartialEq)]
pub enum Scope {
    /// Everything recorded (`run`, `synth`).
    All,
    /// The recorded files under these relative paths (a folder or a file).
    Under(Vec<PathBuf>),
}

impl Scope {
    fn holds(&self, path: &Path) -> bool {
        match self {
            Scope::All => true,
            Scope::Under(parts) => parts.iter().any(|p| path.starts_with(p)),
        }
    }
}

/// How a command holds a folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Alone: no other spinelab command writes into it meanwhile.
    Alone,
    /// Beside other `process` commands (each owning one session folder).
    Shared,
}

/// An output folder held for writing.
#[derive(Debug)]
pub struct OutDir {
    root: PathBuf,
    force: bool,
    _lock: File,
}

impl OutDir {
    /// Hold `root` (created when absent). Refused when another spinelab
    /// command holds it, or when it has no record and holds anything but
    /// spinelab's output names (`force`: written into all the same).
    pub fn open(root: &Path, hold: Hold, force: bool) -> Result<OutDir, RunError> {
        if root.exists() && !root.is_dir() {
            return Err(refused(root, "is a file, not a folder"));
        }
        if !force && !root.join(MANIFEST).is_file() {
            check_foreign(root)?;
        }
        std::fs::create_dir_all(root).map_err(io(root))?;
        let path = root.join(LOCK);
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io(&path))?;
        let got = match hold {
            Hold::Alone => lock.try_lock(),
            Hold::Shared => lock.try_lock_shared(),
        };
        match got {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(refused(
                    root,
                    "another spinelab command is writing into this folder; wait for it to end, or choose another folder",
                ));
            }
            Err(TryLockError::Error(e)) => return Err(io(&path)(e)),
        }
        Ok(OutDir {
            root: root.to_path_buf(),
            force,
            _lock: lock,
        })
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Write `files` (paths relative to the folder) all or nothing, then
    /// remove the recorded files of `scope` that are not among them.
    pub fn publish(&self, files: &[OutputFile], scope: &Scope) -> Result<(), RunError> {
        for f in files {
            if !is_plain_relative(&f.path) {
                return Err(refused(&f.path, "is not a path inside the output folder"));
            }
        }
        let guard_path = self.root.join(MANIFEST_LOCK);
        let guard = File::create(&guard_path).map_err(io(&guard_path))?;
        guard.lock().map_err(io(&guard_path))?;
        let recorded = read_manifest(&self.root)?;
        self.check_conflicts(files, &recorded)?;
        let staged = stage(&self.root, files)?;
        commit(staged)?;
        let written: BTreeSet<PathBuf> = files.iter().map(|f| f.path.clone()).collect();
        let stale: Vec<&PathBuf> = recorded
            .iter()
            .filter(|p| scope.holds(p) && !written.contains(*p))
            .collect();
        for p in &stale {
            remove_recorded(&self.root, p);
        }
        let mut now: BTreeSet<PathBuf> = recorded
            .iter()
            .filter(|p| !stale.contains(p))
            .cloned()
            .collect();
        now.extend(written);
        write_manifest(&self.root, &now)
    }

    /// Every file of `files` that exists without a record (or is a folder),
    /// refused at once.
    fn check_conflicts(
        &self,
        files: &[OutputFile],
        recorded: &BTreeSet<PathBuf>,
    ) -> Result<(), RunError> {
        let mut folders = Vec::new();
        let mut unrecorded = Vec::new();
        for f in files {
            let target = self.root.join(&f.path);
            if target.is_dir() {
                folders.push(f.path.display().to_string());
            } else if target.exists() && !recorded.contains(&f.path) && !self.force {
                unrecorded.push(f.path.display().to_string());
            }
        }
        if !folders.is_empty() {
            return Err(refused(
                &self.root,
                &format!(
                    "{} would be written where a folder is; move it away",
                    listed(&folders)
                ),
            ));
        }
        if unrecorded.is_empty() {
            return Ok(());
        }
        Err(refused(
            &self.root,
            &format!(
                "{} would be replaced, and spinelab has no record of writing {} ({MANIFEST}); move {}, or use --force to replace {}",
                listed(&unrecorded),
                if unrecorded.len() == 1 { "it" } else { "them" },
                if unrecorded.len() == 1 { "it" } else { "them" },
                if unrecorded.len() == 1 { "it" } else { "them" },
            ),
        ))
    }
}

impl Drop for OutDir {
    /// A folder nothing was ever published into is left as it was found:
    /// the lock files go, and the folder too when this made it (empty).
    fn drop(&mut self) {
        if !self.root.join(MANIFEST).exists() {
            let _ = std::fs::remove_file(self.root.join(MANIFEST_LOCK));
            let _ = std::fs::remove_file(self.root.join(LOCK));
            let _ = std::fs::remove_dir(&self.root);
        }
    }
}

/// At most five names, then how many more.
fn listed(names: &[String]) -> String {
    let mut shown: Vec<String> = names.iter().take(5).map(|n| format!("`{n}`")).collect();
    if names.len() > 5 {
        shown.push(format!("and {} more", names.len() - 5));
    }
    shown.join(", ")
}

fn refused(path: &Path, why: &str) -> RunError {
    RunError::Refused {
        path: path.to_path_buf(),
        why: why.into(),
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Whether `name` is one of the files this module keeps at a folder's top.
fn is_ours(name: &str) -> bool {
    name.starts_with(".spinelab-")
}

/// Refuse a folder without a record holding anything but spinelab outputs.
fn check_foreign(root: &Path) -> Result<(), RunError> {
    let Ok(entries) = std::fs::read_dir(root) else {
        return Ok(()); // absent (or unreadable: the write will say so)
    };
    let mut foreign: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !OUTPUT_ENTRIES.contains(&n.as_str()) && !is_ours(n))
        .collect();
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    Err(refused(
        root,
        &format!(
            "holds files that are not spinelab outputs ({}); choose another folder, or use --force to write beside them",
            listed(&foreign).replace('`', "")
        ),
    ))
}

/// A path of normal components only (no root, no `..`): a record cannot
/// point outside its folder.
fn is_plain_relative(p: &Path) -> bool {
    p.components().next().is_some() && p.components().all(|c| matches!(c, Component::Normal(_)))
}

/// The recorded files (none without a record).
fn read_manifest(root: &Path) -> Result<BTreeSet<PathBuf>, RunError> {
    let path = root.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeSet::new()),
        Err(e) => return Err(io(&path)(e)),
    };
    let mut set = BTreeSet::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim_end_matches('\r');
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let p = PathBuf::from(line);
        if !is_plain_relative(&p) {
            return Err(refused(
                &path,
                &format!(
                    "line {}: `{line}` is not a path inside the folder; the record was edited by hand: fix or remove it",
                    i + 1
                ),
            ));
        }
        set.insert(p);
    }
    Ok(set)
}

fn write_manifest(root: &Path, files: &BTreeSet<PathBuf>) -> Result<(), RunError> {
    let mut text = String::from(HEADER);
    for f in files {
        let parts: Vec<String> = f
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        text.push_str(&parts.join("/"));
        text.push('\n');
    }
    super::files::write_atomic(&root.join(MANIFEST), text.as_bytes())
}

/// One file on its way in: its staging file and its target.
#[derive(Debug)]
struct Staged {
    tmp: PathBuf,
    target: PathBuf,
}

/// Every file written to its staging name; on a failure the staging files
/// and the folders made for them are removed.
fn stage(root: &Path, files: &[OutputFile]) -> Result<Vec<Staged>, RunError> {
    use rayon::prelude::*;
    let mut made: Vec<PathBuf> = Vec::new();
    for f in files {
        let target = root.join(&f.path);
        let mut dir = target.parent();
        let mut missing = Vec::new();
        while let Some(d) = dir.filter(|d| !d.exists()) {
            missing.push(d.to_path_buf());
            dir = d.parent();
        }
        if let Some(top) = missing.last() {
            if let Err(e) = std::fs::create_dir_all(missing[0].as_path()) {
                remove_made(&made);
                return Err(io(top)(e));
            }
            made.extend(missing.into_iter().rev());
        }
    }
    let staged: Vec<Staged> = files
        .iter()
        .map(|f| {
            let target = root.join(&f.path);
            Staged {
                tmp: super::files::staging_path(&target),
                target,
            }
        })
        .collect();
    let written: Result<(), RunError> = staged
        .par_iter()
        .zip(files)
        .try_for_each(|(s, f)| std::fs::write(&s.tmp, &f.bytes).map_err(|e| io(&s.target)(e)));
    if let Err(e) = written {
        for s in &staged {
            let _ = std::fs::remove_file(&s.tmp);
        }
        remove_made(&made);
        return Err(e);
    }
    Ok(staged)
}

/// Remove the folders made (deepest first), those still empty.
fn remove_made(made: &[PathBuf]) {
    for d in made.iter().rev() {
        let _ = std::fs::remove_dir(d);
    }
}

/// The kept-aside name of a file being replaced.
fn aside_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.old-{}", std::process::id()))
}

/// Rename every staged file into place, each file it replaces kept aside
/// until all are in; on a failure the previous files are put back.
fn commit(staged: Vec<Staged>) -> Result<(), RunError> {
    // (target, whether an old file was kept aside)
    let mut done: Vec<(&Staged, bool)> = Vec::with_capacity(staged.len());
    let mut failed = None;
    for s in &staged {
        let aside = aside_path(&s.target);
        let had = s.target.exists();
        if had && let Err(e) = std::fs::rename(&s.target, &aside) {
            failed = Some(io(&s.target)(e));
            break;
        }
        if let Err(e) = std::fs::rename(&s.tmp, &s.target) {
            if had {
                let _ = std::fs::rename(&aside, &s.target);
            }
            failed = Some(io(&s.target)(e));
            break;
        }
        done.push((s, had));
    }
    match failed {
        None => {
            for (s, had) in done {
                if had {
                    let _ = std::fs::remove_file(aside_path(&s.target));
                }
            }
            Ok(())
        }
        Some(e) => {
            for (s, had) in done.into_iter().rev() {
                if had {
                    let _ = std::fs::rename(aside_path(&s.target), &s.target);
                } else {
                    let _ = std::fs::remove_file(&s.target);
                }
            }
            for s in &staged {
                let _ = std::fs::remove_file(&s.tmp);
            }
            Err(e)
        }
    }
}

/// Remove a recorded file, and the folders it leaves empty (up to the root).
fn remove_recorded(root: &Path, rel: &Path) {
    let _ = std::fs::remove_file(root.join(rel));
    let mut dir = rel.parent();
    while let Some(d) = dir.filter(|d| !d.as_os_str().is_empty()) {
        if std::fs::remove_dir(root.join(d)).is_err() {
            break; // not empty: the user's files, or other outputs
        }
        dir = d.parent();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("spinelab-outdir-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn file(p: &str, text: &str) -> OutputFile {
        OutputFile::new(p, text.as_bytes())
    }

    #[test]
    fn a_rerun_removes_its_own_stale_files_and_keeps_the_users() {
        let root = temp("rerun");
        let d = OutDir::open(&root, Hold::Alone, false).unwrap();
        d.publish(
            &[file("tables/a.csv", "1"), file("sessions/S09/t.csv", "2")],
            &Scope::All,
        )
        .unwrap();
        std::fs::write(root.join("tables/notes.md"), "mine").unwrap();
        d.publish(&[file("tables/a.csv", "3")], &Scope::All)
            .unwrap();
        assert_eq!(
            std::fs::read_to_string(root.join("tables/a.csv")).unwrap(),
            "3"
        );
        assert_eq!(
            std::fs::read_to_string(root.join("tables/notes.md")).unwrap(),
            "mine"
        );
        assert!(
            !root.join("sessions").exists(),
            "an emptied folder goes too"
        );
        let record = std::fs::read_to_string(root.join(MANIFEST)).unwrap();
        assert!(record.ends_with("\ntables/a.csv\n"), "{record}");
        drop(d);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_scope_removes_only_its_own_part() {
        let root = temp("scope");
        let d = OutDir::open(&root, Hold::Shared, false).unwrap();
        let s01 = Scope::Under(vec![PathBuf::from("sessions/S01")]);
        d.publish(
            &[
                file("sessions/S01/a.csv", "1"),
                file("sessions/S01/b.csv", "1"),
            ],
            &s01,
        )
        .unwrap();
        d.publish(
            &[file("sessions/S02/a.csv", "1")],
            &Scope::Under(vec![PathBuf::from("sessions/S02")]),
        )
        .unwrap();
        d.publish(&[file("sessions/S01/a.csv", "2")], &s01).unwrap();
        assert!(!root.join("sessions/S01/b.csv").exists());
        assert!(root.join("sessions/S02/a.csv").is_file());
        let record = read_manifest(&root).unwrap();
        assert_eq!(record.len(), 2, "{record:?}");
        drop(d);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn unrecorded_files_are_refused_all_at_once_and_nothing_is_written() {
        let root = temp("unrecorded");
        std::fs::create_dir_all(root.join("tables")).unwrap();
        std::fs::write(root.join("tables/a.csv"), "mine").unwrap();
        std::fs::write(root.join("tables/b.csv"), "mine too").unwrap();
        let d = OutDir::open(&root, Hold::Alone, false).unwrap();
        let files = [
            file("tables/a.csv", "x"),
            file("tables/b.csv", "y"),
            file("c.md", "z"),
        ];
        let e = d.publish(&files, &Scope::All).unwrap_err().to_string();
        assert!(
            e.contains("`tables/a.csv`, `tables/b.csv` would be replaced"),
            "{e}"
        );
        assert!(!root.join("c.md").exists());
        assert_eq!(
            std::fs::read_to_string(root.join("tables/a.csv")).unwrap(),
            "mine"
        );
        drop(d);
        let forced = OutDir::open(&root, Hold::Alone, true).unwrap();
        forced.publish(&files, &Scope::All).unwrap();
        assert_eq!(
            std::fs::read_to_string(root.join("tables/b.csv")).unwrap(),
            "y"
        );
        drop(forced);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_failed_publication_leaves_the_previous_files() {
        let root = temp("failed");
        let d = OutDir::open(&root, Hold::Alone, false).unwrap();
        d.publish(&[file("a.csv", "old"), file("b.csv", "old")], &Scope::All)
            .unwrap();
        // the second file cannot be staged: its folder is a file
        std::fs::write(root.join("c"), "a file").unwrap();
        let e = d.publish(&[file("a.csv", "new"), file("c/d.csv", "new")], &Scope::All);
        assert!(e.is_err());
        assert_eq!(std::fs::read_to_string(root.join("a.csv")).unwrap(), "old");
        assert!(root.join("b.csv").is_file(), "nothing removed");
        let names: Vec<String> = std::fs::read_dir(&root)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-") || n.contains(".old-"))
            .collect();
        assert!(names.is_empty(), "{names:?}");
        drop(d);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_held_folder_is_refused_to_a_second_writer() {
        let root = temp("held");
        let first = OutDir::open(&root, Hold::Alone, false).unwrap();
        let e = OutDir::open(&root, Hold::Alone, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("another spinelab command is writing"), "{e}");
        assert!(OutDir::open(&root, Hold::Shared, false).is_err());
        drop(first);
        let a = OutDir::open(&root, Hold::Shared, false).unwrap();
        let b = OutDir::open(&root, Hold::Shared, false).unwrap();
        assert!(OutDir::open(&root, Hold::Alone, false).is_err());
        drop((a, b));
        assert!(OutDir::open(&root, Hold::Alone, false).is_ok());
        assert!(
            !root.exists(),
            "a folder nothing was published into is left as found"
        );
    }

    #[test]
    fn a_record_cannot_point_outside_its_folder() {
        let root = temp("outside");
        std::fs::create_dir_all(&root).unwrap();
        std::fs::write(root.join(MANIFEST), "../../etc/passwd\n").unwrap();
        let d = OutDir::open(&root, Hold::Alone, false).unwrap();
        let e = d.publish(&[], &Scope::All).unwrap_err().to_string();
        assert!(
            e.contains("line 1: `../../etc/passwd` is not a path inside"),
            "{e}"
        );
        drop(d);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
