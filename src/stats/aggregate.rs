//! Subject means per condition from the long metrics.
//!
//! Rule (stated once, used by both implementations):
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

/// The aggregation rule with ordered maps.
pub fn subject_means_plain(rows: &[MetricRow]) -> Vec<SubjectMean> {
    // stage 1: (subject, trial, variable) -> (cycle values, whole-trial values)
    type TrialKey = (String, String, String);
    // cycle values, whole-trial values, exo, load bits, unit
    type TrialValues = (Vec<f64>, Vec<f64>, bool, u64, String);
    let mut per_trial: BTreeMap<TrialKey, TrialValues> = BTreeMap::new();
    for r in rows.iter().filter(|r| !r.value.is_nan()) {
        let e = per_trial
            .entry((r.subject.clone(), r.trial.clone(), r.variable.clone()))
            .or_insert_with(|| {
                (
                    Vec::new(),
                    Vec::new(),
                    r.exo,
                    r.load_kg.to_bits(),
                    r.unit.clone(),
                )
            });
        if r.cycle.is_some() {
            e.0.push(r.value);
        } else {
            e.1.push(r.value);
        }
    }
    // stage 2: (subject, exo, load, variable) -> trial values
    type CondKey = (String, bool, u64, String);
    let mut per_cond: BTreeMap<CondKey, (Vec<f64>, String)> = BTreeMap::new();
    for ((subject, _trial, variable), (cyc, whole, exo, load, unit)) in per_trial {
        let vals = if cyc.is_empty() { whole } else { cyc };
        let v = vals.iter().sum::<f64>() / vals.len() as f64;
        per_cond
            .entry((subject, exo, load, variable))
            .or_insert_with(|| (Vec::new(), unit))
            .0
            .push(v);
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
    sort_means(&mut out, &variable_order(rows));
    out
}

/// Subject means (polars group-by when the `tables` feature is on).
pub fn subject_means(rows: &[MetricRow]) -> Vec<SubjectMean> {
    #[cfg(feature = "tables")]
    {
        match polars_path::subject_means(rows) {
            Ok(mut m) => {
                sort_means(&mut m, &variable_order(rows));
                m
            }
            // the frame is built here from well-typed columns; a polars error
            // would be a bug, and the plain rule gives the same numbers
            Err(e) => {
                eprintln!("warning: polars grouping failed ({e}); using the plain path");
                subject_means_plain(rows)
            }
        }
    }
    #[cfg(not(feature = "tables"))]
    {
        subject_means_plain(rows)
    }
}

#[cfg(feature = "tables")]
mod polars_path {
    use std::collections::BTreeMap;

    use polars::prelude::*;

    use super::{MetricRow, SubjectMean};

    pub(super) fn frame(rows: &[MetricRow]) -> PolarsResult<DataFrame> {
        let rows: Vec<&MetricRow> = rows.iter().filter(|r| !r.value.is_nan()).collect();
        DataFrame::new_infer_height(vec![
            Column::new(
                "subject".into(),
                rows.iter().map(|r| r.subject.as_str()).collect::<Vec<_>>(),
            ),
            Column::new(
                "trial".into(),
                rows.iter().map(|r| r.trial.as_str()).collect::<Vec<_>>(),
            ),
            Column::new("exo".into(), rows.iter().map(|r| r.exo).collect::<Vec<_>>()),
            Column::new(
                "load_kg".into(),
                rows.iter().map(|r| r.load_kg).collect::<Vec<_>>(),
            ),
            Column::new(
                "repetition".into(),
                rows.iter().map(|r| r.repetition).collect::<Vec<_>>(),
            ),
            Column::new(
                "cycle".into(),
                rows.iter().map(|r| r.cycle).collect::<Vec<_>>(),
            ),
            Column::new(
                "has_cycle".into(),
                rows.iter().map(|r| r.cycle.is_some()).collect::<Vec<_>>(),
            ),
            Column::new(
                "variable".into(),
                rows.iter().map(|r| r.variable.as_str()).collect::<Vec<_>>(),
            ),
            Column::new(
                "unit".into(),
                rows.iter().map(|r| r.unit.as_str()).collect::<Vec<_>>(),
            ),
            Column::new(
                "value".into(),
                rows.iter().map(|r| r.value).collect::<Vec<_>>(),
            ),
        ])
    }

    fn missing() -> PolarsError {
        PolarsError::ComputeError("unexpected null in a grouped frame".into())
    }

    // polars marks the eager group-by aggregations deprecated in favour of its
    // lazy engine; that engine roughly doubles the build time on the 2-core
    // machines this runs on (measured: release 12 min with `lazy`, 8.5 without),
    // for a group-by over a few thousand rows.
    #[allow(deprecated)]
    pub(super) fn subject_means(rows: &[MetricRow]) -> PolarsResult<Vec<SubjectMean>> {
        let df = frame(rows)?;
        // stage 1: mean per trial, variable and kind (cycle or whole-trial rows)
        let keys1 = [
            "subject",
            "trial",
            "exo",
            "load_kg",
            "variable",
            "unit",
            "has_cycle",
        ];
        let g1 = df.group_by_stable(keys1)?.select(["value"]).mean()?;
        let (subject, trial, exo, load, variable, unit, has_cycle, value) = (
            g1.column("subject")?.str()?,
            g1.column("trial")?.str()?,
            g1.column("exo")?.bool()?,
            g1.column("load_kg")?.f64()?,
            g1.column("variable")?.str()?,
            g1.column("unit")?.str()?,
            g1.column("has_cycle")?.bool()?,
            g1.column("value_mean")?.f64()?,
        );
        // the cycle mean where a trial has cycles, else its whole-trial value
        let mut per_trial: BTreeMap<(String, String, String), (usize, bool)> = BTreeMap::new();
        for i in 0..g1.height() {
            let key = (
                subject.get(i).ok_or_else(missing)?.to_string(),
                trial.get(i).ok_or_else(missing)?.to_string(),
                variable.get(i).ok_or_else(missing)?.to_string(),
            );
            let cyc = has_cycle.get(i).ok_or_else(missing)?;
            let e = per_trial.entry(key).or_insert((i, cyc));
            if cyc && !e.1 {
                *e = (i, cyc);
            }
        }
        let mut chosen: Vec<usize> = per_trial.values().map(|(i, _)| *i).collect();
        chosen.sort_unstable();
        let pick = |ca: &StringChunked| -> PolarsResult<Vec<String>> {
            chosen
                .iter()
                .map(|&i| ca.get(i).map(str::to_string).ok_or_else(missing))
                .collect()
        };
        let stage2 = DataFrame::new_infer_height(vec![
            Column::new("subject".into(), pick(subject)?),
            Column::new(
                "exo".into(),
                chosen
                    .iter()
                    .map(|&i| exo.get(i).ok_or_else(missing))
                    .collect::<PolarsResult<Vec<bool>>>()?,
            ),
            Column::new(
                "load_kg".into(),
                chosen
                    .iter()
                    .map(|&i| load.get(i).ok_or_else(missing))
                    .collect::<PolarsResult<Vec<f64>>>()?,
            ),
            Column::new("variable".into(), pick(variable)?),
            Column::new("unit".into(), pick(unit)?),
            Column::new(
                "value".into(),
                chosen
                    .iter()
                    .map(|&i| value.get(i).ok_or_else(missing))
                    .collect::<PolarsResult<Vec<f64>>>()?,
            ),
        ])?;
        // stage 2: mean over the trials of each subject and condition
        let keys2 = ["subject", "exo", "load_kg", "variable", "unit"];
        let mean = stage2.group_by_stable(keys2)?.select(["value"]).mean()?;
        let count = stage2.group_by_stable(keys2)?.select(["value"]).count()?;
        let (subject, exo, load, variable, unit, value, trials) = (
            mean.column("subject")?.str()?,
            mean.column("exo")?.bool()?,
            mean.column("load_kg")?.f64()?,
            mean.column("variable")?.str()?,
            mean.column("unit")?.str()?,
            mean.column("value_mean")?.f64()?,
            count.column("value_count")?.u32()?,
        );
        (0..mean.height())
            .map(|i| {
                Ok(SubjectMean {
                    subject: subject.get(i).ok_or_else(missing)?.to_string(),
                    variable: variable.get(i).ok_or_else(missing)?.to_string(),
                    unit: unit.get(i).ok_or_else(missing)?.to_string(),
                    load_kg: load.get(i).ok_or_else(missing)?,
                    exo: exo.get(i).ok_or_else(missing)?,
                    value: value.get(i).ok_or_else(missing)?,
                    trials: trials.get(i).ok_or_else(missing)? as usize,
                })
            })
            .collect()
    }

    /// The long metrics as a frame, for `tables/metrics.parquet`.
    pub fn metrics_frame(rows: &[MetricRow]) -> PolarsResult<DataFrame> {
        frame(rows)
    }
}

/// The long metrics as a polars frame (for the Parquet copy).
#[cfg(feature = "tables")]
pub fn metrics_frame(
    rows: &[MetricRow],
) -> polars::prelude::PolarsResult<polars::prelude::DataFrame> {
    polars_path::metrics_frame(rows)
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
            row("S02", "exo_2", true, None, "b", 4.0),
            row("S01", "exo_1", true, None, "a", 5.0),
            row("S01", "exo_1", true, None, "a", f64::NAN),
            row("S01", "noexo_1", false, None, "a", 7.0),
        ]
    }

    #[test]
    fn cycles_then_repetitions() {
        let m = subject_means_plain(&sample());
        assert_eq!(m.len(), 3);
        // variable order of appearance: b first
        assert_eq!(m[0].variable, "b");
        assert_eq!(m[0].value, 3.0); // mean(mean(1, 3), 4)
        assert_eq!(m[0].trials, 2);
        assert_eq!(m[1].subject, "S01");
        assert!(!m[1].exo && m[1].value == 7.0);
        assert_eq!(m[2].value, 5.0);
    }

    #[test]
    fn polars_and_plain_agree() {
        let rows = sample();
        assert_eq!(subject_means(&rows), subject_means_plain(&rows));
    }
}
