//! Statistics: subject means per condition, normality tests, the paired
//! comparison exo vs no exo, and the tables.
//!
//! Conventions:
//! - The unit of analysis is the subject: a subject's value per condition is the
//!   mean over its repetitions (each repetition first averaged over its cycles).
//!   Trials are never pooled across subjects.
//! - Differences are exo − no exo; % change = (mean exo − mean no exo) / mean no
//!   exo × 100.
//! - Every test matches a named reference on the same data (scipy.stats,
//!   statsmodels), checked in `tests/` against vectors from `tools/refgen.py`.

pub mod aggregate;
pub mod config;
pub mod curves;
pub mod describe;
pub mod fdist;
pub mod frames;
pub mod holm;
pub mod ks;
pub mod lilliefors;
pub mod metrics;
pub mod models;
pub mod normal;
pub mod shapiro;
pub mod spm;
pub mod table;
pub mod ttest;
pub mod wilcoxon;

pub use config::{
    Compare, FamilyGroup, FamilyScope, StatsCfg, TableCfg, TestChoice, matches_pattern,
};
