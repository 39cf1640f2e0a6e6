//! Holm's step-down adjustment (`statsmodels.stats.multitest.multipletests`,
//! method `holm`). NaN p-values are left out of the family and stay NaN.

/// Holm-adjusted p-values, in the order given.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..p.len()).filter(|&i| !p[i].is_nan()).collect();
    idx.sort_by(|&a, &b| p[a].total_cmp(&p[b]).then(a.cmp(&b)));
    let m = idx.len();
    let mut out = vec![f64::NAN; p.len()];
    let mut running: f64 = 0.0;
    for (rank, &i) in idx.iter().enumerate() {
        let adj = p[i] * (m - rank) as f64;
        running = running.max(adj);
        out[i] = running.min(1.0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_down_with_monotonicity_and_nan() {
        let adj = holm(&[0.01, 0.04, 0.03, f64::NAN, 0.5]);
        assert_eq!(adj[0], 0.04);
        assert!((adj[2] - 0.09).abs() < 1e-15);
        assert!((adj[1] - 0.09).abs() < 1e-15);
        assert!(adj[3].is_nan());
        assert_eq!(adj[4], 0.5);
    }
}
