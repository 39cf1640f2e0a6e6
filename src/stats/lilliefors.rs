//! Lilliefors-corrected KS normality test (mean and SD estimated from the data).
//!
//! The p-value interpolates the simulated critical values that `statsmodels`
//! ships (10,000,000 simulations per sample size, `pvalmethod='table'`, the
//! statsmodels default): linear in n between the tabulated sizes 4..1600, the
//! tables' asymptotic fit `exp(a + b ln n + c ln^2 n)` above, then linear in the
//! statistic between the tabulated tail probabilities 0.001..0.99, clipped at
//! both ends. The table is data (`lilliefors_table.json`, written by
//! `tools/refgen.py` from statsmodels 0.15); the interpolation is ours.

use std::sync::LazyLock;

use serde::Deserialize;

use super::ks::normal_statistic;

#[derive(Debug, Deserialize)]
struct Table {
    /// Upper-tail probabilities, ascending.
    alpha: Vec<f64>,
    /// Sample sizes, ascending.
    sizes: Vec<f64>,
    /// `crit[size][alpha]`: critical values (decreasing along alpha).
    crit: Vec<Vec<f64>>,
    /// `asymptotic[alpha] = [a, b, c]`.
    asymptotic: Vec<[f64; 3]>,
}

static TABLE: LazyLock<Table> = LazyLock::new(|| {
    serde_json::from_str(include_str!("lilliefors_table.json")).expect("the embedded table parses")
});

/// Lilliefors statistic and p-value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LillieforsResult {
    /// KS statistic of the z-scored data.
    pub statistic: f64,
    /// Table-interpolated p-value (in [0.001, 0.99]).
    pub p_value: f64,
}

/// Linear interpolation on increasing `xs`.
fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&v| v < x).clamp(1, xs.len() - 1);
    let (x0, x1, y0, y1) = (xs[i - 1], xs[i], ys[i - 1], ys[i]);
    if x1 == x0 {
        return y0;
    }
    y0 + (x - x0) * (y1 - y0) / (x1 - x0)
}

/// Critical values for sample size n, one per alpha.
fn critical_values(t: &Table, n: f64) -> Vec<f64> {
    let max = *t.sizes.last().expect("table has sizes");
    if n > max {
        let l = n.ln();
        return t
            .asymptotic
            .iter()
            .map(|[a, b, c]| (a + b * l + c * l * l).exp())
            .collect();
    }
    (0..t.alpha.len())
        .map(|j| {
            let col: Vec<f64> = t.crit.iter().map(|row| row[j]).collect();
            interp(&t.sizes, &col, n)
        })
        .collect()
}

/// p-value of statistic `d` at sample size `n` (n >= 4).
pub fn lilliefors_p(d: f64, n: usize) -> f64 {
    let t = &*TABLE;
    if n < 4 || d.is_nan() {
        return f64::NAN;
    }
    let mut cv = critical_values(t, n as f64);
    let mut alpha = t.alpha.clone();
    // critical values decrease with alpha: reverse so they increase
    cv.reverse();
    alpha.reverse();
    if d < cv[0] {
        return alpha[0];
    }
    if d > cv[cv.len() - 1] {
        return alpha[alpha.len() - 1];
    }
    interp(&cv, &alpha, d)
}

/// Lilliefors test of normality: NaN below n = 4 or for zero variance.
pub fn lilliefors(x: &[f64]) -> LillieforsResult {
    match normal_statistic(x, 4) {
        Some(d) => LillieforsResult {
            statistic: d,
            p_value: lilliefors_p(d, x.len()),
        },
        None => LillieforsResult {
            statistic: f64::NAN,
            p_value: f64::NAN,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_consistent() {
        let t = &*TABLE;
        assert_eq!(t.crit.len(), t.sizes.len());
        assert!(t.crit.iter().all(|r| r.len() == t.alpha.len()));
        assert_eq!(t.asymptotic.len(), t.alpha.len());
        assert!(t.alpha.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn p_falls_with_the_statistic_and_is_clipped() {
        assert!((lilliefors_p(0.0, 10) - 0.99).abs() < 1e-12);
        assert!((lilliefors_p(0.9, 10) - 0.001).abs() < 1e-12);
        let mut last = 1.0;
        for i in 0..100 {
            let p = lilliefors_p(0.1 + i as f64 * 0.003, 20);
            assert!(p <= last);
            last = p;
        }
    }
}
