//! The models that keep the design against pingouin 0.7 and statsmodels
//! (`tools/models_ref.py`, vectors in `fixtures/ref/models.json`): the
//! two-way repeated-measures ANOVA (F, p, ε, η²) to 1e-10, the REML mixed
//! model's estimates and standard errors to 1e-6, the ICC(3,1)/(3,k) with
//! their CIs to 1e-10; through `stats::models::study_models` on metric rows
//! built from each case (balanced, missing repetitions and a missing cell,
//! three loads with ε < 1, four subjects).

use spinelab::stats::config::{Coding, LmmCfg, RandomPart};
use spinelab::stats::metrics::MetricRow;
use spinelab::stats::models::{Model, ModelRow, study_models};

use crate::common::reference;

/// One repetition's value of the variable `v`.
fn metric(subject: &str, exo: bool, load: f64, rep: u32, value: f64) -> MetricRow {
    MetricRow {
        subject: subject.into(),
        trial: format!("{}_{load}kg_{rep}", if exo { "exo" } else { "noexo" }),
        exo,
        load_kg: load,
        repetition: rep,
        cycle: None,
        variable: "v".into(),
        unit: "u".into(),
        value,
    }
}

fn rows_of(case: &serde_json::Value) -> Vec<MetricRow> {
    case["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let (s, exo, load, rep) = (
                r[0].as_str().unwrap(),
                r[1].as_u64().unwrap() == 1,
                r[2].as_f64().unwrap(),
                r[3].as_u64().unwrap() as u32,
            );
            metric(s, exo, load, rep, r[4].as_f64().unwrap())
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

fn of(rows: &[ModelRow], m: Model) -> Vec<&ModelRow> {
    rows.iter().filter(|r| r.model == Some(m)).collect()
}

/// statsmodels' `mixedlm(value ~ C(exo) * C(load_kg), groups=subject)`:
/// treatment coded, a random intercept per subject.
const STATSMODELS: LmmCfg = LmmCfg {
    coding: Coding::Treatment,
    random: RandomPart::Intercept,
};

#[test]
fn models_match_pingouin_and_statsmodels() {
    let r = reference("models.json");
    let (mut anova, mut lmm, mut icc) = (0.0f64, 0.0f64, 0.0f64);
    let cases = r["cases"].as_object().unwrap();
    assert_eq!(cases.len(), 4);
    for (name, case) in cases {
        let got = study_models(&rows_of(case), &["v".to_string()], 0.95, STATSMODELS);
        // the ANOVA, effect by effect in pingouin's order
        let a = of(&got, Model::RmAnova);
        let want = case["rm_anova"]["table"].as_array().unwrap();
        assert_eq!(a.len(), 3, "{name}");
        for (g, w) in a.iter().zip(want) {
            for (x, y) in [
                (g.statistic, &w["F"]),
                (g.p, &w["p_GG_corr"]),
                (g.df1, &w["ddof1"]),
                (g.df2, &w["ddof2"]),
                (g.eta2_partial, &w["np2"]),
                (g.eta2_generalised, &w["ng2"]),
            ] {
                let d = rel(x.unwrap(), y.as_f64().unwrap());
                assert!(d < 1e-10, "{name} {}: {x:?} vs {y}", g.effect);
                anova = anova.max(d);
            }
        }
        // the mixed model, in statsmodels' order after the intercept
        let m = of(&got, Model::Lmm);
        let l = &case["lmm"];
        let names = l["fe_names"].as_array().unwrap();
        assert_eq!(m.len(), names.len() - 1, "{name}");
        for (g, n) in m.iter().zip(&names[1..]) {
            let n = n.as_str().unwrap();
            let (b, se) = (
                l["params"][n].as_f64().unwrap(),
                l["bse"][n].as_f64().unwrap(),
            );
            let (db, dse) = (rel(g.estimate.unwrap(), b), rel(g.se.unwrap(), se));
            assert!(
                db < 1e-6 && dse < 1e-6,
                "{name} {n}: {:?} {:?} vs {b} {se}",
                g.estimate,
                g.se
            );
            lmm = lmm.max(db).max(dse);
        }
        // the ICCs
        let i: Vec<&ModelRow> = of(&got, Model::Icc)
            .into_iter()
            .filter(|r| r.condition == "pooled")
            .collect();
        let want = case["icc"]["rows"].as_array().unwrap();
        assert_eq!(i.len(), 2, "{name}");
        for (g, w) in i.iter().zip(want) {
            for (x, y) in [
                (g.estimate.unwrap(), w["ICC"].as_f64().unwrap()),
                (g.statistic.unwrap(), w["F"].as_f64().unwrap()),
                (g.p.unwrap(), w["pval"].as_f64().unwrap()),
                (g.ci_low.unwrap(), w["CI95"][0].as_f64().unwrap()),
                (g.ci_high.unwrap(), w["CI95"][1].as_f64().unwrap()),
            ] {
                let d = rel(x, y);
                assert!(d < 1e-10, "{name} {}: {x} vs {y}", g.effect);
                icc = icc.max(d);
            }
        }
    }
    println!(
        "models, largest relative deviations: rm_anova {anova:.1e}, lmm {lmm:.1e}, icc {icc:.1e}"
    );
}

#[test]
fn a_subject_missing_a_cell_leaves_the_anova_but_not_the_mixed_model() {
    let r = reference("models.json");
    let case = &r["cases"]["missing_reps"];
    let got = study_models(&rows_of(case), &["v".to_string()], 0.95, STATSMODELS);
    let a = of(&got, Model::RmAnova);
    assert!(a[0].notes.contains("S03"), "{}", a[0].notes);
    let m = of(&got, Model::Lmm);
    assert!(
        m[0].notes.contains("112 observations of 10 subjects"),
        "{}",
        m[0].notes
    );
}

/// Deterministic noise in (−1, 1).
fn noise(i: usize) -> f64 {
    ((i as f64 * 12.9898).sin() * 43_758.545_3).fract()
}

/// A balanced exo × load design with subject-level variation of every
/// within effect, and repetitions.
fn balanced_with_slopes(g: usize, reps: u32) -> Vec<MetricRow> {
    let mut rows = Vec::new();
    for s in 0..g {
        let (b0, be, bl, bc) = (
            10.0 * noise(s + 7),
            4.0 * noise(s + 50),
            4.0 * noise(s + 90),
            0.6 * noise(s + 130),
        );
        for (ci, (exo, load)) in [(false, 0.0), (true, 0.0), (false, 8.0), (true, 8.0)]
            .into_iter()
            .enumerate()
        {
            let (e, l) = (
                if exo { 0.5 } else { -0.5 },
                if load > 0.0 { 0.5 } else { -0.5 },
            );
            for rep in 1..=reps {
                let i = 1000 + s * 100 + ci * 10 + rep as usize;
                let cell = bc * (if ci % 3 == 0 { 1.0 } else { -1.0 });
                let value = 20.0 + b0 + (2.0 + be) * e + (4.0 + bl) * l + cell + 0.4 * noise(i);
                rows.push(metric(&format!("S{s:02}"), exo, load, rep, value));
            }
        }
    }
    rows
}

/// Issue 34 item 1: in a balanced design whose variance components are all
/// interior, the mixed model tests each within effect in its own stratum:
/// t² is the rm-ANOVA's F (pingouin-checked above) and df its error df.
#[test]
fn the_design_mixed_model_is_the_anova_in_a_balanced_design() {
    let rows = balanced_with_slopes(9, 3);
    let got = study_models(&rows, &["v".to_string()], 0.95, LmmCfg::default());
    let (a, m) = (of(&got, Model::RmAnova), of(&got, Model::Lmm));
    assert!(
        m[0].notes.contains("subject × exo × load"),
        "{}",
        m[0].notes
    );
    assert!(!m[0].notes.contains("boundary"), "{}", m[0].notes);
    for (anova, lmm) in a.iter().zip(&m) {
        assert_eq!(anova.effect, lmm.effect, "one label, one meaning");
        assert_eq!(lmm.coding, "sum");
        let (f, t) = (anova.statistic.unwrap(), lmm.statistic.unwrap());
        assert!(
            rel(t * t, f) < 1e-9,
            "{}: t² {} vs F {f}",
            lmm.effect,
            t * t
        );
        let df = lmm.df1.unwrap();
        assert!(
            (df - anova.df2.unwrap()).abs() < 1e-8,
            "{}: df {df}",
            lmm.effect
        );
    }
}

/// Issue 34 item 1: one observation per subject and condition (a paired
/// design) gives the paired t-test exactly, df = N − 1.
#[test]
fn one_observation_per_condition_is_the_paired_t_test() {
    let rows: Vec<MetricRow> = balanced_with_slopes(30, 1)
        .into_iter()
        .filter(|r| r.load_kg == 0.0)
        .collect();
    let got = study_models(&rows, &["v".to_string()], 0.95, LmmCfg::default());
    let m = of(&got, Model::Lmm);
    let (a, b): (Vec<f64>, Vec<f64>) = {
        let mut a = Vec::new();
        let mut b = Vec::new();
        for r in rows.iter().filter(|r| r.exo) {
            a.push(r.value);
            let twin = rows
                .iter()
                .find(|x| !x.exo && x.subject == r.subject)
                .unwrap();
            b.push(twin.value);
        }
        (a, b)
    };
    let t = spinelab::stats::ttest::paired_t(&a, &b, 0.95);
    assert_eq!(m[0].effect, "exo (main)");
    println!(
        "paired: LMM t = {:.15}, df = {:.12}; paired t = {:.15}, df = {}",
        m[0].statistic.unwrap(),
        m[0].df1.unwrap(),
        t.t,
        t.df
    );
    assert!(rel(m[0].statistic.unwrap(), t.t) < 1e-10);
    assert!((m[0].df1.unwrap() - 29.0).abs() < 1e-10);
    assert!(rel(m[0].p.unwrap(), t.p_value) < 1e-9);
}

/// The metric rows the demo study's tables read (8 subjects, seed 1).
fn demo_rows() -> Vec<MetricRow> {
    use spinelab::run::{Quiet, RunOptions, run_study, write_files};
    let dir = std::env::temp_dir().join(format!("spinelab-signflip-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = spinelab::synth::synthesize(&spinelab::synth::SynthOptions::default());
    write_files(&dir.join("study"), &s.files).unwrap();
    let opts = RunOptions {
        out: dir.join("out"),
        ..RunOptions::default()
    };
    let p = spinelab::pipeline::Pipeline::default();
    let r = run_study(&dir.join("study"), &p, &opts, &Quiet).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    r.sessions.iter().flat_map(|s| s.table_metrics()).collect()
}

/// Issue 34 item 1: over all 256 per-subject label flips of the demo's
/// 0 kg EMG (the exact sign-flip null: the exoskeleton did nothing), the
/// design mixed model rejects at α = 0.05 in at most 7 % of flips (18 of
/// 256) for every variable, as often as the paired t on the subject means;
/// the subject-intercept model (the one spinelab had: 34–50 %) is printed
/// beside it.
#[test]
fn the_mixed_model_holds_its_size_under_the_exact_sign_flip_null() {
    let rows: Vec<MetricRow> = demo_rows()
        .into_iter()
        .filter(|r| r.load_kg == 0.0 && r.variable.contains("_pct_mvc_"))
        .collect();
    let mut subjects: Vec<String> = rows.iter().map(|r| r.subject.clone()).collect();
    subjects.sort();
    subjects.dedup();
    assert_eq!(subjects.len(), 8);
    let intercept = LmmCfg {
        random: RandomPart::Intercept,
        ..LmmCfg::default()
    };
    let mut counts: std::collections::BTreeMap<String, [usize; 3]> = Default::default();
    let flips = 1usize << subjects.len();
    for mask in 0..flips {
        let flipped: Vec<MetricRow> = rows
            .iter()
            .map(|r| {
                let k = subjects.iter().position(|s| *s == r.subject).unwrap();
                let mut r = r.clone();
                r.exo ^= mask >> k & 1 == 1;
                r
            })
            .collect();
        for v in [
            "peak_pct_mvc_TES",
            "peak_pct_mvc_LES",
            "peak_pct_mvc_RA",
            "mean_pct_mvc_TES",
            "mean_pct_mvc_LES",
            "mean_pct_mvc_RA",
        ] {
            let mean = |exo: bool, s: &str| {
                let x: Vec<f64> = flipped
                    .iter()
                    .filter(|r| r.variable == v && r.exo == exo && r.subject == s)
                    .map(|r| r.value)
                    .collect();
                x.iter().sum::<f64>() / x.len() as f64
            };
            let a: Vec<f64> = subjects.iter().map(|s| mean(true, s)).collect();
            let b: Vec<f64> = subjects.iter().map(|s| mean(false, s)).collect();
            let t = spinelab::stats::ttest::paired_t(&a, &b, 0.95);
            counts.entry(v.to_string()).or_default()[2] += usize::from(t.p_value < 0.05);
        }
        for (i, cfg) in [LmmCfg::default(), intercept].into_iter().enumerate() {
            let got = study_models(&flipped, &["*".to_string()], 0.95, cfg);
            for m in of(&got, Model::Lmm) {
                let c = counts.entry(m.variable.clone()).or_default();
                c[i] += usize::from(m.p.is_some_and(|p| p < 0.05));
            }
        }
    }
    assert_eq!(counts.len(), 6);
    for (v, [design, plain, paired]) in &counts {
        let rate = |n: usize| n as f64 / flips as f64;
        let (d, p) = (rate(*design), rate(*plain));
        println!(
            "sign-flip null, {v} at 0 kg: design LMM rejects {:.1} %, subject-intercept LMM {:.1} %, paired t on subject means {:.1} %",
            100.0 * d,
            100.0 * p,
            100.0 * rate(*paired)
        );
        // flips come in mirror pairs (flipping every subject gives the same
        // |t|), so the attainable rates are multiples of 2/256: 7 % lies
        // between 16/256 and 18/256, which the paired t on the subject
        // means (the exact test's own statistic) reaches for peak LES
        assert!(*design <= 18, "{v}: the design mixed model rejects {d}");
        assert!(
            *design <= *paired + 2,
            "{v}: {design} vs the paired t's {paired}"
        );
    }
}

/// Issue 34 item 1: the design mixed model against an exact REML profile
/// (`tools/vc_ref.py`: dense numpy, the score equations solved to 1e-14,
/// vectors in `fixtures/ref/vc.json`) on the four model studies and
/// pingouin's `blandaltman` as a paired design: estimates, SEs and
/// Satterthwaite df to 1e-9; and statsmodels' `MixedLM` with the same
/// variance components: its estimates to 1e-5 (its optimiser's stopping
/// rule), its SEs to 1e-4 in the balanced cases (its SEs come from the
/// observed Hessian, which differs from (XᵀV⁻¹X)⁻¹ by the cross terms where
/// the design is unbalanced).
#[test]
fn the_design_mixed_model_matches_an_exact_reml_profile() {
    let r = reference("vc.json");
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for (name, case) in r["cases"].as_object().unwrap() {
        let got = study_models(&rows_of(case), &["v".to_string()], 0.95, LmmCfg::default());
        let m = of(&got, Model::Lmm);
        let (beta, se, df) = (
            crate::common::nums(&case["beta"]),
            crate::common::nums(&case["se"]),
            crate::common::nums(&case["df"]),
        );
        assert_eq!(m.len(), beta.len() - 1, "{name}");
        for (k, g) in m.iter().enumerate() {
            let (db, ds, dd) = (
                rel(g.estimate.unwrap(), beta[k + 1]),
                rel(g.se.unwrap(), se[k + 1]),
                rel(g.df1.unwrap(), df[k + 1]),
            );
            assert!(
                db < 1e-9 && ds < 1e-9 && dd < 1e-9,
                "{name} {}: {:?} {:?} {:?} vs {} {} {}",
                g.effect,
                g.estimate,
                g.se,
                g.df1,
                beta[k + 1],
                se[k + 1],
                df[k + 1]
            );
            worst = (worst.0.max(db), worst.1.max(ds), worst.2.max(dd));
            let sm = &case["statsmodels"];
            let sb = crate::common::nums(&sm["beta"]);
            assert!(
                (g.estimate.unwrap() - sb[k + 1]).abs() < 1e-5 * (1.0 + sb[k + 1].abs()),
                "{name} {}: statsmodels {}",
                g.effect,
                sb[k + 1]
            );
            if name != "missing_reps" {
                let ss = crate::common::nums(&sm["se"]);
                assert!(
                    rel(g.se.unwrap(), ss[k + 1]) < 1e-4,
                    "{name} {}: statsmodels SE",
                    g.effect
                );
            }
        }
        if name == "blandaltman_paired" {
            println!(
                "blandaltman: t = {:.15}, df = {:.15}",
                m[0].statistic.unwrap(),
                m[0].df1.unwrap()
            );
        }
    }
    println!(
        "design LMM vs the exact REML profile: largest relative deviations beta {:.1e}, se {:.1e}, df {:.1e}",
        worst.0, worst.1, worst.2
    );
}
