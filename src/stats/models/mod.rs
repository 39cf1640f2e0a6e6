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
//! - The mixed model ([`vc`], by default) has a random intercept per
//!   subject and per subject × each within factor the design can tell
//!   apart from the residual (`[stats.lmm] random = "design"`): exo, load,
//!   and the exo × load cell where cells hold repetitions; `random =
//!   "intercept"` is the subject intercept alone ([`lmm`], statsmodels').
//! - Coding (`[stats.lmm] coding`, column `coding`): `sum` (default) codes
//!   exo ±½ and each load above the lowest as a centred contrast against
//!   it, so `exo (main)` is the exoskeleton's effect averaged over the
//!   loads, as the rm-ANOVA's `exo (main)`; `treatment` codes 0/1 against
//!   no exoskeleton at the lowest load (`exo at 0 kg`). The interaction
//!   `exo × load_kg` is the exo effect at the load minus at the lowest in
//!   both.
//! - ICC targets are the subject × condition cells, its raters the
//!   repetitions; cells without every repetition are left out. It is given
//!   per condition (`condition` = `noexo 0 kg`, ...) and pooled over the
//!   conditions (`pooled`), where differences between conditions count as
//!   differences between targets.

pub mod icc;
pub mod lmm;
pub mod rm_anova;
pub mod vc;

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::DMatrix;

use super::aggregate::{RepetitionValue, repetition_values, variable_order};
use super::config::{Coding, LmmCfg, RandomPart};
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
    /// What the row estimates: `exo (main)`, `exo at 0 kg`, `load_kg
    /// (main)`, `exo × load_kg`, `ICC3_1`, `ICC3_k`.
    pub effect: String,
    /// `sum` or `treatment` (the mixed model's and the ANOVA's effects;
    /// empty for the ICC).
    pub coding: String,
    /// The condition an ICC is of (`noexo 0 kg`, ..., `pooled`); empty
    /// for the other models, which span the conditions.
    pub condition: String,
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
pub fn study_models(
    rows: &[MetricRow],
    patterns: &[String],
    level: f64,
    lmm: LmmCfg,
) -> Vec<ModelRow> {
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
            out.extend(lmm_rows(v, reps, level, lmm));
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
        coding: Coding::Sum.name().into(),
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
        row("exo (main)", &a.a),
        row("load_kg (main)", &a.b),
        row("exo × load_kg", &a.ab),
    ]
}

/// The index of a load among the levels.
fn load_index(loads: &[f64], load: f64) -> usize {
    loads.iter().position(|&l| l == load).unwrap_or(0)
}

/// The fixed-effect matrix of `coding` (intercept, exo, the loads above the
/// lowest, their interactions with exo) and the names of its columns after
/// the intercept.
fn fixed_effects(
    reps: &[RepetitionValue],
    loads: &[f64],
    coding: Coding,
) -> (DMatrix<f64>, Vec<String>) {
    let k = loads.len();
    let mut x = Vec::with_capacity(reps.len() * 2 * k);
    for r in reps {
        let li = load_index(loads, r.load_kg);
        let is = |j: usize| f64::from(u8::from(li == j));
        let (e, d): (f64, Vec<f64>) = match coding {
            Coding::Treatment => (f64::from(u8::from(r.exo)), (1..k).map(is).collect()),
            Coding::Sum => (
                if r.exo { 0.5 } else { -0.5 },
                (1..k).map(|j| is(j) - 1.0 / k as f64).collect(),
            ),
        };
        x.push(1.0);
        x.push(e);
        x.extend(&d);
        x.extend(d.iter().map(|v| e * v));
    }
    let kg = |l: f64| format!("{l}");
    let versus = |j: usize| match k {
        2 => String::new(),
        _ => format!(" {} vs {}", kg(loads[j]), kg(loads[0])),
    };
    let mut names = vec![match coding {
        Coding::Sum => "exo (main)".to_string(),
        Coding::Treatment => format!("exo at {} kg", kg(loads[0])),
    }];
    names.extend((1..k).map(|j| match coding {
        Coding::Sum => format!("load_kg{} (main)", versus(j)),
        Coding::Treatment => format!("load_kg{} (no exo)", versus(j)),
    }));
    names.extend((1..k).map(|j| format!("exo × load_kg{}", versus(j))));
    (DMatrix::from_row_slice(reps.len(), 2 * k, &x), names)
}

/// The random components the design can tell apart: of a random
/// intercept per subject, per subject × exo, per subject × load and per
/// subject × cell, those whose groups differ from the observations
/// themselves (that would be the residual) and from every component kept
/// before them. Their names and labels.
fn components(
    reps: &[RepetitionValue],
    loads: &[f64],
    subject: &[usize],
) -> (Vec<&'static str>, Vec<Vec<usize>>) {
    let labels = |f: &dyn Fn(&RepetitionValue) -> usize| reps.iter().map(f).collect::<Vec<_>>();
    let candidates: [(&'static str, Vec<usize>); 4] = [
        ("subject", labels(&|_| 0)),
        ("subject × exo", labels(&|r| usize::from(r.exo))),
        ("subject × load", labels(&|r| load_index(loads, r.load_kg))),
        (
            "subject × exo × load",
            labels(&|r| 2 * load_index(loads, r.load_kg) + usize::from(r.exo)),
        ),
    ];
    let groups = |l: &[usize]| -> BTreeSet<(usize, usize)> {
        subject.iter().copied().zip(l.iter().copied()).collect()
    };
    let same = |a: &[usize], b: &[usize]| {
        let joint: BTreeSet<(usize, usize, usize)> = subject
            .iter()
            .zip(a.iter().zip(b))
            .map(|(&s, (&x, &y))| (s, x, y))
            .collect();
        joint.len() == groups(a).len() && joint.len() == groups(b).len()
    };
    let mut kept: (Vec<&'static str>, Vec<Vec<usize>>) = (Vec::new(), Vec::new());
    for (name, l) in candidates {
        let residual = groups(&l).len() == reps.len();
        if !residual && !kept.1.iter().any(|k| same(k, &l)) {
            kept.0.push(name);
            kept.1.push(l);
        }
    }
    kept
}

fn not_fitted(v: &str, coding: Coding, e: &lmm::LmmError) -> Vec<ModelRow> {
    vec![ModelRow {
        variable: v.to_string(),
        model: Some(Model::Lmm),
        coding: coding.name().into(),
        notes: format!("not fitted: {e}"),
        ..ModelRow::default()
    }]
}

fn lmm_rows(v: &str, reps: &[RepetitionValue], level: f64, cfg: LmmCfg) -> Vec<ModelRow> {
    let (loads, subjects) = levels(reps);
    let (x, names) = fixed_effects(reps, &loads, cfg.coding);
    let y: Vec<f64> = reps.iter().map(|r| r.value).collect();
    let g: Vec<usize> = reps
        .iter()
        .map(|r| subjects.iter().position(|s| *s == r.subject).unwrap_or(0))
        .collect();
    // (estimate, se, df) per effect, and the notes
    let (effects, notes): (Vec<(f64, f64, f64)>, String) = match cfg.random {
        RandomPart::Intercept => match lmm::fit(&x, &y, &g) {
            Ok(f) => (
                (1..x.ncols())
                    .map(|i| (f.beta[i], f.se[i], f.df[i]))
                    .collect(),
                format!(
                    "REML; {} observations of {} subjects; random intercept per subject: τ² = {:.4}, σ² = {:.4}; df Satterthwaite",
                    f.n_obs, f.n_groups, f.tau2, f.sigma2
                ),
            ),
            Err(e) => return not_fitted(v, cfg.coding, &e),
        },
        RandomPart::Design => {
            let (comp_names, labels) = components(reps, &loads, &g);
            let d = vc::Design {
                x: x.clone(),
                y,
                subject: g,
                labels,
            };
            match vc::fit(&d) {
                Ok(f) => (
                    (1..x.ncols())
                        .map(|i| {
                            let c = nalgebra::DVector::from_fn(x.ncols(), |j, _| {
                                f64::from(u8::from(j == i))
                            });
                            (f.beta[i], f.var(&c).sqrt(), f.satterthwaite(&c))
                        })
                        .collect(),
                    vc_notes(&f, &comp_names, reps.len(), subjects.len()),
                ),
                Err(e) => return not_fitted(v, cfg.coding, &e),
            }
        }
    };
    names
        .iter()
        .zip(effects)
        .map(|(name, (b, se, df))| {
            let half = t_upper_quantile((1.0 - level) / 2.0, df) * se;
            ModelRow {
                variable: v.to_string(),
                model: Some(Model::Lmm),
                effect: name.clone(),
                coding: cfg.coding.name().into(),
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

/// The variance components in words.
fn vc_notes(f: &vc::VcFit, names: &[&str], n: usize, g: usize) -> String {
    let mut parts: Vec<String> = names
        .iter()
        .zip(&f.theta[1..])
        .map(|(name, t)| match *t {
            0.0 => format!("{name} 0 (at the boundary)"),
            t => format!("{name} {t:.4}"),
        })
        .collect();
    parts.push(format!("residual {:.4}", f.theta[0]));
    format!(
        "REML; {n} observations of {g} subjects; variance components: {}; df Satterthwaite",
        parts.join(", ")
    )
}

/// The ICCs of the repetitions: pooled over the conditions (each subject ×
/// condition cell a target), then per condition (each subject a target).
fn icc_rows(v: &str, reps: &[RepetitionValue], level: f64) -> Vec<ModelRow> {
    let mut cells: BTreeMap<(bool, u64, &str), BTreeMap<u32, f64>> = BTreeMap::new();
    for r in reps {
        cells
            .entry((r.exo, r.load_kg.to_bits(), &r.subject))
            .or_default()
            .insert(r.repetition, r.value);
    }
    let mut conditions: Vec<(bool, u64)> = cells.keys().map(|(e, l, _)| (*e, *l)).collect();
    conditions.dedup();
    let mut out = icc_of(
        v,
        cells.values().collect(),
        "pooled",
        "subject × condition cells",
        level,
    );
    if conditions.len() > 1 {
        for (exo, load) in conditions {
            let of: Vec<&BTreeMap<u32, f64>> = cells
                .iter()
                .filter(|((e, l, _), _)| (*e, *l) == (exo, load))
                .map(|(_, c)| c)
                .collect();
            let name = format!(
                "{} {} kg",
                if exo { "exo" } else { "noexo" },
                f64::from_bits(load)
            );
            out.extend(icc_of(v, of, &name, "subjects", level));
        }
    }
    out
}

/// ICC(3,1) and ICC(3,k) of `cells` (targets) × their repetitions (raters).
fn icc_of(
    v: &str,
    cells: Vec<&BTreeMap<u32, f64>>,
    condition: &str,
    targets: &str,
    level: f64,
) -> Vec<ModelRow> {
    let raters: BTreeSet<u32> = cells.iter().flat_map(|c| c.keys().copied()).collect();
    let y: Vec<Vec<f64>> = cells
        .iter()
        .filter(|c| c.len() == raters.len())
        .map(|c| c.values().copied().collect())
        .collect();
    if y.len() < 2 || raters.len() < 2 {
        return Vec::new();
    }
    let dropped = cells.len() - y.len();
    let (one, k) = icc::icc3(&y, level);
    let notes = format!(
        "{} {targets} × {} repetitions{}",
        y.len(),
        raters.len(),
        if dropped > 0 {
            format!("; {dropped} without every repetition left out")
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
            condition: condition.into(),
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
