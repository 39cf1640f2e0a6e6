//! Paired t-test with its confidence interval and effect sizes
//! (`scipy.stats.ttest_rel(exo, noexo)` and its `confidence_interval`).

use statrs::distribution::{Continuous, ContinuousCDF, StudentsT};

use super::describe::{mean, sd};

/// Result of a paired t-test of `a - b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedT {
    /// Number of pairs.
    pub n: usize,
    /// Mean of the differences a - b.
    pub mean_diff: f64,
    /// SD of the differences (ddof = 1).
    pub sd_diff: f64,
    /// t statistic.
    pub t: f64,
    /// Degrees of freedom, n - 1.
    pub df: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Lower end of the confidence interval of the mean difference.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Cohen's d_z = mean_diff / sd_diff.
    pub dz: f64,
    /// Cohen's d_av = mean_diff / mean(sd_a, sd_b).
    pub dav: f64,
}

/// Upper quantile of Student's t: the t with P(T > t) = q. statrs' inverse is
/// polished by Newton steps on the survival function so the quantile is exact to
/// rounding. NaN where there is no distribution (df ≤ 0 or NaN: a single
/// pair, or a model that could not be fitted) or `q` is not a probability.
pub fn t_upper_quantile(q: f64, df: f64) -> f64 {
    let Some(dist) = student(df).filter(|_| q > 0.0 && q < 1.0) else {
        return f64::NAN;
    };
    let mut t = dist.inverse_cdf(1.0 - q);
    for _ in 0..4 {
        let f = dist.sf(t) - q;
        let d = dist.pdf(t);
        if !(d > 0.0) || f == 0.0 {
            break;
        }
        let step = f / d;
        t += step;
        if step.abs() <= 1e-15 * t.abs() {
            break;
        }
    }
    t
}

/// Two-sided p-value of t with df degrees of freedom, `2 sf(|t|)` (no
/// cancellation in the tail).
pub fn t_two_sided_p(t: f64, df: f64) -> f64 {
    if t.is_nan() || !(df > 0.0) {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    let Some(dist) = student(df) else {
        return f64::NAN;
    };
    (2.0 * dist.sf(t.abs())).min(1.0)
}

/// Student's t with `df` degrees of freedom, none where df is not positive
/// (or NaN): every caller gives NaN then, never a panic.
pub fn student(df: f64) -> Option<StudentsT> {
    if !(df > 0.0) {
        return None;
    }
    StudentsT::new(0.0, 1.0, df).ok()
}

/// Paired t-test of `a - b` at confidence level `ci_level`. Pairs are the
/// elements at the same index. With fewer than 2 pairs every result is NaN; with
/// zero variance of the differences t is ±inf (p = 0) or NaN when the mean
/// difference is 0, as scipy gives.
pub fn paired_t(a: &[f64], b: &[f64], ci_level: f64) -> PairedT {
    assert_eq!(a.len(), b.len(), "paired samples have equal length");
    let n = a.len();
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let mean_diff = mean(&d);
    let sd_diff = sd(&d);
    let df = n as f64 - 1.0;
    let se = sd_diff / (n as f64).sqrt();
    let t = mean_diff / se;
    let p_value = t_two_sided_p(t, df);
    let (ci_low, ci_high) = if n >= 2 {
        let tq = t_upper_quantile((1.0 - ci_level) / 2.0, df);
        (mean_diff - tq * se, mean_diff + tq * se)
    } else {
        (f64::NAN, f64::NAN)
    };
    let sd_avg = (sd(a) + sd(b)) / 2.0;
    PairedT {
        n,
        mean_diff,
        sd_diff,
        t,
        df: if n >= 2 { df } else { f64::NAN },
        p_value,
        ci_low,
        ci_high,
        dz: mean_diff / sd_diff,
        dav: mean_diff / sd_avg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textbook_example() {
        // d = [1, 2, 3, 4, 5]: mean 3, sd sqrt(2.5), t = 3 / (sqrt(2.5)/sqrt(5)) = 4.2426
        let a = [2.0, 4.0, 6.0, 8.0, 10.0];
        let b = [1.0, 2.0, 3.0, 4.0, 5.0];
        let r = paired_t(&a, &b, 0.95);
        assert!((r.t - 18f64.sqrt()).abs() < 1e-12);
        assert_eq!(r.df, 4.0);
        // t_{0.975, 4} = 2.7764451051977987
        assert!((t_upper_quantile(0.025, 4.0) - 2.7764451051977987).abs() < 1e-12);
    }

    #[test]
    fn zero_variance_and_tiny_samples() {
        let r = paired_t(&[2.0, 3.0, 4.0], &[1.0, 2.0, 3.0], 0.95);
        assert!(r.t.is_infinite() && r.p_value == 0.0);
        let r = paired_t(&[1.0, 2.0], &[1.0, 2.0], 0.95);
        assert!(r.t.is_nan() && r.p_value.is_nan());
        let r = paired_t(&[1.0], &[2.0], 0.95);
        assert!(r.df.is_nan() && r.ci_low.is_nan());
    }
}
