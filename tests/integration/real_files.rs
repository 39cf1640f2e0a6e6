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
    // in memory and streamed (`--stream`), against the same scipy vectors
    for stream in [false, true] {
        emg_rms_matches_scipy(&real, &dir, &r, stream);
    }
    std::fs::remove_dir_all(dir).unwrap();
}

fn emg_rms_matches_scipy(real: &Path, dir: &Path, r: &serde_json::Value, stream: bool) {
    let out = dir.join(format!("rms-{stream}.csv"));
    let status = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .arg("emg")
        .arg(real.join("kineticstoolkit/emg_biceps_brachii.csv"))
        .args(["--stage", "rms", "--force", "--out"])
        .arg(&out)
        .args(stream.then_some("--stream"))
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,BicepsBrachiiR [V]"));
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
    w.report(&format!(
        "spinelab emg{} on the real Delsys EMG vs scipy (relative to the peak)",
        if stream { " --stream" } else { "" }
    ));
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
fn delsys_exports_match_the_reference_script() {
    // fixtures/ref/delsys.json comes from tools/delsys_ref.py (the csv
    // module, cross-checked with the `delsys` package): per file the format,
    // the signals read and not read, and two channels' rate, start, samples
    // and first and last values in SI
    let Some(real) = real_data() else { return };
    let text =
        std::fs::read_to_string(crate::common::root().join("fixtures/ref/delsys.json")).unwrap();
    let reference: serde_json::Value = serde_json::from_str(&text).unwrap();
    let files = reference.as_object().unwrap();
    assert_eq!(files.len(), 7);
    for (name, want) in files {
        let path = real.join("delsys-namburi").join(name);
        let format = ingest::detect(&path).unwrap().name();
        assert_eq!(format, want["format"], "{name}");
        let e = ingest::delsys::read(&path).unwrap();
        assert_eq!(e.signals.len() as u64, want["signals"], "{name}");
        let n: usize = e.signals.iter().map(|s| s.channels.len()).sum();
        assert_eq!(n as u64, want["channels"], "{name}");
        assert_eq!(e.unread.len() as u64, want["unread"], "{name}");
        for c in want["channels_checked"].as_array().unwrap() {
            let cname = c["name"].as_str().unwrap();
            let (s, ch) = e
                .signals
                .iter()
                .find_map(|s| {
                    s.channels
                        .iter()
                        .find(|ch| ch.name == cname)
                        .map(|ch| (s, ch))
                })
                .unwrap_or_else(|| panic!("{name}: no channel `{cname}`"));
            let close = |a: f64, b: &serde_json::Value| {
                let b = b.as_f64().unwrap();
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                    "{name} {cname}: {a} vs {b}"
                );
            };
            close(s.rate_hz, &c["rate_hz"]);
            close(s.start_s, &c["start_s"]);
            assert_eq!(ch.data.len() as u64, c["samples"], "{name} {cname}");
            close(ch.data[0], &c["first"]);
            close(*ch.data.last().unwrap(), &c["last"]);
        }
    }
}

#[test]
fn delsys_exports_give_the_trial_their_emg() {
    // the trial model gets the signal with the most EMG channels, in volts;
    // link devices are listed as not read
    let Some(real) = real_data() else { return };
    let dir = real.join("delsys-namburi");
    let (s, m) = ingest::read_parts(&dir.join("discover170.csv"), &IngestCfg::default()).unwrap();
    assert!(m.is_none());
    let s = s.unwrap();
    assert_eq!(s.rate_hz, 17.0 / 0.0135);
    let emg = s.channels.iter().filter(|c| c.component == "EMG 1").count();
    assert_eq!(emg, 12);
    let es = s
        .resolve("Snaplead 36 01392 (62174): EMG 1")
        .expect("the lower erector spinae of the channel map");
    assert_eq!(s.channels[es].unit.si_name(), "V");
    let link = ingest::delsys::read(&dir.join("discover164_link.csv")).unwrap();
    assert!(
        link.unread
            .iter()
            .all(|(n, _, _)| n.starts_with("VO2 Master") || n.starts_with("HR Strap"))
    );
    assert_eq!(link.unread.len(), 11);
}

#[test]
fn delsys_on_the_command_line() {
    // inspect names the format, the notes and what was not read; emg runs on
    // the channels of one rate and refuses a mix; convert refuses to drop
    // the other rates
    let Some(real) = real_data() else { return };
    let dir = real.join("delsys-namburi");
    let bin = env!("CARGO_BIN_EXE_spinelab");
    let out = Command::new(bin)
        .args(["inspect", "--json"])
        .arg(dir.join("discover164_link.csv"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["format"], "delsys-discover");
    assert_eq!(j["sections"].as_array().unwrap().len(), 4);
    assert_eq!(j["unread"].as_array().unwrap().len(), 11);
    assert!(
        j["notes"][1]
            .as_str()
            .unwrap()
            .contains("Collection Length 0.1125 s")
    );
    let tmp = std::env::temp_dir().join(format!("spinelab-delsys-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let csv = tmp.join("emg.csv");
    let run = |channels: &str| {
        Command::new(bin)
            .arg("emg")
            .arg(dir.join("emgworks.csv"))
            .args([
                "--channels",
                channels,
                "--stage",
                "rectified",
                "--force",
                "--out",
            ])
            .arg(&csv)
            .output()
            .unwrap()
    };
    let ok = run("EMG 2,EMG 5");
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 201);
    let head = text.lines().next().unwrap();
    assert!(
        head.starts_with("t,Avanti sensor 2: EMG 2 [")
            && head.contains(",Snap-Lead sensor 5: EMG 5 ["),
        "{head}"
    );
    let mixed = run("EMG 1,EMG 2");
    assert_eq!(mixed.status.code(), Some(2));
    let e = String::from_utf8_lossy(&mixed.stderr);
    assert!(
        e.contains("`EMG 1` is sampled at 1925.9259 Hz and `EMG 2` at 1259.2593 Hz"),
        "{e}"
    );
    let conv = Command::new(bin)
        .arg("convert")
        .arg(dir.join("discover164_mvc.csv"))
        .arg(tmp.join("x.c3d"))
        .output()
        .unwrap();
    assert_eq!(conv.status.code(), Some(2));
    let e = String::from_utf8_lossy(&conv.stderr);
    assert!(
        e.contains("holds channels at 2 rates (2148.148 Hz: 8 channels; 2222.222 Hz: 1 channel)"),
        "{e}"
    );
    assert!(!tmp.join("x.c3d").exists());
    std::fs::remove_dir_all(&tmp).unwrap();
}
