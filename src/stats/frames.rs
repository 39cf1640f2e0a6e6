//! Every use of polars in spinelab, in one place (the `tables` feature): the
//! group-by of the subject means, the Parquet copy of the long metrics, and
//! the CSV writer of the comparison tables. Each has a plain twin outside
//! this module (tested against it: the CSV bytes are the same; the subject
//! means agree to a few units in the last place, polars summing in another
//! order);
//! without the feature only the twins are built. A polars error is carried
//! to the caller as a [`FrameError`], never replaced silently by the twin.

/// A polars operation that failed (a bug on the well-typed frames built here).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("polars: {0}")]
pub struct FrameError(pub String);

#[cfg(feature = "tables")]
pub use with_polars::*;

#[cfg(feature = "tables")]
mod with_polars {
    use std::collections::BTreeMap;

    use polars::prelude::*;

    use super::super::aggregate::SubjectMean;
    use super::super::metrics::MetricRow;
    use super::super::table::{ComparisonRow, StatsTable};
    use super::FrameError;

    fn err(e: PolarsError) -> FrameError {
        FrameError(e.to_string())
    }

    /// Subject means by polars group-by (unsorted).
    pub fn subject_means(rows: &[MetricRow]) -> Result<Vec<SubjectMean>, FrameError> {
        subject_means_frame(rows).map_err(err)
    }

    /// `tables/metrics.parquet`: the long metrics (NaN values left out).
    pub fn metrics_parquet(rows: &[MetricRow]) -> Result<Vec<u8>, FrameError> {
        let mut df = frame(rows).map_err(err)?;
        let mut buf = Vec::new();
        ParquetWriter::new(&mut buf).finish(&mut df).map_err(err)?;
        Ok(buf)
    }

    /// A comparison table as CSV through polars.
    pub fn table_csv(
        t: &StatsTable,
        columns: &[&str; 31],
        numbers: fn(&ComparisonRow) -> [f64; 22],
    ) -> Result<String, FrameError> {
        table_csv_frame(t, columns, numbers).map_err(err)
    }

    fn frame(rows: &[MetricRow]) -> PolarsResult<DataFrame> {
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
    pub(super) fn subject_means_frame(rows: &[MetricRow]) -> PolarsResult<Vec<SubjectMean>> {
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
        let chosen = trial_values(&g1)?;
        let stage2 = picked(&g1, &chosen)?;
        // stage 2: mean over the trials of each subject and condition
        let keys2 = ["subject", "exo", "load_kg", "variable", "unit"];
        let mean = stage2.group_by_stable(keys2)?.select(["value"]).mean()?;
        let count = stage2.group_by_stable(keys2)?.select(["value"]).count()?;
        means_of(&mean, &count)
    }

    /// The rows of the stage-1 frame that stand for their trial: the cycle
    /// mean where a trial has cycles, else its whole-trial value; in frame
    /// order.
    fn trial_values(g1: &DataFrame) -> PolarsResult<Vec<usize>> {
        let (subject, trial, variable, has_cycle) = (
            g1.column("subject")?.str()?,
            g1.column("trial")?.str()?,
            g1.column("variable")?.str()?,
            g1.column("has_cycle")?.bool()?,
        );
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
        Ok(chosen)
    }

    /// The stage-2 frame: the `chosen` rows of the stage-1 frame, one value
    /// per trial.
    fn picked(g1: &DataFrame, chosen: &[usize]) -> PolarsResult<DataFrame> {
        let (subject, exo, load, variable, unit, value) = (
            g1.column("subject")?.str()?,
            g1.column("exo")?.bool()?,
            g1.column("load_kg")?.f64()?,
            g1.column("variable")?.str()?,
            g1.column("unit")?.str()?,
            g1.column("value_mean")?.f64()?,
        );
        // the chosen rows of one column (a null is an error)
        fn pick<T>(chosen: &[usize], get: impl Fn(usize) -> Option<T>) -> PolarsResult<Vec<T>> {
            chosen.iter().map(|&i| get(i).ok_or_else(missing)).collect()
        }
        let text = |ca: &StringChunked| pick(chosen, |i| ca.get(i).map(str::to_string));
        DataFrame::new_infer_height(vec![
            Column::new("subject".into(), text(subject)?),
            Column::new("exo".into(), pick(chosen, |i| exo.get(i))?),
            Column::new("load_kg".into(), pick(chosen, |i| load.get(i))?),
            Column::new("variable".into(), text(variable)?),
            Column::new("unit".into(), text(unit)?),
            Column::new("value".into(), pick(chosen, |i| value.get(i))?),
        ])
    }

    /// The subject means of the stage-2 group-by (`mean` and `count` frames).
    fn means_of(mean: &DataFrame, count: &DataFrame) -> PolarsResult<Vec<SubjectMean>> {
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

    /// A comparison table through polars' CSV writer; `columns` and `numbers`
    /// are the CSV schema of `report::tables`.
    pub(crate) fn table_csv_frame(
        t: &StatsTable,
        columns: &[&str; 31],
        numbers: fn(&ComparisonRow) -> [f64; 22],
    ) -> PolarsResult<String> {
        let rows = &t.rows;
        let mut cols: Vec<Column> = Vec::new();
        cols.push(Column::new(
            "variable".into(),
            rows.iter().map(|r| r.variable.as_str()).collect::<Vec<_>>(),
        ));
        for (k, name) in columns.iter().enumerate().skip(1).take(21) {
            if *name == "n" {
                cols.push(Column::new(
                    "n".into(),
                    rows.iter().map(|r| r.n as u32).collect::<Vec<_>>(),
                ));
            } else {
                cols.push(Column::new(
                    (*name).into(),
                    rows.iter().map(|r| numbers(r)[k - 1]).collect::<Vec<_>>(),
                ));
            }
        }
        cols.push(Column::new(
            "test_used".into(),
            rows.iter().map(|r| r.test_used.name()).collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "unit".into(),
            rows.iter().map(|r| r.unit.as_str()).collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "mean_diff".into(),
            rows.iter().map(|r| r.t.mean_diff).collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "sd_diff".into(),
            rows.iter().map(|r| r.t.sd_diff).collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "excluded".into(),
            rows.iter()
                .map(|r| r.excluded.join(";"))
                .collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "notes".into(),
            rows.iter().map(|r| r.notes.join("; ")).collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "family".into(),
            rows.iter().map(|r| r.family.as_str()).collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "family_size".into(),
            rows.iter()
                .map(|r| r.family_size as u32)
                .collect::<Vec<_>>(),
        ));
        cols.push(Column::new(
            "sign_p".into(),
            rows.iter().map(|r| r.sign_p).collect::<Vec<_>>(),
        ));
        let mut df = DataFrame::new_infer_height(cols)?;
        let mut buf = Vec::new();
        CsvWriter::new(&mut buf)
            .include_header(true)
            .finish(&mut df)?;
        String::from_utf8(buf).map_err(|e| PolarsError::ComputeError(e.to_string().into()))
    }
}
