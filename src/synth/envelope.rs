//! The truths read from the generator's noise-free envelopes: the
//! erectors' flexion–relaxation and the co-contraction of RA with them.
//!
//! Flexion–relaxation: the erectors fall silent between two chosen stoop
//! fractions of the trial's excursion (one in flexion, one in extension).
//! Their activation is `g a + (1 − g) SILENT`, with `a` the burst model and
//! `g` the gate: 1 outside the silence, 0 inside, linear over ±`RAMP` of the
//! stoop around each edge. The truth is where the noise-free envelope, the
//! RMS of activation and mains together, `100 √(act² + line² / 2)` %MVC,
//! falls below the pipeline's `silence_pct_mvc` and rises above it again
//! (the longest such run in the true cycle, if it lasts `min_silence_ms`),
//! read as the generating geometry's trunk and lumbar angles and as cycle %
//! (onset → maximum flexion 0–50 %, maximum → end 50–100 %). The band-pass
//! passes the 50 Hz line whole but not quite all the EMG noise, so the
//! measured envelope's floor is a little higher than this truth's (by
//! ~0.1 %MVC, ~0.1° at the edges).
//!
//! Co-contraction over the true cycle, from the same noise-free envelopes:
//! Winter's index `200 Σ min / Σ (a + b)` % and the mean of Rudolph's
//! `lower / higher × (lower + higher)` %MVC (Winter 2009; Rudolph et al.
//! 2000), written here from those definitions.

use super::{TrialGeometry, Truth, Variable};
use crate::emg::relaxation::RelaxationCfg;

/// Half the width of the gate's ramps, stoop fraction.
const RAMP: f64 = 0.08;
/// The erectors' activation in the silence, fraction of MVC.
const SILENT: f64 = 0.008;

/// The activation `a` at stoop `stoop` and cycle `phase` (NaN outside the
/// cycle) with the silence between the stoop fractions `on` (flexion) and
/// `off` (extension).
pub(super) fn silenced(a: f64, stoop: f64, phase: f64, (on, off): (f64, f64)) -> f64 {
    if phase.is_nan() {
        return a;
    }
    let edge = if phase < 0.5 { on } else { off };
    let g = ((edge + RAMP - stoop) / (2.0 * RAMP)).clamp(0.0, 1.0);
    g * a + (1.0 - g) * SILENT
}

/// One erector's true activation and its mains.
pub(super) struct Envelope<'a> {
    /// The muscle's name.
    pub muscle: &'a str,
    /// The activation per EMG sample, fraction of MVC.
    pub activation: &'a [f64],
    /// The mains amplitude, fraction of the MVC plateau.
    pub line: f64,
    /// EMG samples per second.
    pub rate_hz: f64,
}

impl Envelope<'_> {
    /// The noise-free envelope, %MVC: the RMS of activation and mains.
    fn pct_mvc(&self) -> Vec<f64> {
        let l2 = self.line * self.line / 2.0;
        self.activation
            .iter()
            .map(|a| 100.0 * (a * a + l2).sqrt())
            .collect()
    }

    /// The samples `[from, to]` of the window `(from_s, to_s)`.
    fn window(&self, (from_s, to_s): (f64, f64)) -> (usize, usize) {
        let fs = self.rate_hz;
        let to = ((to_s * fs).floor() as usize).min(self.activation.len() - 1);
        ((from_s * fs).ceil() as usize, to)
    }
}

/// The co-contraction truths of each configured pair over the true cycle.
pub(super) fn cocontraction_truth(
    envs: &[Envelope<'_>],
    pairs: &[[String; 2]],
    cycle: (f64, f64),
    truth: &mut Truth,
) {
    for [a, b] in pairs {
        let find = |name: &str| envs.iter().find(|e| e.muscle == name);
        let (Some(ea), Some(eb)) = (find(a), find(b)) else {
            continue;
        };
        let (from, to) = ea.window(cycle);
        let (x, y) = (ea.pct_mvc(), eb.pct_mvc());
        let (mut common, mut total, mut rudolph) = (0.0, 0.0, 0.0);
        for (&u, &v) in x[from..=to].iter().zip(&y[from..=to]) {
            let (lo, hi) = (u.min(v), u.max(v));
            common += lo;
            total += u + v;
            rudolph += lo / hi * (lo + hi);
        }
        let pair = format!("{a}_{b}");
        truth.push((Variable::CciWinter(pair.clone()), 200.0 * common / total));
        let n = (to + 1 - from) as f64;
        truth.push((Variable::CciRudolph(pair), rudolph / n));
    }
}

/// The silence's truth of one erector in one trial: present or not, and its
/// onset and end as trunk and lumbar angles and as cycle % (absent: NaN).
pub(super) fn silence_truth(
    geometry: &TrialGeometry<'_>,
    env: &Envelope<'_>,
    cycle: (f64, f64),
    cfg: &RelaxationCfg,
    truth: &mut Truth,
) {
    let m = env.muscle.to_string();
    let fs = env.rate_hz;
    let e = env.pct_mvc();
    let thr = cfg.silence_pct_mvc;
    let (from, to) = env.window(cycle);
    let run = longest_run_below(&e[..=to], from, thr)
        .filter(|&(a, b)| (b - a + 1) as f64 / fs * 1000.0 >= cfg.min_silence_ms);
    truth.push((Variable::FrpPresent(m.clone()), f64::from(run.is_some())));
    let (on, off) = run.map_or((f64::NAN, f64::NAN), |(a, b)| {
        // the crossings between samples, by linear interpolation
        let cross = |i: usize, j: usize| i as f64 + (e[i] - thr) / (e[i] - e[j]);
        let end = if b + 1 < e.len() {
            cross(b, b + 1)
        } else {
            b as f64
        };
        (cross(a - 1, a) / fs, end / fs)
    });
    let t_max = geometry.timing.stand + geometry.timing.flex;
    let pct = |t: f64| {
        if t <= t_max {
            50.0 * (t - cycle.0) / (t_max - cycle.0)
        } else {
            50.0 + 50.0 * (t - t_max) / (cycle.1 - t_max)
        }
    };
    let angles = |t: f64| {
        if t.is_nan() {
            [f64::NAN; 5]
        } else {
            geometry.angles_deg(t)
        }
    };
    let (a_on, a_off) = (angles(on), angles(off));
    for (k, angle) in [(0, "trunk"), (1, "lumbar")] {
        let key = format!("{m}_{angle}");
        truth.push((Variable::SilenceOnsetAngle(key.clone()), a_on[k]));
        truth.push((Variable::SilenceEndAngle(key), a_off[k]));
    }
    truth.push((Variable::SilenceOnsetPct(m.clone()), pct(on)));
    truth.push((Variable::SilenceEndPct(m), pct(off)));
}

/// The longest run of samples `[a, b]` with `a > from` (so that `a − 1`
/// is there to interpolate from) and `x < thr` throughout; `b` may be the
/// last sample.
fn longest_run_below(x: &[f64], from: usize, thr: f64) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for i in from.max(1)..x.len() {
        match (x[i] < thr, start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                best = longer(best, (a, i - 1));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        best = longer(best, (a, x.len() - 1));
    }
    best
}

fn longer(best: Option<(usize, usize)>, run: (usize, usize)) -> Option<(usize, usize)> {
    match best {
        Some((a, b)) if b - a >= run.1 - run.0 => Some((a, b)),
        _ => Some(run),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gate_is_open_outside_and_closed_inside() {
        let (on, off) = (0.5, 0.6);
        let gate = |stoop: f64, phase: f64| silenced(0.2, stoop, phase, (on, off));
        // flexion: open below on − RAMP, half at on, closed above on + RAMP
        assert_eq!(gate(on - RAMP - 0.01, 0.2), 0.2);
        assert!((gate(on, 0.3) - (0.5 * 0.2 + 0.5 * SILENT)).abs() < 1e-15);
        assert_eq!(gate(on + RAMP + 0.01, 0.3), SILENT);
        // extension: about `off`
        assert_eq!(gate(off + RAMP + 0.01, 0.7), SILENT);
        assert_eq!(gate(off - RAMP - 0.01, 0.7), 0.2);
        // outside the cycle
        assert_eq!(gate(1.0, f64::NAN), 0.2);
    }

    #[test]
    fn the_longest_run_below_is_found() {
        let x = [5.0, 1.0, 5.0, 1.0, 1.0, 1.0, 5.0, 1.0, 1.0];
        assert_eq!(longest_run_below(&x, 0, 3.0), Some((3, 5)));
        assert_eq!(longest_run_below(&x, 7, 3.0), Some((7, 8)));
        assert_eq!(longest_run_below(&[5.0; 4], 0, 3.0), None);
    }
}
