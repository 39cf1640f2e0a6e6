//! Natural cubic spline interpolation (for marker gap filling).
//!
//! Through knots (t_k, y_k), second derivatives M solve the tridiagonal system
//! h_{k-1} M_{k-1} + 2(h_{k-1} + h_k) M_k + h_k M_{k+1} = 6 (Δ_k − Δ_{k-1}) with
//! M_0 = M_n = 0 (Thomas algorithm); between knots the cubic is the usual
//! Hermite form in M.

/// A natural cubic spline.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl Spline {
    /// Fit through increasing `t` (at least 2 knots).
    pub fn new(t: &[f64], y: &[f64]) -> Spline {
        assert!(t.len() == y.len() && t.len() >= 2, "a spline needs 2 knots");
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            // interior unknowns 1..n-1
            let k = n - 2;
            let mut diag = vec![0.0; k];
            let mut upper = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            for i in 0..k {
                diag[i] = 2.0 * (h[i] + h[i + 1]);
                upper[i] = h[i + 1];
                rhs[i] = 6.0 * ((y[i + 2] - y[i + 1]) / h[i + 1] - (y[i + 1] - y[i]) / h[i]);
            }
            // forward elimination (lower[i] = h[i] for row i >= 1)
            for i in 1..k {
                let w = h[i] / diag[i - 1];
                diag[i] -= w * upper[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
            let mut sol = vec![0.0; k];
            sol[k - 1] = rhs[k - 1] / diag[k - 1];
            for i in (0..k - 1).rev() {
                sol[i] = (rhs[i] - upper[i] * sol[i + 1]) / diag[i];
            }
            m[1..n - 1].copy_from_slice(&sol);
        }
        Spline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// Value at `x` (extrapolates linearly-cubic outside, callers stay inside).
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.t.len();
        let i = self.t.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let a = (t1 - x) / h;
        let b = (x - t0) / h;
        a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[i + 1]) * h * h / 6.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_cubics_inside_and_knots_exactly() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|x| (x * 1.3).sin()).collect();
        let s = Spline::new(&t, &y);
        for (ti, yi) in t.iter().zip(&y) {
            assert!((s.eval(*ti) - yi).abs() < 1e-14);
        }
        // smooth function between knots, away from the natural ends
        for k in 50..400 {
            let x = k as f64 * 0.01;
            assert!((s.eval(x) - (x * 1.3).sin()).abs() < 2e-5, "x={x}");
        }
        // a straight line is reproduced everywhere
        let s = Spline::new(&[0.0, 1.0, 3.0], &[1.0, 3.0, 7.0]);
        assert!((s.eval(2.0) - 5.0).abs() < 1e-14);
    }
}
