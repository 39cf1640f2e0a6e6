//! The MVC reference per muscle, one rule for `spinelab run` and
//! `spinelab emg`: every MVC trial that serves a muscle is processed exactly
//! like a task trial, [`emg::mvc_reference`] reads its envelope (the peak, or
//! the best window of `emg.mvc.window_ms`), and the largest value over the
//! trials is the reference. A muscle no MVC trial serves, or whose best
//! reference is not positive, has none: `spinelab emg` refuses it, a study
//! drops that muscle's %MVC for the session with a warning
//! ([`MvcBest::finish_dropping_flat`]).

use crate::emg::{self, EmgDesign, Envelopes};
use crate::outcome::MvcAudit;

/// Why the references cannot be formed.
#[derive(Debug, Clone, PartialEq)]
pub enum MvcProblem {
    /// No MVC trial serves this muscle.
    Missing(String),
    /// The best reference of a muscle is zero (or NaN).
    Zero(MvcAudit),
}

/// The best reference so far of each muscle.
#[derive(Debug, Clone)]
pub struct MvcBest {
    muscles: Vec<String>,
    best: Vec<Option<MvcAudit>>,
}

impl MvcBest {
    /// No MVC trial seen yet for `muscles`.
    pub fn new(muscles: &[String]) -> MvcBest {
        MvcBest {
            muscles: muscles.to_vec(),
            best: vec![None; muscles.len()],
        }
    }

    /// Fold in one MVC trial: `served[k]` is the muscle of envelope channel `k`.
    pub fn add(&mut self, trial: &str, served: &[String], e: &Envelopes, d: &EmgDesign) {
        let env = &e.envelope;
        for ((m, ch), pk) in served.iter().zip(&env.channels).zip(&e.peaks) {
            let Some(k) = self.muscles.iter().position(|x| x == m) else {
                continue;
            };
            let (value, time) = emg::mvc_reference(&ch.data, *pk, env.rate_hz, env.start_s, d);
            if self.best[k].as_ref().is_none_or(|b| value > b.value_v) {
                self.best[k] = Some(MvcAudit {
                    muscle: m.clone(),
                    value_v: value,
                    trial: trial.to_string(),
                    time_s: time,
                });
            }
        }
    }

    /// The references in the order of the muscles, `None` for a muscle no
    /// MVC trial served; a reference that is not positive is refused (the
    /// error is that reference).
    pub fn finish_partial(self) -> Result<Vec<Option<MvcAudit>>, MvcAudit> {
        if let Some(b) = self.best.iter().flatten().find(|b| !(b.value_v > 0.0)) {
            return Err(b.clone());
        }
        Ok(self.best)
    }

    /// The references in the order of the muscles, a muscle whose best
    /// reference is not positive (a flat or dead MVC channel) set to `None`
    /// and returned apart: a study drops that muscle's %MVC for the session
    /// instead of the session.
    pub fn finish_dropping_flat(self) -> (Vec<Option<MvcAudit>>, Vec<MvcAudit>) {
        let mut flat = Vec::new();
        let best = self
            .best
            .into_iter()
            .map(|b| match b {
                Some(a) if !(a.value_v > 0.0) => {
                    flat.push(a);
                    None
                }
                other => other,
            })
            .collect();
        (best, flat)
    }

    /// The references in the order of the muscles, or the first problem (a
    /// muscle without MVC included).
    pub fn finish(self) -> Result<Vec<MvcAudit>, MvcProblem> {
        let muscles = self.muscles.clone();
        let best = self.finish_partial().map_err(MvcProblem::Zero)?;
        muscles
            .into_iter()
            .zip(best)
            .map(|(m, b)| b.ok_or(MvcProblem::Missing(m)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emg::EmgCfg;
    use crate::model::{Channel, Signal};
    use crate::units::Unit;

    fn env(values: &[f64]) -> Envelopes {
        let data = values.to_vec();
        let (peak, i) = emg::peak(&data);
        Envelopes {
            filtered: None,
            envelope: Signal {
                rate_hz: 10.0,
                start_s: 0.0,
                channels: vec![Channel {
                    description: String::new(),
                    name: "LES".into(),
                    component: "LES".into(),
                    unit: Unit::volt(),
                    data,
                }],
            },
            peaks: vec![(peak, i)],
        }
    }

    #[test]
    fn the_largest_over_trials_wins_and_missing_muscles_are_named() {
        let mut cfg = EmgCfg::default();
        cfg.mvc.method = crate::emg::MvcMethod::Peak;
        let d = EmgDesign::new(&cfg, 2000.0).unwrap();
        let muscles = ["LES".to_string(), "RA".to_string()];
        let mut b = MvcBest::new(&muscles);
        b.add("mvc_a", &muscles[..1], &env(&[0.1, 0.3, 0.2]), &d);
        b.add("mvc_b", &muscles[..1], &env(&[0.2, 0.25]), &d);
        assert_eq!(b.clone().finish(), Err(MvcProblem::Missing("RA".into())));
        let mut only = MvcBest::new(&muscles[..1]);
        only.add("mvc_b", &muscles[..1], &env(&[0.2, 0.25]), &d);
        only.add("mvc_a", &muscles[..1], &env(&[0.1, 0.3, 0.2]), &d);
        let a = only.finish().unwrap();
        assert_eq!(
            (a[0].trial.as_str(), a[0].value_v, a[0].time_s),
            ("mvc_a", 0.3, 0.1)
        );
    }

    #[test]
    fn a_zero_reference_is_refused() {
        let d = EmgDesign::new(&EmgCfg::default(), 2000.0).unwrap();
        let muscles = ["LES".to_string()];
        let mut b = MvcBest::new(&muscles);
        b.add("flat", &muscles, &env(&[0.0, 0.0]), &d);
        assert!(matches!(b.finish(), Err(MvcProblem::Zero(a)) if a.trial == "flat"));
    }

    /// Issue 38 case 9: a trial shorter than the window is one window of its
    /// length, its time the centre of that window, inside the trial (it was
    /// the centre of a full window, past the trial's end).
    #[test]
    fn the_reference_time_of_a_short_trial_is_inside_it() {
        let d = EmgDesign::new(&EmgCfg::default(), 2000.0).unwrap();
        assert_eq!(d.mvc_window, 1000);
        let env: Vec<f64> = (0..466).map(|i| 1.0 + (i as f64 * 0.1).sin()).collect();
        let (_, t) = emg::mvc_reference(&env, emg::peak(&env), 2000.0, 0.0, &d);
        assert!((t - 465.0 / 2.0 / 2000.0).abs() < 1e-15, "{t}");
        assert!(emg::shorter_than_mvc_window(env.len(), &d));
    }
}
