//! Flexion–relaxation of the erector spinae in one flexion–extension cycle,
//! from the muscle's %MVC envelope and the cycle angle (times in s on the
//! trial's clock; the cycle: onset, maximum flexion, end).
//!
//! - Windows: the *flexion phase* runs from onset to maximum flexion; the
//!   *full-flexion window* is the part of the cycle where the cycle angle is
//!   at least `full_flexion_pct` % of its maximum (its first to last such
//!   frame).
//! - Flexion–relaxation ratio (Watson et al. 1997, Clin Biomech 12:165):
//!   the envelope's maximum in the flexion phase over its mean in the
//!   full-flexion window.
//! - Myoelectric silence (Kippers & Parker 1984, Spine 9:740): the run of
//!   envelope samples below `silence_pct_mvc` that overlaps the
//!   full-flexion window (the longest if several), when it lasts at least
//!   `min_silence_ms`; its onset is its first sample, its cessation its
//!   last. A threshold in %MVC is one of the criteria Schinkel-Ivy et al.
//!   2013 (J Manipulative Physiol Ther 36:349) found sensitive; the level
//!   and duration are the pipeline's. A cycle without such a run has no
//!   silence: its onset and cessation are absent (NaN, left out of the
//!   means), never 0, and `frp_present` is 0 for it.
//! - The cycle % of a time maps onset → maximum to 0–50 % and maximum →
//!   end to 50–100 %, as the curves' piecewise warp.

use serde::{Deserialize, Serialize};

use crate::config::Problems;

/// `[emg.flexion_relaxation]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RelaxationCfg {
    /// The erector muscles to analyse (none unless asked).
    pub muscles: Vec<String>,
    /// The full-flexion window: cycle angle ≥ this % of its maximum.
    pub full_flexion_pct: f64,
    /// Silence: envelope below this, %MVC.
    pub silence_pct_mvc: f64,
    /// For at least this long, ms.
    pub min_silence_ms: f64,
}

impl Default for RelaxationCfg {
    fn default() -> Self {
        RelaxationCfg {
            muscles: Vec::new(),
            full_flexion_pct: 90.0,
            silence_pct_mvc: 3.0,
            min_silence_ms: 250.0,
        }
    }
}

impl RelaxationCfg {
    /// Check the section against the pipeline's muscles.
    pub fn validate(&self, muscles: &[String], p: &mut Problems<'_>) {
        for m in &self.muscles {
            if !muscles.contains(m) {
                p.bad(
                    "emg.flexion_relaxation.muscles",
                    format!("`{m}` is not one of emg.muscles {muscles:?}"),
                );
            }
        }
        let f = self.full_flexion_pct;
        p.require(
            f > 0.0 && f < 100.0,
            "emg.flexion_relaxation.full_flexion_pct",
            || format!("must be in (0, 100), got {f}"),
        );
        p.require(
            self.silence_pct_mvc > 0.0,
            "emg.flexion_relaxation.silence_pct_mvc",
            || format!("must be > 0 %MVC, got {}", self.silence_pct_mvc),
        );
        p.require(
            self.min_silence_ms >= 0.0,
            "emg.flexion_relaxation.min_silence_ms",
            || format!("must be >= 0 ms, got {}", self.min_silence_ms),
        );
    }
}

/// A sampled series: values, rate, time of sample 0.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Samples.
    pub values: &'a [f64],
    /// Hz.
    pub rate_hz: f64,
    /// s.
    pub start_s: f64,
}

impl Series<'_> {
    fn time(&self, i: usize) -> f64 {
        self.start_s + i as f64 / self.rate_hz
    }

    fn index(&self, t: f64) -> usize {
        (((t - self.start_s) * self.rate_hz).round().max(0.0) as usize).min(self.values.len())
    }

    /// The value at time `t`, linearly interpolated (NaN outside).
    pub fn at(&self, t: f64) -> f64 {
        let x = (t - self.start_s) * self.rate_hz;
        let i = x.floor();
        if i < 0.0 || i as usize + 1 >= self.values.len() {
            return self
                .values
                .get(x.round().max(0.0) as usize)
                .copied()
                .unwrap_or(f64::NAN);
        }
        let (k, f) = (i as usize, x - i);
        self.values[k] + f * (self.values[k + 1] - self.values[k])
    }
}

/// One cycle's onset, maximum and end times.
#[derive(Debug, Clone, Copy)]
pub struct Phases {
    /// Onset, s.
    pub onset: f64,
    /// Maximum flexion, s.
    pub max: f64,
    /// End, s.
    pub end: f64,
}

impl Phases {
    /// The cycle % of time `t` (piecewise: 0–50 % to the maximum).
    pub fn pct(&self, t: f64) -> f64 {
        if t <= self.max {
            50.0 * (t - self.onset) / (self.max - self.onset)
        } else {
            50.0 + 50.0 * (t - self.max) / (self.end - self.max)
        }
    }
}

/// What one cycle shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxation {
    /// Flexion–relaxation ratio.
    pub frr: f64,
    /// Silence onset and cessation times, s (`None`: no silence).
    pub silence: Option<(f64, f64)>,
}

/// The full-flexion window of the cycle angle: its first and last time at
/// or above `pct` % of its maximum within the cycle.
fn full_flexion(angle: Series<'_>, c: Phases, pct: f64) -> Option<(f64, f64)> {
    let (i0, i1) = (
        angle.index(c.onset),
        angle.index(c.end).min(angle.values.len()),
    );
    let seg = &angle.values[i0..i1];
    let max = seg.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let level = pct / 100.0 * max;
    let first = seg.iter().position(|&v| v >= level)?;
    let last = seg.iter().rposition(|&v| v >= level)?;
    Some((angle.time(i0 + first), angle.time(i0 + last)))
}

/// The flexion–relaxation of `env` (%MVC) in the cycle `c` of `angle`.
pub fn relaxation(
    env: Series<'_>,
    angle: Series<'_>,
    c: Phases,
    cfg: &RelaxationCfg,
) -> Relaxation {
    let Some((f0, f1)) = full_flexion(angle, c, cfg.full_flexion_pct) else {
        return Relaxation {
            frr: f64::NAN,
            silence: None,
        };
    };
    let (a, m) = (
        env.index(c.onset),
        env.index(c.max).max(env.index(c.onset) + 1),
    );
    let peak = env.values[a..m.min(env.values.len())]
        .iter()
        .copied()
        .fold(f64::NAN, f64::max);
    let (b0, b1) = (env.index(f0), (env.index(f1) + 1).min(env.values.len()));
    let full = &env.values[b0..b1.max(b0 + 1).min(env.values.len())];
    let mean = full.iter().sum::<f64>() / full.len() as f64;
    Relaxation {
        frr: peak / mean,
        silence: silence(env, c, (b0, b1), cfg),
    }
}

/// The longest run below the threshold that overlaps samples `b0..b1`,
/// within the cycle, if it is long enough.
fn silence(
    env: Series<'_>,
    c: Phases,
    (b0, b1): (usize, usize),
    cfg: &RelaxationCfg,
) -> Option<(f64, f64)> {
    let (i0, i1) = (
        env.index(c.onset),
        (env.index(c.end) + 1).min(env.values.len()),
    );
    let below = |i: usize| env.values[i] < cfg.silence_pct_mvc;
    let mut best: Option<(usize, usize)> = None;
    let mut i = i0;
    while i < i1 {
        if !below(i) {
            i += 1;
            continue;
        }
        let start = i;
        while i < i1 && below(i) {
            i += 1;
        }
        let overlaps = start < b1 && i > b0;
        if overlaps && best.is_none_or(|(s, e)| i - start > e - s) {
            best = Some((start, i));
        }
    }
    let (s, e) = best?;
    let long_enough = (e - s) as f64 / env.rate_hz * 1000.0 >= cfg.min_silence_ms;
    long_enough.then(|| (env.time(s), env.time(e - 1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(values: &[f64]) -> Series<'_> {
        Series {
            values,
            rate_hz: 100.0,
            start_s: 0.0,
        }
    }

    /// A 4-s cycle at 100 Hz: the angle rises to 80° at 2 s and back; the
    /// envelope is 20 %MVC but 1 %MVC while the angle is above 70°.
    fn cycle() -> (Vec<f64>, Vec<f64>, Phases) {
        let angle: Vec<f64> = (0..=400)
            .map(|i| 80.0 * (std::f64::consts::PI * i as f64 / 400.0).sin())
            .collect();
        let env = angle
            .iter()
            .map(|&a| if a > 70.0 { 1.0 } else { 20.0 })
            .collect();
        (
            angle,
            env,
            Phases {
                onset: 0.0,
                max: 2.0,
                end: 4.0,
            },
        )
    }

    #[test]
    fn silence_starts_and_ends_where_the_envelope_drops_and_returns() {
        let (angle, env, c) = cycle();
        let cfg = RelaxationCfg::default();
        let r = relaxation(s(&env), s(&angle), c, &cfg);
        let (on, off) = r.silence.expect("silent in full flexion");
        // 80 sin(pi t / 4) > 70 from t = 4 asin(7/8) / pi
        let t70 = 4.0 * (7.0f64 / 8.0).asin() / std::f64::consts::PI;
        assert!(
            (on - t70).abs() <= 0.01 && (off - (4.0 - t70)).abs() <= 0.01,
            "{on} {off}"
        );
        assert!((s(&angle).at(on) - 70.0).abs() < 1.0);
        // peak 20 in flexion over a mean of 1 in full flexion (≥ 72°)
        assert!((r.frr - 20.0).abs() < 1e-12, "{}", r.frr);
        assert!((c.pct(on) - 50.0 * on / 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_short_dip_or_none_is_no_silence() {
        let (angle, mut env, c) = cycle();
        let strict = RelaxationCfg {
            min_silence_ms: 2000.0,
            ..RelaxationCfg::default()
        };
        assert!(relaxation(s(&env), s(&angle), c, &strict).silence.is_none());
        env.iter_mut().for_each(|v| *v = 20.0);
        let r = relaxation(s(&env), s(&angle), c, &RelaxationCfg::default());
        assert!(r.silence.is_none());
        assert!((r.frr - 1.0).abs() < 1e-12);
    }
}
