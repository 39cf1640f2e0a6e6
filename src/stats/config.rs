//! `[stats]`: the statistics section of a pipeline, owned and validated here,
//! and the `*` wildcard of its metric patterns.

use serde::{Deserialize, Serialize};

use crate::config::Problems;

/// The within-subject factor a table compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compare {
    /// Exoskeleton vs none, per load.
    Exo,
}

/// `[[stats.table]]`: one table, one family for the Holm adjustment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableCfg {
    /// File stem in `tables/`.
    pub name: String,
    /// Title in the Markdown table.
    pub title: String,
    /// Variable names as in `trials.csv`; `*` matches any text.
    pub metrics: Vec<String>,
}

/// `[stats]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StatsCfg {
    /// Significance level of the paired t-test and of the normality tests.
    pub alpha: f64,
    /// Confidence level of the interval of the mean difference.
    pub ci_level: f64,
    /// The within-subject factor compared.
    pub compare: Compare,
    /// The tables, in report order.
    pub table: Vec<TableCfg>,
}

impl Default for StatsCfg {
    fn default() -> Self {
        let t = |name: &str, title: &str, metrics: &[&str]| TableCfg {
            name: name.into(),
            title: title.into(),
            metrics: metrics.iter().map(|m| m.to_string()).collect(),
        };
        StatsCfg {
            alpha: 0.05,
            ci_level: 0.95,
            compare: Compare::Exo,
            table: vec![
                t(
                    "emg_peak",
                    "Peak EMG (%MVC), exoskeleton vs none (seed Figure 9)",
                    &["peak_pct_mvc_*"],
                ),
                t("emg_mean", "Mean EMG (%MVC)", &["mean_pct_mvc_*"]),
                t(
                    "kinematics",
                    "Peak joint angles (deg)",
                    &[
                        "peak_trunk_deg",
                        "peak_lumbar_deg",
                        "peak_hip_deg",
                        "peak_knee_deg",
                    ],
                ),
                t(
                    "dynamics",
                    "Peak extensor torque (N m) and cumulative low-back load (N m s)",
                    &["peak_tau_*_nm", "clbl_*_nms"],
                ),
                t(
                    "emg_spectrum",
                    "EMG median and mean power frequency (Hz)",
                    &["mdf_hz_*", "mnf_hz_*"],
                ),
            ],
        }
    }
}

impl StatsCfg {
    /// Check the section.
    pub fn validate(&self, p: &mut Problems<'_>) {
        let (a, c) = (self.alpha, self.ci_level);
        p.require(a > 0.0 && a < 1.0, "stats.alpha", || {
            format!("must be in (0, 1), got {a}")
        });
        p.require(c > 0.0 && c < 1.0, "stats.ci_level", || {
            format!("must be in (0, 1), got {c}")
        });
        for (i, t) in self.table.iter().enumerate() {
            let key = format!("stats.table[{i}].name");
            if t.name.is_empty() || t.name.contains(['/', '\\', '.']) {
                p.bad(&key, format!("`{}` is not a plain file stem", t.name));
            }
            if self.table[..i].iter().any(|o| o.name == t.name) {
                p.bad(&key, format!("table `{}` is defined twice", t.name));
            }
        }
    }
}

/// Does a variable name match a pattern with `*` wildcards?
pub fn matches_pattern(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let mut rest = name;
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            let Some(r) = rest.strip_prefix(part) else {
                return false;
            };
            rest = r;
        } else if i == parts.len() - 1 {
            return rest.ends_with(part);
        } else {
            match rest.find(part) {
                Some(k) => rest = &rest[k + part.len()..],
                None => return false,
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards() {
        assert!(matches_pattern("peak_pct_mvc_*", "peak_pct_mvc_LES"));
        assert!(matches_pattern("peak_tau_*_nm", "peak_tau_L5_nm"));
        assert!(!matches_pattern("peak_tau_*_nm", "peak_tau_L5_nms"));
        assert!(matches_pattern("clbl_*_nms", "clbl_S1_nms"));
        assert!(!matches_pattern("peak_lumbar_deg", "peak_lumbar_deg2"));
    }
}
