//! The readers on the public files of `../shared/data/real/` (see its README for
//! each file's origin and the counts checked here). A missing folder fails them,
//! unless `SPINELAB_WITHOUT_SHARED=1` skips them knowingly (with a notice).

use std::path::{Path, PathBuf};
use std::process::Command;

use spinelab::ingest::IngestCfg;
use spinelab::ingest::vicon_csv::{self, SectionKind, ViconOptions};
use spinelab::ingest::{self, ErrorKind, tidy_csv};
use spinelab::kinematics::gaps::gap_runs;

use crate::common::real_data;

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

#[test]
fn pyomeca_markers_csv_counts() {
    let Some(real) = real_data() else { return };
    let path = real.join("pyomeca/markers.csv");
    let v = vicon_csv::read(&path, &ViconOptions::default()).unwrap();
    assert_eq!(v.sections.len(), 1);
    let s = &v.sections[0];
    assert_eq!(s.name, "Trajectories");
    assert_eq!(s.kind, SectionKind::Markers);
    assert_eq!(s.rate_hz, 100.0);
    assert_eq!(s.frames, 580);
    assert_eq!(s.first_frame, 1);
    let m = v.markers(&path).unwrap().unwrap();
    assert_eq!(m.names.len(), 51);
    assert_eq!(&m.names[..2], ["gauche_ext", "gauche_int"]);
    assert!(m.names.contains(&"ASISr".to_string()) && m.names.contains(&"LATH".to_string()));
    // 915 empty cells = 305 gap point-frames, grouped by marker
    let per_marker: Vec<(String, usize)> = (0..m.names.len())
        .map(|k| {
            (
                m.names[k].clone(),
                gap_runs(&m, k).iter().map(|r| r.1).sum(),
            )
        })
        .collect();
    let total: usize = per_marker.iter().map(|(_, n)| n).sum();
    assert_eq!(total, 305);
    let get = |name: &str| per_marker.iter().find(|(n, _)| n == name).unwrap().1;
    assert_eq!(get("gauche_ext"), 6);
    assert_eq!(get("STERr"), 32);
    assert_eq!(get("ASISr"), 0);
    // frame 119, LASTC is a gap (README example)
    let k = m.index("LASTC").unwrap();
    assert!(m.positions[k][118][0].is_nan());
    // mm -> m once
    let asis = m.positions[m.index("ASISr").unwrap()][0];
    assert!((asis[0] - 0.667120).abs() < 1e-12, "{asis:?}");
    // prefixes kept on request
    let kept = vicon_csv::read(
        &path,
        &ViconOptions {
            keep_subject_prefix: true,
        },
    )
    .unwrap();
    let names = kept.markers(&path).unwrap().unwrap().names;
    assert_eq!(names[0], "boite:gauche_ext");
    assert_eq!(names[8], "Daphnee:ASISr");
}

#[test]
fn pyomeca_analogs_csv_counts() {
    let Some(real) = real_data() else { return };
    let path = real.join("pyomeca/analogs.csv");
    let v = vicon_csv::read(&path, &ViconOptions::default()).unwrap();
    let s = &v.sections[0];
    assert_eq!(s.name, "Devices");
    assert_eq!(s.kind, SectionKind::Analog);
    assert_eq!(s.rate_hz, 2000.0);
    assert_eq!(s.samples(), 11_600);
    assert_eq!(s.per_frame, 20);
    assert_eq!(s.frames, 580);
    assert_eq!(s.columns.len(), 38);
    assert!(s.columns.iter().all(|c| c.unit.declared == "V"));
    // the camera rate follows from the sub frames
    assert_eq!(v.camera_rate(), Some(100.0));
    let sig = v.signal().unwrap();
    assert_eq!(
        sig.channels[6].name,
        "Imported Delsys Trigno EMG 2.0 - Sensor 1 - EMG1"
    );
    // look-up by component where unambiguous
    assert_eq!(sig.resolve("EMG1"), Ok(6));
    assert_eq!(sig.resolve("IM EMG1"), Ok(22));
    assert_eq!(sig.channels[6].data[0], -2.61e-5);
    // the last sub frame of the Voltage columns is 0 (README), never a gap
    assert_eq!(sig.channels[0].data[11_599], 0.0);
    assert!(
        sig.channels
            .iter()
            .all(|c| c.data.iter().all(|v| !v.is_nan()))
    );
}

#[test]
fn inspect_json_on_the_real_exports() {
    let Some(real) = real_data() else { return };
    let out = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .args(["inspect", "--json"])
        .arg(real.join("pyomeca/markers.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["format"], "vicon-csv");
    let s = &v["sections"][0];
    assert_eq!(s["name"], "Trajectories");
    assert_eq!(s["kind"], "markers");
    assert_eq!(s["rate_hz"], 100.0);
    assert_eq!(s["frames"], 580);
    assert_eq!(s["first_frame"], 1);
    let ch = s["channels"].as_array().unwrap();
    assert_eq!(ch.len(), 51);
    assert_eq!(
        ch.iter()
            .map(|c| c["gap_frames"].as_u64().unwrap())
            .sum::<u64>(),
        305
    );
    let asis = ch.iter().find(|c| c["name"] == "ASISr").unwrap();
    assert_eq!(asis["unit"], "m");
    assert_eq!(asis["file_unit"], "mm");
    let out = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .args(["inspect", "--json"])
        .arg(real.join("pyomeca/analogs.csv"))
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["sections"][0]["kind"], "analog");
    assert_eq!(v["sections"][0]["frames"], 11_600);
}

#[test]
fn kineticstoolkit_emg_is_a_tidy_csv() {
    let Some(real) = real_data() else { return };
    let path = real.join("kineticstoolkit/emg_biceps_brachii.csv");
    assert_eq!(ingest::detect(&path).unwrap(), ingest::Format::TidyCsv);
    let t = tidy_csv::read(&path, &tidy_csv::TidyOptions::default()).unwrap();
    let s = t.signal.unwrap();
    assert_eq!(s.channels[0].name, "BicepsBrachiiR");
    assert_eq!(s.len(), 6534);
    assert!((s.start_s - 20.6711).abs() < 1e-12);
    assert!((s.rate_hz - 1926.0).abs() < 1.0, "{}", s.rate_hz);
    assert_eq!(s.channels[0].data[0], -1.23e-5);
}

#[test]
fn emg_command_on_real_emg_matches_scipy() {
    let Some(real) = real_data() else { return };
    let r = crate::common::reference("real_emg.json");
    let dir = std::env::temp_dir().join(format!("spinelab-real-emg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("rms.csv");
    let status = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .arg("emg")
        .arg(real.join("kineticstoolkit/emg_biceps_brachii.csv"))
        .args(["--stage", "rms", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,BicepsBrachiiR"));
    let got: Vec<f64> = lines
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let want = crate::common::nums(&r["rms"]);
    let step = r["step"].as_u64().unwrap() as usize;
    let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut w = crate::common::Worst::default();
    for (k, e) in want.iter().enumerate() {
        w.check("real EMG rms", got[k * step] / scale, e / scale, 1e-10);
    }
    w.report("spinelab emg on the real Delsys EMG vs scipy (relative to the peak)");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn every_real_file_reads_or_fails_cleanly() {
    let Some(real) = real_data() else { return };
    let mut files = Vec::new();
    files_under(&real, &mut files);
    files.sort();
    let cfg = IngestCfg::default();
    let (mut ok, mut refused) = (0, 0);
    for f in &files {
        let ext = f
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if !matches!(ext.as_str(), "csv" | "mcap" | "c3d") {
            continue;
        }
        // never a panic: either the trial model or an error naming the file
        match std::panic::catch_unwind(|| ingest::read_parts(f, &cfg)) {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                refused += 1;
                let msg = e.to_string();
                assert!(msg.starts_with(&f.display().to_string()), "{msg}");
                if ext == "c3d" {
                    // the three that cannot be read (see c3d.rs)
                    assert!(matches!(e.kind, ErrorKind::C3d { .. }), "{msg}");
                    let name = f.file_name().unwrap().to_string_lossy();
                    assert!(
                        ["bad_parameter_section.c3d", "Optotrak.c3d", "MACsample.c3d"]
                            .contains(&name.as_ref()),
                        "{msg}"
                    );
                }
            }
            Err(_) => panic!("{}: the reader panicked", f.display()),
        }
    }
    println!("real files: {ok} read, {refused} refused with a message");
    assert!(ok >= 42 && refused > 400);
}

#[test]
fn delsys_exports_are_refused_naming_their_layout() {
    // not read yet (issue 18): each of the folder's exports is refused with
    // the layout it has, not a tidy-CSV error on its first line
    let Some(real) = real_data() else { return };
    let dir = real.join("delsys-namburi");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        let e = ingest::read_parts(&p, &IngestCfg::default())
            .unwrap_err()
            .to_string();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let which = if name.starts_with("emgworks") {
            "EMGworks"
        } else {
            "Trigno Discover"
        };
        assert!(
            e.contains(&format!(
                "a Delsys {which} export, which spinelab does not read yet"
            )),
            "{e}"
        );
        seen += 1;
    }
    assert_eq!(seen, 7);
}
