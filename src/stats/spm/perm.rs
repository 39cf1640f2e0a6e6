//! The sign-flip permutation test of a paired SPM{t}, as spm1d 0.4's
//! `nonparam.ttest_paired(...).inference(two_tailed=True)`:
//!
//! - Every sign vector of the differences in `itertools.product((1, -1))`
//!   order, only its first half (first sign +1) for two tailes: t(−s) = −t(s),
//!   so the half gives every max |t| once.
//! - t without spm1d's parametric `+ eps` (its permutation calculator has
//!   none); a node of zero variance would make t infinite or NaN there, so
//!   this module adds the eps too and the caller says so in a note.
//! - z* = the `100 (1 − α)` percentile of the max |t| distribution, linear
//!   interpolation (numpy's default); α is not halved for two tails.
//! - A cluster's metric is its integral above z* (`trapz(t − z*)` over its
//!   points in unit steps, crossings included; `t − z*` for one point). The
//!   secondary distribution is each permuted field's largest positive
//!   cluster integral (`t > z*`, 0 when none).
//! - p = share of that distribution ≥ the cluster's metric, at least
//!   1/2^n, at most α; doubled for two tails and again at most α.
//! - α below 1/2^n is refused (as spm1d): the test cannot reach it.
//! - Above `max_exact` subjects, `random` sign vectors from a fixed seed
//!   replace the enumeration (then p is at least 1/random).

use super::field::{Cluster, t_field};

/// The distributions a permutation test reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Permuted {
    /// Max |t| of each permutation, sorted.
    pub max_t: Vec<f64>,
    /// Every permuted field (for the secondary distribution).
    fields: Vec<Vec<f64>>,
    /// The p floor's denominator: 2^n when enumerated, else the count.
    pub n_perm: f64,
}

/// A small, fixed generator (SplitMix64) for the sign vectors of large n:
/// the same flips on every machine.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// Sign vector number `k` of `itertools.product((1, -1), repeat=n)`: the
/// first subject varies slowest, bit set = −1.
fn signs_of(k: u64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| if k >> (n - 1 - j) & 1 == 1 { -1.0 } else { 1.0 })
        .collect()
}

/// The field of `d` with the rows' signs flipped by `s`.
fn flipped(d: &[Vec<f64>], s: &[f64]) -> Vec<f64> {
    let rows: Vec<Vec<f64>> = d
        .iter()
        .zip(s)
        .map(|(r, &si)| r.iter().map(|v| si * v).collect())
        .collect();
    t_field(&rows, true)
}

/// Permute: every sign vector's first half when `n <= max_exact`, else
/// `random` vectors from `seed`.
pub fn permute(d: &[Vec<f64>], max_exact: usize, random: usize, seed: u64) -> Permuted {
    let n = d.len();
    let fields: Vec<Vec<f64>> = if n <= max_exact {
        (0..1u64 << (n - 1))
            .map(|k| flipped(d, &signs_of(k, n)))
            .collect()
    } else {
        let mut rng = SplitMix(seed);
        (0..random)
            .map(|_| {
                let s: Vec<f64> = (0..n)
                    .map(|_| if rng.next() >> 63 == 1 { -1.0 } else { 1.0 })
                    .collect();
                flipped(d, &s)
            })
            .collect()
    };
    let mut max_t: Vec<f64> = fields
        .iter()
        .map(|f| f.iter().fold(0.0f64, |m, v| m.max(v.abs())))
        .collect();
    max_t.sort_by(f64::total_cmp);
    let n_perm = if n <= max_exact {
        2f64.powi(n as i32)
    } else {
        random as f64
    };
    Permuted {
        max_t,
        fields,
        n_perm,
    }
}

/// numpy's `percentile(x, 100 p, method="linear")` of sorted `x`.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// `trapz(z - u)` in unit steps, or `z - u` for one point.
fn integral(zs: &[f64], u: f64) -> f64 {
    if zs.len() == 1 {
        return zs[0] - u;
    }
    zs.windows(2).map(|w| 0.5 * (w[0] - u + w[1] - u)).sum()
}

/// The largest integral of a run of `t > u` (0 when none).
fn max_cluster_integral(t: &[f64], u: f64) -> f64 {
    let mut best = 0.0f64;
    let mut i = 0;
    while i < t.len() {
        if !(t[i] > u) {
            i += 1;
            continue;
        }
        let i0 = i;
        while i < t.len() && t[i] > u {
            i += 1;
        }
        best = best.max(integral(&t[i0..i], u));
    }
    best
}

impl Permuted {
    /// The secondary distribution at threshold `u`.
    pub fn cluster_pdf(&self, u: f64) -> Vec<f64> {
        self.fields
            .iter()
            .map(|f| max_cluster_integral(f, u))
            .collect()
    }
}

/// The metric of an observed cluster at `u` (its |integral| for two tails).
pub fn cluster_metric(c: &Cluster, u: f64) -> f64 {
    let s = f64::from(c.sign);
    (integral(&c.zs, s * u) * s).abs()
}

/// The cluster's p from the secondary distribution `pdf`.
pub fn cluster_p(metric: f64, pdf: &[f64], n_perm: f64, alpha: f64, two_tailed: bool) -> f64 {
    let share = pdf.iter().filter(|&&m| m >= metric).count() as f64 / pdf.len() as f64;
    let p = alpha.min(share.max(1.0 / n_perm));
    if two_tailed { alpha.min(2.0 * p) } else { p }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_vectors_in_itertools_order() {
        assert_eq!(signs_of(0, 3), vec![1.0, 1.0, 1.0]);
        assert_eq!(signs_of(1, 3), vec![1.0, 1.0, -1.0]);
        assert_eq!(signs_of(4, 3), vec![-1.0, 1.0, 1.0]);
    }

    #[test]
    fn percentile_as_numpy_linear() {
        let x = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(percentile(&x, 0.5), 3.0);
        assert_eq!(percentile(&x, 1.0), 8.0);
        assert!((percentile(&x, 0.95) - 7.4).abs() < 1e-12);
    }

    #[test]
    fn integrals_and_the_largest_cluster() {
        assert_eq!(integral(&[3.0], 2.0), 1.0);
        assert_eq!(integral(&[2.0, 4.0, 2.0], 2.0), 2.0);
        assert_eq!(max_cluster_integral(&[0.0, 3.0, 0.0, 3.0, 5.0], 2.0), 2.0);
        assert_eq!(max_cluster_integral(&[0.0, 1.0], 2.0), 0.0);
    }
}
