//! `[spm]`: the curve tests of a pipeline, owned and validated here.

use serde::{Deserialize, Serialize};

use super::Method;
use crate::config::Problems;

/// `[spm]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpmCfg {
    /// Test the curves at all.
    pub enabled: bool,
    /// Type I error rate of each SPM.
    pub alpha: f64,
    /// Curve variables to test (`LES_pct_mvc`, `lumbar_deg`; `*` matches any
    /// text).
    pub variables: Vec<String>,
    /// Thresholds, in report order; the figures shade the first that ran.
    pub methods: Vec<Method>,
    /// Clusters shorter than this (% of the cycle) are marked in
    /// `spm_clusters.md`, never dropped from `spm.csv`.
    pub min_extent_pct: f64,
    /// Test both signs (exo above and below no exo).
    pub two_tailed: bool,
}

impl Default for SpmCfg {
    fn default() -> Self {
        SpmCfg {
            enabled: true,
            alpha: 0.05,
            variables: vec!["*".into()],
            methods: vec![Method::Permutation, Method::Rft],
            min_extent_pct: 0.0,
            two_tailed: true,
        }
    }
}

impl SpmCfg {
    /// Check the section.
    pub fn validate(&self, p: &mut Problems<'_>) {
        let a = self.alpha;
        p.require(a > 0.0 && a < 1.0, "spm.alpha", || {
            format!("must be in (0, 1), got {a}")
        });
        let m = self.min_extent_pct;
        p.require((0.0..=100.0).contains(&m), "spm.min_extent_pct", || {
            format!("must be in [0, 100] (% of the cycle), got {m}")
        });
        if self.enabled {
            p.require(!self.methods.is_empty(), "spm.methods", || {
                "needs at least one of \"permutation\", \"rft\"".into()
            });
            p.require(!self.variables.is_empty(), "spm.variables", || {
                "needs at least one variable pattern (\"*\" for all)".into()
            });
        }
        for (i, x) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(x) {
                p.bad(
                    format!("spm.methods[{i}]"),
                    format!("`{}` is listed twice", x.name()),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problems(text: &str) -> usize {
        let cfg: SpmCfg = toml::from_str(text).unwrap();
        Problems::count(|p| cfg.validate(p))
    }

    #[test]
    fn parsed_strictly_and_checked_all_at_once() {
        assert!(toml::from_str::<SpmCfg>("methods = [\"bootstrap\"]").is_err());
        assert!(toml::from_str::<SpmCfg>("alfa = 0.05").is_err());
        assert_eq!(problems(""), 0);
        assert_eq!(problems("alpha = 1.5\nmin_extent_pct = -1.0"), 2);
        assert_eq!(problems("methods = [\"rft\", \"rft\"]"), 1);
        assert_eq!(problems("methods = []"), 1);
        assert_eq!(problems("enabled = false\nmethods = []"), 0);
    }
}
