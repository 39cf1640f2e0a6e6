//! Subject means per condition from the long metrics.
//!
//! Rule (stated once, used by both implementations):
//! 0. one window per variable ([`one_window`]): a variable with per-cycle
//!    values anywhere in the study is read from its cycle rows only, so a trial
//!    without a cycle adds nothing to it (its QC row `cycles` is flagged) rather
//!    than a whole-trial value over another window; a variable without
//!    per-cycle values (the spectra over `active` or `trial`) is read from its
//!    whole-trial rows;
//! 1. per subject, trial and variable: the mean over the trial's cycles when the
//!    variable has per-cycle values, else the whole-trial value;
//! 2. per subject, condition (exo, load) and variable: the mean over the trials
//!    (repetitions).
//!
//! NaN values (metrics a stage could not produce) are left out. With the `tables`
//! feature the grouping runs in polars ([`subject_means`]); [`subject_means_plain`]
//! is the same rule written out with ordered maps, the oracle the polars path is
//! tested against and the path without the feature.

use std::collections::BTreeMap;

use super::metrics::MetricRow;

/// A subject's value of one variable in one condition.
#[derive(Debug, Clone, PartialEq)]
pub struct SubjectMean {
    /// Subject id.
    pub subject: String,
    /// Variable.
    pub variable: String,
    /// Unit.
    pub unit: String,
    /// Hand load, kg.
    pub load_kg: f64,
    /// With the exoskeleton.
    pub exo: bool,
    /// Mean over repetitions.
    pub value: f64,
    /// Number of trials averaged.
    pub trials: usize,
}

/// The order variables first appear in (the runner writes them in pipeline
/// order), used to order every table deterministically.
pub fn variable_order(rows: &[MetricRow]) -> Vec<String> {
    let mut seen = Vec::<String>::new();
    for r in rows {
        if !seen.iter().any(|v| v == &r.variable) {
            seen.push(r.variable.clone());
        }
    }
    seen
}

fn sort_means(means: &mut [SubjectMean], order: &[String]) {
    let pos = |v: &str| order.iter().position(|o| o == v).unwrap_or(usize::MAX);
    means.sort_by(|a, b| {
        pos(&a.variable)
            .cmp(&pos(&b.variable))
            .then(a.load_kg.total_cmp(&b.load_kg))
            .then(a.subject.cmp(&b.subject))
            .then(a.exo.cmp(&b.exo))
    });
}

/// Step 0 of the rule: the rows of each variable's one window (its cycle rows
/// when it has any in `rows`, else its whole-trial rows).
pub fn one_window(rows: &[MetricRow]) -> Vec<MetricRow> {
    let cyclic: std::collections::BTreeSet<&str> = rows
        .iter()
        .filter(|r| r.cycle.is_some())
        .map(|r| r.variable.as_str())
        .collect();
    rows.iter()
        .filter(|r| r.cycle.is_some() || !cyclic.contains(r.variable.as_str()))
        .cloned()
        .collect()
}

/// One repetition's value of one variable: step 1 of the rule (its cycles'
/// mean, or its whole-trial value).
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitionValue {
    /// Subject id.
    pub subject: String,
    /// Trial id.
    pub trial: String,
    /// Variable.
    pub variable: String,
    /// Unit.
    pub unit: String,
    /// With the exoskeleton.
    pub exo: bool,
    /// Hand load, kg.
    pub load_kg: f64,
    /// Repetition number.
    pub repetition: u32,
    /// The value.
    pub value: f64,
}

/// Steps 0 and 1 of the rule: one value per subject, trial and variable,
/// ordered by subject, trial and variable.
pub fn repetition_values(rows: &[MetricRow]) -> Vec<RepetitionValue> {
    let rows = &one_window(rows)[..];
    type TrialKey = (String, String, String);
    // cycle values, whole-trial values, and the first row for the rest
    let mut per_trial: BTreeMap<TrialKey, (Vec<f64>, Vec<f64>, &MetricRow)> = BTreeMap::new();
    for r in rows.iter().filter(|r| !r.value.is_nan()) {
        let e = per_trial
            .entry((r.subject.clone(), r.trial.clone(), r.variable.clone()))
            .or_insert_with(|| (Vec::new(), Vec::new(), r));
        if r.cycle.is_some() {
            e.0.push(r.value);
        } else {
            e.1.push(r.value);
        }
    }
    per_trial
        .into_iter()
        .map(|((subject, trial, variable), (cyc, whole, r))| {
            let vals = if cyc.is_empty() { whole } else { cyc };
            RepetitionValue {
                subject,
                trial,
                variable,
                unit: r.unit.clone(),
                exo: r.exo,
                load_kg: r.load_kg,
                repetition: r.repetition,
                value: vals.iter().sum::<f64>() / vals.len() as f64,
            }
        })
        .collect()
}

/// The mean over subjects of each (variable, exo, load bits) of `means`,
/// with the number of subjects.
pub fn condition_means(means: &[SubjectMean]) -> BTreeMap<(String, bool, u64), (f64, usize)> {
    let mut acc: BTreeMap<(String, bool, u64), Vec<f64>> = BTreeMap::new();
    for m in means {
        let key = (m.variable.clone(), m.exo, m.load_kg.to_bits());
        acc.entry(key).or_default().push(m.value);
    }
    acc.into_iter()
        .map(|(k, v)| (k, (v.iter().sum::<f64>() / v.len() as f64, v.len())))
        .collect()
}

/// The aggregation rule with ordered maps.
pub fn subject_means_plain(rows: &[MetricRow]) -> Vec<SubjectMean> {
    let order = variable_order(rows);
    // step 2: (subject, exo, load, variable) -> trial values
    type CondKey = (String, bool, u64, String);
    let mut per_cond: BTreeMap<CondKey, (Vec<f64>, String)> = BTreeMap::new();
    for r in repetition_values(rows) {
        per_cond
            .entry((r.subject, r.exo, r.load_kg.to_bits(), r.variable))
            .or_insert_with(|| (Vec::new(), r.unit))
            .0
            .push(r.value);
    }
    let mut out: Vec<SubjectMean> = per_cond
        .into_iter()
        .map(
            |((subject, exo, load, variable), (vals, unit))| SubjectMean {
                subject,
                variable,
                unit,
                load_kg: f64::from_bits(load),
                exo,
                value: vals.iter().sum::<f64>() / vals.len() as f64,
                trials: vals.len(),
            },
        )
        .collect();
    sort_means(&mut out, &order);
    out
}

/// Subject means (the polars group-by with the `tables` feature, the plain
/// rule otherwise; the two agree to a few units in the last place, tested
/// against each other).
pub fn subject_means(rows: &[MetricRow]) -> Result<Vec<SubjectMean>, super::frames::FrameError> {
    #[cfg(feature = "tables")]
    {
        let mut m = super::frames::subject_means(&one_window(rows))?;
        sort_means(&mut m, &variable_order(rows));
        Ok(m)
    }
    #[cfg(not(feature = "tables"))]
    {
        Ok(subject_means_plain(rows))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(
        subject: &str,
        trial: &str,
        exo: bool,
        cycle: Option<u32>,
        variable: &str,
        value: f64,
    ) -> MetricRow {
        MetricRow {
            subject: subject.into(),
            trial: trial.into(),
            exo,
            load_kg: 8.0,
            repetition: 1,
            cycle,
            variable: variable.into(),
            unit: "u".into(),
            value,
        }
    }

    fn sample() -> Vec<MetricRow> {
        vec![
            row("S02", "exo_1", true, Some(1), "b", 1.0),
            row("S02", "exo_1", true, Some(2), "b", 3.0),
            row("S02", "exo_1", true, None, "b", 100.0), // ignored: cycles exist
            row("S02", "exo_2", true, None, "b", 4.0),   // ignored: b has cycles elsewhere
            row("S01", "exo_1", true, None, "a", 5.0),
            row("S01", "exo_1", true, None, "a", f64::NAN),
            row("S01", "noexo_1", false, None, "a", 7.0),
        ]
    }

    #[test]
    fn one_window_then_cycles_then_repetitions() {
        let m = subject_means_plain(&sample());
        assert_eq!(m.len(), 3);
        // variable order of appearance: b first; exo_2 has no cycle of b, so
        // its whole-trial b (another window) is not mixed in
        assert_eq!(m[0].variable, "b");
        assert_eq!(m[0].value, 2.0); // mean(1, 3)
        assert_eq!(m[0].trials, 1);
        assert_eq!(m[1].subject, "S01");
        assert!(!m[1].exo && m[1].value == 7.0);
        assert_eq!(m[2].value, 5.0);
    }

    /// A study-sized set of rows: 8 subjects × 2 conditions × 6 trials × 3
    /// cycles × 5 variables, values that are not short binary fractions.
    fn study_sized() -> Vec<MetricRow> {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut rows = Vec::new();
        for s in 0..8 {
            for exo in [false, true] {
                for t in 0..6 {
                    for v in 0..5 {
                        for c in 1..=3 {
                            let trial = format!("{}_{t}", if exo { "exo" } else { "noexo" });
                            let value = 10.0 + 90.0 * next();
                            let var = format!("v{v}");
                            rows.push(row(&format!("S{s}"), &trial, exo, Some(c), &var, value));
                        }
                    }
                }
            }
        }
        rows
    }

    #[cfg(feature = "tables")]
    #[test]
    fn polars_and_plain_agree_to_the_last_places_on_a_study_sized_set() {
        let rows = study_sized();
        let plain = subject_means_plain(&rows);
        let mut polars = crate::stats::frames::subject_means(&rows).unwrap();
        sort_means(&mut polars, &variable_order(&rows));
        assert_eq!(plain.len(), polars.len());
        let (mut worst, mut differ) = (0.0f64, 0);
        for (a, b) in plain.iter().zip(&polars) {
            differ += usize::from(a.value != b.value);
            assert_eq!(
                (&a.subject, &a.variable, a.exo, a.trials),
                (&b.subject, &b.variable, b.exo, b.trials)
            );
            worst = worst.max((a.value - b.value).abs() / a.value.abs());
        }
        // not bit for bit (the sums run in another order), but within 4 ulp
        println!(
            "{differ} of {} means differ; largest relative difference {worst:e}",
            plain.len()
        );
        assert!(worst <= 4.0 * f64::EPSILON, "{worst:e}");
    }

    #[test]
    fn polars_and_plain_agree() {
        let rows = sample();
        let plain = subject_means_plain(&rows);
        assert_eq!(subject_means(&rows).unwrap(), plain);
        // the polars group-by itself (after step 0), not whatever
        // subject_means chose
        #[cfg(feature = "tables")]
        {
            let mut m = crate::stats::frames::subject_means(&one_window(&rows)).unwrap();
            sort_means(&mut m, &variable_order(&rows));
            assert_eq!(m, plain);
        }
    }
}
