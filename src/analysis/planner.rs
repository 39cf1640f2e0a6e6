//! Filter designs planned once per sample rate and shared (as RustFFT's
//! planner hands out one plan per length): the EMG chain and the marker
//! low-pass of a pipeline are designed the first time a rate is seen, then
//! every MVC, static and task trial at that rate, in any session of the run,
//! uses the same design. A design that fails at a rate fails every time, with
//! the same error.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, PoisonError};

use crate::emg::{EmgCfg, EmgDesign, EmgError};
use crate::kinematics::MarkersCfg;
use crate::signal::butterworth::{Band, DesignError, Sos, butter};

type Cache<T, E> = Mutex<BTreeMap<u64, Result<Arc<T>, E>>>;

/// The designs of one pipeline, by rate.
#[derive(Debug)]
pub struct Planner {
    emg_cfg: EmgCfg,
    markers_cfg: MarkersCfg,
    emg: Cache<EmgDesign, EmgError>,
    markers: Cache<Sos, DesignError>,
}

impl Planner {
    /// A planner for the `[emg]` and `[markers]` sections of a pipeline.
    pub fn new(emg: &EmgCfg, markers: &MarkersCfg) -> Planner {
        Planner {
            emg_cfg: emg.clone(),
            markers_cfg: markers.clone(),
            emg: Mutex::default(),
            markers: Mutex::default(),
        }
    }

    /// The EMG chain (band-pass, envelope, MVC window) at `rate_hz`.
    pub fn emg(&self, rate_hz: f64) -> Result<Arc<EmgDesign>, EmgError> {
        cached(&self.emg, rate_hz, || {
            EmgDesign::new(&self.emg_cfg, rate_hz)
        })
    }

    /// The marker low-pass at `rate_hz`.
    pub fn markers(&self, rate_hz: f64) -> Result<Arc<Sos>, DesignError> {
        let m = &self.markers_cfg;
        cached(&self.markers, rate_hz, || {
            butter(m.lowpass_order, Band::Lowpass(m.lowpass_hz), rate_hz)
        })
    }

    /// Rates designed so far: (EMG rates, marker rates).
    pub fn rates(&self) -> (usize, usize) {
        let e = self
            .emg
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len();
        let m = self
            .markers
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len();
        (e, m)
    }
}

fn cached<T, E: Clone>(
    cache: &Cache<T, E>,
    rate_hz: f64,
    design: impl FnOnce() -> Result<T, E>,
) -> Result<Arc<T>, E> {
    let key = rate_hz.to_bits();
    if let Some(hit) = cache
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .get(&key)
    {
        return hit.clone();
    }
    // designed outside the lock; two threads may both design a new rate, and
    // the first stored wins (the designs are equal)
    let made = design().map(Arc::new);
    cache
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .entry(key)
        .or_insert(made)
        .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_design_per_rate_equal_to_a_fresh_one() {
        let (e, m) = (EmgCfg::default(), MarkersCfg::default());
        let p = Planner::new(&e, &m);
        let a = p.emg(2000.0).unwrap();
        let b = p.emg(2000.0).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(*a, EmgDesign::new(&e, 2000.0).unwrap());
        let s = p.markers(200.0).unwrap();
        assert!(Arc::ptr_eq(&s, &p.markers(200.0).unwrap()));
        p.emg(1000.0).unwrap();
        assert_eq!(p.rates(), (2, 1));
    }

    #[test]
    fn a_failed_design_fails_again_with_the_same_error() {
        let p = Planner::new(&EmgCfg::default(), &MarkersCfg::default());
        let first = p.emg(500.0).unwrap_err();
        assert_eq!(p.emg(500.0).unwrap_err(), first);
        assert!(p.markers(10.0).is_err());
    }
}
