//! Ensemble statistics of normalised curves (the figures' mean ± SD bands).
//!
//! A subject's curve per key (variable, load, exo) is the point-by-point mean
//! of all its cycles of that key, over its trials; the ensemble of a key is the
//! mean and SD (ddof = 1) of the subject curves, point by point. Curves of one
//! key have equal length (the pipeline's `cycles.points`).

use std::collections::BTreeMap;

use super::describe::{mean, sd};

/// Mean and SD (ddof = 1) point by point over curves of equal length.
pub fn ensemble(curves: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = curves.first().map_or(0, Vec::len);
    let mut m = vec![0.0; n];
    let mut s = vec![f64::NAN; n];
    for k in 0..n {
        let col: Vec<f64> = curves.iter().map(|c| c[k]).collect();
        m[k] = mean(&col);
        s[k] = sd(&col);
    }
    (m, s)
}

/// Per key, one curve per subject (in the order the subjects come): the mean
/// of that subject's cycles. `subjects` yields, per subject, its (key, cycle
/// curve) pairs.
pub fn subject_curves<'a, K, S, C>(subjects: S) -> BTreeMap<K, Vec<Vec<f64>>>
where
    K: Ord,
    S: IntoIterator<Item = C>,
    C: IntoIterator<Item = (K, &'a [f64])>,
{
    let mut out: BTreeMap<K, Vec<Vec<f64>>> = BTreeMap::new();
    for cycles in subjects {
        let mut per: BTreeMap<K, Vec<Vec<f64>>> = BTreeMap::new();
        for (k, c) in cycles {
            per.entry(k).or_default().push(c.to_vec());
        }
        for (k, curves) in per {
            out.entry(k).or_default().push(ensemble(&curves).0);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subjects_weigh_equally_whatever_their_cycle_counts() {
        // subject A: three cycles of 1.0; subject B: one cycle of 4.0
        let a: Vec<(u8, &[f64])> = vec![(0, &[1.0, 1.0]), (0, &[1.0, 1.0]), (0, &[1.0, 1.0])];
        let b: Vec<(u8, &[f64])> = vec![(0, &[4.0, 2.0])];
        let c = subject_curves([a, b]);
        assert_eq!(c[&0], vec![vec![1.0, 1.0], vec![4.0, 2.0]]);
        let (m, s) = ensemble(&c[&0]);
        assert_eq!(m, vec![2.5, 1.5]);
        assert!((s[0] - 4.5f64.sqrt()).abs() < 1e-15);
    }
}
