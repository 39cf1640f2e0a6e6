//! The C3D reader on the real files of `../shared/data/real`: against py-c3d
//! (`tools/c3d_ref.py` -> `fixtures/ref/c3d.json`), across the six encodings of
//! one trial, against the Nexus CSV export of the same trial, and on damaged
//! copies (errors with a byte offset, never a panic).

use std::path::Path;

use spinelab::ingest::IngestCfg;
use spinelab::ingest::c3d::{self, C3d};
use spinelab::ingest::{self, ErrorKind};

use crate::common::{Lcg, num, nums, real_data, reference};

/// The same markers and analogs, bit for bit (NaN gaps included).
fn same_bits(a: &C3d, b: &C3d) -> bool {
    let pos = |c: &C3d| {
        c.markers.as_ref().map(|m| {
            let bits: Vec<u64> = m
                .positions
                .iter()
                .flatten()
                .flatten()
                .map(|v| v.to_bits())
                .collect();
            (m.names.clone(), m.rate_hz, m.first_frame, bits)
        })
    };
    let ana = |c: &C3d| {
        c.analog.as_ref().map(|s| {
            let chans: Vec<(String, String, Vec<u64>)> = s
                .channels
                .iter()
                .map(|ch| {
                    (
                        ch.name.clone(),
                        ch.unit.declared.clone(),
                        ch.data.iter().map(|v| v.to_bits()).collect(),
                    )
                })
                .collect();
            (s.rate_hz, s.start_s, chans)
        })
    };
    pos(a) == pos(b) && ana(a) == ana(b)
}

fn read(real: &Path, rel: &str) -> C3d {
    c3d::read(&real.join(rel), false).unwrap_or_else(|e| panic!("{e}"))
}

/// Relative difference, against the larger magnitude (at least `floor`).
fn rel(a: f64, b: f64, floor: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(floor)
}

#[test]
fn every_file_py_c3d_reads_gives_its_numbers() {
    // Tolerance: py-c3d scales int16 points and analog samples in float32
    // (~6e-8 relative per value); the sums here are of up to 10^5 values,
    // so 1e-5 of the sum's magnitude (at least the largest value's) is room
    // for that, and far below any misread sample, scale or offset.
    let Some(real) = real_data() else { return };
    let r = reference("c3d.json");
    let files = r["files"].as_object().unwrap();
    let (mut compared, mut worst_pt, mut worst_an) =
        (0, (0.0f64, String::new()), (0.0f64, String::new()));
    let mut with_events = 0;
    for (rel_path, want) in files {
        if want.get("skipped").is_some() {
            continue;
        }
        let c = read(&real, rel_path);
        compared += 1;
        assert_eq!(
            c.frames,
            want["frames"].as_u64().unwrap() as usize,
            "{rel_path}"
        );
        assert_eq!(
            c.first_frame,
            want["first_frame"].as_i64().unwrap(),
            "{rel_path}"
        );
        assert_eq!(c.rate_hz, num(&want["point_rate"]), "{rel_path}");
        let points = want["points"].as_array().unwrap();
        if c.markers.is_some() {
            // model outputs (POINT:ANGLES etc.) left out, every marker kept
            assert_eq!(
                c.marker_points.len() as u64,
                want["marker_points"].as_u64().unwrap(),
                "{rel_path}: marker points kept"
            );
        }
        if let Some(m) = &c.markers {
            let to_file = 1.0 / spinelab::units::parse_unit(&c.point_unit).unwrap().to_si;
            for (k, &i) in c.marker_points.iter().enumerate() {
                let p = &points[i];
                let gaps = m.gap_frames(k);
                assert_eq!(
                    gaps,
                    p["gaps"].as_u64().unwrap() as usize,
                    "{rel_path} point {i}"
                );
                let valid: Vec<[f64; 3]> = m.positions[k]
                    .iter()
                    .filter(|v| !v[0].is_nan())
                    .copied()
                    .collect();
                let sum: f64 = valid.iter().map(|v| (v[0] + v[1] + v[2]) * to_file).sum();
                let mag: f64 = valid
                    .iter()
                    .map(|v| (v[0].abs() + v[1].abs() + v[2].abs()) * to_file)
                    .sum();
                let d = (sum - num(&p["sum"])).abs() / mag.max(1e-30);
                if d > worst_pt.0 {
                    worst_pt = (d, format!("{rel_path} point {i} sum"));
                }
                assert!(d < 1e-5, "{rel_path} point {i}: sum {sum} vs {}", p["sum"]);
                // per axis (an x/y swap keeps the total) and at sampled frames
                // (a frame-order error keeps every sum)
                for (a, want) in nums(&p["sum_axes"]).iter().enumerate() {
                    let got: f64 = valid.iter().map(|v| v[a] * to_file).sum();
                    let mag: f64 = valid.iter().map(|v| v[a].abs() * to_file).sum();
                    let d = (got - want).abs() / mag.max(1e-30);
                    assert!(
                        d < 1e-5,
                        "{rel_path} point {i} axis {a}: sum {got} vs {want}"
                    );
                }
                for at in p["frames_at"].as_array().unwrap() {
                    let at = nums(at);
                    let f = at[0] as usize;
                    for a in 0..3 {
                        let d = rel(m.positions[k][f][a] * to_file, at[1 + a], 1e-3);
                        assert!(d < 1e-6, "{rel_path} point {i} frame {f} axis {a}: {d:e}");
                    }
                }
                if let Some(first) = p["first"].as_array() {
                    for a in 0..3 {
                        let d = rel(valid[0][a] * to_file, num(&first[a]), 1e-3);
                        assert!(d < 1e-6, "{rel_path} point {i} first {a}: {d:e}");
                    }
                }
            }
        } else {
            assert!(
                points.is_empty() || c.frames == 0,
                "{rel_path}: points not read"
            );
        }
        let analogs = want["analogs"].as_array().unwrap();
        match &c.analog {
            Some(s) => {
                assert_eq!(
                    s.channels.len(),
                    analogs.len(),
                    "{rel_path}: analog channels"
                );
                let spf = want["analog_per_frame"].as_u64().unwrap() as f64;
                assert_eq!(s.rate_hz, c.rate_hz * spf, "{rel_path}");
                for (ch, a) in s.channels.iter().zip(analogs) {
                    let to_file = 1.0 / ch.unit.to_si;
                    let sum: f64 = ch.data.iter().map(|v| v * to_file).sum();
                    let mag: f64 = ch.data.iter().map(|v| (v * to_file).abs()).sum();
                    let d = (sum - num(&a["sum"])).abs() / mag.max(1e-30);
                    if d > worst_an.0 {
                        worst_an = (d, format!("{rel_path} {}", ch.name));
                    }
                    assert!(
                        d < 1e-5 || mag == 0.0,
                        "{rel_path} {}: {sum} vs {}",
                        ch.name,
                        a["sum"]
                    );
                    let d = rel(ch.data[0] * to_file, num(&a["first"]), 1e-9);
                    assert!(d < 1e-6, "{rel_path} {} first: {d:e}", ch.name);
                }
            }
            None => assert!(analogs.is_empty(), "{rel_path}: analogs not read"),
        }
        // EVENT:CONTEXTS, LABELS and TIMES (60 min + s) as py-c3d reads them
        let events = want["events"].as_array().unwrap();
        assert_eq!(c.events.len(), events.len(), "{rel_path}: events");
        for (e, w) in c.events.iter().zip(events) {
            let key = (e.context.as_str(), e.label.as_str());
            assert_eq!(
                key,
                (w["context"].as_str().unwrap(), w["label"].as_str().unwrap())
            );
            assert_eq!(
                e.time_s,
                num(&w["time_s"]),
                "{rel_path}: {} {}",
                e.context,
                e.label
            );
        }
        with_events += usize::from(!events.is_empty());
    }
    assert!(with_events >= 6, "{with_events} files with events");
    println!(
        "C3D vs py-c3d: {compared} files ({with_events} with events); largest relative deviation of a point sum {:e} ({}), of an analog sum {:e} ({})",
        worst_pt.0, worst_pt.1, worst_an.0, worst_an.1
    );
    assert!(compared >= 30, "{compared}");
}

#[test]
fn one_trial_in_six_encodings_gives_the_same_numbers() {
    // Intel, MIPS and DEC, int and float: each kind bit-identical across the
    // processors; int against float to the int scale's resolution
    let Some(real) = real_data() else { return };
    let get = |k: &str| read(&real, &format!("btkdata/c3d.org/sample01/Eb015{k}.c3d"));
    let (pi, si, vi) = (get("pi"), get("si"), get("vi"));
    let (pr, sr, vr) = (get("pr"), get("sr"), get("vr"));
    assert_eq!(
        (pi.encoding.name(), si.encoding.name(), vi.encoding.name()),
        ("Intel", "MIPS", "DEC")
    );
    for (a, b) in [(&pi, &si), (&pi, &vi), (&pr, &sr), (&pr, &vr)] {
        assert!(same_bits(a, b), "{:?} vs {:?}", a.encoding, b.encoding);
    }
    assert!(!pi.float && pr.float);
    let (mi, mr) = (pi.markers.as_ref().unwrap(), pr.markers.as_ref().unwrap());
    let mut worst = 0.0f64;
    for (a, b) in crate::common::zip_eq(&mi.positions, &mr.positions, "markers") {
        for (p, q) in crate::common::zip_eq(a, b, "frames") {
            for k in 0..3 {
                assert_eq!(p[k].is_nan(), q[k].is_nan());
                if !p[k].is_nan() {
                    worst = worst.max((p[k] - q[k]).abs());
                }
            }
        }
    }
    // the int file's scale (POINT:SCALE) bounds the difference
    println!("Eb015 int vs float points: largest difference {worst:e} m");
    assert!(worst < 1e-4, "{worst}");
    let (ai, ar) = (pi.analog.unwrap(), pr.analog.unwrap());
    for (a, b) in crate::common::zip_eq(&ai.channels, &ar.channels, "channels") {
        assert_eq!(a.name, b.name);
        for (x, y) in crate::common::zip_eq(&a.data, &b.data, "samples") {
            assert!(
                (x - y).abs() <= 1e-6 * x.abs().max(1e-3),
                "{}: {x} vs {y}",
                a.name
            );
        }
    }
}

#[test]
fn the_c3d_and_its_nexus_csv_exports_agree() {
    // pyomeca: markers.csv and analogs.csv are Nexus exports of
    // markers_analogs.c3d rounded to 6 significant digits, so every value
    // agrees to half a unit of its 6th digit. (The data README gives 6e-4 mm
    // as the largest marker difference; py-c3d shows 5.0e-3 mm too, at frame
    // 278 of the 5th marker: 1041.795 mm in the C3D, `1041.8` in the CSV.)
    let Some(real) = real_data() else { return };
    let cfg = IngestCfg::default();
    let (s3, m3) = ingest::read_parts(&real.join("pyomeca/markers_analogs.c3d"), &cfg).unwrap();
    let (_, mc) = ingest::read_parts(&real.join("pyomeca/markers.csv"), &cfg).unwrap();
    let (sc, _) = ingest::read_parts(&real.join("pyomeca/analogs.csv"), &cfg).unwrap();
    let (m3, mc) = (m3.unwrap(), mc.unwrap());
    assert_eq!(m3.names, mc.names);
    assert_eq!(
        (m3.rate_hz, m3.first_frame, m3.frames()),
        (mc.rate_hz, mc.first_frame, mc.frames())
    );
    let mut worst = 0.0f64;
    for (a, b) in crate::common::zip_eq(&m3.positions, &mc.positions, "markers") {
        for (p, q) in crate::common::zip_eq(a, b, "frames") {
            for k in 0..3 {
                assert_eq!(p[k].is_nan(), q[k].is_nan());
                if !p[k].is_nan() {
                    worst = worst.max((p[k] - q[k]).abs());
                    let six_digits = (p[k] - q[k]).abs() <= 5.0001e-6 * q[k].abs();
                    assert!(six_digits, "{} vs {}", p[k], q[k]);
                }
            }
        }
    }
    println!(
        "markers_analogs.c3d vs markers.csv: largest difference {:e} mm",
        worst * 1e3
    );
    let (s3, sc) = (s3.unwrap(), sc.unwrap());
    assert_eq!(
        (s3.rate_hz, s3.len(), s3.start_s),
        (sc.rate_hz, sc.len(), sc.start_s)
    );
    let (mut worst, mut worst_emg) = (0.0f64, 0.0f64);
    for ch in &sc.channels {
        // the CSV's component is the text after the C3D label's last `.`
        let k = s3
            .resolve(&ch.component)
            .unwrap_or_else(|e| panic!("{}: {e:?}", ch.component));
        for (x, y) in crate::common::zip_eq(&s3.channels[k].data, &ch.data, "samples") {
            let d = (x - y).abs();
            worst = worst.max(d);
            if ch.component.contains("EMG") {
                worst_emg = worst_emg.max(d);
            }
            // Nexus writes 6 significant digits, but E notation (below 1e-4)
            // with 3 (`-2.61E-05`): half a unit of the last digit either way
            // (and the C3D value is a float32: a tie may round either way)
            let tol = (5.0001e-6 * y.abs()).max(5.1e-8);
            assert!(d <= tol, "{}: {x} vs {y}", ch.name);
        }
    }
    println!(
        "markers_analogs.c3d vs analogs.csv: largest difference {worst:e} V, {worst_emg:e} V on the EMG channels"
    );
    assert!(worst_emg <= 5.1e-8, "{worst_emg}");
}

#[test]
fn files_other_readers_get_wrong_or_refuse() {
    let Some(real) = real_data() else { return };
    // 922 channels, labels over LABELS..LABELS4, ANALOG:RATE 1 against 100 Hz
    let c = read(&real, "kineticstoolkit/many_analogs.c3d");
    let a = c.analog.unwrap();
    assert_eq!((a.channels.len(), a.rate_hz), (922, 100.0));
    assert!(a.channels.iter().all(|ch| !ch.name.starts_with("Channel")));
    // first frame 153; `mm/s²` in Latin-1; Plug-in Gait outputs are not markers
    let c = read(&real, "kineticstoolkit/walk.c3d");
    let m = c.markers.unwrap();
    assert_eq!((m.first_frame, m.frames()), (153, 221));
    assert!(m.index("LASI").is_some() && m.index("LHipAngles").is_none());
    assert!((m.start_s - 152.0 / 100.0).abs() < 1e-12);
    let a = c.analog.unwrap();
    assert!(a.channels.iter().any(|ch| ch.unit.declared == "mm/s²"));
    let emg = a.resolve("IM EMG1").unwrap();
    assert_eq!(
        a.channels[emg].unit.quantity,
        spinelab::units::Quantity::Voltage
    );
    // no points at all: analogs only
    let c = read(&real, "ezc3d-testFiles/Kistler.c3d");
    assert!(c.markers.is_none());
    assert_eq!(c.analog.unwrap().rate_hz, 600.0);
    // ANALOG:OFFSET stored as floats, DATA_START 0 in the parameters
    let c = read(&real, "btkdata/c3d.org/sample13/Dance.c3d");
    assert_eq!((c.frames, c.markers.unwrap().names.len()), (499, 40));
    // the header's data pointers at unusual blocks: the same as Eb015pi
    let base = read(&real, "btkdata/c3d.org/sample01/Eb015pi.c3d");
    for k in ["TESTAPI", "TESTBPI", "TESTCPI", "TESTDPI"] {
        let c = read(&real, &format!("btkdata/c3d.org/sample08/{k}.c3d"));
        assert!(same_bits(&c, &base), "{k}");
    }
    // a corrupt parameter section, a header that declares 1149 frames where
    // the file holds 29, and a header scale that POINT:SCALE contradicts (py-c3d
    // refuses that one too): errors with the byte offset
    for (f, says) in [
        (
            "btkdata/c3d.org/sample18/bad_parameter_section.c3d",
            "offset to the next parameter is negative",
        ),
        (
            "btkdata/c3d.org/sample06/MACsample.c3d",
            "scale factor 0.05511364 and POINT:SCALE 0.021541154 disagree",
        ),
        (
            "ezc3d-testFiles/Optotrak.c3d",
            "declares 1149 frames of 864 bytes from byte 3584, but the file holds 29 whole frames",
        ),
    ] {
        let e = c3d::read(&real.join(f), false).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e.kind, ErrorKind::C3d { .. }) && msg.contains(says),
            "{msg}"
        );
        assert!(
            msg.starts_with(&real.join(f).display().to_string()),
            "{msg}"
        );
    }
}

#[test]
fn damaged_c3d_copies_fail_with_an_offset_never_a_panic() {
    // every cut of a small real file, and bit flips anywhere in two files
    let Some(real) = real_data() else { return };
    let (mut cuts, mut flips, mut flip_errors) = (0, 0, 0);
    let small = std::fs::read(real.join("ezc3d-testFiles/FP_Type3.c3d")).unwrap();
    // the file is padded to whole 512-byte blocks after its last frame
    let end = {
        let c = c3d::parse(&small, false).unwrap();
        let a = c.analog.unwrap();
        let spf = (a.rate_hz / c.rate_hz) as usize;
        let words = 4 * c.markers.unwrap().names.len() + a.channels.len() * spf;
        let start = u16::from_le_bytes([small[16], small[17]]) as usize;
        (start - 1) * 512 + c.frames * words * 4
    };
    for cut in 0..end {
        let r = std::panic::catch_unwind(|| c3d::parse(&small[..cut], false));
        let e = r
            .unwrap_or_else(|_| panic!("cut at {cut}: panic"))
            .expect_err("a cut file");
        assert!(
            e.offset as usize <= cut && !e.message.is_empty(),
            "cut {cut}: {e:?}"
        );
        cuts += 1;
    }
    let mut rng = Lcg(7);
    for f in [
        "ezc3d-testFiles/FP_Type3.c3d",
        "btkdata/c3d.org/sample02/DEC_INT.C3D",
    ] {
        let good = std::fs::read(real.join(f)).unwrap();
        for _ in 0..1500 {
            let mut bad = good.clone();
            // most flips in the header and parameters, where they change the layout
            let span = if rng.below(4) == 0 {
                bad.len()
            } else {
                bad.len().min(4096)
            };
            let at = rng.below(span);
            bad[at] ^= 1 << rng.below(8);
            let r = std::panic::catch_unwind(|| c3d::parse(&bad, false));
            match r.unwrap_or_else(|_| panic!("{f}: flip at {at}: panic")) {
                // a flip in a sample is a valid file with another value
                Ok(_) => {}
                Err(e) => {
                    assert!(
                        !e.message.is_empty() && (e.offset as usize) <= bad.len(),
                        "{f}: flip at {at}: {e:?} (the offset must lie in the file or at its end)"
                    );
                    flip_errors += 1;
                }
            }
            flips += 1;
        }
    }
    println!(
        "damaged C3D copies: {cuts} cuts (all errors), {flips} bit flips ({flip_errors} errors), 0 panics"
    );
}

#[test]
fn a_study_converted_to_c3d_gives_the_same_metrics_to_float_precision() {
    // The fixture study's Vicon CSV trials written as C3D (32-bit float
    // samples), run end to end: every per-trial metric within 5e-6 relative
    // (floor 1 in the metric's unit) of the CSV run's. Float32 holds the CSV's
    // 5-7 digit values to ~6e-8; angles, torques and spectra amplify that
    // (measured: 2.3e-6 at most on this fixture; the bound is twice that).
    let fixture = crate::common::root().join("fixtures/study-small");
    let files = crate::common::study_files(&fixture);
    let c3d_files = spinelab::run::convert::study_to_c3d(files).unwrap();
    assert!(
        c3d_files
            .iter()
            .all(|(p, _)| p.extension().is_none_or(|e| e != "csv"))
    );
    let tmp = std::env::temp_dir().join(format!("spinelab-c3d-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let study = tmp.join("study");
    spinelab::run::write_files(&study, &c3d_files).unwrap();
    let run = crate::common::run_quiet;
    run(&fixture, &tmp.join("out-csv"));
    run(&study, &tmp.join("out-c3d"));
    let (mut cells, mut worst) = (0, 0.0f64);
    for e in std::fs::read_dir(tmp.join("out-csv/sessions")).unwrap() {
        let s = e.unwrap().path();
        let name = s.file_name().unwrap();
        let a = std::fs::read_to_string(s.join("trials.csv")).unwrap();
        let b = std::fs::read_to_string(tmp.join("out-c3d/sessions").join(name).join("trials.csv"))
            .unwrap();
        assert_eq!(a.lines().count(), b.lines().count());
        for (la, lb) in a.lines().zip(b.lines()) {
            let (ca, cb): (Vec<&str>, Vec<&str>) =
                (la.split(',').collect(), lb.split(',').collect());
            assert_eq!(ca[..ca.len() - 1], cb[..cb.len() - 1], "the rows' keys");
            let (x, y) = (ca[ca.len() - 1], cb[cb.len() - 1]);
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) if !x.is_nan() => {
                    let d = (x - y).abs() / x.abs().max(y.abs()).max(1.0);
                    worst = worst.max(d);
                    assert!(d <= 5e-6, "{la} vs {lb}");
                    cells += 1;
                }
                _ => assert_eq!(x, y),
            }
        }
    }
    assert!(cells > 100, "{cells}");
    println!("CSV and C3D study: {cells} trial metrics, largest relative difference {worst:e}");
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// Every `.c3d` file under `dir`, sorted.
fn c3d_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            c3d_files(&p, out);
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("c3d")) {
            out.push(p);
        }
    }
    out.sort();
}

/// What a conversion must keep of an analog channel: name, unit as
/// declared, its quantity and factor, description.
fn channel_keys(s: &spinelab::model::Signal) -> Vec<(String, String, String, String)> {
    s.channels
        .iter()
        .map(|c| {
            let u = &c.unit;
            let unit = format!("{:?} {}", u.quantity, u.to_si);
            (
                c.name.clone(),
                u.declared.clone(),
                unit,
                c.description.clone(),
            )
        })
        .collect()
}

/// A marker's description (empty where the file has none).
fn described(m: &spinelab::model::Markers, k: usize) -> &str {
    m.descriptions.get(k).map_or("", String::as_str)
}

#[test]
fn real_c3d_files_survive_mcap_and_c3d_round_trips() {
    // Every real C3D spinelab reads: C3D -> MCAP -> model must be the model
    // read from the C3D bit for bit (labels, declared units, descriptions,
    // values); that model -> C3D -> model the same up to float32 (the C3D
    // writer stores 32-bit floats: 1.2e-7 relative of the channel's largest
    // value, doubled). Markers: names, descriptions, gaps, positions.
    let Some(real) = real_data() else { return };
    let mut files = Vec::new();
    c3d_files(&real, &mut files);
    let (mut through_mcap, mut through_c3d, mut refused) = (0, 0, Vec::<String>::new());
    let (mut described_channels, mut not_volts, mut described_markers, mut events) = (0, 0, 0, 0);
    for path in &files {
        let Ok(c) = c3d::read(path, false) else {
            continue; // the files spinelab refuses are checked elsewhere
        };
        let name = path.strip_prefix(&real).unwrap().display().to_string();
        let (sig, mk) = (c.analog.as_ref(), c.markers.as_ref());
        let chans = sig.iter().flat_map(|s| &s.channels);
        described_channels += chans.clone().filter(|c| !c.description.is_empty()).count();
        not_volts += chans.filter(|c| c.unit.declared != "V").count();
        described_markers += mk.map_or(0, |m| {
            m.descriptions.iter().filter(|d| !d.is_empty()).count()
        });
        events += mk.map_or(0, |m| m.events.len());
        let back = match spinelab::run::convert::to_mcap(sig, mk, Default::default()) {
            Ok(bytes) => {
                let len = bytes.len() as u64;
                let cursor = std::io::Cursor::new(bytes);
                let back = spinelab::ingest::mcap::profile::read_in(cursor, len, Path::new("x"))
                    .unwrap_or_else(|e| panic!("{name} -> MCAP: {e}"));
                let (s2, m2) = (back.signal.as_ref(), back.markers.as_ref());
                same_trial_through_mcap(&name, sig, mk, s2, m2);
                through_mcap += 1;
                Some(back)
            }
            Err(e) => {
                // only what the profile cannot hold, said so
                assert!(e.to_string().contains("would be lost"), "{name}: {e}");
                refused.push(format!("{name} as MCAP: {e}"));
                None
            }
        };
        // the trial read back from MCAP (or the C3D's own), written as C3D
        let (sig2, mk2) = match &back {
            Some(b) => (b.signal.as_ref(), b.markers.as_ref()),
            None => (sig, mk),
        };
        match c3d::write::to_c3d(sig2, mk2) {
            Ok(bytes) => {
                let again = c3d::parse(&bytes, false).unwrap();
                same_trial_to_f32(
                    &name,
                    sig,
                    mk,
                    again.analog.as_ref(),
                    again.markers.as_ref(),
                );
                through_c3d += 1;
            }
            Err(e) => refused.push(format!("{name} as C3D: {e}")),
        }
    }
    println!(
        "{through_mcap} real C3D files through MCAP unchanged, {through_c3d} back to C3D to float32; refused: {refused:#?}"
    );
    assert!(through_mcap >= 30, "{through_mcap}");
    assert!(through_c3d >= 30, "{through_c3d}: {refused:#?}");
    // the round trips carried what they must keep, not only blanks and volts
    println!(
        "{described_channels} described channels, {not_volts} not in V, {described_markers} described markers, {events} events"
    );
    assert!(described_channels > 100 && not_volts > 100 && described_markers > 100);
    assert!(events > 100, "{events} events");
}

fn same_trial_through_mcap(
    name: &str,
    sig: Option<&spinelab::model::Signal>,
    mk: Option<&spinelab::model::Markers>,
    sig2: Option<&spinelab::model::Signal>,
    mk2: Option<&spinelab::model::Markers>,
) {
    assert_eq!(sig.is_some(), sig2.is_some(), "{name}: analog");
    if let (Some(a), Some(b)) = (sig, sig2) {
        assert_eq!(channel_keys(a), channel_keys(b), "{name}: channels");
        assert_eq!(a.rate_hz, b.rate_hz, "{name}");
        assert!((a.start_s - b.start_s).abs() < 1e-9, "{name}");
        for (x, y) in a.channels.iter().zip(&b.channels) {
            let same = x.data.len() == y.data.len()
                && x.data
                    .iter()
                    .zip(&y.data)
                    .all(|(p, q)| p.to_bits() == q.to_bits());
            assert!(same, "{name}: {} changed through MCAP", x.name);
        }
    }
    assert_eq!(mk.is_some(), mk2.is_some(), "{name}: markers");
    if let (Some(a), Some(b)) = (mk, mk2) {
        assert_eq!(a.names, b.names, "{name}: marker names");
        assert_eq!(
            a.descriptions, b.descriptions,
            "{name}: marker descriptions"
        );
        assert_eq!(a.events, b.events, "{name}: events");
        assert_eq!(a.positions.len(), b.positions.len());
        for (k, (p, q)) in a.positions.iter().zip(&b.positions).enumerate() {
            let same = p.len() == q.len()
                && p.iter()
                    .flatten()
                    .zip(q.iter().flatten())
                    .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()));
            assert!(same, "{name}: marker {} changed through MCAP", a.names[k]);
        }
    }
}

fn same_trial_to_f32(
    name: &str,
    sig: Option<&spinelab::model::Signal>,
    mk: Option<&spinelab::model::Markers>,
    sig2: Option<&spinelab::model::Signal>,
    mk2: Option<&spinelab::model::Markers>,
) {
    let (sig, sig2) = (
        sig.filter(|s| !s.channels.is_empty()),
        sig2.filter(|s| !s.channels.is_empty()),
    );
    assert_eq!(sig.is_some(), sig2.is_some(), "{name}: analog");
    if let (Some(a), Some(b)) = (sig, sig2) {
        assert_eq!(channel_keys(a), channel_keys(b), "{name}: channels");
        for (x, y) in a.channels.iter().zip(&b.channels) {
            let top = x.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = x
                .data
                .iter()
                .zip(&y.data)
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            assert_eq!(x.data.len(), y.data.len(), "{name}: {}", x.name);
            assert!(
                worst <= 2.4e-7 * top,
                "{name}: {} off by {worst:e} of {top:e}",
                x.name
            );
        }
    }
    let (mk, mk2) = (
        mk.filter(|m| !m.names.is_empty()),
        mk2.filter(|m| !m.names.is_empty()),
    );
    assert_eq!(mk.is_some(), mk2.is_some(), "{name}: markers");
    if let (Some(a), Some(b)) = (mk, mk2) {
        assert_eq!(a.names, b.names, "{name}: marker names");
        assert_eq!(a.events.len(), b.events.len(), "{name}: events");
        for (x, y) in a.events.iter().zip(&b.events) {
            assert_eq!((&x.context, &x.label), (&y.context, &y.label), "{name}");
            let tol = 1e-6 * x.time_s.abs().max(1.0);
            assert!((x.time_s - y.time_s).abs() <= tol, "{name}: {x:?} {y:?}");
        }
        for k in 0..a.names.len() {
            assert_eq!(described(a, k), described(b, k), "{name}: {}", a.names[k]);
            let top = a.positions[k].iter().flatten().filter(|v| !v.is_nan());
            let top = top.fold(0.0f64, |m, v| m.max(v.abs()));
            for (p, q) in a.positions[k].iter().zip(&b.positions[k]) {
                for (x, y) in p.iter().zip(q) {
                    assert_eq!(x.is_nan(), y.is_nan(), "{name}: {} gap", a.names[k]);
                    if !x.is_nan() {
                        assert!((x - y).abs() <= 2.4e-7 * top, "{name}: {}", a.names[k]);
                    }
                }
            }
        }
    }
}

/// The analog channels read a block of frames at a time (`emg --stream`)
/// are those of the whole-file reader, bit for bit, on every real file
/// py-c3d reads (Intel, DEC and MIPS; int16, unsigned and float); and a
/// file cut anywhere gives the stream the whole-file reader's error.
#[test]
fn the_analog_stream_gives_the_whole_file_readers_samples_and_errors() {
    let Some(real) = real_data() else { return };
    let r = reference("c3d.json");
    let mut compared = 0;
    for (rel_path, want) in r["files"].as_object().unwrap() {
        if want.get("skipped").is_some() {
            continue;
        }
        let path = real.join(rel_path);
        let whole = read(&real, rel_path).analog;
        let stream = c3d::AnalogStream::open(&path).unwrap_or_else(|e| panic!("{e}"));
        let (Some(whole), Some(mut stream)) = (whole, stream) else {
            continue;
        };
        let h = stream.header().clone();
        assert_eq!(
            (h.rate_hz, h.start_s),
            (whole.rate_hz, whole.start_s),
            "{rel_path}"
        );
        let mut data = vec![Vec::new(); h.channels.len()];
        let mut blocks = 0;
        while let Some(b) = stream.next_block().unwrap() {
            for (d, c) in data.iter_mut().zip(b) {
                d.extend(c);
            }
            blocks += 1;
        }
        for (w, (s, d)) in whole.channels.iter().zip(h.channels.iter().zip(&data)) {
            assert_eq!((&w.name, &w.unit), (&s.name, &s.unit), "{rel_path}");
            let same = w.data.len() == d.len()
                && w.data
                    .iter()
                    .zip(d)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{rel_path}: channel {} ({blocks} blocks)", w.name);
        }
        compared += 1;
    }
    assert!(compared >= 10, "only {compared} files with analog channels");
    // cuts of a small file, written out: the stream opens (or reads) with
    // the error the whole-file reader gives
    let small = std::fs::read(real.join("ezc3d-testFiles/FP_Type3.c3d")).unwrap();
    let dir = std::env::temp_dir().join(format!("spinelab-c3d-cuts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cut_file = dir.join("cut.c3d");
    for cut in (0..small.len()).step_by(97) {
        std::fs::write(&cut_file, &small[..cut]).unwrap();
        let whole = c3d::read(&cut_file, false)
            .map(|_| ())
            .map_err(|e| e.to_string());
        let streamed = c3d::AnalogStream::open(&cut_file).and_then(|s| {
            let Some(mut s) = s else { return Ok(()) };
            while s.next_block()?.is_some() {}
            Ok(())
        });
        let streamed = streamed.map_err(|e| e.to_string());
        assert_eq!(
            whole.is_err(),
            streamed.is_err(),
            "cut at {cut}: {whole:?} vs {streamed:?}"
        );
        if let (Err(a), Err(b)) = (&whole, &streamed) {
            assert_eq!(a, b, "cut at {cut}");
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
    println!("C3D analog stream: {compared} real files bit for bit");
}
