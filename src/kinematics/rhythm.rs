//! Lumbopelvic rhythm in the flexion phase of a cycle (onset to maximum
//! flexion), from the trunk and lumbar angles (degrees, flexion positive,
//! on the marker clock):
//!
//! - the lumbar share of trunk flexion at `at_pct` % of the trunk's
//!   flexion: at the first frame where the trunk has covered that share of
//!   its excursion from its onset value, `100 Δlumbar / Δtrunk` (both from
//!   their onset values; the rest is the pelvis and hips);
//! - the L5–S1 flexion: the lumbar angle spans T12–S1, which seed 003
//!   partitions over its levels (T11–T12 … L5–S1: 6.0, 10.9, 14.1, 13.2,
//!   16.9, 20.1, 18.7 %); the last entry over the sum of the entries after
//!   the first (T12–L1 … L5–S1) is L5–S1's share of the lumbar angle, and
//!   its peak over the cycle is reported.

use serde::{Deserialize, Serialize};

use crate::config::Problems;

/// `[rhythm]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RhythmCfg {
    /// The trunk angle (empty: no rhythm).
    pub trunk: String,
    /// The lumbar angle (T12–S1).
    pub lumbar: String,
    /// Shares of the trunk's flexion to read the lumbar share at, %.
    pub at_pct: Vec<f64>,
    /// Seed 003's partition of flexion over T11–T12 … L5–S1, %.
    pub partition_pct: Vec<f64>,
}

impl Default for RhythmCfg {
    fn default() -> Self {
        RhythmCfg {
            trunk: String::new(),
            lumbar: String::new(),
            at_pct: vec![25.0, 50.0, 75.0],
            partition_pct: vec![6.0, 10.9, 14.1, 13.2, 16.9, 20.1, 18.7],
        }
    }
}

impl RhythmCfg {
    /// Whether the rhythm is asked for.
    pub fn enabled(&self) -> bool {
        !self.trunk.is_empty()
    }

    /// L5–S1's share of the lumbar angle.
    pub fn l5s1_fraction(&self) -> f64 {
        l5s1_fraction_of(&self.partition_pct)
    }

    /// Check the section against the pipeline's angles.
    pub fn validate(&self, angles: &[&String], p: &mut Problems<'_>) {
        if !self.enabled() {
            return;
        }
        for (key, name) in [
            ("rhythm.trunk", &self.trunk),
            ("rhythm.lumbar", &self.lumbar),
        ] {
            if !angles.contains(&name) {
                p.bad(
                    key,
                    format!("`{name}` is not one of the pipeline's [angles]"),
                );
            }
        }
        p.require(
            self.at_pct.iter().all(|&x| x > 0.0 && x <= 100.0),
            "rhythm.at_pct",
            || format!("each must be in (0, 100], got {:?}", self.at_pct),
        );
        p.require(
            self.partition_pct.len() == 7 && self.partition_pct.iter().all(|&x| x > 0.0),
            "rhythm.partition_pct",
            || {
                format!(
                    "needs 7 positive shares (T11-T12 ... L5-S1), got {:?}",
                    self.partition_pct
                )
            },
        );
    }
}

/// The lumbar share (%) at each of `at_pct` of the trunk's flexion between
/// frames `onset` and `max` (NaN where the trunk never gets there).
pub fn lumbar_shares(
    trunk: &[f64],
    lumbar: &[f64],
    onset: usize,
    max: usize,
    at_pct: &[f64],
) -> Vec<f64> {
    let (t0, l0) = (trunk[onset], lumbar[onset]);
    let range = trunk[max] - t0;
    at_pct
        .iter()
        .map(|&p| {
            (onset..=max)
                .find(|&i| trunk[i] - t0 >= p / 100.0 * range)
                .map_or(f64::NAN, |i| 100.0 * (lumbar[i] - l0) / (trunk[i] - t0))
        })
        .collect()
}

/// L5–S1's share of a lumbar angle spanning T12–S1, from seed 003's
/// partition T11–T12 … L5–S1: the last entry over the sum of the entries
/// after the first.
pub fn l5s1_fraction_of(partition_pct: &[f64]) -> f64 {
    let p = partition_pct;
    p[p.len() - 1] / p[1..].iter().sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_rhythm_is_read_back_at_every_share() {
        // the lumbar spine gives 40 % of the trunk's flexion throughout
        let trunk: Vec<f64> = (0..=100).map(|i| i as f64).collect();
        let lumbar: Vec<f64> = trunk.iter().map(|t| 3.0 + 0.4 * t).collect();
        let s = lumbar_shares(&trunk, &lumbar, 0, 100, &[25.0, 50.0, 75.0]);
        for v in s {
            assert!((v - 40.0).abs() < 1e-12, "{v}");
        }
        assert!((RhythmCfg::default().l5s1_fraction() - 18.7 / 93.9).abs() < 1e-15);
    }
}
