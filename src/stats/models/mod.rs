//! Models that keep the design (issue 20 item 4): per tabulated variable,
//! the two-way repeated-measures ANOVA exo × load on subject means
//! ([`rm_anova`], as pingouin), the linear mixed model on the repetitions
//! with a random intercept per subject ([`lmm`], REML, as statsmodels), and
//! the consistency of the repetitions ([`icc`], ICC(3,1) and ICC(3,k), as
//! pingouin).
//!
//! Conventions:
//! - Values are the repetition values of [`super::aggregate`] (one window,
//!   each repetition averaged over its cycles); subject means per condition
//!   average them.
//! - The ANOVA needs every subject in every cell: a subject missing one is
//!   left out of it (listwise, as pingouin; listed in `notes`). The mixed
//!   model keeps every repetition of every subject, so a missing
//!   repetition or condition drops nothing else.
//! - The mixed model is treatment coded against no exoskeleton at the lowest
//!   load: `exo` is the exoskeleton's effect at that load, `load_kg` the
//!   load's effect without it, `exo:load_kg` the change of the exo effect
//!   with the load (with more than two loads, one `load_kg=L` and one
//!   `exo:load_kg=L` per load above the lowest).
//! - ICC targets are the subject × condition cells, its raters the
//!   repetitions; cells without every repetition are left out.

pub mod icc;
pub mod lmm;
pub mod rm_anova;

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::DMatrix;

use super::aggregate::{RepetitionValue, repetition_values, variable_order};
use super::metrics::MetricRow;
use super::ttest::{t_two_sided_p, t_upper_quantile};

/// Which model a row comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// Two-way repeated-measures ANOVA.
    RmAnova,
    /// Linear mixed model (REML).
    Lmm,
    /// Intraclass correlation of the repetitions.
    Icc,
}

impl Model {
    /// The name in `tables/models.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Model::RmAnova => "rm_anova",
            Model::Lmm => "lmm",
            Model::Icc => "icc",
        }
    }
}

/// One row of `tables/models.csv`; a cell that does not apply is `None`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelRow {
    /// Variable.
    pub variable: String,
    /// Model (`None` only in `Default`).
    pub model: Option<Model>,
    /// `exo`, `load_kg`, `exo:load_kg`, `ICC3_1`, `ICC3_k`.
    pub effect: String,
    /// Coefficient or ICC.
    pub estimate: Option<f64>,
    /// Standard error.
    pub se: Option<f64>,
    /// Numerator (ANOVA, ICC) or Satterthwaite (mixed model) df.
    pub df1: Option<f64>,
    /// Denominator df.
    pub df2: Option<f64>,
    /// F or t.
    pub statistic: Option<f64>,
    /// p.
    pub p: Option<f64>,
    /// Lower CI bound.
    pub ci_low: Option<f64>,
    /// Upper CI bound.
    pub ci_high: Option<f64>,
    /// Partial η².
    pub eta2_partial: Option<f64>,
    /// Generalised η².
    pub eta2_generalised: Option<f64>,
    /// What was left out or assumed, in words.
    pub notes: String,
}

/// Every model of every variable matching `patterns`, in the variables'
/// order, at the confidence `level`.
pub fn study_models(rows: &[MetricRow], patterns: &[String], level: f64) -> Vec<ModelRow> {
    let order = variable_order(rows);
    let mut by_var: BTreeMap<String, Vec<RepetitionValue>> = BTreeMap::new();
    for r in repetition_values(rows) {
        if patterns
            .iter()
            .any(|p| super::matches_pattern(p, &r.variable))
        {
            by_var.entry(r.variable.clone()).or_default().push(r);
        }
    }
    order
        .iter()
        .filter_map(|v| by_var.get(v).map(|reps| (v, reps)))
        .flat_map(|(v, reps)| {
            if reps.iter().all(|r| r.value == reps[0].value) {
                return constant_rows(v, reps[0].value);
            }
            let mut out = anova_rows(v, reps);
            out.extend(lmm_rows(v, reps, level));
            out.extend(icc_rows(v, reps, level));
            out
        })
        .collect()
}

/// A variable whose every value is the same: one row per model saying so
/// (every statistic would be 0 / 0).
fn constant_rows(v: &str, value: f64) -> Vec<ModelRow> {
    [Model::RmAnova, Model::Lmm, Model::Icc]
        .into_iter()
        .map(|m| ModelRow {
            variable: v.to_string(),
            model: Some(m),
            notes: format!(
                "every value is {}: nothing to model",
                crate::format::num(value)
            ),
            ..ModelRow::default()
        })
        .collect()
}

/// The loads present, ascending, and the subjects, in order.
fn levels(reps: &[RepetitionValue]) -> (Vec<f64>, Vec<String>) {
    let mut loads: Vec<f64> = reps.iter().map(|r| r.load_kg).collect();
    loads.sort_by(f64::total_cmp);
    loads.dedup();
    let subjects: BTreeSet<&str> = reps.iter().map(|r| r.subject.as_str()).collect();
    (loads, subjects.into_iter().map(str::to_string).collect())
}

/// Effect names: `load_kg` with two loads, `load_kg=L` per load above the
/// lowest with more.
fn load_names(loads: &[f64]) -> Vec<String> {
    if loads.len() == 2 {
        return vec!["load_kg".into()];
    }
    loads[1..]
        .iter()
        .map(|l| format!("load_kg={}", crate::format::num(*l)))
        .collect()
}

fn anova_rows(v: &str, reps: &[RepetitionValue]) -> Vec<ModelRow> {
    let (loads, subjects) = levels(reps);
    if loads.len() < 2 {
        return Vec::new();
    }
    // subject × exo × load means; a subject lacking a cell is left out
    let mut cells: BTreeMap<(&str, bool, u64), Vec<f64>> = BTreeMap::new();
    for r in reps {
        cells
            .entry((&r.subject, r.exo, r.load_kg.to_bits()))
            .or_default()
            .push(r.value);
    }
    let cell = |s: &str, exo: bool, l: f64| {
        cells
            .get(&(s, exo, l.to_bits()))
            .map(|v| v.iter().sum::<f64>() / v.len() as f64)
    };
    let (mut y, mut left) = (Vec::new(), Vec::new());
    for s in &subjects {
        let grid: Option<Vec<Vec<f64>>> = [false, true]
            .iter()
            .map(|&e| loads.iter().map(|&l| cell(s, e, l)).collect())
            .collect();
        match grid {
            Some(g) => y.push(g),
            None => left.push(s.clone()),
        }
    }
    if y.len() < 2 {
        return Vec::new();
    }
    let a = rm_anova::rm_anova(&y);
    let notes = if left.is_empty() {
        String::new()
    } else {
        format!("left out (a condition missing): {}", left.join(";"))
    };
    let row = |effect: &str, e: &rm_anova::Effect| ModelRow {
        variable: v.to_string(),
        model: Some(Model::RmAnova),
        effect: effect.to_string(),
        df1: Some(e.df1),
        df2: Some(e.df2),
        statistic: Some(e.f),
        p: Some(e.p_gg),
        eta2_partial: Some(e.eta2_partial),
        eta2_generalised: Some(e.eta2_generalised),
        notes: if e.eps < 1.0 {
            format!(
                "Greenhouse–Geisser ε = {}; {notes}",
                crate::format::fixed(e.eps, 3)
            )
        } else {
            notes.clone()
        },
        ..ModelRow::default()
    };
    vec![
        row("exo", &a.a),
        row("load_kg", &a.b),
        row("exo:load_kg", &a.ab),
    ]
}

fn lmm_rows(v: &str, reps: &[RepetitionValue], level: f64) -> Vec<ModelRow> {
    let (loads, subjects) = levels(reps);
    let k = loads.len();
    let p = 2 * k; // intercept, exo, (k - 1) loads, (k - 1) interactions
    let mut x = Vec::with_capacity(reps.len() * p);
    let (mut y, mut g) = (Vec::new(), Vec::new());
    for r in reps {
        let e = f64::from(u8::from(r.exo));
        let li = loads.iter().position(|&l| l == r.load_kg).unwrap_or(0);
        x.push(1.0);
        x.push(e);
        x.extend((1..k).map(|j| f64::from(u8::from(li == j))));
        x.extend((1..k).map(|j| e * f64::from(u8::from(li == j))));
        y.push(r.value);
        g.push(subjects.iter().position(|s| *s == r.subject).unwrap_or(0));
    }
    let x = DMatrix::from_row_slice(y.len(), p, &x);
    let names: Vec<String> = std::iter::once("exo".to_string())
        .chain(load_names(&loads))
        .chain(load_names(&loads).into_iter().map(|n| format!("exo:{n}")))
        .collect();
    let fit = match lmm::fit(&x, &y, &g) {
        Ok(f) => f,
        Err(e) => {
            return vec![ModelRow {
                variable: v.to_string(),
                model: Some(Model::Lmm),
                effect: "exo".into(),
                notes: format!("not fitted: {e}"),
                ..ModelRow::default()
            }];
        }
    };
    let notes = format!(
        "REML; {} observations of {} subjects; τ² = {:.4}, σ² = {:.4}; df Satterthwaite",
        fit.n_obs, fit.n_groups, fit.tau2, fit.sigma2
    );
    names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let (b, se, df) = (fit.beta[i + 1], fit.se[i + 1], fit.df[i + 1]);
            let half = t_upper_quantile((1.0 - level) / 2.0, df) * se;
            ModelRow {
                variable: v.to_string(),
                model: Some(Model::Lmm),
                effect: name.clone(),
                estimate: Some(b),
                se: Some(se),
                df1: Some(df),
                statistic: Some(b / se),
                p: Some(t_two_sided_p(b / se, df)),
                ci_low: Some(b - half),
                ci_high: Some(b + half),
                notes: notes.clone(),
                ..ModelRow::default()
            }
        })
        .collect()
}

fn icc_rows(v: &str, reps: &[RepetitionValue], level: f64) -> Vec<ModelRow> {
    let mut cells: BTreeMap<(&str, bool, u64), BTreeMap<u32, f64>> = BTreeMap::new();
    for r in reps {
        cells
            .entry((&r.subject, r.exo, r.load_kg.to_bits()))
            .or_default()
            .insert(r.repetition, r.value);
    }
    let raters: BTreeSet<u32> = cells.values().flat_map(|c| c.keys().copied()).collect();
    let y: Vec<Vec<f64>> = cells
        .values()
        .filter(|c| c.len() == raters.len())
        .map(|c| c.values().copied().collect())
        .collect();
    if y.len() < 2 || raters.len() < 2 {
        return Vec::new();
    }
    let dropped = cells.len() - y.len();
    let (one, k) = icc::icc3(&y, level);
    let notes = format!(
        "{} subject × condition cells × {} repetitions{}",
        y.len(),
        raters.len(),
        if dropped > 0 {
            format!("; {dropped} cells without every repetition left out")
        } else {
            String::new()
        }
    );
    [("ICC3_1", one), ("ICC3_k", k)]
        .into_iter()
        .map(|(name, i)| ModelRow {
            variable: v.to_string(),
            model: Some(Model::Icc),
            effect: name.into(),
            estimate: Some(i.icc),
            df1: Some(i.df1),
            df2: Some(i.df2),
            statistic: Some(i.f),
            p: Some(i.p),
            ci_low: Some(i.ci[0]),
            ci_high: Some(i.ci[1]),
            notes: notes.clone(),
            ..ModelRow::default()
        })
        .collect()
}
