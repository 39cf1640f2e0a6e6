//! `tables/models.csv` and `tables/models.md`: the models that keep the
//! design ([`crate::stats::models`]), one row per variable × model × effect.
//!
//! CSV columns: `variable,model,effect,coding,condition,estimate,se,df1,
//! df2,statistic,p,ci_low,ci_high,eta2_partial,eta2_generalised,notes`;
//! `model` is `rm_anova` (df1, df2, statistic = F, p, both η²), `lmm`
//! (estimate, se, df1 = the Satterthwaite df used, statistic = t, p, CI) or
//! `icc` (effect `ICC3_1` / `ICC3_k`: estimate, df1, df2, statistic = F, p,
//! CI; `condition` the condition, or `pooled`); `effect` names what the row
//! estimates (`exo (main)`, `exo at 0 kg`, `exo × load_kg`) under the
//! `coding` (`sum` or `treatment`); a cell that does not apply is empty.

use std::fmt::Write;

use crate::format::{field, fixed, num, pvalue};
use crate::stats::config::{Coding, LmmCfg, RandomPart};
use crate::stats::models::ModelRow;

/// The CSV columns.
pub const COLUMNS: [&str; 16] = [
    "variable",
    "model",
    "effect",
    "coding",
    "condition",
    "estimate",
    "se",
    "df1",
    "df2",
    "statistic",
    "p",
    "ci_low",
    "ci_high",
    "eta2_partial",
    "eta2_generalised",
    "notes",
];

fn cells(r: &ModelRow) -> [Option<f64>; 10] {
    [
        r.estimate,
        r.se,
        r.df1,
        r.df2,
        r.statistic,
        r.p,
        r.ci_low,
        r.ci_high,
        r.eta2_partial,
        r.eta2_generalised,
    ]
}

/// `tables/models.csv`.
pub fn models_csv(rows: &[ModelRow]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        let _ = write!(
            out,
            "{},{},{},{},{}",
            field(&r.variable),
            r.model.map_or("", |m| m.name()),
            field(&r.effect),
            field(&r.coding),
            field(&r.condition)
        );
        for c in cells(r) {
            out.push(',');
            if let Some(v) = c {
                out.push_str(&num(v));
            }
        }
        let _ = writeln!(out, ",{}", field(&r.notes));
    }
    out
}

/// The mixed model's random part, in words.
fn random_words(r: RandomPart) -> &'static str {
    match r {
        RandomPart::Design => {
            "random intercepts per subject and per subject × exo, × load and × exo × load cell where the design tells them apart (each within effect tested against its own subject-level variation)"
        }
        RandomPart::Intercept => "a random intercept per subject",
    }
}

/// The coding, in words.
fn coding_words(c: Coding) -> &'static str {
    match c {
        Coding::Sum => {
            "sum coded (exo ±½, loads centred against the lowest): `exo (main)` is the exoskeleton's effect averaged over the loads, the ANOVA's main effect"
        }
        Coding::Treatment => {
            "treatment coded against no exoskeleton at the lowest load: `exo at L kg` is the exoskeleton's effect at that load only"
        }
    }
}

/// `tables/models.md`, rounded for reading.
pub fn models_md(rows: &[ModelRow], level: f64, lmm: LmmCfg) -> String {
    let mut out = String::from("# Models that keep the design: exo × load\n\n");
    let _ = writeln!(
        out,
        "rm_anova: two-way repeated-measures ANOVA on subject means (F, p Greenhouse–Geisser corrected where ε < 1, partial and generalised η²; main effects). lmm: linear mixed model on the repetitions, REML, {}; {} (estimate, SE, Satterthwaite df, t, p, {} % CI). icc: ICC(3,1) and ICC(3,k) of the repetitions, per condition and pooled over the conditions.\n",
        random_words(lmm.random),
        coding_words(lmm.coding),
        fixed(level * 100.0, 0)
    );
    out.push_str("| variable | model | effect | condition | estimate | SE | df | statistic | p | CI | η²p | η²G | notes |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let f = |v: Option<f64>, d: usize| v.map_or(String::new(), |x| fixed(x, d));
    for r in rows {
        let df = match (r.df1, r.df2) {
            (Some(a), Some(b)) => format!("{}, {}", fixed(a, 1), fixed(b, 1)),
            (Some(a), None) => fixed(a, 1),
            _ => String::new(),
        };
        let ci = match (r.ci_low, r.ci_high) {
            (Some(a), Some(b)) => format!("[{}, {}]", fixed(a, 3), fixed(b, 3)),
            _ => String::new(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {df} | {} | {} | {ci} | {} | {} | {} |",
            r.variable,
            r.model.map_or("", |m| m.name()),
            r.effect,
            r.condition,
            f(r.estimate, 3),
            f(r.se, 3),
            f(r.statistic, 2),
            r.p.map_or(String::new(), pvalue),
            f(r.eta2_partial, 3),
            f(r.eta2_generalised, 3),
            r.notes
        );
    }
    out
}
