//! ICC(3,1) and ICC(3,k) (Shrout & Fleiss 1979; McGraw & Wong 1996's
//! ICC(C,1) and ICC(C,k): consistency, raters fixed), as
//! `pingouin.intraclass_corr` 0.7 computes them from the two-way ANOVA of
//! targets × raters without replication: MSB (targets), MSE (residual),
//! ICC(3,1) = (MSB − MSE) / (MSB + (k − 1) MSE), ICC(3,k) = (MSB − MSE) /
//! MSB, F = MSB / MSE on (n − 1, (n − 1)(k − 1)) degrees of freedom, and
//! the 95 % CI from the F quantiles.
//!
//! Input: `y[t][r]`, target t rated by rater r, complete (the caller drops
//! targets with a missing rating, as pingouin's `nan_policy="omit"`).

use crate::stats::fdist::{f_quantile, f_sf};

/// One ICC with its test and interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Icc {
    /// The coefficient.
    pub icc: f64,
    /// F = MSB / MSE.
    pub f: f64,
    /// n − 1.
    pub df1: f64,
    /// (n − 1)(k − 1).
    pub df2: f64,
    /// P(F > f).
    pub p: f64,
    /// CI at the level asked.
    pub ci: [f64; 2],
}

/// ICC(3,1) and ICC(3,k) of `y` (n ≥ 2 targets × k ≥ 2 raters), with CIs
/// at `level` (pingouin: 0.95).
pub fn icc3(y: &[Vec<f64>], level: f64) -> (Icc, Icc) {
    let (n, k) = (y.len() as f64, y[0].len() as f64);
    let mu = y.iter().flatten().sum::<f64>() / (n * k);
    let row = |t: &Vec<f64>| t.iter().sum::<f64>() / k;
    let col = |r: usize| y.iter().map(|t| t[r]).sum::<f64>() / n;
    let ss_b = k * y.iter().map(|t| (row(t) - mu).powi(2)).sum::<f64>();
    let ss_j = n * (0..y[0].len()).map(|r| (col(r) - mu).powi(2)).sum::<f64>();
    let ss_t: f64 = y.iter().flatten().map(|v| (v - mu).powi(2)).sum();
    let (df1, df2) = (n - 1.0, (n - 1.0) * (k - 1.0));
    let msb = ss_b / df1;
    let mse = (ss_t - ss_b - ss_j) / df2;
    let f = msb / mse;
    let p = f_sf(f, df1, df2);
    let q = 1.0 - (1.0 - level) / 2.0;
    let fl = f / f_quantile(q, df1, df2);
    let fu = f * f_quantile(q, df2, df1);
    let single = Icc {
        icc: (msb - mse) / (msb + (k - 1.0) * mse),
        f,
        df1,
        df2,
        p,
        ci: [(fl - 1.0) / (fl + k - 1.0), (fu - 1.0) / (fu + k - 1.0)],
    };
    let average = Icc {
        icc: (msb - mse) / msb,
        ci: [1.0 - 1.0 / fl, 1.0 - 1.0 / fu],
        ..single.clone()
    };
    (single, average)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfectly_consistent_raters_give_one() {
        // raters differ by a constant only: consistency is perfect
        let y: Vec<Vec<f64>> = (0..6)
            .map(|t| vec![t as f64, t as f64 + 2.0, t as f64 + 5.0])
            .map(|mut r| {
                r[0] += if r[0] == 3.0 { 1e-9 } else { 0.0 };
                r
            })
            .collect();
        let (one, k) = icc3(&y, 0.95);
        assert!((one.icc - 1.0).abs() < 1e-6 && (k.icc - 1.0).abs() < 1e-6);
        assert_eq!((one.df1, one.df2), (5.0, 10.0));
    }
}
