//! The comparison tables: one row per variable × load, exo vs no exo.
//!
//! For each row the pairs are the subjects with both conditions; a subject
//! missing one is listed in `excluded`. Normality is tested on the paired
//! differences (the t-test's assumption) and on each condition (as the seed
//! reports). The test read is `stats.test`: pre-specified (`t`, `wilcoxon`) or
//! `auto`, where a Shapiro–Wilk rejection of the differences at α switches to
//! Wilcoxon, but only from [`MIN_N_PRETEST`] pairs (a data-driven choice, noted
//! on the row). Holm's adjustment runs over the p-values read within each
//! family (`stats.family`: each table, the whole study, or named groups, which
//! may span tables); every row carries its family's name and size.

use super::aggregate::SubjectMean;
use super::config::{MIN_N_PRETEST, StatsCfg, TableCfg, TestChoice, matches_pattern};
use super::describe::{mean, sd};
use super::{holm, ks, lilliefors, shapiro, ttest, wilcoxon};

/// The test whose p a row reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestKind {
    /// Paired t-test.
    T,
    /// Wilcoxon signed-rank test.
    Wilcoxon,
    /// The exact sign test of the differences, for a 0/1 outcome
    /// (McNemar's exact test when each subject has one 0/1 value per
    /// condition).
    Sign,
}

impl TestKind {
    /// The name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            TestKind::T => "t",
            TestKind::Wilcoxon => "wilcoxon",
            TestKind::Sign => "sign",
        }
    }
}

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
    /// The exact sign test's p (binary outcomes; NaN for the others).
    pub sign_p: f64,
    /// Holm-adjusted p of the test used.
    pub p_holm: f64,
    /// The test read.
    pub test_used: TestKind,
    /// Holm family name.
    pub family: String,
    /// Number of p-values in the family.
    pub family_size: usize,
    /// Subjects left out for lack of a condition.
    pub excluded: Vec<String>,
    /// Notes on degenerate data.
    pub notes: Vec<String>,
}

impl ComparisonRow {
    /// The p-value to read (of the test used).
    pub fn p_to_read(&self) -> f64 {
        match self.test_used {
            TestKind::Wilcoxon => self.wilcoxon_p,
            TestKind::Sign => self.sign_p,
            TestKind::T => self.t.p_value,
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

/// The test to read under `stats.test`, noting a data-driven switch (or a
/// rejection too small a sample cannot act on) in `notes`.
fn choose_test(shapiro_p_diff: f64, n: usize, cfg: &StatsCfg, notes: &mut Vec<String>) -> TestKind {
    let rejected = shapiro_p_diff < cfg.alpha;
    match cfg.test {
        TestChoice::T => TestKind::T,
        TestChoice::Wilcoxon => TestKind::Wilcoxon,
        TestChoice::Auto if rejected && n < MIN_N_PRETEST => {
            notes.push(format!(
                "Shapiro-Wilk p = {shapiro_p_diff:.3} < {} not acted on at n = {n} < {MIN_N_PRETEST} (no power to choose a test): read the t p",
                cfg.alpha
            ));
            TestKind::T
        }
        TestChoice::Auto if rejected => {
            notes.push(format!(
                "normality of differences rejected (Shapiro-Wilk p = {shapiro_p_diff:.3} < {}): read the Wilcoxon p (a data-driven choice, test = \"auto\")",
                cfg.alpha
            ));
            TestKind::Wilcoxon
        }
        TestChoice::Auto => TestKind::T,
    }
}

/// The two-sided exact sign test of `diff` (zeros dropped): `2 P(B ≤ k)`,
/// `B ~ Bin(m, ½)`, m the non-zero differences and k the fewer of the two
/// signs, capped at 1 (1 without a non-zero difference; NaN without a
/// difference), as `scipy.stats.binomtest(k, m).pvalue`.
pub fn sign_test(diff: &[f64]) -> f64 {
    if diff.is_empty() || diff.iter().any(|d| d.is_nan()) {
        return f64::NAN;
    }
    let pos = diff.iter().filter(|&&d| d > 0.0).count();
    let neg = diff.iter().filter(|&&d| d < 0.0).count();
    let (m, k) = (pos + neg, pos.min(neg));
    // Σ_{i ≤ k} C(m, i) / 2^m, the terms built as ratios (no overflow)
    let (mut term, mut sum) = (0.5f64.powi(m as i32), 0.0);
    for i in 0..=k {
        sum += term;
        term *= (m - i) as f64 / (i + 1) as f64;
    }
    (2.0 * sum).min(1.0)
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
    let binary = variable
        .parse::<crate::model::Variable>()
        .is_ok_and(|v| v.is_binary());
    let (test_used, sign_p) = if binary {
        notes.push(
            "a 0/1 outcome per cycle: the exact sign test of the subjects' differences (McNemar's exact test when each subject has one 0/1 value per condition), not the t-test".into(),
        );
        (TestKind::Sign, sign_test(&diff))
    } else {
        (choose_test(shapiro_p_diff, n, cfg, &mut notes), f64::NAN)
    };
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
        sign_p,
        p_holm: f64::NAN,
        test_used,
        family: String::new(),
        family_size: 0,
        excluded,
        notes,
    }
}

/// Build one table from the subject means, adjusted as a family of its own
/// (whatever `cfg.family` says: the other tables are not there).
pub fn build_table(table: &TableCfg, means: &[SubjectMean], cfg: &StatsCfg) -> StatsTable {
    let mut t = [table_rows(table, means, cfg)];
    let own = StatsCfg {
        family: super::config::FamilyScope::Table,
        group: Vec::new(),
        ..cfg.clone()
    };
    adjust(&mut t, &own);
    let [t] = t;
    t
}

/// One table's rows, not yet adjusted.
fn table_rows(table: &TableCfg, means: &[SubjectMean], cfg: &StatsCfg) -> StatsTable {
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
    // every subject of the study (of any variable): one with no value of a
    // row's variable at its load (no MVC of that muscle, say) is named
    let everyone: std::collections::BTreeSet<&str> =
        means.iter().map(|m| m.subject.as_str()).collect();
    let rows: Vec<ComparisonRow> = keys
        .iter()
        .map(|(v, l)| {
            let subset: Vec<&SubjectMean> = means
                .iter()
                .filter(|m| &m.variable == v && m.load_kg == *l)
                .collect();
            let mut row = compare(v, *l, &subset, cfg);
            let absent: Vec<&str> = everyone
                .iter()
                .copied()
                .filter(|s| !subset.iter().any(|m| m.subject == *s))
                .collect();
            if !absent.is_empty() {
                row.notes.push(format!(
                    "no value for {} (left out; e.g. no MVC of the muscle, or every trial excluded)",
                    absent.join(", ")
                ));
            }
            row
        })
        .collect();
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
    let mut tables: Vec<StatsTable> = cfg
        .table
        .iter()
        .map(|t| table_rows(t, means, cfg))
        .filter(|t| !t.rows.is_empty())
        .collect();
    adjust(&mut tables, cfg);
    tables
}

/// Holm's adjustment within each family of `cfg` (which may span tables):
/// sets every row's `family`, `family_size` and `p_holm`.
pub fn adjust(tables: &mut [StatsTable], cfg: &StatsCfg) {
    let mut families: Vec<(String, Vec<(usize, usize)>)> = Vec::new();
    for (ti, t) in tables.iter_mut().enumerate() {
        for (ri, r) in t.rows.iter_mut().enumerate() {
            r.family = cfg.family_of(&t.name, &r.variable);
            match families.iter_mut().find(|(f, _)| *f == r.family) {
                Some((_, members)) => members.push((ti, ri)),
                None => families.push((r.family.clone(), vec![(ti, ri)])),
            }
        }
    }
    for (_, members) in families {
        let p: Vec<f64> = members
            .iter()
            .map(|&(t, r)| tables[t].rows[r].p_to_read())
            .collect();
        // m counts the p-values adjusted: a row without one (an undefined
        // test) is in no family's count
        let m = p.iter().filter(|x| !x.is_nan()).count();
        for (&(t, r), adjusted) in members.iter().zip(holm::holm(&p)) {
            let row = &mut tables[t].rows[r];
            row.p_holm = adjusted;
            row.family_size = m;
        }
    }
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

    /// Subject means of `variable` at 0 kg: no exo `base + i`, exo that
    /// minus `diff[i]`, for subjects S01.. .
    fn pairs(variable: &str, diffs: &[f64]) -> Vec<SubjectMean> {
        let mut out = Vec::new();
        for (i, d) in diffs.iter().enumerate() {
            for (exo, v) in [(false, 40.0 + i as f64), (true, 40.0 + i as f64 - d)] {
                out.push(SubjectMean {
                    variable: variable.into(),
                    subject: format!("S{:02}", i + 1),
                    ..m("", exo, v)
                });
            }
        }
        out
    }

    #[test]
    fn auto_never_switches_on_shapiro_below_five_pairs() {
        // tied differences: Shapiro-Wilk p ~ 1e-15 at n = 3
        let means = pairs("v", &[1.0, 1.0, 3.0]);
        let refs: Vec<&SubjectMean> = means.iter().collect();
        let r = compare("v", 0.0, &refs, &StatsCfg::default());
        assert!(r.shapiro_p_diff < 0.05);
        assert_eq!(r.test_used, TestKind::T);
        assert!(
            r.notes.iter().any(|n| n.contains("not acted on at n = 3")),
            "{:?}",
            r.notes
        );
        // from five pairs the same rejection switches, and says it is data-driven
        let means = pairs("v", &[1.0, 1.0, 1.0, 1.0, 9.0]);
        let refs: Vec<&SubjectMean> = means.iter().collect();
        let r = compare("v", 0.0, &refs, &StatsCfg::default());
        assert_eq!(r.test_used, TestKind::Wilcoxon);
        assert!(r.notes.iter().any(|n| n.contains("data-driven")));
        // pre-specified: whatever Shapiro says
        let cfg = StatsCfg {
            test: TestChoice::T,
            ..StatsCfg::default()
        };
        assert_eq!(compare("v", 0.0, &refs, &cfg).test_used, TestKind::T);
        let cfg = StatsCfg {
            test: TestChoice::Wilcoxon,
            ..StatsCfg::default()
        };
        let r = compare(
            "v",
            0.0,
            &pairs("v", &[1.0, 2.0, 3.5, 2.5, 3.0])
                .iter()
                .collect::<Vec<_>>(),
            &cfg,
        );
        assert_eq!(r.test_used, TestKind::Wilcoxon);
        assert_eq!(r.p_to_read(), r.wilcoxon_p);
    }

    /// Issue 38 case 11: a subject with no value of a row's variable (no
    /// MVC of that muscle) is named in the row's notes.
    #[test]
    fn a_subject_without_a_variable_is_named() {
        let mut means = pairs("a", &[1.0, 2.0, 1.5]);
        means.extend(pairs("b", &[1.0, 2.0]));
        let cfg = two_tables(false);
        let tables = build_tables(&means, &cfg);
        let b = row_of(&tables, "b");
        assert!(
            b.notes
                .iter()
                .any(|n| n.starts_with("no value for S03 (left out")),
            "{:?}",
            b.notes
        );
        assert!(
            row_of(&tables, "a")
                .notes
                .iter()
                .all(|n| !n.contains("no value"))
        );
    }

    fn two_tables(extra: bool) -> StatsCfg {
        let t = |name: &str, metrics: &[&str]| TableCfg {
            name: name.into(),
            title: name.into(),
            metrics: metrics.iter().map(|m| m.to_string()).collect(),
        };
        let second = if extra { vec!["b", "c"] } else { vec!["b"] };
        StatsCfg {
            table: vec![t("one", &["a"]), t("two", &second)],
            ..StatsCfg::default()
        }
    }

    fn study_means() -> Vec<SubjectMean> {
        let mut m = pairs("a", &[1.0, 2.0, 1.5, 2.5, 1.2, 1.9]);
        m.extend(pairs("b", &[0.5, -0.2, 0.9, 0.1, 0.4, 0.3]));
        m.extend(pairs("c", &[3.0, 2.0, 2.5, 2.8, 3.1, 2.2]));
        m
    }

    #[test]
    fn the_sign_test_by_hand() {
        // scipy.stats.binomtest(1, 8).pvalue = 0.0703125 (= 2 * 9 / 256)
        assert_eq!(
            sign_test(&[1.0, 1.0, 1.0, -1.0, 1.0, 0.0, 1.0, 1.0, 1.0]),
            0.0703125
        );
        // binomtest(0, 5) = 2 / 32
        assert_eq!(sign_test(&[0.5, 0.2, 1.0, 0.1, 0.3]), 0.0625);
        assert_eq!(sign_test(&[0.0, 0.0]), 1.0);
        assert!(sign_test(&[]).is_nan());
        // binomtest(4, 8) = 1
        assert_eq!(
            sign_test(&[1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0]),
            1.0
        );
    }

    fn row_of<'a>(tables: &'a [StatsTable], v: &str) -> &'a ComparisonRow {
        tables
            .iter()
            .flat_map(|t| &t.rows)
            .find(|r| r.variable == v)
            .unwrap()
    }

    #[test]
    fn holm_runs_over_the_family_the_pipeline_names() {
        let means = study_means();
        // table families: a alone, b with c
        let t = build_tables(&means, &two_tables(true));
        let a = row_of(&t, "a");
        assert_eq!((a.family.as_str(), a.family_size), ("one", 1));
        assert_eq!(a.p_holm, a.p_to_read());
        assert_eq!(row_of(&t, "b").family_size, 2);
        // one family for the study: three p-values
        let cfg = StatsCfg {
            family: super::super::config::FamilyScope::Study,
            ..two_tables(true)
        };
        let t = build_tables(&means, &cfg);
        let p: Vec<f64> = ["a", "b", "c"]
            .iter()
            .map(|v| row_of(&t, v).p_to_read())
            .collect();
        // Holm by hand (not the function under test): the k-th smallest of
        // the three times 3 - k, made non-decreasing, capped at 1
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| p[i].total_cmp(&p[j]));
        let (mut want, mut run) = ([0.0f64; 3], 0.0f64);
        for (k, &i) in order.iter().enumerate() {
            run = run.max(((3 - k) as f64 * p[i]).min(1.0));
            want[i] = run;
        }
        assert!(
            want.iter().zip(&p).any(|(w, p)| w != p),
            "the family changed something"
        );
        for (v, w) in ["a", "b", "c"].iter().zip(want) {
            let r = row_of(&t, v);
            assert_eq!(
                (r.family.as_str(), r.family_size, r.p_holm),
                ("study", 3, w)
            );
        }
    }

    #[test]
    fn a_named_family_is_untouched_by_a_metric_added_elsewhere() {
        use super::super::config::{FamilyGroup, FamilyScope};
        let grouped = |extra: bool| StatsCfg {
            family: FamilyScope::Groups,
            group: vec![FamilyGroup {
                name: "primary".into(),
                metrics: vec!["a".into(), "b".into()],
            }],
            ..two_tables(extra)
        };
        let before = build_tables(&study_means(), &grouped(false));
        let after = build_tables(&study_means(), &grouped(true));
        for v in ["a", "b"] {
            let (x, y) = (row_of(&before, v), row_of(&after, v));
            assert_eq!((x.family.as_str(), x.family_size), ("primary", 2));
            assert_eq!(x.p_holm, y.p_holm, "{v}");
        }
        // c is in no group: its table's family
        let c = row_of(&after, "c");
        assert_eq!((c.family.as_str(), c.family_size), ("two", 1));
    }
}
