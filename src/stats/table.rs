//! The comparison tables: one row per variable × load, exo vs no exo.
//!
//! For each row the pairs are the subjects with both conditions; a subject
//! missing one is listed in `excluded`. Normality is tested on the paired
//! differences (the t-test's assumption) and on each condition (as the seed
//! reports). When Shapiro–Wilk rejects normality of the differences at α, the
//! row's `test_used` is `wilcoxon` and its Wilcoxon p is the one to read; Holm's
//! adjustment runs over the p-values to read of each table (its family).

use super::aggregate::SubjectMean;
use super::config::{StatsCfg, TableCfg, matches_pattern};
use super::describe::{mean, sd};
use super::{holm, ks, lilliefors, shapiro, ttest, wilcoxon};

/// One comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonRow {
    /// Variable name.
    pub variable: String,
    /// Its unit.
    pub unit: String,
    /// Hand load, kg.
    pub load_kg: f64,
    /// Number of pairs.
    pub n: usize,
    /// Mean and SD over subjects, no exo.
    pub mean_noexo: f64,
    /// SD, no exo.
    pub sd_noexo: f64,
    /// Mean, exo.
    pub mean_exo: f64,
    /// SD, exo.
    pub sd_exo: f64,
    /// (mean exo − mean no exo) / mean no exo × 100.
    pub change_pct: f64,
    /// Exact KS p of the no-exo values (z-scored).
    pub ks_p_noexo: f64,
    /// Exact KS p of the exo values.
    pub ks_p_exo: f64,
    /// Exact KS p of the differences.
    pub ks_p_diff: f64,
    /// Lilliefors p of the differences.
    pub lilliefors_p_diff: f64,
    /// Shapiro–Wilk p of the differences.
    pub shapiro_p_diff: f64,
    /// The paired t-test of exo − no exo.
    pub t: ttest::PairedT,
    /// Wilcoxon signed-rank p.
    pub wilcoxon_p: f64,
    /// Holm-adjusted p of the test used.
    pub p_holm: f64,
    /// `t` or `wilcoxon`.
    pub test_used: &'static str,
    /// Subjects left out for lack of a condition.
    pub excluded: Vec<String>,
    /// Notes on degenerate data.
    pub notes: Vec<String>,
}

impl ComparisonRow {
    /// The p-value to read (of the test used).
    pub fn p_to_read(&self) -> f64 {
        if self.test_used == "wilcoxon" {
            self.wilcoxon_p
        } else {
            self.t.p_value
        }
    }
}

/// A finished table.
#[derive(Debug, Clone, PartialEq)]
pub struct StatsTable {
    /// File stem.
    pub name: String,
    /// Title.
    pub title: String,
    /// Rows in variable then load order.
    pub rows: Vec<ComparisonRow>,
}

/// The paired values of one comparison and the subjects left out.
struct Pairs {
    /// Exo value per paired subject, in subject order.
    exo: Vec<f64>,
    /// No-exo value per paired subject, in subject order.
    noexo: Vec<f64>,
    /// Subjects without both conditions.
    excluded: Vec<String>,
}

/// Pairs the exo and no-exo means by subject (sorted, unique subjects).
fn pair_by_subject(means: &[&SubjectMean]) -> Pairs {
    let mut subjects: Vec<&str> = means.iter().map(|m| m.subject.as_str()).collect();
    subjects.sort();
    subjects.dedup();
    let mut exo = Vec::new();
    let mut noexo = Vec::new();
    let mut excluded = Vec::new();
    for s in &subjects {
        let find = |e: bool| {
            means
                .iter()
                .find(|m| m.subject == *s && m.exo == e)
                .map(|m| m.value)
        };
        match (find(true), find(false)) {
            (Some(a), Some(b)) => {
                exo.push(a);
                noexo.push(b);
            }
            _ => excluded.push(s.to_string()),
        }
    }
    Pairs {
        exo,
        noexo,
        excluded,
    }
}

/// Notes on too few pairs or constant differences.
fn degeneracy_notes(n: usize, diff: &[f64]) -> Vec<String> {
    let mut notes = Vec::new();
    if n < 3 {
        notes.push(format!("n = {n} < 3: normality not tested"));
    }
    if n >= 2 && sd(diff) == 0.0 {
        notes.push("all differences equal: t undefined or infinite".into());
    }
    notes
}

/// The test to read (`wilcoxon` when Shapiro–Wilk rejects normality of the
/// differences at α, else `t`), noting the rejection in `notes`.
fn choose_test(shapiro_p_diff: f64, cfg: &StatsCfg, notes: &mut Vec<String>) -> &'static str {
    let test_used = if shapiro_p_diff < cfg.alpha {
        "wilcoxon"
    } else {
        "t"
    };
    if test_used == "wilcoxon" {
        notes.push(format!(
            "normality of differences rejected (Shapiro-Wilk p = {:.3} < {}): read the Wilcoxon p",
            shapiro_p_diff, cfg.alpha
        ));
    }
    test_used
}

/// Compare exo vs no exo for one variable and load.
pub fn compare(
    variable: &str,
    load_kg: f64,
    means: &[&SubjectMean],
    cfg: &StatsCfg,
) -> ComparisonRow {
    let Pairs {
        exo,
        noexo,
        excluded,
    } = pair_by_subject(means);
    let n = exo.len();
    let diff: Vec<f64> = exo.iter().zip(&noexo).map(|(a, b)| a - b).collect();
    let mut notes = degeneracy_notes(n, &diff);
    let t = if n >= 1 {
        ttest::paired_t(&exo, &noexo, cfg.ci_level)
    } else {
        ttest::paired_t(&[], &[], cfg.ci_level)
    };
    let shapiro_p_diff = if n >= 3 {
        shapiro::shapiro(&diff).p_value
    } else {
        f64::NAN
    };
    let wilcoxon_p = wilcoxon::wilcoxon(&diff).p_value;
    let test_used = choose_test(shapiro_p_diff, cfg, &mut notes);
    let unit = means.first().map_or_else(String::new, |m| m.unit.clone());
    let (mean_exo, mean_noexo) = (mean(&exo), mean(&noexo));
    let ks_p = |x: &[f64]| {
        if n >= 3 {
            ks::ks_normal_exact(x).p_value
        } else {
            f64::NAN
        }
    };
    ComparisonRow {
        variable: variable.to_string(),
        unit,
        load_kg,
        n,
        mean_noexo,
        sd_noexo: sd(&noexo),
        mean_exo,
        sd_exo: sd(&exo),
        change_pct: (mean_exo - mean_noexo) / mean_noexo * 100.0,
        ks_p_noexo: ks_p(&noexo),
        ks_p_exo: ks_p(&exo),
        ks_p_diff: ks_p(&diff),
        lilliefors_p_diff: if n >= 4 {
            lilliefors::lilliefors(&diff).p_value
        } else {
            f64::NAN
        },
        shapiro_p_diff,
        t,
        wilcoxon_p,
        p_holm: f64::NAN,
        test_used,
        excluded,
        notes,
    }
}

/// Build one table from the subject means.
pub fn build_table(table: &TableCfg, means: &[SubjectMean], cfg: &StatsCfg) -> StatsTable {
    // variables and loads in the order the means are sorted in
    let mut keys: Vec<(String, f64)> = Vec::new();
    for m in means {
        if table
            .metrics
            .iter()
            .any(|p| matches_pattern(p, &m.variable))
            && !keys
                .iter()
                .any(|(v, l)| v == &m.variable && *l == m.load_kg)
        {
            keys.push((m.variable.clone(), m.load_kg));
        }
    }
    // group by pattern order first, so the table follows the pipeline's list
    let rank = |v: &str| {
        table
            .metrics
            .iter()
            .position(|p| matches_pattern(p, v))
            .unwrap_or(usize::MAX)
    };
    keys.sort_by_key(|(v, _)| rank(v));
    let mut rows: Vec<ComparisonRow> = keys
        .iter()
        .map(|(v, l)| {
            let subset: Vec<&SubjectMean> = means
                .iter()
                .filter(|m| &m.variable == v && m.load_kg == *l)
                .collect();
            compare(v, *l, &subset, cfg)
        })
        .collect();
    let adjusted = holm::holm(
        &rows
            .iter()
            .map(ComparisonRow::p_to_read)
            .collect::<Vec<_>>(),
    );
    for (r, p) in rows.iter_mut().zip(adjusted) {
        r.p_holm = p;
    }
    StatsTable {
        name: table.name.clone(),
        title: table.title.clone(),
        rows,
    }
}

/// The (table, pattern) pairs whose pattern matches no variable of the means
/// (a table none of whose patterns match is left out of the outputs; the
/// caller reports both).
pub fn unmatched_patterns(means: &[SubjectMean], cfg: &StatsCfg) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for t in &cfg.table {
        for p in &t.metrics {
            if !means.iter().any(|m| matches_pattern(p, &m.variable)) {
                out.push((t.name.clone(), p.clone()));
            }
        }
    }
    out
}

/// All tables of the pipeline (empty tables are dropped: see
/// [`unmatched_patterns`]).
pub fn build_tables(means: &[SubjectMean], cfg: &StatsCfg) -> Vec<StatsTable> {
    cfg.table
        .iter()
        .map(|t| build_table(t, means, cfg))
        .filter(|t| !t.rows.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(subject: &str, exo: bool, value: f64) -> SubjectMean {
        SubjectMean {
            subject: subject.into(),
            variable: "peak_pct_mvc_LES".into(),
            unit: "%MVC".into(),
            load_kg: 0.0,
            exo,
            value,
            trials: 6,
        }
    }

    #[test]
    fn pairs_by_subject_and_lists_the_missing() {
        let means = [
            m("S01", false, 40.0),
            m("S01", true, 37.0),
            m("S02", false, 50.0),
            m("S02", true, 46.0),
            m("S03", false, 30.0),
            m("S03", true, 29.0),
            m("S04", false, 45.0),
        ];
        let refs: Vec<&SubjectMean> = means.iter().collect();
        let r = compare("peak_pct_mvc_LES", 0.0, &refs, &StatsCfg::default());
        assert_eq!(r.n, 3);
        assert_eq!(r.excluded, vec!["S04"]);
        assert!((r.mean_noexo - 40.0).abs() < 1e-12);
        assert!((r.change_pct - (112.0 / 3.0 - 40.0) / 40.0 * 100.0).abs() < 1e-12);
        assert!((r.t.mean_diff + 8.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_rows_have_notes_not_panics() {
        let means = [m("S01", false, 40.0), m("S01", true, 37.0)];
        let refs: Vec<&SubjectMean> = means.iter().collect();
        let r = compare("v", 0.0, &refs, &StatsCfg::default());
        assert_eq!(r.n, 1);
        assert!(r.t.t.is_nan() && r.shapiro_p_diff.is_nan());
        assert!(r.notes.iter().any(|n| n.contains("n = 1")));
        let r = compare("v", 0.0, &[], &StatsCfg::default());
        assert_eq!(r.n, 0);
    }
}
