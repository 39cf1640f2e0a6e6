//! The sensitivity of the spinal load to where the L5/S1 joint centre is: the
//! trial stage also computes the base torque and the compression with the
//! chain's base moved 2 cm ventral and 2 cm dorsal
//! ([`super::trial::BASE_SHIFT_M`], `sens_peak_*` metrics); here the rows of
//! the peak base torque and the peak compression get a note with the means
//! over subjects of those peaks per condition, beside the table's own.

use crate::model::Variable;
use crate::stats::aggregate::{condition_means, subject_means_plain};
use crate::stats::metrics::MetricRow;
use crate::stats::table::StatsTable;

/// The mean over subjects of `variable` at `load_kg` without and with the
/// exoskeleton.
fn condition_pair(means: &ConditionMeans, variable: &str, load_kg: f64) -> Option<(f64, f64)> {
    let mean = |exo: bool| {
        let key = (variable.to_string(), exo, load_kg.to_bits());
        means.get(&key).map(|&(m, _)| m)
    };
    Some((mean(false)?, mean(true)?))
}

/// [`condition_means`]' map.
type ConditionMeans = std::collections::BTreeMap<(String, bool, u64), (f64, usize)>;

/// The `sens_` variables (with their units) of a table row's variable and a
/// shift: the base torque's for its peak; the base torque's and the
/// compression's for the peak compression (the spinal-load table shows
/// both).
fn shifted(row: &str, shift: &str, joint: Option<&str>) -> Vec<(Variable, &'static str)> {
    let torque = |j: &str| (Variable::SensPeakTorque(format!("{j}_{shift}")), "N m");
    match row.parse::<Variable>() {
        Ok(Variable::PeakTorque(j)) if joint == Some(j.as_str()) => vec![torque(&j)],
        Ok(Variable::PeakCompression(l)) => {
            let mut out: Vec<_> = joint.map(torque).into_iter().collect();
            out.push((Variable::SensPeakCompression(format!("{l}_{shift}")), "N"));
            out
        }
        _ => Vec::new(),
    }
}

/// The base joint of the `sens_peak_tau_<joint>_<shift>_nm` rows.
fn base_joint(rows: &[MetricRow]) -> Option<String> {
    rows.iter()
        .find_map(|r| match r.variable.parse::<Variable>() {
            Ok(Variable::SensPeakTorque(k)) => k.strip_suffix("_ventral2cm").map(str::to_string),
            _ => None,
        })
}

/// Puts the sensitivity note on every table row that has `sens_` metrics.
pub fn annotate(tables: &mut [StatsTable], rows: &[MetricRow]) {
    let sens: Vec<MetricRow> = rows
        .iter()
        .filter(|r| r.variable.starts_with("sens_"))
        .cloned()
        .collect();
    if sens.is_empty() {
        return;
    }
    let joint = base_joint(&sens);
    let means = condition_means(&subject_means_plain(&sens));
    for row in tables.iter_mut().flat_map(|t| &mut t.rows) {
        let mut parts = Vec::new();
        for (shift, label) in [("ventral2cm", "2 cm ventral"), ("dorsal2cm", "2 cm dorsal")] {
            for (v, unit) in shifted(&row.variable, shift, joint.as_deref()) {
                let what = match &v {
                    Variable::SensPeakTorque(_) => "peak torque",
                    _ => "peak compression",
                };
                if let Some((no, yes)) = condition_pair(&means, &v.to_string(), row.load_kg) {
                    parts.push(format!(
                        "{label}, {what}: no exo {no:.1}, exo {yes:.1} {unit} ({:+.1} %)",
                        100.0 * (yes - no) / no
                    ));
                }
            }
        }
        if !parts.is_empty() {
            row.notes.push(format!(
                "sensitivity to the joint centre (means over subjects), base moved {}",
                parts.join("; ")
            ));
        }
    }
}
