//! Random field theory for a 1-D Student t field, as spm1d 0.4's `rft1d`
//! (itself after SPM12's `spm_P_RF`): expected Euler characteristic
//! densities (Worsley et al. 1996, 2004), the corrected probability of `c`
//! upcrossings of extent at least `k` resels at height `u` (Friston et al.
//! 1994), its inverse at `c = 1, k = 0` (the critical threshold z*), and the
//! Bonferroni and single-node floors spm1d applies. Written here: no Rust
//! crate has RFT; statrs gives the t distribution.

use statrs::distribution::ContinuousCDF;
use statrs::function::gamma::gamma;

/// numpy's `finfo(float).eps`, which spm1d adds where a count could be 0.
pub const EPS: f64 = f64::EPSILON;

/// Upper tail of Student's t with `df` degrees of freedom (NaN without a
/// distribution: df ≤ 0 or NaN).
pub fn t_sf(z: f64, df: f64) -> f64 {
    crate::stats::ttest::student(df).map_or(f64::NAN, |d| d.sf(z))
}

/// The 0-D and 1-D Euler characteristic densities of a t field at `z`,
/// each at least [`EPS`] (SPM12's floor).
fn ec_density(z: f64, df: f64) -> [f64; 2] {
    let four_ln2 = 4.0 * std::f64::consts::LN_2;
    let ec0 = t_sf(z, df);
    let ec1 =
        four_ln2.sqrt() / (2.0 * std::f64::consts::PI) * (1.0 + z * z / df).powf((1.0 - df) / 2.0);
    [ec0.max(EPS), ec1.max(EPS)]
}

/// `P(X <= a)` for `X ~ Poisson(b)`; 0 when `b <= 0`, as spm1d.
fn poisson_cdf(a: f64, b: f64) -> f64 {
    if b <= 0.0 || a < 0.0 {
        return 0.0;
    }
    let (mut term, mut sum) = ((-b).exp(), 0.0);
    for i in 0..=(a.floor() as u64) {
        if i > 0 {
            term *= b / i as f64;
        }
        sum += term;
    }
    sum.min(1.0)
}

/// The search region: `resels = [segments, (nodes - segments) / FWHM]`
/// and the number of nodes (for the Bonferroni floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Resel counts `[r0, r1]`.
    pub resels: [f64; 2],
    /// Nodes.
    pub nodes: f64,
}

/// Corrected probability of `c` or more upcrossings of extent `k` resels or
/// more above `u` in a t field with `df` degrees of freedom.
pub fn p_rft(c: f64, k: f64, u: f64, df: f64, region: Region) -> f64 {
    let [r0, mut r1] = region.resels;
    if r1 == 0.0 {
        r1 = EPS; // an infinitely smooth field
    }
    let ec = ec_density(u, df);
    let em = [r0 * ec[0], r1 * ec[1]];
    let expected_c = em[0] + em[1];
    let expected_k = ec[0] * r1 / em[1];
    let p_k = if k == 0.0 {
        1.0
    } else {
        let beta = (gamma(1.5) / expected_k).powi(2);
        (-beta * k * k).exp()
    };
    let mut p = if p_k == 0.0 {
        0.0
    } else {
        1.0 - poisson_cdf(c - 1.0, (expected_c + EPS) * p_k)
    };
    if c == 1.0 && k == 0.0 {
        // Bonferroni, when it is the less severe
        p = p.min((region.nodes * t_sf(u, df)).min(1.0));
    }
    if c <= 1.0 && k <= 0.0 {
        // never below the probability at a single node
        p = p.max(t_sf(u, df).min(1.0));
    }
    p
}

/// The height z* whose corrected probability of the field maximum is `a`
/// (`a = alpha / 2` for a two-tailed test). spm1d finds it with a
/// Nelder–Mead search to 1e-9; here bisection on the monotone probability,
/// to the last bits.
pub fn zstar(a: f64, df: f64, region: Region) -> f64 {
    let f = |z: f64| p_rft(1.0, 0.0, z, df, region) - a;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while f(hi) > 0.0 && hi < 1e6 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poisson_cdf_by_hand() {
        assert!((poisson_cdf(0.0, 2.0) - (-2.0f64).exp()).abs() < 1e-16);
        let want = (-2.0f64).exp() * (1.0 + 2.0 + 2.0);
        assert!((poisson_cdf(2.0, 2.0) - want).abs() < 1e-15);
        assert_eq!(poisson_cdf(0.0, 0.0), 0.0);
    }

    #[test]
    fn zstar_inverts_the_field_maximum_probability() {
        let r = Region {
            resels: [1.0, 10.0],
            nodes: 101.0,
        };
        let z = zstar(0.025, 7.0, r);
        assert!((p_rft(1.0, 0.0, z, 7.0, r) - 0.025).abs() < 1e-12);
        // rougher fields need higher thresholds; one node needs the 0-D one
        assert!(
            zstar(
                0.025,
                7.0,
                Region {
                    resels: [1.0, 30.0],
                    ..r
                }
            ) > z
        );
        let single = zstar(
            0.025,
            7.0,
            Region {
                resels: [1.0, 0.0],
                nodes: 1.0,
            },
        );
        assert!((t_sf(single, 7.0) - 0.025).abs() < 1e-12);
    }

    #[test]
    fn longer_clusters_are_less_likely() {
        let r = Region {
            resels: [1.0, 10.0],
            nodes: 101.0,
        };
        let (a, b) = (p_rft(1.0, 0.5, 3.0, 7.0, r), p_rft(1.0, 1.0, 3.0, 7.0, r));
        assert!(a > b && b > 0.0);
    }
}
