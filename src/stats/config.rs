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

/// Which test's p a row reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TestChoice {
    /// The paired t-test, unless Shapiro–Wilk rejects normality of the
    /// differences at α with n ≥ [`MIN_N_PRETEST`]: then Wilcoxon. A
    /// data-driven choice, said so in the notes.
    Auto,
    /// The paired t-test, pre-specified.
    T,
    /// The Wilcoxon signed-rank test, pre-specified.
    Wilcoxon,
}

/// Below this many pairs `auto` never switches on Shapiro–Wilk: the pre-test
/// has almost no power there (at n = 3 it rejects exponential data ~7 % of
/// the time), and the exact Wilcoxon p cannot go below 2/2^n (0.25 at n = 3).
pub const MIN_N_PRETEST: usize = 5;

/// The family Holm's adjustment runs over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FamilyScope {
    /// Each `[[stats.table]]` is a family.
    Table,
    /// Every row of every table is one family.
    Study,
    /// The `[[stats.group]]`s: a row belongs to the first group one of whose
    /// patterns matches its variable; a row in no group stays in its table's
    /// family.
    Groups,
}

/// How the mixed model codes exo and load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coding {
    /// exo ±½ and loads as centred contrasts against the lowest: every
    /// coefficient is a main effect averaged over the other factor's levels
    /// with equal weights (the rm-ANOVA's effects); the interaction is the
    /// difference of the exo effects.
    #[default]
    Sum,
    /// 0/1 against no exoskeleton at the lowest load: `exo` is the exo
    /// effect at that load, each load its effect without the exoskeleton.
    Treatment,
}

impl Coding {
    /// The name in `models.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Coding::Sum => "sum",
            Coding::Treatment => "treatment",
        }
    }
}

/// The mixed model's random part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RandomPart {
    /// A random intercept per subject and per subject × each within
    /// factor (exo, load, and exo × load where the cells hold
    /// repetitions), the components the design can tell apart: each
    /// within effect is tested against its own subject-level variation.
    #[default]
    Design,
    /// A random intercept per subject only (statsmodels' `mixedlm(...,
    /// groups=subject)`): the repetitions are the error of every within
    /// effect, anti-conservative when subjects differ in their effects.
    Intercept,
}

/// `[stats.lmm]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LmmCfg {
    /// `sum` (default) or `treatment`.
    pub coding: Coding,
    /// `design` (default) or `intercept`.
    pub random: RandomPart,
}

/// `[[stats.group]]`: a named family of variables for Holm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilyGroup {
    /// Family name, shown in the tables.
    pub name: String,
    /// Variable patterns (`*` matches any text).
    pub metrics: Vec<String>,
}

/// `[[stats.table]]`: one table (by default one family for the Holm adjustment).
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
    /// `auto`, `t` or `wilcoxon`.
    pub test: TestChoice,
    /// The Holm family: `table`, `study` or `groups`.
    pub family: FamilyScope,
    /// The named families of `family = "groups"`.
    pub group: Vec<FamilyGroup>,
    /// The tables, in report order.
    pub table: Vec<TableCfg>,
    /// The mixed model.
    pub lmm: LmmCfg,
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
            test: TestChoice::Auto,
            family: FamilyScope::Table,
            group: Vec::new(),
            lmm: LmmCfg::default(),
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
                        "peak_ankle_deg",
                    ],
                ),
                t(
                    "dynamics",
                    "Peak extensor torque (N m, the body's own) and cumulative low-back load (N m s)",
                    &["peak_tau_*_nm", "clbl_*_nms"],
                ),
                t(
                    "spinal_load",
                    "L5/S1 disc load: compression (peak, mean: N; cumulative: N s), shear (N) and intradiscal pressure (MPa)",
                    &[
                        "peak_compression_*",
                        "mean_compression_*",
                        "cum_compression_*",
                        "peak_shear_*",
                        "peak_idp_*",
                    ],
                ),
                t(
                    "rhythm",
                    "Lumbopelvic rhythm: lumbar share of trunk flexion (%) and peak L5–S1 flexion (deg, seed 003's partition)",
                    &["lumbar_share_*", "peak_l5s1_deg"],
                ),
                t(
                    "flexion_relaxation",
                    "Flexion–relaxation of the erectors: FRR and silence present (share of cycles)",
                    &["frr_*", "frp_present_*"],
                ),
                t(
                    "cocontraction",
                    "Co-contraction of RA with the erectors (Winter CCI, %; Rudolph index, %MVC)",
                    &["cci_winter_*", "cci_rudolph_*"],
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
    /// The Holm family of `variable` in `table`.
    pub fn family_of(&self, table: &str, variable: &str) -> String {
        match self.family {
            FamilyScope::Table => table.to_string(),
            FamilyScope::Study => "study".to_string(),
            FamilyScope::Groups => self
                .group
                .iter()
                .find(|g| g.metrics.iter().any(|p| matches_pattern(p, variable)))
                .map_or_else(|| table.to_string(), |g| g.name.clone()),
        }
    }

    /// Check the section.
    pub fn validate(&self, p: &mut Problems<'_>) {
        let (a, c) = (self.alpha, self.ci_level);
        p.require(a > 0.0 && a < 1.0, "stats.alpha", || {
            format!("must be in (0, 1), got {a}")
        });
        p.require(c > 0.0 && c < 1.0, "stats.ci_level", || {
            format!("must be in (0, 1), got {c}")
        });
        match (self.family, self.group.is_empty()) {
            (FamilyScope::Groups, true) => p.bad(
                "stats.family",
                "`groups` needs at least one [[stats.group]]".to_string(),
            ),
            (FamilyScope::Table | FamilyScope::Study, false) => p.bad(
                "stats.group",
                "[[stats.group]] is read only with family = \"groups\"".to_string(),
            ),
            _ => {}
        }
        for (i, g) in self.group.iter().enumerate() {
            if g.name.is_empty() || self.group[..i].iter().any(|o| o.name == g.name) {
                p.bad(
                    format!("stats.group[{i}].name"),
                    format!("`{}` is empty or defined twice", g.name),
                );
            }
        }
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

    #[test]
    fn families_are_parsed_and_checked() {
        let cfg: StatsCfg = toml::from_str(
            "family = \"groups\"\n[[group]]\nname = \"primary\"\nmetrics = [\"peak_*\"]\n",
        )
        .unwrap();
        assert_eq!(cfg.family, FamilyScope::Groups);
        assert_eq!(cfg.family_of("emg_peak", "peak_pct_mvc_LES"), "primary");
        assert_eq!(cfg.family_of("emg_mean", "mean_pct_mvc_LES"), "emg_mean");
        assert!(toml::from_str::<StatsCfg>("family = \"tables\"").is_err());
        assert!(toml::from_str::<StatsCfg>("test = \"welch\"").is_err());
        let check = |cfg: &StatsCfg| Problems::count(|p| cfg.validate(p));
        assert_eq!(check(&cfg), 0);
        let lonely = StatsCfg {
            family: FamilyScope::Groups,
            ..StatsCfg::default()
        };
        assert_eq!(check(&lonely), 1);
        let unused = StatsCfg {
            family: FamilyScope::Table,
            ..cfg
        };
        assert_eq!(check(&unused), 1);
    }
}
