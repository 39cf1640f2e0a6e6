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
    let out = temp("stale-out");
    assert!(
        spinelab(&["run", "-q", "--out"], &[&out, &study])
            .status
            .success()
    );
    // leftovers of an earlier, larger run
    std::fs::create_dir_all(out.join("sessions/S99")).unwrap();
    std::fs::write(out.join("sessions/S99/trials.csv"), "stale").unwrap();
    std::fs::write(out.join("tables/removed_table.csv"), "stale").unwrap();
    assert!(
        spinelab(&["run", "-q", "--out"], &[&out, &study])
            .status
            .success()
    );
    assert!(!out.join("sessions/S99").exists());
    assert!(!out.join("tables/removed_table.csv").exists());
    assert!(out.join("tables/emg_peak.csv").is_file());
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
    let o = spinelab(&["run", "-q", "--out"], &[&mine, &study]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("not spinelab outputs (thesis.docx)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(mine.join("thesis.docx")).unwrap(), b"mine");
    for d in [&study, &out, &mine] {
        std::fs::remove_dir_all(d).unwrap();
    }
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
    let o = spinelab(&["emg", "--band", "20", "600", "--out"], &[&out, &input]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`--band` at 1000 Hz"), "{}", stderr(&o));
    let o = spinelab(&["emg", "--order", "0", "--out"], &[&out, &input]);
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
    assert_eq!(h, "t,Noraxon Ultium EMG - LES,Noraxon Ultium EMG - TES");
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
