//! The models that keep the design against pingouin 0.7 and statsmodels
//! (`tools/models_ref.py`, vectors in `fixtures/ref/models.json`): the
//! two-way repeated-measures ANOVA (F, p, ε, η²) to 1e-10, the REML mixed
//! model's estimates and standard errors to 1e-6, the ICC(3,1)/(3,k) with
//! their CIs to 1e-10; through `stats::models::study_models` on metric rows
//! built from each case (balanced, missing repetitions and a missing cell,
//! three loads with ε < 1, four subjects).

use spinelab::stats::metrics::MetricRow;
use spinelab::stats::models::{Model, ModelRow, study_models};

use crate::common::reference;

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
            MetricRow {
                subject: s.into(),
                trial: format!("{}_{load}kg_{rep}", if exo { "exo" } else { "noexo" }),
                exo,
                load_kg: load,
                repetition: rep,
                cycle: None,
                variable: "v".into(),
                unit: "u".into(),
                value: r[4].as_f64().unwrap(),
            }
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

#[test]
fn models_match_pingouin_and_statsmodels() {
    let r = reference("models.json");
    let (mut anova, mut lmm, mut icc) = (0.0f64, 0.0f64, 0.0f64);
    let cases = r["cases"].as_object().unwrap();
    assert_eq!(cases.len(), 4);
    for (name, case) in cases {
        let got = study_models(&rows_of(case), &["v".to_string()], 0.95);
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
        let i = of(&got, Model::Icc);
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
    let got = study_models(&rows_of(case), &["v".to_string()], 0.95);
    let a = of(&got, Model::RmAnova);
    assert!(a[0].notes.contains("S03"), "{}", a[0].notes);
    let m = of(&got, Model::Lmm);
    assert!(
        m[0].notes.contains("112 observations of 10 subjects"),
        "{}",
        m[0].notes
    );
}
