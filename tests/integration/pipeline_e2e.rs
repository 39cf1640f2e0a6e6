//! The fixture study `fixtures/study-small/` (3 subjects, 8 kg, exo/no exo × 2
//! repetitions, short stoops; `spinelab synth --subjects 3 --reps 2 --loads 8
//! --marker-rate 100 --phase-s 1.2 --standing-s 0.5 --single-mvc --seed 7`) run
//! end to end: recovered values against its `truth.json`, and the tables against
//! golden copies.
//!
//! Tolerances, and where they come from:
//! - angles: the generator's geometry is exact and the noise is 0.3 mm per
//!   coordinate on segments of 10–40 cm, ~0.05° after the 6 Hz filter; the
//!   filter's attenuation at the stoop's ~0.4 Hz is ~1e-4: 0.5° (knee 0.3°);
//! - L5 and T12 torques: the truth is a Newton–Euler solution written in the
//!   generator (centre-of-mass accelerations from the noise-free positions,
//!   not spinelab's Gordon chain; the two agree to ~3e-6 on the noise-free
//!   motion); the marker noise twice differentiated, filtered at 6 Hz, gives
//!   ~1 % ripple on the inertial part; ±3 % on the peaks, ±1 % on the CLBL
//!   integral (which averages it out);
//! - every value is compared over the same window as the tables use: the
//!   per-cycle rows, averaged by `stats::aggregate`, against `truth.json`'s
//!   values over the true cycle (the noise-free trunk angle above the onset);
//!   the cycle's duration within 20 ms (two marker frames);
//! - MVC reference (best 500 ms window of the RMS envelope) against the
//!   generator's plateau σ_MVC: the RMS of 20–300 Hz noise over 500 ms has a
//!   relative SD of ~4 % and the best of the overlapping windows sits above
//!   the mean: each within ±6 %, their mean within ±3 %;
//! - mean %MVC over the cycle: the envelope's mean is unbiased up to the MVC
//!   reference's ±4 % (per subject) and ~2.5 % of envelope noise per trial,
//!   and the erectors' mains (RMS 0.7 % of σ_MVC) in quadrature lifts their
//!   silence by ~1.5 %: −8…+10 %; RA
//!   (2–9 %MVC, its subjects' gains 20 % apart) carries its line (RMS 2.8 %
//!   of σ_MVC) in quadrature, +10…+40 %: allowed 0…+45 %;
//! - peak %MVC: the maximum of a noisy envelope (relative SD ~13 %) over a
//!   burst scatters −15…+30 % about the true peak per trial: −10…+25 % for
//!   the mean of two repetitions of the erectors, 0…+45 % for RA with the
//!   line on top;
//! - exo effect (% change): the MVC reference cancels in the ratio; the
//!   per-trial peak noise (~11 %) over 3 subjects × 2 repetitions leaves ~6
//!   points of SD on a difference of two means: ±12 points for the peaks
//!   (measured 7.7, RA), and the sign of the LES and RA effects must come out
//!   negative; a cycle's mean envelope averages the noise down to ~2.5 %
//!   per trial (~1.4 points of SD on the difference of two means of 6
//!   trials), and the mains lifts the quieter exo trials a little more:
//!   the mean %MVC effect is held to ±4 points (measured 3.0, TES); RA's
//!   mains compresses its relative change toward 0 (between half the true
//!   change and the true change).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;
use spinelab::pipeline::Pipeline;
use spinelab::run::{RunOptions, run_study};

use crate::common::root;

fn fixture() -> PathBuf {
    root().join("fixtures/study-small")
}

fn golden() -> PathBuf {
    root().join("fixtures/study-small-golden")
}

fn run_into(out: &Path, threads: usize) -> spinelab::outcome::StudyResult {
    run_with(out, threads, &Pipeline::default())
}

fn run_with(out: &Path, threads: usize, p: &Pipeline) -> spinelab::outcome::StudyResult {
    run_opts(out, threads, p, true)
}

fn run_opts(
    out: &Path,
    threads: usize,
    p: &Pipeline,
    strict: bool,
) -> spinelab::outcome::StudyResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let opts = RunOptions {
        out: out.to_path_buf(),
        signals: false,
        base: Some(fixture()),
        strict,
        force: false,
    };
    pool.install(|| run_study(&fixture(), p, &opts, &spinelab::run::Quiet))
        .unwrap()
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spinelab-e2e-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A copy of the fixture study at `study`.
fn copy_fixture(study: &Path) {
    let mut files = BTreeMap::new();
    files_under(&fixture(), &fixture(), &mut files);
    for (k, v) in &files {
        let p = study.join(k);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, v).unwrap();
    }
}

fn files_under(dir: &Path, base: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, base, out);
        } else {
            out.insert(
                p.strip_prefix(base).unwrap().display().to_string(),
                std::fs::read(&p).unwrap(),
            );
        }
    }
}

/// Subject means per (subject, exo, variable) by the tables' own rule
/// (`stats::aggregate`): the per-cycle rows, mean over cycles then repetitions.
fn recovered(out: &spinelab::outcome::StudyResult) -> BTreeMap<(String, bool, String), f64> {
    let rows: Vec<_> = out
        .sessions
        .iter()
        .flat_map(|s| s.metrics().cloned())
        .collect();
    spinelab::stats::aggregate::subject_means_plain(&rows)
        .into_iter()
        .map(|m| ((m.subject, m.exo, m.variable), m.value))
        .collect()
}

/// A subject's MVC references (V) of a run, by muscle.
fn references(out: &spinelab::outcome::StudyResult, subject: &str) -> BTreeMap<String, f64> {
    let s = out
        .sessions
        .iter()
        .find(|s| s.subject.id == subject)
        .unwrap();
    s.mvc
        .iter()
        .map(|a| (a.muscle.clone(), a.value_v))
        .collect()
}

/// The joint is where `chain.base_offset` puts it: on the skin marker (the
/// offset left out) the chain misses the generator's joint centre by 6 cm
/// and the peak L5 torque and compression leave their ±3 % tolerance.
#[test]
fn the_skin_marker_is_not_the_joint() {
    let out = temp("skin");
    let mut p = Pipeline::default();
    p.chain.base_offset = spinelab::pipeline::Offset::default();
    let r = run_with(&out, 2, &p);
    let truth: Value =
        serde_json::from_slice(&std::fs::read(fixture().join("truth.json")).unwrap()).unwrap();
    let got = recovered(&r);
    let mut worst: f64 = 0.0;
    for c in truth["conditions"].as_array().unwrap() {
        let key = |v: &str| {
            (
                c["subject"].as_str().unwrap().to_string(),
                c["exo"].as_bool().unwrap(),
                v.to_string(),
            )
        };
        for v in ["peak_tau_L5_nm", "peak_compression_L5S1_n"] {
            let rel = got[&key(v)] / c[v].as_f64().unwrap() - 1.0;
            worst = worst.max(rel.abs());
        }
    }
    println!(
        "on the skin marker: peak L5 torque and compression off by up to {:.1} %",
        100.0 * worst
    );
    assert!(worst > 0.03, "{worst}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn recovers_the_truth_of_the_fixture_study() {
    let out = temp("truth");
    let r = run_into(&out, 2);
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    assert_eq!(r.sessions.len(), 3);
    let truth: Value =
        serde_json::from_slice(&std::fs::read(fixture().join("truth.json")).unwrap()).unwrap();
    let got = recovered(&r);
    let mut worst: BTreeMap<&str, f64> = BTreeMap::new();
    let mut note = |k: &'static str, v: f64| {
        let e = worst.entry(k).or_insert(0.0);
        *e = e.max(v.abs());
    };
    for c in truth["conditions"].as_array().unwrap() {
        let subject = c["subject"].as_str().unwrap().to_string();
        let exo = c["exo"].as_bool().unwrap();
        let g = |v: &str| got[&(subject.clone(), exo, v.to_string())];
        let t = |v: &str| c[v].as_f64().unwrap();
        for (v, tol) in [
            ("peak_trunk_deg", 0.5),
            ("peak_lumbar_deg", 0.5),
            ("peak_hip_deg", 0.5),
            ("peak_knee_deg", 0.3),
            ("peak_ankle_deg", 0.3),
        ] {
            let d = g(v) - t(v);
            note("angles (deg)", d);
            assert!(
                d.abs() < tol,
                "{subject} exo={exo} {v}: {} vs truth {}",
                g(v),
                t(v)
            );
        }
        let rel = |v: &str| (g(v) - t(v)) / t(v);
        let d = g("cycle_duration_s") - t("cycle_duration_s");
        note("cycle duration (s)", d);
        assert!(
            d.abs() < 0.02,
            "{subject} exo={exo} cycle {} vs {}",
            g("cycle_duration_s"),
            t("cycle_duration_s")
        );
        note("peak T12 torque (rel)", rel("peak_tau_T12_nm"));
        assert!(
            rel("peak_tau_T12_nm").abs() < 0.03,
            "{subject} exo={exo} peak T12 torque {} vs {}",
            g("peak_tau_T12_nm"),
            t("peak_tau_T12_nm")
        );
        note("peak L5 torque (rel)", rel("peak_tau_L5_nm"));
        assert!(
            rel("peak_tau_L5_nm").abs() < 0.03,
            "{subject} exo={exo} peak torque {} vs {}",
            g("peak_tau_L5_nm"),
            t("peak_tau_L5_nm")
        );
        // the disc: compression from the torque (one muscle) and the joint
        // reaction (the accelerations' ripple as the torque's): ±3 % on the
        // peaks, ±1 % on the mean and the integral
        for (v, tol) in [
            ("peak_compression_L5S1_n", 0.03),
            ("peak_shear_L5S1_n", 0.03),
            ("peak_idp_L5S1_mpa", 0.03),
            ("mean_compression_L5S1_n", 0.01),
            ("cum_compression_L5S1_ns", 0.01),
        ] {
            note("disc loads (rel)", rel(v));
            assert!(
                rel(v).abs() < tol,
                "{subject} exo={exo} {v}: {} vs {}",
                g(v),
                t(v)
            );
        }
        // the device on the measured posture: positions only (no
        // derivatives), so within the markers' 0.3 mm noise: ±1 %; none
        // without the exoskeleton
        for v in [
            "peak_exo_chest_n",
            "peak_exo_back_n",
            "peak_exo_moment_L5_nm",
        ] {
            if exo {
                note("device (rel)", rel(v));
                assert!(rel(v).abs() < 0.01, "{subject} {v}: {} vs {}", g(v), t(v));
            } else {
                assert_eq!((g(v), t(v)), (0.0, 0.0), "{subject} {v}");
            }
        }
        note("CLBL (rel)", rel("clbl_L5_nms"));
        assert!(
            rel("clbl_L5_nms").abs() < 0.01,
            "{subject} exo={exo} CLBL {} vs {}",
            g("clbl_L5_nms"),
            t("clbl_L5_nms")
        );
        for m in ["TES", "LES", "RA"] {
            let (pv, mv) = (format!("peak_pct_mvc_{m}"), format!("mean_pct_mvc_{m}"));
            let (peak, mean) = (rel(&pv), rel(&mv));
            note("peak %MVC (rel)", peak);
            note("mean %MVC (rel)", mean);
            // bounds: see the module docs
            let (peak_range, mean_range) = if m == "RA" {
                ((0.0, 0.45), (0.0, 0.45))
            } else {
                ((-0.10, 0.25), (-0.08, 0.10))
            };
            let within = |x: f64, (lo, hi): (f64, f64)| x > lo && x < hi;
            assert!(
                within(peak, peak_range),
                "{subject} exo={exo} {pv}: {} vs truth {}",
                g(&pv),
                t(&pv)
            );
            assert!(
                within(mean, mean_range),
                "{subject} exo={exo} {mv}: {} vs truth {}",
                g(&mv),
                t(&mv)
            );
        }
    }
    let mut all = Vec::new();
    for s in truth["subjects"].as_array().unwrap() {
        let id = s["subject"].as_str().unwrap();
        let refs = references(&r, id);
        for m in ["TES", "LES", "RA"] {
            let d = refs[m] / s["mvc_plateau_v"][m].as_f64().unwrap() - 1.0;
            note("MVC reference (rel)", d);
            assert!(
                d.abs() < 0.06,
                "{id} {m}: MVC reference {:+.1} % off the plateau",
                100.0 * d
            );
            all.push(d);
        }
    }
    let mean_ref = all.iter().sum::<f64>() / all.len() as f64;
    assert!(
        mean_ref.abs() < 0.03,
        "MVC references {:+.1} % off on average",
        100.0 * mean_ref
    );
    // the exo effect, from the tables against the truth's subject means:
    // peaks (noisy, ±12 points) and means over the cycle (±4 points)
    for (table, prefix, bound) in [
        ("emg_peak", "peak_pct_mvc_", 12.0),
        ("emg_mean", "mean_pct_mvc_", 4.0),
    ] {
        let table = r.tables.iter().find(|t| t.name == table).unwrap();
        for m in ["TES", "LES", "RA"] {
            let v = format!("{prefix}{m}");
            let row = table
                .rows
                .iter()
                .find(|r| r.variable == v && r.load_kg == 8.0)
                .unwrap();
            let mean = |exo: bool| {
                let vals: Vec<f64> = truth["conditions"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|c| c["exo"] == exo)
                    .map(|c| c[&v].as_f64().unwrap())
                    .collect();
                vals.iter().sum::<f64>() / vals.len() as f64
            };
            let true_change = (mean(true) - mean(false)) / mean(false) * 100.0;
            println!(
                "exo effect {v}: recovered {:+.1} %, truth {:+.1} %",
                row.change_pct, true_change
            );
            note(
                if prefix.starts_with("peak") {
                    "exo effect, peak (points)"
                } else {
                    "exo effect, mean (points)"
                },
                row.change_pct - true_change,
            );
            // RA's mean carries its mains in quadrature, which scales a
            // relative change by a² / (a² + L²), 0.5…1 at RA's 3–9 %MVC:
            // the recovered effect lies between half the truth and the
            // truth (less the noise bound)
            let ok = if m == "RA" && !prefix.starts_with("peak") {
                row.change_pct > true_change - bound && row.change_pct < 0.5 * true_change
            } else {
                (row.change_pct - true_change).abs() < bound
            };
            assert!(ok, "{v}: {} vs {true_change}", row.change_pct);
            if m != "TES" {
                assert!(
                    row.change_pct < 0.0,
                    "{v}: the exoskeleton lowers it in the truth"
                );
            }
        }
    }
    for (k, v) in &worst {
        println!("largest deviation from truth, {k}: {v:.4}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn tables_equal_the_golden_copies() {
    let out = temp("golden");
    run_into(&out, 2);
    let mut got = BTreeMap::new();
    files_under(&out.join("tables"), &out, &mut got);
    let mut want = BTreeMap::new();
    files_under(&golden(), &golden(), &mut want);
    assert!(!want.is_empty());
    for (name, bytes) in &want {
        let path = format!("tables/{}", name.trim_start_matches("tables/"));
        let g = got
            .get(&path)
            .unwrap_or_else(|| panic!("{path} not written"));
        assert!(
            g == bytes,
            "{path} differs from fixtures/study-small-golden/{name} (regenerate with tools/golden.sh if the change is intended)"
        );
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn outputs_are_byte_identical_across_runs_and_thread_counts() {
    let (a, b) = (temp("t1"), temp("t2"));
    run_into(&a, 1);
    run_into(&b, 2);
    let (mut fa, mut fb) = (BTreeMap::new(), BTreeMap::new());
    files_under(&a, &a, &mut fa);
    files_under(&b, &b, &mut fb);
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{k} differs between 1 and 2 threads");
    }
    // no absolute paths or timestamps in the outputs
    let prov = String::from_utf8(fa["provenance.json"].clone()).unwrap();
    assert!(
        !prov.contains(&*root().to_string_lossy()),
        "absolute path in provenance.json"
    );
    assert!(prov.contains("\"file\": \"S01/session.toml\""), "{prov}");
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn stats_regenerates_the_tables_from_trials_csv_alone() {
    let out = temp("stats");
    run_into(&out, 2);
    let mut before = BTreeMap::new();
    files_under(&out.join("tables"), &out, &mut before);
    std::fs::remove_dir_all(out.join("tables")).unwrap();
    spinelab::run::stats_from_out(&out, &Pipeline::default(), false).unwrap();
    let mut after = BTreeMap::new();
    files_under(&out.join("tables"), &out, &mut after);
    for (k, v) in &before {
        if k.ends_with(".csv") || k.ends_with(".md") {
            assert!(
                after.get(k) == Some(v),
                "{k} differs after `spinelab stats`"
            );
        }
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_failing_session_does_not_stop_the_others() {
    // copy the fixture, break one trial and one session
    let study = temp("broken-study");
    copy_fixture(&study);
    let bad = study.join("S02/exo_8kg_1.csv");
    let text = std::fs::read_to_string(&bad)
        .unwrap()
        .replacen("101,3,", "101,3,abc", 1);
    std::fs::write(&bad, text).unwrap();
    std::fs::remove_file(study.join("S03/mvc_all.csv")).unwrap();
    let out = temp("broken-out");
    let opts = RunOptions {
        out: out.clone(),
        signals: false,
        base: None,
        strict: false,
        force: false,
    };
    let r = run_study(&study, &Pipeline::default(), &opts, &spinelab::run::Quiet).unwrap();
    assert_eq!(
        r.sessions.len(),
        3,
        "S03, without MVC, keeps its other metrics"
    );
    assert_eq!(r.failures.len(), 1);
    assert!(
        r.failures
            .iter()
            .any(|f| f.trial == "exo_8kg_1" && f.full().contains("exo_8kg_1.csv:9:3: `abc")),
        "{:?}",
        r.failures
    );
    // every muscle without MVC is named, and only %MVC values are left out
    let w: Vec<String> = r.warnings.iter().map(ToString::to_string).collect();
    assert!(
        w.iter()
            .any(|w| w.starts_with("S03: no MVC trial for muscles TES, LES, RA")),
        "{w:?}"
    );
    let s03 = std::fs::read_to_string(out.join("sessions/S03/trials.csv")).unwrap();
    assert!(s03.contains(",peak_trunk_deg,") && s03.contains(",peak_tau_L5_nm,"));
    assert!(s03.contains(",peak_time_s_LES,") && s03.contains(",mdf_hz_LES,"));
    assert!(!s03.contains("pct_mvc"), "{s03}");
    assert!(out.join("sessions/S01/trials.csv").is_file());
    // `stats` afterwards (as the last job of a cohort) lists the failed trial
    // the session's provenance records, and exits as `run` does (2: bad input)
    let stats = std::process::Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .arg("stats")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&stats.stderr);
    assert_eq!(stats.status.code(), Some(2), "{err}");
    assert!(
        err.contains("S02 / exo_8kg_1: ") && err.contains("exo_8kg_1.csv:9:3"),
        "{err}"
    );
    assert!(out.join("tables/emg_peak.csv").is_file());
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&study).unwrap();
}

#[test]
fn process_per_session_then_stats_equals_run() {
    // the cohort contract: sessions processed as separate jobs (in reverse
    // order, two at once), then `stats`, give run's outputs byte for byte
    let whole = temp("contract-run");
    let jobs = temp("contract-jobs");
    let bin = env!("CARGO_BIN_EXE_spinelab");
    let run = std::process::Command::new(bin)
        .args(["run", "-q", "--out"])
        .arg(&whole)
        .arg(fixture())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let spawn = |s: &str| {
        std::process::Command::new(bin)
            .args(["process", "-q", "--out"])
            .arg(&jobs)
            .arg(fixture().join(s))
            .spawn()
            .unwrap()
    };
    let (mut a, mut b) = (spawn("S03"), spawn("S02"));
    assert!(a.wait().unwrap().success() && b.wait().unwrap().success());
    assert!(spawn("S01").wait().unwrap().success());
    let stats = std::process::Command::new(bin)
        .arg("stats")
        .arg(&jobs)
        .output()
        .unwrap();
    assert!(
        stats.status.success(),
        "{}",
        String::from_utf8_lossy(&stats.stderr)
    );
    let (mut fw, mut fj) = (BTreeMap::new(), BTreeMap::new());
    files_under(&whole, &whole, &mut fw);
    files_under(&jobs, &jobs, &mut fj);
    assert_eq!(fw.keys().collect::<Vec<_>>(), fj.keys().collect::<Vec<_>>());
    for (k, v) in &fw {
        assert!(v == &fj[k], "{k} differs between run and process + stats");
    }
    // a pipeline with other processing settings is refused, --force overrides
    let other = jobs.join("other.toml");
    std::fs::write(&other, "[emg]\nrms_window_ms = 100.0\n").unwrap();
    let refused = std::process::Command::new(bin)
        .args(["stats", "--pipeline"])
        .arg(&other)
        .arg(&jobs)
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    // a file without [exo] or [rhythm] turns them off: that differs too
    assert!(
        err.contains("processed with other [emg], [exo], [rhythm] settings"),
        "{err}"
    );
    std::fs::remove_dir_all(&whole).unwrap();
    std::fs::remove_dir_all(&jobs).unwrap();
}

#[cfg(feature = "tables")]
#[test]
fn the_session_parquet_files_are_the_cohort_as_one_dataset() {
    // README's query, through the polars crate: the sessions' metrics.parquet
    // files, read as one partitioned dataset (folder order), are the study's
    // tables/metrics.parquet row for row
    use polars::prelude::{ParquetReader, SerReader};
    let out = temp("parquet");
    let r = run_into(&out, 2);
    let read = |p: &Path| {
        ParquetReader::new(std::fs::File::open(p).unwrap())
            .finish()
            .unwrap()
    };
    let whole = read(&out.join("tables/metrics.parquet"));
    let mut folders: Vec<PathBuf> = std::fs::read_dir(out.join("sessions"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    folders.sort();
    assert_eq!(folders.len(), r.sessions.len());
    let mut cohort: Option<polars::prelude::DataFrame> = None;
    for d in &folders {
        // each partition holds its own session's rows only
        let part = read(&d.join("metrics.parquet"));
        let subjects = part.column("subject").unwrap().str().unwrap().clone();
        let id = d.file_name().unwrap().to_str();
        assert!((0..part.height()).all(|i| subjects.get(i) == id), "{d:?}");
        match cohort.as_mut() {
            Some(c) => _ = c.vstack_mut(&part).unwrap(),
            None => cohort = Some(part),
        }
    }
    let cohort = cohort.unwrap();
    assert!(whole.height() > 500, "{}", whole.height());
    assert_eq!(cohort.shape(), whole.shape());
    assert!(cohort.equals_missing(&whole), "{cohort}\n{whole}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn polars_and_plain_subject_means_agree_on_the_fixture_study() {
    // the polars group-by against the plain rule on real metrics (not only a
    // hand-made sample): the same keys in the same order, values to a few
    // units in the last place (polars sums in another order)
    let out = temp("polars-plain");
    let r = run_into(&out, 2);
    let rows: Vec<_> = r
        .sessions
        .iter()
        .flat_map(|s| s.metrics().cloned())
        .collect();
    let plain = spinelab::stats::aggregate::subject_means_plain(&rows);
    let chosen = spinelab::stats::aggregate::subject_means(&rows).unwrap();
    assert_eq!(plain.len(), chosen.len());
    let (mut worst, mut differ) = (0.0f64, 0usize);
    for (a, b) in plain.iter().zip(&chosen) {
        assert_eq!(
            (
                &a.subject,
                &a.variable,
                a.exo,
                a.load_kg.to_bits(),
                a.trials
            ),
            (
                &b.subject,
                &b.variable,
                b.exo,
                b.load_kg.to_bits(),
                b.trials
            )
        );
        if a.value.is_nan() {
            assert!(b.value.is_nan());
            continue;
        }
        let rel = (a.value - b.value).abs() / a.value.abs().max(1e-300);
        worst = worst.max(rel);
        differ += usize::from(a.value != b.value);
    }
    println!(
        "subject means: {} of {}, largest relative difference {worst:e}",
        differ,
        plain.len()
    );
    assert!(worst <= 4.0 * f64::EPSILON, "{worst:e}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// The % change of each spectral row of a run's `emg_spectrum` table.
fn spectral_changes(r: &spinelab::outcome::StudyResult) -> BTreeMap<String, f64> {
    let t = r.tables.iter().find(|t| t.name == "emg_spectrum").unwrap();
    t.rows
        .iter()
        .map(|row| (format!("{} {}", row.variable, row.load_kg), row.change_pct))
        .collect()
}

#[test]
fn the_mains_line_makes_a_spectral_effect_only_when_it_is_left_in() {
    // The generator gives every condition the same EMG spectrum and a 50 Hz
    // line of fixed amplitude; RA is quieter with the exoskeleton, so a line
    // left in the spectrum pulls its median frequency down with the device.
    let mut raw = Pipeline::default();
    raw.emg.line_bw_hz = 0.0;
    raw.emg.spectrum_window = spinelab::emg::SpectrumWindow::Trial;
    let out = temp("spectrum-raw");
    let left_in = spectral_changes(&run_with(&out, 2, &raw));
    std::fs::remove_dir_all(&out).unwrap();
    let out = temp("spectrum");
    let r = run_with(&out, 2, &Pipeline::default());
    std::fs::remove_dir_all(&out).unwrap();
    let removed = spectral_changes(&r);
    println!("left in {left_in:?}\nremoved {removed:?}");
    assert!(left_in["mdf_hz_RA 8"] < -8.0, "{left_in:?}");
    // 3 subjects x 2 repetitions of 1.2 s phases: a trial's MDF over its
    // cycle comes from a few bursts' Welch segments and varies by ~10 %
    // between trials, so a null change is held to what chance gives (the
    // paired t-test does not reject, and within 10 %), not to the demo's
    // 2.5 % (`the_demo_report_shows_no_spectral_effect`, 8 subjects × 6)
    let t = r.tables.iter().find(|t| t.name == "emg_spectrum").unwrap();
    for row in &t.rows {
        let v = row.change_pct;
        assert!(
            v.abs() < 10.0 && row.t.p_value >= 0.05,
            "{} {}: {v:+.2} % (p {}) with the line removed",
            row.variable,
            row.load_kg,
            row.t.p_value
        );
    }
    assert_eq!(t.rows.len(), removed.len());
}

#[test]
fn the_demo_report_shows_no_spectral_effect() {
    // reports/demo-study is regenerated by tools/demo-report.sh (CI diffs it):
    // its generator has no spectral effect, so none may be reported
    let text =
        std::fs::read_to_string(root().join("reports/demo-study/tables/emg_spectrum.csv")).unwrap();
    let mut lines = text.lines();
    let head = spinelab::stats::metrics::split_csv(lines.next().unwrap());
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let (var, change, holm) = (col("variable"), col("change_pct"), col("p_holm"));
    let mut n = 0;
    for line in lines {
        let c = spinelab::stats::metrics::split_csv(line);
        let (dc, p): (f64, f64) = (c[change].parse().unwrap(), c[holm].parse().unwrap());
        assert!(
            dc.abs() < 2.5 && p >= 0.05,
            "{}: {dc:+.2} %, Holm p {p}",
            c[var]
        );
        n += 1;
    }
    assert_eq!(n, 12, "MDF and MNF of three muscles at two loads");
}

#[test]
fn a_qc_posture_limit_excludes_trials_from_the_tables_and_says_so() {
    let out = temp("qc-all");
    let all = run_with(&out, 2, &Pipeline::default());
    std::fs::remove_dir_all(&out).unwrap();
    // whole-trial knee peaks; a limit between the smallest and the largest
    let mut peaks: Vec<(String, String, f64)> = all
        .sessions
        .iter()
        .flat_map(|s| s.metrics())
        .filter(|r| r.cycle.is_none() && r.variable == "peak_knee_deg")
        .map(|r| (r.subject.clone(), r.trial.clone(), r.value))
        .collect();
    peaks.sort_by(|a, b| a.2.total_cmp(&b.2));
    let limit = (peaks[peaks.len() - 3].2 + peaks[peaks.len() - 2].2) / 2.0;
    let over: Vec<&(String, String, f64)> = peaks.iter().filter(|p| p.2 > limit).collect();
    assert_eq!(over.len(), 2);
    let mut p = Pipeline::default();
    p.qc.max_knee_deg = Some(limit);
    let out = temp("qc-limit");
    let r = run_opts(&out, 2, &p, false);
    // flagged in qc.csv, listed as warnings, rows kept in trials.csv
    for (subject, trial, peak) in &over {
        let qc =
            std::fs::read_to_string(out.join("sessions").join(subject).join("qc.csv")).unwrap();
        assert!(
            qc.lines()
                .any(|l| l.starts_with(&format!("{trial},excluded,knee,")) && l.contains(",true,")),
            "{subject}/{trial} ({peak} > {limit}) not flagged:\n{qc}"
        );
        assert!(
            r.warnings
                .iter()
                .chain(r.sessions.iter().flat_map(|s| &s.warnings))
                .any(|w| w.to_string().contains(&format!("trial `{trial}` excluded")))
        );
        let trials =
            std::fs::read_to_string(out.join("sessions").join(subject).join("trials.csv")).unwrap();
        assert!(trials.contains(&format!("{subject},{trial},")));
        let prov = std::fs::read_to_string(out.join("provenance.json")).unwrap();
        assert!(
            prov.contains(&format!("trial `{trial}` excluded")),
            "{prov}"
        );
    }
    // the tables count the trials without them
    let trials_in = |res: &spinelab::outcome::StudyResult| -> usize {
        let rows: Vec<_> = res
            .sessions
            .iter()
            .flat_map(|s| s.table_metrics())
            .collect();
        spinelab::stats::aggregate::subject_means_plain(&rows)
            .iter()
            .filter(|m| m.variable == "peak_trunk_deg")
            .map(|m| m.trials)
            .sum()
    };
    assert_eq!(trials_in(&r) + 2, trials_in(&all));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn the_recording_block_reaches_methods_and_survives_stats() {
    // study.toml's [recording] with one session overriding one item: METHODS
    // names every item, "not recorded" for the rest, and which sessions
    // differ; `stats` on the output writes the same METHODS.md
    let study = temp("recording-study");
    for (rel, bytes) in crate::common::study_files(&fixture()) {
        let to = study.join(&rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::write(to, bytes).unwrap();
    }
    let append = |file: &str, text: &str| {
        let path = study.join(file);
        let mut s = std::fs::read_to_string(&path).unwrap();
        s.push_str(text);
        std::fs::write(path, s).unwrap();
    };
    append(
        "study.toml",
        "\n[recording]\nelectrodes = \"bipolar Ag/AgCl, pre-gelled\"\ngain = \"1000\"\n",
    );
    append("S02/session.toml", "\n[recording]\ngain = \"500\"\n");
    let out = temp("recording-out");
    crate::common::run_quiet(&study, &out);
    let methods = std::fs::read_to_string(out.join("METHODS.md")).unwrap();
    assert!(
        methods.contains("- Electrodes: bipolar Ag/AgCl, pre-gelled\n"),
        "{methods}"
    );
    assert!(
        methods.contains("- Gain: 1000 (S01, S03); 500 (S02)\n"),
        "{methods}"
    );
    assert!(methods.contains("- CMRR: not recorded\n"), "{methods}");
    spinelab::run::stats_from_out(&out, &Pipeline::default(), false).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("METHODS.md")).unwrap(),
        methods
    );
    // an unknown item is an error naming it
    append("study.toml", "gian = \"1\"\n");
    let err = spinelab::run::run_study(
        &study,
        &Pipeline::default(),
        &RunOptions {
            out: temp("recording-bad"),
            signals: false,
            base: None,
            strict: false,
            force: false,
        },
        &spinelab::run::Quiet,
    );
    let text = match err {
        Ok(r) => format!("{:?}", r.failures),
        Err(e) => e.to_string(),
    };
    assert!(text.contains("gian"), "{text}");
    std::fs::remove_dir_all(&study).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn one_fixture_trial_matches_a_numpy_pass_over_its_file() {
    // tools/refgen.py trial: study-small S01 exo_8kg_1 and mvc_all read with
    // pandas, the chain with scipy (sosfiltfilt, cumulative-sum RMS, best
    // 500 ms window, Welch + np.interp over the mains bins): the MVC
    // references, whole-trial peak and mean %MVC and (with
    // spectrum_window = "trial") MDF and MNF, to 1e-9 relative
    let r = crate::common::reference("trial.json");
    let mut p = Pipeline::default();
    p.emg.spectrum_window = spinelab::emg::SpectrumWindow::Trial;
    let out = temp("numpy-trial");
    let res = run_with(&out, 2, &p);
    std::fs::remove_dir_all(&out).unwrap();
    let s = res.sessions.iter().find(|s| s.subject.id == "S01").unwrap();
    let value = |v: &str| {
        s.metrics()
            .find(|m| m.trial == "exo_8kg_1" && m.cycle.is_none() && m.variable == v)
            .unwrap_or_else(|| panic!("{v}"))
            .value
    };
    let mut w = crate::common::Worst::default();
    for (k, m) in ["TES", "LES", "RA"].iter().enumerate() {
        let at = |key: &str| crate::common::nums(&r[key])[k];
        let mvc = s.mvc.iter().find(|a| a.muscle == *m).unwrap().value_v;
        let rel = |got: f64, want: f64| (got / want - 1.0).abs();
        for (what, got, want) in [
            ("MVC reference", mvc, at("mvc_v")),
            (
                "peak %MVC",
                value(&format!("peak_pct_mvc_{m}")),
                at("peak_pct_mvc"),
            ),
            (
                "mean %MVC",
                value(&format!("mean_pct_mvc_{m}")),
                at("mean_pct_mvc"),
            ),
            ("MDF", value(&format!("mdf_hz_{m}")), at("mdf_hz")),
            ("MNF", value(&format!("mnf_hz_{m}")), at("mnf_hz")),
        ] {
            w.check(&format!("{m} {what}"), rel(got, want), 0.0, 1e-9);
        }
    }
    w.report("one trial against numpy/scipy (relative)");
}

#[test]
fn an_emg_export_paired_with_its_marker_file_gives_the_same_metrics() {
    // S01's exo_8kg_1 with its EMG moved to a tidy CSV of its own (time from
    // 0, written by this test from the export's text) and paired in
    // session.toml with `emg_offset_s = 1.0` (the export's first frame, 101
    // at 100 Hz, is at 1.0 s): every metric of the session as without the
    // pairing (the tidy file's rate comes from its time column: to 1e-9)
    let study = temp("paired-study");
    copy_fixture(&study);
    let s01 = study.join("S01");
    let text = std::fs::read_to_string(s01.join("exo_8kg_1.csv")).unwrap();
    let mut tidy = String::from("t,TES,LES,RA\n");
    let rows = text.lines().skip(5).take_while(|l| !l.trim().is_empty());
    for (i, line) in rows.enumerate() {
        let c: Vec<&str> = line.split(',').collect();
        tidy.push_str(&format!(
            "{},{},{},{}\n",
            i as f64 / 2000.0,
            c[2],
            c[3],
            c[4]
        ));
    }
    std::fs::write(s01.join("emg_exo_8kg_1.csv"), tidy).unwrap();
    let mut toml = std::fs::read_to_string(s01.join("session.toml")).unwrap();
    toml.push_str("[[trial]]\nmarkers = \"exo_8kg_1.csv\"\nemg = \"emg_exo_8kg_1.csv\"\nemg_offset_s = 1.0\nexo = true\nload_kg = 8.0\nrepetition = 1\n");
    for (f, exo, rep) in [
        ("exo_8kg_2", true, 2),
        ("noexo_8kg_1", false, 1),
        ("noexo_8kg_2", false, 2),
    ] {
        toml.push_str(&format!(
            "[[trial]]\nfile = \"{f}.csv\"\nexo = {exo}\nload_kg = 8.0\nrepetition = {rep}\n"
        ));
    }
    std::fs::write(s01.join("session.toml"), toml).unwrap();
    let (a, b) = (temp("paired-a"), temp("paired-b"));
    let opts = |out: &Path| RunOptions {
        out: out.to_path_buf(),
        signals: false,
        base: None,
        strict: true,
        force: false,
    };
    let p = Pipeline::default();
    let q = spinelab::run::Quiet;
    let plain = run_study(&fixture(), &p, &opts(&a), &q).unwrap();
    let paired = run_study(&study, &p, &opts(&b), &q).unwrap();
    let rows = |r: &spinelab::outcome::StudyResult| -> BTreeMap<String, f64> {
        r.sessions[0]
            .metrics()
            .map(|m| (format!("{} {:?} {}", m.trial, m.cycle, m.variable), m.value))
            .collect()
    };
    let (x, y) = (rows(&plain), rows(&paired));
    assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
    let mut emg_rows = 0;
    for (k, v) in &x {
        let w = y[k];
        let same = (v.is_nan() && w.is_nan()) || (v - w).abs() <= 1e-9 * v.abs().max(1.0);
        assert!(same, "{k}: {v} vs {w}");
        emg_rows += usize::from(k.starts_with("exo_8kg_1 ") && k.contains("pct_mvc"));
    }
    assert!(emg_rows > 5, "{emg_rows}");
    // the EMG export is an input of the session, hashed in its provenance
    let prov = std::fs::read_to_string(b.join("sessions/S01/provenance.json")).unwrap();
    assert!(
        prov.contains("emg_exo_8kg_1.csv"),
        "the paired file is not in the provenance"
    );
    for d in [&study, &a, &b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn curve_tests_are_written_with_their_figures_and_can_be_turned_off() {
    let out = temp("spm-on");
    let r = run_into(&out, 2);
    let csv = std::fs::read_to_string(out.join("tables/spm.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("variable,load_kg,n,method,alpha,fwhm,zstar,cluster,start_pct,end_pct,p")
    );
    // every test has a row per method, whatever it found
    let tests = &r.curve_tests;
    assert!(!tests.is_empty());
    for t in tests {
        for m in ["permutation", "rft"] {
            let head = format!("{},{},", t.variable, spinelab::format::num(t.load_kg));
            assert!(
                csv.lines()
                    .any(|l| l.starts_with(&head) && l.split(',').nth(3) == Some(m)),
                "{head} {m}"
            );
        }
        assert_eq!(t.subjects.len() + t.left_out.len(), r.sessions.len());
    }
    let curves = std::fs::read_to_string(out.join("tables/spm_curves.csv")).unwrap();
    let with_effect = tests.iter().filter(|t| t.effect.is_some()).count();
    assert_eq!(curves.lines().count(), 1 + 101 * with_effect);
    let md = std::fs::read_to_string(out.join("tables/spm_clusters.md")).unwrap();
    assert!(md.contains("## lumbar_deg, 8 kg (n = 3)"), "{md}");
    assert!(out.join("figures/spm_lumbar_deg_8kg.svg").is_file());
    let methods = std::fs::read_to_string(out.join("METHODS.md")).unwrap();
    assert!(methods.contains("## Curve statistics"));
    std::fs::remove_dir_all(&out).unwrap();
    let mut p = Pipeline::default();
    p.spm.enabled = false;
    let out = temp("spm-off");
    let r = run_with(&out, 2, &p);
    assert!(r.curve_tests.is_empty());
    assert!(!out.join("tables/spm.csv").exists());
    assert!(!out.join("figures/spm_lumbar_deg_8kg.svg").exists());
    let methods = std::fs::read_to_string(out.join("METHODS.md")).unwrap();
    assert!(!methods.contains("## Curve statistics"));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn cocontraction_and_flexion_relaxation_are_reported_per_cycle_within_their_bounds() {
    let out = temp("cci");
    let r = run_into(&out, 2);
    let mut seen = 0;
    for t in r.sessions.iter().flat_map(|s| &s.trials) {
        for m in t.metrics.iter().filter(|m| m.cycle.is_some()) {
            if m.variable.starts_with("cci_winter_") {
                assert!(
                    (0.0..=100.0).contains(&m.value),
                    "{}: {}",
                    m.variable,
                    m.value
                );
                seen += 1;
            } else if m.variable.starts_with("cci_rudolph_") {
                assert!(m.value >= 0.0, "{}: {}", m.variable, m.value);
            }
        }
        assert!(
            t.curves
                .variables
                .iter()
                .any(|v| v.to_string() == "cci_RA_LES_pct_mvc")
        );
        // flexion-relaxation per cycle: a ratio, and silence present or not
        for m in t.metrics.iter().filter(|m| m.cycle.is_some()) {
            match m.variable.as_str() {
                "frr_TES" | "frr_LES" => assert!(m.value > 0.0, "{}", m.value),
                "frp_present_TES" | "frp_present_LES" => {
                    assert!(m.value == 0.0 || m.value == 1.0)
                }
                _ => {}
            }
        }
    }
    assert!(seen > 0);
    let md = std::fs::read_to_string(out.join("tables/cocontraction.md")).unwrap();
    assert!(
        md.contains("cci_winter_RA_TES") && md.contains("cci_rudolph_RA_LES"),
        "{md}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// Per trial (subject, exo, repetition, variable): the cycle's value (the
/// synthetic trials have one cycle each).
fn per_trial(r: &spinelab::outcome::StudyResult) -> BTreeMap<(String, bool, u32, String), f64> {
    r.sessions
        .iter()
        .flat_map(|s| s.metrics())
        .filter(|m| m.cycle == Some(1))
        .map(|m| {
            (
                (m.subject.clone(), m.exo, m.repetition, m.variable.clone()),
                m.value,
            )
        })
        .collect()
}

/// The generator silences the erectors between two stoop fractions chosen
/// per subject and gives RA an exo effect of its own (synth::envelope): the
/// silence's onset and end are recovered trial by trial within 2° (trunk and
/// lumbar) and 3 points of the cycle, and the co-contraction indices within
/// the bounds of a noisy envelope (the minimum of two noisy envelopes lies
/// above the noise-free one's: Winter −5…+15 %, Rudolph ±10 %).
#[test]
fn the_silence_and_the_cocontraction_recover_the_generators() {
    let out = temp("silence");
    let r = run_into(&out, 2);
    let truth: Value =
        serde_json::from_slice(&std::fs::read(fixture().join("truth.json")).unwrap()).unwrap();
    let got = per_trial(&r);
    let mut worst: BTreeMap<String, f64> = BTreeMap::new();
    for c in truth["conditions"].as_array().unwrap() {
        let subject = c["subject"].as_str().unwrap();
        let exo = c["exo"].as_bool().unwrap();
        let reps = &c["repetitions"];
        let mut check = |v: &str, bound: (f64, f64), relative: bool| {
            for (k, t) in reps[v].as_array().unwrap().iter().enumerate() {
                let t = t.as_f64().unwrap();
                let g = got[&(subject.to_string(), exo, k as u32 + 1, v.to_string())];
                let d = if relative { g / t - 1.0 } else { g - t };
                let e = worst.entry(v.to_string()).or_insert(0.0);
                *e = e.max(d.abs());
                assert!(
                    d > bound.0 && d < bound.1,
                    "{subject} exo={exo} rep {} {v}: {g} vs truth {t}",
                    k + 1
                );
            }
        };
        for m in ["TES", "LES"] {
            check(&format!("frp_present_{m}"), (-0.5, 0.5), false);
            for a in ["trunk", "lumbar"] {
                check(&format!("silence_onset_{m}_{a}_deg"), (-2.0, 2.0), false);
                check(&format!("silence_end_{m}_{a}_deg"), (-2.0, 2.0), false);
            }
            check(&format!("silence_onset_pct_{m}"), (-3.0, 3.0), false);
            check(&format!("silence_end_pct_{m}"), (-3.0, 3.0), false);
            check(&format!("cci_winter_RA_{m}"), (-0.05, 0.15), true);
            check(&format!("cci_rudolph_RA_{m}"), (-0.10, 0.10), true);
        }
    }
    for (k, v) in &worst {
        println!("largest deviation from truth, {k}: {v:.3}");
    }
    // the figure marks every subject's silence (all 3 fell silent)
    for m in ["TES", "LES"] {
        let svg =
            std::fs::read_to_string(out.join(format!("figures/relaxation_{m}_8kg.svg"))).unwrap();
        assert_eq!(svg.matches("onset (n = 3)").count(), 2, "{m}: {svg}");
        assert_eq!(svg.matches("end (n = 3)").count(), 2, "{m}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// ICC(3,1) of a subject × condition by repetition table, from the two-way
/// ANOVA's mean squares (Shrout & Fleiss 1979, case 3), written here and not
/// with `stats::models::icc`.
fn icc3_1(y: &[Vec<f64>]) -> f64 {
    let (n, k) = (y.len() as f64, y[0].len() as f64);
    let grand = y.iter().flatten().sum::<f64>() / (n * k);
    let rows: Vec<f64> = y.iter().map(|r| r.iter().sum::<f64>() / k).collect();
    let cols: Vec<f64> = (0..y[0].len())
        .map(|j| y.iter().map(|r| r[j]).sum::<f64>() / n)
        .collect();
    let ms_rows = k * rows.iter().map(|m| (m - grand).powi(2)).sum::<f64>() / (n - 1.0);
    let mut sse = 0.0;
    for (i, r) in y.iter().enumerate() {
        for (j, v) in r.iter().enumerate() {
            sse += (v - rows[i] - cols[j] + grand).powi(2);
        }
    }
    let ms_err = sse / ((n - 1.0) * (k - 1.0));
    (ms_rows - ms_err) / (ms_rows + (k - 1.0) * ms_err)
}

/// The demo study (`reports/demo-study`, 8 subjects × 2 loads × 2 conditions
/// × 6 repetitions; the generator's repetition SD 10 % of the activation
/// about its subject's 20 %): the models table's ICC(3,1) of mean %MVC lies
/// within 0.05 of the ICC of the true repetition values (measurement error
/// only lowers it), and the mixed model's exo effect and exo × load
/// interaction hold the true contrasts (the cell means' differences of the
/// true values) in their 95 % CIs.
#[test]
fn the_demo_models_recover_the_generators_repetitions() {
    let dir = root().join("reports/demo-study");
    let truth: Value =
        serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
    let text = std::fs::read_to_string(dir.join("tables/models.csv")).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .map(spinelab::stats::metrics::split_csv)
        .collect();
    let cell = |v: &str, model: &str, effect: &str, col: usize| -> f64 {
        let r = rows
            .iter()
            .find(|r| r[0] == v && r[1] == model && r[2] == effect)
            .unwrap_or_else(|| panic!("{v} {model} {effect} in models.csv"));
        r[col].parse().unwrap()
    };
    let conditions = truth["conditions"].as_array().unwrap();
    let cell_mean = |v: &str, exo: bool, load: f64| {
        let vals: Vec<f64> = conditions
            .iter()
            .filter(|c| c["exo"] == exo && c["load_kg"].as_f64() == Some(load))
            .flat_map(|c| c["repetitions"][v].as_array().unwrap().clone())
            .map(|x| x.as_f64().unwrap())
            .collect();
        vals.iter().sum::<f64>() / vals.len() as f64
    };
    for m in ["TES", "LES", "RA"] {
        let v = format!("mean_pct_mvc_{m}");
        let y: Vec<Vec<f64>> = conditions
            .iter()
            .map(|c| {
                let reps = c["repetitions"][&v].as_array().unwrap();
                reps.iter().map(|x| x.as_f64().unwrap()).collect()
            })
            .collect();
        let (want, got) = (icc3_1(&y), cell(&v, "icc", "ICC3_1", 5));
        println!("{v}: ICC(3,1) {got:.3}, of the true repetitions {want:.3}");
        assert!((got - want).abs() < 0.05, "{v}: ICC {got} vs truth {want}");
        // sum coding: the exo effect averaged over the loads, and its change
        // from 0 to 8 kg
        let exo0 = cell_mean(&v, true, 0.0) - cell_mean(&v, false, 0.0);
        let exo8 = cell_mean(&v, true, 8.0) - cell_mean(&v, false, 8.0);
        for (effect, want) in [
            ("exo (main)", (exo0 + exo8) / 2.0),
            ("exo × load_kg", exo8 - exo0),
        ] {
            let (est, lo, hi) = (
                cell(&v, "lmm", effect, 5),
                cell(&v, "lmm", effect, 11),
                cell(&v, "lmm", effect, 12),
            );
            println!("{v} lmm {effect}: {est:.3} [{lo:.3}, {hi:.3}], truth {want:.3}");
            assert!(
                lo < want && want < hi,
                "{v} {effect}: truth {want} outside [{lo}, {hi}]"
            );
        }
    }
}

#[test]
fn the_rhythm_recovers_the_generators_lumbar_share() {
    // the generator splits trunk flexion into pelvis (1 − s) and lumbar
    // spine (s) per subject: the lumbar share at every stage of flexion is
    // 100 s, whatever spinelab's own angle definitions
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture().join("truth.json")).unwrap())
            .unwrap();
    let out = temp("rhythm");
    let r = run_into(&out, 2);
    let mut worst = 0.0f64;
    for s in truth["subjects"].as_array().unwrap() {
        let id = s["subject"].as_str().unwrap();
        let want = 100.0 * s["lumbar_share"].as_f64().unwrap();
        let session = r.sessions.iter().find(|x| x.subject.id == id).unwrap();
        for at in ["25", "50", "75"] {
            let name = format!("lumbar_share_{at}pct");
            let v: Vec<f64> = session
                .metrics()
                .filter(|m| m.cycle.is_some() && m.variable == name)
                .map(|m| m.value)
                .collect();
            assert!(!v.is_empty(), "{id} {name}");
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            worst = worst.max((mean - want).abs());
            assert!((mean - want).abs() < 2.0, "{id} {name}: {mean} vs {want}");
        }
    }
    // the rhythm curve at maximum flexion (50 % of the cycle) says the same
    for s in truth["subjects"].as_array().unwrap() {
        let id = s["subject"].as_str().unwrap();
        let want = 100.0 * s["lumbar_share"].as_f64().unwrap();
        let session = r.sessions.iter().find(|x| x.subject.id == id).unwrap();
        let at_max: Vec<f64> = session
            .condition_curves()
            .iter()
            .filter(|(k, _)| k.variable.to_string() == "share_lumbar_pct")
            .map(|(_, c)| c[50])
            .collect();
        assert!(!at_max.is_empty(), "{id}");
        for v in at_max {
            assert!((v - want).abs() < 2.0, "{id}: curve {v} vs {want}");
        }
    }
    println!("rhythm: largest |recovered − true| lumbar share {worst:.2} percentage points");
    std::fs::remove_dir_all(&out).unwrap();
}
