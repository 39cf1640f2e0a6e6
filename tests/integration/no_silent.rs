//! Nothing skipped, stale or overwritten without a word (the command line as
//! a user meets it): unused files, folders that are not sessions and table
//! patterns that match nothing are warnings (errors with `--strict`); an
//! output folder holds exactly one run; user data is never written over.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::{root, study_files};

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spinelab-quiet-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn spinelab(args: &[&str], paths: &[&Path]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_spinelab"));
    c.args(args);
    for p in paths {
        c.arg(p);
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A copy of the fixture study at `dir`.
fn copy_study(dir: &Path) {
    for (f, bytes) in study_files(&root().join("fixtures/study-small")) {
        let p = dir.join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

#[test]
fn skipped_inputs_are_warned_about_and_refused_with_strict() {
    let study = temp("skipped");
    copy_study(&study);
    let trial = std::fs::read(study.join("S01/exo_8kg_1.csv")).unwrap();
    for near in ["exo_0kgs_7.csv", "Noexo_8kg_7.csv", "exo_8kg_7.csv.csv"] {
        std::fs::write(study.join("S01").join(near), &trial).unwrap();
    }
    std::fs::rename(
        study.join("S02/session.toml"),
        study.join("S02/Session.toml"),
    )
    .unwrap();
    let mvc = std::fs::read(study.join("S03/mvc_all.csv")).unwrap();
    std::fs::write(study.join("S03/mvc_BIC.csv"), mvc).unwrap();
    let pipeline = study.join("p.toml");
    std::fs::write(
        &pipeline,
        "[[stats.table]]\nname = \"k\"\ntitle = \"K\"\nmetrics = [\"peak_trunk_degs\", \"peak_trunk_deg\"]\n",
    )
    .unwrap();
    let out = temp("skipped-out");
    let o = spinelab(
        &["run", "-q", "--out"],
        &[&out, &study, Path::new("--pipeline"), &pipeline],
    );
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    for near in ["exo_0kgs_7.csv", "Noexo_8kg_7.csv", "exo_8kg_7.csv.csv"] {
        assert!(
            err.contains(&format!("warning: S01: `{near}` is not used")),
            "{err}"
        );
    }
    assert!(
        err.contains("folder `S02` has no session.toml") && err.contains("`Session.toml`"),
        "{err}"
    );
    assert!(
        err.contains("pattern `peak_trunk_degs` matches no metric"),
        "{err}"
    );
    assert!(
        err.contains("S03: `mvc_BIC.csv` is an MVC trial of BIC, not in emg.muscles: ignored"),
        "{err}"
    );
    let prov = std::fs::read_to_string(out.join("provenance.json")).unwrap();
    assert!(
        prov.contains("exo_0kgs_7.csv") && prov.contains("peak_trunk_degs"),
        "{prov}"
    );
    // --strict: exit 2, every warning named, the outputs of the first run kept
    let before = study_files(&out);
    let o = spinelab(&["run", "-q", "--strict", "--out"], &[&out, &study]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--strict: S01: `Noexo_8kg_7.csv` is not used"));
    assert_eq!(study_files(&out), before);
    std::fs::remove_dir_all(&study).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn an_output_folder_holds_exactly_one_run() {
    let study = temp("stale");
    copy_study(&study);
    // an earlier, larger run: a fourth subject
    copy_dir(&study.join("S03"), &study.join("S04"));
    let toml = study.join("S04/session.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, text.replace("\"S03\"", "\"S04\"")).unwrap();
    let out = temp("stale-out");
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("sessions/S04/trials.csv").is_file());
    // the user's own files in the output's subfolders (issue 38 case 2)
    let mine = [
        "tables/notes.md",
        "figures/my_edit.svg",
        "sessions/S01/my_analysis.xlsx",
    ];
    for m in mine {
        std::fs::write(out.join(m), "mine").unwrap();
    }
    std::fs::remove_dir_all(study.join("S04")).unwrap();
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !out.join("sessions/S04").exists(),
        "its own stale outputs go"
    );
    assert!(out.join("tables/emg_peak.csv").is_file());
    for m in mine {
        assert_eq!(std::fs::read_to_string(out.join(m)).unwrap(), "mine", "{m}");
    }
    // process and stats leave them too
    let o = spinelab(&["process", "-q", "--out"], &[&out, &study.join("S01")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = spinelab(&["stats"], &[&out]);
    assert!(o.status.success(), "{}", stderr(&o));
    for m in mine {
        assert_eq!(std::fs::read_to_string(out.join(m)).unwrap(), "mine", "{m}");
    }
    // a file of the user's where an output goes is refused, named, and
    // nothing is written
    std::fs::remove_file(out.join("tables/emg_peak.md")).unwrap();
    std::fs::write(out.join("tables/emg_peak.md"), "my table").unwrap();
    let record = std::fs::read_to_string(out.join(".spinelab-out")).unwrap();
    std::fs::write(
        out.join(".spinelab-out"),
        record.replace("tables/emg_peak.md\n", ""),
    )
    .unwrap();
    let before = study_files(&out);
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("`tables/emg_peak.md` would be replaced, and spinelab has no record"),
        "{}",
        stderr(&o)
    );
    assert_eq!(study_files(&out), before);
    let o = spinelab(&["run", "-q", "--force", "--out"], &[&out, &study]);
    assert!(o.status.success(), "{}", stderr(&o));
    // a run in which every session fails leaves the previous outputs as they were
    let before = study_files(&out);
    for s in ["S01", "S02", "S03"] {
        let toml = study.join(s).join("session.toml");
        let text = std::fs::read_to_string(&toml).unwrap();
        std::fs::write(&toml, text.replace("mass_kg = ", "mass_kg = -")).unwrap();
    }
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    assert_ne!(o.status.code(), Some(0));
    assert!(
        stderr(&o).contains("every session failed"),
        "{}",
        stderr(&o)
    );
    assert_eq!(study_files(&out), before);
    // a folder with files of the user's own is not an output folder
    let mine = temp("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("thesis.docx"), "mine").unwrap();
    for cmd in [&["run", "-q", "--out"][..], &["process", "-q", "--out"][..]] {
        let input = if cmd[0] == "run" {
            study.clone()
        } else {
            study.join("S01")
        };
        let o = spinelab(cmd, &[&mine, &input]);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        assert!(
            stderr(&o).contains("not spinelab outputs (thesis.docx)"),
            "{}",
            stderr(&o)
        );
    }
    let o = spinelab(&["stats"], &[&mine]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(mine.join("thesis.docx")).unwrap(), b"mine");
    let names: Vec<_> = std::fs::read_dir(&mine).unwrap().collect();
    assert_eq!(names.len(), 1, "nothing left beside it: {names:?}");
    for d in [&study, &out, &mine] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// A copy of a folder's files (one level).
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// Issue 38 case 3: a rerun in which every trial fails writes nothing (the
/// previous tables stay), and says so.
#[test]
fn a_rerun_whose_every_trial_fails_leaves_the_previous_outputs() {
    let study = temp("all-trials-fail");
    copy_study(&study);
    let out = temp("all-trials-fail-out");
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = study_files(&out);
    let pipeline = study.join("p.toml");
    std::fs::write(&pipeline, "[markers]\nlabels = { T7 = \"T8\" }\n").unwrap();
    let o = spinelab(
        &["run", "-q", "--out"],
        &[&out, &study, Path::new("--pipeline"), &pipeline],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no trial of any session could be processed")
            && stderr(&o).contains("left unchanged"),
        "{}",
        stderr(&o)
    );
    assert_eq!(study_files(&out), before);
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 38 case 4: a second run into a folder another run is writing into
/// is refused at once.
#[test]
fn two_runs_into_one_folder_at_once_the_second_is_refused() {
    let study = temp("two-runs");
    copy_study(&study);
    let out = temp("two-runs-out");
    let first = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .args(["run", "-q", "--out"])
        .arg(&out)
        .arg(&study)
        .spawn()
        .unwrap();
    // the first holds the folder from its start: wait until it does
    let lock = out.join(".spinelab-lock");
    let t0 = std::time::Instant::now();
    while !lock.exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success());
    // the second either found the folder held, or (on a machine fast enough
    // to finish the first before the second started) ran after it
    if !o.status.success() {
        assert!(
            stderr(&o).contains("another spinelab command is writing into this folder"),
            "{}",
            stderr(&o)
        );
    }
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 38 case 5: a smaller synthetic study over a larger one leaves no
/// subject of the old one behind.
#[test]
fn synth_over_its_own_study_leaves_no_stale_subject() {
    let dir = temp("synth-smaller");
    let o = spinelab(&["synth", "--subjects", "3", "--reps", "1"], &[&dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(dir.join("S01/notes.txt"), "mine").unwrap();
    let o = spinelab(
        &["synth", "--force", "--subjects", "2", "--reps", "1"],
        &[&dir],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("S02/session.toml").is_file());
    assert!(!dir.join("S03").exists(), "the old S03 is gone");
    assert_eq!(
        std::fs::read_to_string(dir.join("S01/notes.txt")).unwrap(),
        "mine"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 38 case 1: `emg --out` is never its input, is a `.csv`, and an
/// existing file is replaced only with `--force`.
#[test]
fn the_emg_command_never_writes_over_its_input_or_an_existing_file() {
    let dir = temp("emg-out");
    std::fs::create_dir_all(&dir).unwrap();
    let c3d = dir.join("x.c3d");
    let o = spinelab(
        &["convert"],
        &[
            &root().join("fixtures/study-small/S01/noexo_8kg_1.csv"),
            &c3d,
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let original = std::fs::read(&c3d).unwrap();
    for stream in [&[][..], &["--stream"][..]] {
        let mut args = vec!["emg"];
        args.extend(stream);
        args.push("--out");
        let o = spinelab(&args, &[&c3d, &c3d]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("give --out a `.csv` name"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(std::fs::read(&c3d).unwrap(), original);
    let csv = dir.join("env.csv");
    std::fs::write(&csv, "my table").unwrap();
    let o = spinelab(&["emg", "--out"], &[&csv, &c3d]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("exists; use --force"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "my table");
    let o = spinelab(&["emg", "--force", "--out"], &[&csv, &c3d]);
    assert!(o.status.success(), "{}", stderr(&o));
    let tidy = dir.join("tidy.csv");
    std::fs::write(&tidy, "t,a\n0,1\n0.0005,2\n0.001,3\n").unwrap();
    let o = spinelab(&["emg", "--force", "--out"], &[&tidy, &tidy]);
    assert!(stderr(&o).contains("is the input file"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn user_data_is_never_written_over() {
    let dir = temp("mine-study");
    std::fs::create_dir_all(dir.join("S01")).unwrap();
    std::fs::write(dir.join("S01/session.toml"), "subject = \"mine\"").unwrap();
    for cmd in [&["synth"][..], &["demo"][..]] {
        let o = spinelab(cmd, &[&dir]);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("is not empty; use --force"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("S01/session.toml")).unwrap(),
        "subject = \"mine\""
    );
    // convert: never onto its input, the format from the extension, no overwrite
    let input = root().join("fixtures/study-small/S01/noexo_8kg_1.csv");
    let copy = dir.join("noexo_8kg_1.csv");
    std::fs::copy(&input, &copy).unwrap();
    let original = std::fs::read(&copy).unwrap();
    let o = spinelab(&["convert"], &[&copy, &dir.join("noexo_8kg_1.mcap")]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (target, says) in [
        (copy.clone(), "`.mcap` or `.c3d`"),
        (dir.join("x.txt"), "`.mcap` or `.c3d`"),
        (dir.join("noexo_8kg_1.mcap"), "exists; use --force"),
    ] {
        let o = spinelab(&["convert"], &[&copy, &target]);
        assert_eq!(o.status.code(), Some(2), "{}", target.display());
        assert!(
            stderr(&o).contains(says),
            "{}: {}",
            target.display(),
            stderr(&o)
        );
    }
    let same = dir.join("same.c3d");
    std::fs::write(&same, b"").unwrap();
    let o = spinelab(&["convert", "--force"], &[&same, &dir.join("./same.c3d")]);
    assert!(stderr(&o).contains("is the input file"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&copy).unwrap(), original);
    let o = spinelab(
        &["convert", "--force"],
        &[&copy, &dir.join("noexo_8kg_1.mcap")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_pipeline_with_several_mistakes_reports_each_on_its_line() {
    let dir = temp("many");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("p.toml");
    std::fs::write(
        &p,
        "[emg]\norder = 0\nrms_window_ms = -5.0\n[stats]\nalpha = 2.0\n",
    )
    .unwrap();
    let o = spinelab(&["stats", "/nonexistent", "--pipeline"], &[&p]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 3, "{err}");
    assert!(
        lines
            .iter()
            .all(|l| l.starts_with("error: ") && l.contains("p.toml")),
        "{err}"
    );
    // the three runs in one (issue 38 case 13): an unknown key, a
    // value of the wrong spelling, a negative order, each on its line
    std::fs::write(
        &p,
        "[emg]\nbandpas_hz = [20.0, 450.0]\nenvelope = \"RMS\"\n[markers]\nmax_gap_frames = -4\n[stats]\nalpha = 2.0\n",
    )
    .unwrap();
    let o = spinelab(&["stats", "/nonexistent", "--pipeline"], &[&p]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    for (line, what) in [
        (2, "bandpas_hz"),
        (3, "RMS"),
        (5, "max_gap_frames"),
        (7, "alpha"),
    ] {
        assert!(
            err.lines().any(|l| l.contains(&format!("p.toml:{line}:"))
                || (l.contains("p.toml") && l.contains(what))),
            "line {line} ({what}) not reported: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_emg_command_checks_its_rate_and_names_its_own_options() {
    let dir = temp("emg");
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("in.csv");
    let mut text = String::from("t,LES\n");
    for i in 0..2000 {
        let t = i as f64 / 1000.0;
        text.push_str(&format!("{t},{}\n", (t * 313.0).sin() * 1e-4));
    }
    std::fs::write(&input, text).unwrap();
    let out = dir.join("out.csv");
    let o = spinelab(&["emg", "--fs", "2000", "--out"], &[&out, &input]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`--fs`: 2000 Hz, but the file's time column gives 1000 Hz"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let o = spinelab(
        &["emg", "--fs", "2000", "--force-rate", "--out"],
        &[&out, &input],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = spinelab(
        &["emg", "--force", "--band", "20", "600", "--out"],
        &[&out, &input],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`--band` at 1000 Hz"), "{}", stderr(&o));
    let o = spinelab(
        &["emg", "--force", "--order", "0", "--out"],
        &[&out, &input],
    );
    assert!(stderr(&o).contains("`--order`"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn built_in_pipelines_by_name_and_plural_words() {
    let study = temp("named");
    copy_study(&study);
    let out = temp("named-out");
    let o = spinelab(
        &["run", "--pipeline", "lumbar-exo", "--out"],
        &[&out, &study],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("3 sessions, "), "{}", stderr(&o));
    let one = study.join("S01");
    let o = spinelab(
        &["process", "--pipeline", "lumbar-exo", "--out"],
        &[&out, &one],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = spinelab(&["process", "-q", "--out"], &[&out, &one]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&study).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

/// `(header, rows of cells)` of a CSV text.
fn csv_cells(text: &str) -> (String, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

#[test]
fn the_emg_command_reads_every_format_and_picks_channels() {
    let dir = temp("emg-formats");
    std::fs::create_dir_all(&dir).unwrap();
    let vicon = crate::common::root().join("fixtures/study-small/S01/exo_8kg_1.csv");
    let run = |input: &Path, name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec!["emg"];
        args.extend_from_slice(extra);
        args.push("--out");
        let o = spinelab(&args, &[&out, input]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        csv_cells(&std::fs::read_to_string(out).unwrap())
    };
    let pick = ["--channels", "LES,TES"];
    let (h, from_vicon) = run(&vicon, "vicon.csv", &pick);
    assert_eq!(
        h,
        "t,Noraxon Ultium EMG - LES [V],Noraxon Ultium EMG - TES [V]"
    );
    // the same samples, taken from the export's text by this test, as a tidy
    // CSV without a time column: the same envelope, number for number
    let text = std::fs::read_to_string(&vicon).unwrap();
    let mut tidy = String::from("LES,TES\n");
    for line in text.lines().skip(5).take_while(|l| !l.trim().is_empty()) {
        let c: Vec<&str> = line.split(',').collect();
        tidy.push_str(&format!("{},{}\n", c[3], c[2]));
    }
    let tidy_path = dir.join("tidy_in.csv");
    std::fs::write(&tidy_path, tidy).unwrap();
    let (_, from_tidy) = run(&tidy_path, "tidy.csv", &["--fs", "2000"]);
    assert_eq!(from_tidy.len(), from_vicon.len());
    assert!(
        from_tidy
            .iter()
            .zip(&from_vicon)
            .all(|(a, b)| a[..] == b[1..])
    );
    // t is the export's own time: first frame 101 at 100 Hz is 1.0 s
    assert_eq!(
        (from_vicon[0][0].as_str(), from_vicon[1][0].as_str()),
        ("1.0", "1.0005")
    );
    // as MCAP: the same values; as C3D (32-bit floats): to float precision
    for ext in ["mcap", "c3d"] {
        let conv = dir.join(format!("trial.{ext}"));
        let o = spinelab(&["convert"], &[&vicon, &conv]);
        assert!(o.status.success(), "{}", stderr(&o));
        let (h, rows) = run(&conv, &format!("{ext}.csv"), &pick);
        assert_eq!(h.split(',').count(), 3, "{h}");
        assert_eq!(rows.len(), from_vicon.len());
        let num = |s: &str| s.parse::<f64>().unwrap();
        let top = from_vicon
            .iter()
            .map(|r| num(&r[1]).abs())
            .fold(0.0, f64::max);
        for (a, b) in rows.iter().zip(&from_vicon) {
            assert!(
                (num(&a[0]) - num(&b[0])).abs() < 1e-9,
                "{ext}: t {} vs {}",
                a[0],
                b[0]
            );
            for k in 1..3 {
                let d = (num(&a[k]) - num(&b[k])).abs();
                let bound = if ext == "mcap" { 0.0 } else { 1e-6 * top };
                assert!(d <= bound, "{ext}: {} vs {}", a[k], b[k]);
            }
        }
    }
    // a name the file lacks, and a rate it contradicts, are errors
    let out = dir.join("x.csv");
    let o = spinelab(&["emg", "--channels", "LES,EO", "--out"], &[&out, &vicon]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(
            "`--channels`: `EO` is not a channel of the file (it has Noraxon Ultium EMG - TES, "
        ),
        "{}",
        stderr(&o)
    );
    let o = spinelab(&["emg", "--fs", "1000", "--out"], &[&out, &vicon]);
    assert!(
        stderr(&o).contains("1000 Hz, but the file's analog rate gives 2000 Hz"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 38 case 6: EMG that covers a cycle in part leaves that cycle's EMG
/// metrics out with a QC row and a warning; EMG that covers none of the
/// cycles fails the trial with the offsets named.
#[test]
fn emg_that_does_not_cover_a_cycle_is_left_out_and_said() {
    let study = temp("coverage");
    copy_study(&study);
    let s01 = study.join("S01");
    let listed = |offset: f64| {
        format!(
            "subject = \"S01\"\nmass_kg = 73.3\nheight_m = 1.76\n\
             [[trial]]\nmarkers = \"noexo_8kg_1.csv\"\nemg = \"noexo_8kg_1.csv\"\nemg_offset_s = {offset}\nexo = false\nload_kg = 8\nrepetition = 1\n\
             [[trial]]\nfile = \"noexo_8kg_2.csv\"\nexo = false\nload_kg = 8\nrepetition = 2\n\
             [[trial]]\nfile = \"exo_8kg_1.csv\"\nexo = true\nload_kg = 8\nrepetition = 1\n\
             [[trial]]\nfile = \"exo_8kg_2.csv\"\nexo = true\nload_kg = 8\nrepetition = 2\n\
             [[mvc]]\nfile = \"mvc_all.csv\"\n"
        )
    };
    let out = temp("coverage-out");
    // the EMG starts 1.5 s late: the first cycle is covered in part
    std::fs::write(s01.join("session.toml"), listed(1.5)).unwrap();
    let o = spinelab(&["process", "--out"], &[&out, &s01]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("trial `noexo_8kg_1`: the EMG does not cover the whole cycle")
            && err.contains("covers"),
        "{err}"
    );
    let qc = std::fs::read_to_string(out.join("sessions/S01/qc.csv")).unwrap();
    assert!(qc.contains("emg_coverage"), "{qc}");
    let trials = std::fs::read_to_string(out.join("sessions/S01/trials.csv")).unwrap();
    let header: Vec<&str> = trials.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (trial, cycle, var) = (col("trial"), col("cycle"), col("variable"));
    let cycle_rows = |id: &str, v: &str| {
        trials
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|c| c[trial] == id && !c[cycle].is_empty() && c[var] == v)
            .count()
    };
    assert_eq!(cycle_rows("noexo_8kg_1", "peak_pct_mvc_TES"), 0, "{trials}");
    assert!(cycle_rows("noexo_8kg_1", "peak_trunk_deg") > 0);
    assert!(cycle_rows("noexo_8kg_2", "peak_pct_mvc_TES") > 0);
    // the EMG entirely after the trial: the trial fails, the offsets named
    for offset in [100.0, -100.0] {
        std::fs::write(s01.join("session.toml"), listed(offset)).unwrap();
        let o = spinelab(&["process", "--out"], &[&out, &s01]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("the EMG covers none of the cycles")
                && err.contains(&format!("emg_offset_s {offset}")),
            "{err}"
        );
    }
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 34 item 6: a two-subject study of one repetition at one load (the
/// degrees of freedom of several tests are 0) runs without a panic.
#[test]
fn a_study_too_small_for_some_tests_runs_without_a_panic() {
    let dir = temp("tiny");
    let o = spinelab(
        &["synth", "--subjects", "2", "--reps", "1", "--loads", "0"],
        &[&dir.join("study")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = spinelab(
        &["run", "-q", "--out"],
        &[&dir.join("out"), &dir.join("study")],
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = spinelab(&["stats"], &[&dir.join("out")]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 38 case 9: an MVC recording shorter than the MVC window (the real
/// Delsys `discover164_mvc.csv`, 0.233 s, window 500 ms) is refused by
/// `spinelab emg` with its length named, and its reference time stays
/// inside the recording (a window of its own length).
#[test]
fn an_mvc_recording_shorter_than_its_window_is_said() {
    let Some(real) = crate::common::real_data() else {
        return;
    };
    let real = real.join("delsys-namburi");
    let dir = temp("short-mvc");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("pct.csv");
    let o = spinelab(
        &["emg", "--channels", "EMG 01 04498 (54717): EMG 1", "--mvc"],
        &[
            &real.join("discover164_mvc.csv"),
            Path::new("--out"),
            &out,
            &real.join("discover164_basic.csv"),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("s long, shorter than --mvc-window-ms 500"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let o = spinelab(
        &[
            "emg",
            "--channels",
            "EMG 01 04498 (54717): EMG 1",
            "--mvc-window-ms",
            "100",
            "--mvc",
        ],
        &[
            &real.join("discover164_mvc.csv"),
            Path::new("--out"),
            &out,
            &real.join("discover164_basic.csv"),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 38 cases 13 and 14: a trial without a cycle is kept and flagged
/// (its whole-trial rows stay, it is in no per-cycle table) instead of
/// failing, and the QC note names the real cause (`min_duration_s`, not
/// "never rises above").
#[test]
fn a_trial_without_a_cycle_is_flagged_with_its_cause() {
    let study = temp("no-cycle");
    copy_study(&study);
    let pipeline = study.join("p.toml");
    std::fs::write(&pipeline, "[cycles]\nmin_duration_s = 100.0\n").unwrap();
    let out = temp("no-cycle-out");
    let o = spinelab(
        &["process", "-q", "--out"],
        &[&out, &study.join("S01"), Path::new("--pipeline"), &pipeline],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let qc = std::fs::read_to_string(out.join("sessions/S01/qc.csv")).unwrap();
    assert!(
        qc.contains(
            "but no excursion lasts `cycles.min_duration_s` = 100 s (the longest that returns lasts"
        ),
        "{qc}"
    );
    assert!(!qc.contains("never rises above"), "{qc}");
    let trials = std::fs::read_to_string(out.join("sessions/S01/trials.csv")).unwrap();
    assert!(
        trials
            .lines()
            .any(|l| l.contains("exo_8kg_1,") && l.contains("peak_pct_mvc_TES"))
    );
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 38 case 13: a folder given as a file says so; `stats -q` and
/// `synth -q` are accepted.
#[test]
fn a_folder_is_not_a_file_and_quiet_is_everywhere() {
    let dir = temp("folder-quiet");
    std::fs::create_dir_all(dir.join("a.csv")).unwrap();
    let o = spinelab(&["inspect"], &[&dir.join("a.csv")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is a folder, not a file"),
        "{}",
        stderr(&o)
    );
    let o = spinelab(
        &["synth", "-q", "--subjects", "3", "--reps", "1"],
        &[&dir.join("study")],
    );
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
    let o = spinelab(
        &["run", "-q", "--out"],
        &[&dir.join("out"), &dir.join("study")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = spinelab(&["stats", "-q"], &[&dir.join("out")]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 38 case 15: a flat MVC channel of one muscle drops that muscle's
/// %MVC for the session with a warning; the session and its other muscles
/// stay.
#[test]
fn a_flat_mvc_of_one_muscle_drops_only_that_muscle() {
    let study = temp("flat-mvc");
    copy_study(&study);
    let mvc = study.join("S01/mvc_all.csv");
    let text = std::fs::read_to_string(&mvc).unwrap();
    let mut out_text = String::new();
    for (i, line) in text.lines().enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if i >= 5 && cells.len() == 5 {
            // RA (the last column) flat at zero
            out_text.push_str(&format!(
                "{},{},{},{},0\n",
                cells[0], cells[1], cells[2], cells[3]
            ));
        } else {
            out_text.push_str(line);
            out_text.push('\n');
        }
    }
    std::fs::write(&mvc, out_text).unwrap();
    let out = temp("flat-mvc-out");
    let o = spinelab(&["process", "--out"], &[&out, &study.join("S01")]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("S01: the MVC reference of RA is 0.0 V")
            && err.contains("%MVC metrics and curves of RA left out"),
        "{err}"
    );
    assert!(!err.contains("no MVC trial for"), "{err}");
    let trials = std::fs::read_to_string(out.join("sessions/S01/trials.csv")).unwrap();
    assert!(trials.contains("peak_pct_mvc_TES") && !trials.contains("peak_pct_mvc_RA"));
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 38 case 15: one file may be a task trial and the MVC trial (a lab
/// that records the MVC within a trial); twice as a task trial it is still
/// refused.
#[test]
fn one_file_serves_as_trial_and_mvc() {
    let study = temp("trial-mvc");
    copy_study(&study);
    let s01 = study.join("S01");
    let trials = "[[trial]]\nfile = \"noexo_8kg_1.csv\"\nexo = false\nload_kg = 8\nrepetition = 1\n\
        [[trial]]\nfile = \"exo_8kg_1.csv\"\nexo = true\nload_kg = 8\nrepetition = 1\n";
    let head = "subject = \"S01\"\nmass_kg = 69.5\nheight_m = 1.76\n";
    std::fs::write(
        s01.join("session.toml"),
        format!("{head}{trials}[[mvc]]\nfile = \"exo_8kg_1.csv\"\n"),
    )
    .unwrap();
    std::fs::remove_file(s01.join("mvc_all.csv")).unwrap();
    let out = temp("trial-mvc-out");
    let o = spinelab(&["process", "-q", "--out"], &[&out, &s01]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mvc = std::fs::read_to_string(out.join("sessions/S01/mvc.csv")).unwrap();
    assert!(mvc.contains(",exo_8kg_1,"), "{mvc}");
    let prov = std::fs::read_to_string(out.join("sessions/S01/provenance.json")).unwrap();
    assert_eq!(
        prov.matches("\"file\": \"S01/exo_8kg_1.csv\"").count(),
        1,
        "listed once: {prov}"
    );
    std::fs::write(
        s01.join("session.toml"),
        format!("{head}{trials}[[trial]]\nfile = \"exo_8kg_1.csv\"\nexo = true\nload_kg = 8\nrepetition = 2\n[[mvc]]\nfile = \"exo_8kg_1.csv\"\n"),
    )
    .unwrap();
    let o = spinelab(&["process", "-q", "--out"], &[&out, &s01]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`exo_8kg_1.csv` is listed twice"),
        "{}",
        stderr(&o)
    );
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 38 case 15: `[[trial]] start_s / end_s` crop a trial: the cycle is
/// found inside the window at the same times, the EMG is cropped with the
/// markers, and a window outside the recording fails the trial by name.
#[test]
fn a_trial_is_cropped_to_its_window() {
    let study = temp("crop");
    copy_study(&study);
    let s01 = study.join("S01");
    let listed = |window: &str| {
        format!(
            "subject = \"S01\"\nmass_kg = 69.5\nheight_m = 1.76\n\
             [[trial]]\nfile = \"noexo_8kg_1.csv\"\nexo = false\nload_kg = 8\nrepetition = 1\n{window}\
             [[trial]]\nfile = \"exo_8kg_1.csv\"\nexo = true\nload_kg = 8\nrepetition = 1\n\
             [[mvc]]\nfile = \"mvc_all.csv\"\n"
        )
    };
    let run = |window: &str, out: &Path| {
        std::fs::write(s01.join("session.toml"), listed(window)).unwrap();
        spinelab(&["process", "-q", "--force", "--out"], &[out, &s01])
    };
    let value = |out: &Path, var: &str| -> f64 {
        let t = std::fs::read_to_string(out.join("sessions/S01/trials.csv")).unwrap();
        t.lines()
            .find(|l| l.contains("noexo_8kg_1,") && l.contains(&format!(",1,{var},")))
            .unwrap_or_else(|| panic!("{var}: {t}"))
            .rsplit(',')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (whole, cut) = (temp("crop-whole"), temp("crop-cut"));
    assert!(run("", &whole).status.success());
    let o = run("start_s = 0.25\nend_s = 5.25\n", &cut);
    assert!(o.status.success(), "{}", stderr(&o));
    // the cycle inside the window: the same duration and EMG peak to the
    // filters' edge effects
    for (var, tol) in [("cycle_duration_s", 0.02), ("peak_pct_mvc_TES", 0.05)] {
        let (a, b) = (value(&whole, var), value(&cut, var));
        assert!(
            (a - b).abs() <= tol * a.abs(),
            "{var}: {a} whole, {b} cropped"
        );
    }
    let o = run("start_s = 100.0\nend_s = 200.0\n", &cut);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("start_s 100 to end_s 200 holds fewer than two marker frames"),
        "{}",
        stderr(&o)
    );
    let o = run("start_s = 3.0\nend_s = 1.0\n", &cut);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("trial[0].start_s"), "{}", stderr(&o));
    for d in [&study, &whole, &cut] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Issue 38 case 15: `--strict` refuses an MVC trial of a muscle the
/// pipeline does not analyse before anything is processed (the plan says
/// it), and without `--strict` it is one warning, not two.
#[test]
fn an_unknown_mvc_muscle_is_said_by_the_plan() {
    let study = temp("unknown-mvc");
    copy_study(&study);
    let mvc = std::fs::read(study.join("S03/mvc_all.csv")).unwrap();
    std::fs::write(study.join("S03/mvc_BIC.csv"), mvc).unwrap();
    let out = temp("unknown-mvc-out");
    let o = spinelab(&["run", "-q", "--strict", "--out"], &[&out, &study]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--strict: S03: `mvc_BIC.csv` is an MVC trial of BIC"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "refused before any output");
    let o = spinelab(&["run", "-q", "--out"], &[&out, &study]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o)
            .matches("mvc_BIC.csv` is an MVC trial of BIC")
            .count(),
        1,
        "{}",
        stderr(&o)
    );
    for d in [&study, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
