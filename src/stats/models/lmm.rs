//! A linear mixed model with a random intercept per subject, fitted by
//! restricted maximum likelihood (REML), as statsmodels' `MixedLM(y, X,
//! groups).fit(reml=True)`:
//!
//! `y = X β + b_subject + e`, `b ~ N(0, τ²)`, `e ~ N(0, σ²)`. With γ = τ²/σ²
//! every subject's covariance is `σ² (I + γ 11ᵀ)`, whose inverse and
//! determinant are closed forms, so β(γ), σ²(γ) and the profiled REML
//! log-likelihood are sums over subjects; γ is found by golden-section
//! search on log γ (then γ = 0 is checked, the boundary). Written here:
//! no Rust crate fits mixed models.
//!
//! Standard errors as statsmodels': the fixed-effect block of the inverse
//! of the negative Hessian of the REML log-likelihood in (β, γ), σ²
//! profiled out (analytic; in a balanced design the cross terms vanish and
//! this is `σ² (Xᵀ V⁻¹ X)⁻¹`).
//! Degrees of freedom: Satterthwaite's (1946; as lmerTest, Kuznetsova et
//! al. 2017): `2 var(c'β)² / (∇ᵀ A ∇)`, ∇ the gradient of `var(c'β)` in
//! (σ², τ²) and A the inverse of the negative Hessian of the REML
//! log-likelihood there, both by central differences. statsmodels itself
//! reports z (normal) tests; at τ² = 0 the df are the residual `N − p`.

use nalgebra::{DMatrix, DVector};

/// A fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct Lmm {
    /// Fixed effects, in the columns' order.
    pub beta: Vec<f64>,
    /// Their standard errors.
    pub se: Vec<f64>,
    /// Satterthwaite degrees of freedom of each.
    pub df: Vec<f64>,
    /// Residual variance σ².
    pub sigma2: f64,
    /// Random-intercept variance τ².
    pub tau2: f64,
    /// The REML log-likelihood at the estimate (statsmodels' `llf`).
    pub reml_llf: f64,
    /// Observations.
    pub n_obs: usize,
    /// Subjects.
    pub n_groups: usize,
}

/// Why a model was not fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LmmError {
    /// X is rank deficient (an empty cell of the design).
    #[error("the fixed effects cannot all be estimated (an empty condition?)")]
    Singular,
    /// Not more observations than fixed effects.
    #[error("{n} observations for {p} fixed effects")]
    TooFew {
        /// Observations.
        n: usize,
        /// Fixed effects.
        p: usize,
    },
}

/// The GLS solution at one γ.
struct At {
    /// β(γ).
    beta: DVector<f64>,
    /// `r' W r` at β(γ).
    q: f64,
    /// `log det Xᵀ W X`.
    logdet_a: f64,
    /// `Σ log(1 + n γ)`.
    logdet_v: f64,
}

/// The per-subject sums the likelihood needs.
struct Sums {
    n: Vec<f64>,
    xtx: Vec<DMatrix<f64>>,
    xt1: Vec<DVector<f64>>,
    xty: Vec<DVector<f64>>,
    yty: Vec<f64>,
    sy: Vec<f64>,
    p: usize,
    total: f64,
}

impl Sums {
    fn new(x: &DMatrix<f64>, y: &[f64], groups: &[usize]) -> Sums {
        let p = x.ncols();
        let g = groups.iter().max().map_or(0, |m| m + 1);
        let mut s = Sums {
            n: vec![0.0; g],
            xtx: vec![DMatrix::zeros(p, p); g],
            xt1: vec![DVector::zeros(p); g],
            xty: vec![DVector::zeros(p); g],
            yty: vec![0.0; g],
            sy: vec![0.0; g],
            p,
            total: y.len() as f64,
        };
        for (r, (&k, &yr)) in groups.iter().zip(y).enumerate() {
            let xr = x.row(r).transpose();
            s.n[k] += 1.0;
            s.xtx[k] += &xr * xr.transpose();
            s.xt1[k] += &xr;
            s.xty[k] += &xr * yr;
            s.yty[k] += yr * yr;
            s.sy[k] += yr;
        }
        s
    }

    /// `Xᵀ W X`, `Xᵀ W y`, `yᵀ W y` and `Σ log(1 + n γ)` for `W = (I + γ 11ᵀ)⁻¹`.
    fn weighted(&self, gamma: f64) -> (DMatrix<f64>, DVector<f64>, f64, f64) {
        let p = self.p;
        let (mut a, mut b, mut q, mut logdet) = (DMatrix::zeros(p, p), DVector::zeros(p), 0.0, 0.0);
        for k in 0..self.n.len() {
            let c = gamma / (1.0 + self.n[k] * gamma);
            a += &self.xtx[k] - &self.xt1[k] * self.xt1[k].transpose() * c;
            b += &self.xty[k] - &self.xt1[k] * (c * self.sy[k]);
            q += self.yty[k] - c * self.sy[k] * self.sy[k];
            logdet += (1.0 + self.n[k] * gamma).ln();
        }
        (a, b, q, logdet)
    }

    /// β, the residual quadratic form, log det A and Σ log(1 + nγ) at γ.
    fn at(&self, gamma: f64) -> Option<At> {
        let (a, b, yy, logdet_v) = self.weighted(gamma);
        let chol = a.clone().cholesky()?;
        let diag = chol.l().diagonal();
        let (lo, hi) = diag
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &d| (l.min(d), h.max(d)));
        if !(lo > 1e-7 * hi) {
            return None; // numerically rank deficient
        }
        let beta = chol.solve(&b);
        let q = yy - b.dot(&beta);
        let logdet_a = 2.0 * chol.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        Some(At {
            beta,
            q,
            logdet_a,
            logdet_v,
        })
    }

    /// The REML log-likelihood in (σ², τ²), constants included as
    /// statsmodels writes them.
    fn reml(&self, sigma2: f64, tau2: f64) -> f64 {
        let Some(At {
            q,
            logdet_a,
            logdet_v,
            ..
        }) = self.at(tau2 / sigma2)
        else {
            return f64::NEG_INFINITY;
        };
        let (n, p) = (self.total, self.p as f64);
        -0.5 * ((n - p) * (2.0 * std::f64::consts::PI).ln() + n * sigma2.ln() + logdet_v + logdet_a
            - p * sigma2.ln()
            + q / sigma2)
    }

    /// The REML log-likelihood profiled over σ² (= q / (N − p)).
    fn profiled(&self, gamma: f64) -> f64 {
        match self.at(gamma) {
            Some(At { q, .. }) if q > 0.0 => self.reml(
                q / (self.total - self.p as f64),
                gamma * q / (self.total - self.p as f64),
            ),
            _ => f64::NEG_INFINITY,
        }
    }
}

/// Fit the model: `x` (N × p, full column rank), `y`, and each row's
/// subject `groups[r]` in `0..G`.
pub fn fit(x: &DMatrix<f64>, y: &[f64], groups: &[usize]) -> Result<Lmm, LmmError> {
    let (n, p) = (y.len(), x.ncols());
    if n <= p {
        return Err(LmmError::TooFew { n, p });
    }
    let s = Sums::new(x, y, groups);
    s.at(1.0).ok_or(LmmError::Singular)?;
    let gamma = best_gamma(&s);
    let At { beta, q, .. } = s.at(gamma).ok_or(LmmError::Singular)?;
    let sigma2 = q / (n - p) as f64;
    let tau2 = gamma * sigma2;
    let cov = observed_cov(&s, x, y, groups, &beta, gamma, sigma2).ok_or(LmmError::Singular)?;
    let df = (0..p).map(|k| satterthwaite(&s, sigma2, tau2, k)).collect();
    Ok(Lmm {
        beta: beta.iter().copied().collect(),
        se: (0..p).map(|k| cov[(k, k)].sqrt()).collect(),
        df,
        sigma2,
        tau2,
        reml_llf: s.reml(sigma2, tau2),
        n_obs: n,
        n_groups: s.n.iter().filter(|&&c| c > 0.0).count(),
    })
}

/// The covariance of β̂: the β block of `(−H)⁻¹`, H the Hessian of
/// `L(β, γ) = −½ Σ log(1 + nγ) − (m/2) log qf − ½ log det A` (m = N − p,
/// qf = Σ r'W r) at the estimate, where the β gradient is 0. At γ = 0 (the
/// boundary) only the β block is used.
fn observed_cov(
    s: &Sums,
    x: &DMatrix<f64>,
    y: &[f64],
    groups: &[usize],
    beta: &DVector<f64>,
    gamma: f64,
    sigma2: f64,
) -> Option<DMatrix<f64>> {
    let p = s.p;
    let m = s.total - p as f64;
    let ng = s.n.len();
    // per subject: the residual sum 1'r
    let mut sr = vec![0.0; ng];
    for (r, &k) in groups.iter().enumerate() {
        sr[k] += y[r] - (x.row(r) * beta)[(0, 0)];
    }
    let (a, _, _, _) = s.weighted(gamma);
    let qf = sigma2 * m;
    let (mut h_bg, mut qf1, mut qf2) = (DVector::zeros(p), 0.0, 0.0);
    let (mut a1, mut a2) = (DMatrix::zeros(p, p), DMatrix::zeros(p, p));
    let mut logdet2 = 0.0;
    for k in 0..ng {
        let d = 1.0 + s.n[k] * gamma;
        let (c1, c2) = (1.0 / (d * d), -2.0 * s.n[k] / (d * d * d));
        h_bg -= &s.xt1[k] * (c1 * sr[k] / sigma2);
        qf1 -= c1 * sr[k] * sr[k];
        qf2 -= c2 * sr[k] * sr[k];
        let outer = &s.xt1[k] * s.xt1[k].transpose();
        a1 -= &outer * c1;
        a2 -= &outer * c2;
        logdet2 += s.n[k] * s.n[k] / (d * d);
    }
    let ai = a.clone().try_inverse()?;
    let h_gg = 0.5 * logdet2
        - 0.5 * m * (qf2 / qf - qf1 * qf1 / (qf * qf))
        - 0.5 * ((&ai * &a2).trace() - (&ai * &a1 * &ai * &a1).trace());
    let mut h = DMatrix::zeros(p + 1, p + 1);
    h.view_mut((0, 0), (p, p)).copy_from(&(-&a / sigma2));
    if gamma > 0.0 {
        for i in 0..p {
            h[(i, p)] = h_bg[i];
            h[(p, i)] = h_bg[i];
        }
        h[(p, p)] = h_gg;
    } else {
        h[(p, p)] = -1.0; // the boundary: no coupling
    }
    let inv = (-h).try_inverse()?;
    Some(inv.view((0, 0), (p, p)).into_owned())
}

/// γ maximising the profiled REML likelihood: golden section on log γ over
/// [e^-30, e^12], then the boundary γ = 0.
fn best_gamma(s: &Sums) -> f64 {
    let f = |phi: f64| s.profiled(phi.exp());
    let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (-30.0f64, 12.0f64);
    let mut c = hi - inv_phi * (hi - lo);
    let mut d = lo + inv_phi * (hi - lo);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..200 {
        if hi - lo < 1e-13 {
            break;
        }
        if fc > fd {
            hi = d;
            (d, fd) = (c, fc);
            c = hi - inv_phi * (hi - lo);
            fc = f(c);
        } else {
            lo = c;
            (c, fc) = (d, fd);
            d = lo + inv_phi * (hi - lo);
            fd = f(d);
        }
    }
    let g = (0.5 * (lo + hi)).exp();
    if s.profiled(0.0) >= s.profiled(g) {
        0.0
    } else {
        g
    }
}

/// Satterthwaite's df of coefficient `k`.
fn satterthwaite(s: &Sums, sigma2: f64, tau2: f64, k: usize) -> f64 {
    let resid = s.total - s.p as f64;
    if tau2 <= 0.0 {
        return resid;
    }
    let var = |t: [f64; 2]| -> f64 {
        let (a, _, _, _) = s.weighted(t[1] / t[0]);
        a.try_inverse().map_or(f64::NAN, |inv| inv[(k, k)] * t[0])
    };
    let theta = [sigma2, tau2];
    let h = [1e-4 * sigma2, 1e-4 * tau2];
    let shifted = |i: usize, d: f64| {
        let mut t = theta;
        t[i] += d;
        t
    };
    let grad: Vec<f64> = (0..2)
        .map(|i| (var(shifted(i, h[i])) - var(shifted(i, -h[i]))) / (2.0 * h[i]))
        .collect();
    let ll = |t: [f64; 2]| s.reml(t[0], t[1]);
    let mut hess = DMatrix::zeros(2, 2);
    for i in 0..2 {
        for j in 0..2 {
            let mut pp = theta;
            let mut pm = theta;
            let mut mp = theta;
            let mut mm = theta;
            pp[i] += h[i];
            pp[j] += h[j];
            pm[i] += h[i];
            pm[j] -= h[j];
            mp[i] -= h[i];
            mp[j] += h[j];
            mm[i] -= h[i];
            mm[j] -= h[j];
            hess[(i, j)] = (ll(pp) - ll(pm) - ll(mp) + ll(mm)) / (4.0 * h[i] * h[j]);
        }
    }
    let Some(acov) = (-hess).try_inverse() else {
        return resid;
    };
    let g = DVector::from_vec(grad);
    let denom = (g.transpose() * acov * &g)[(0, 0)];
    2.0 * var(theta).powi(2) / denom
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A balanced design: `g` subjects × 4 cells (2 × 2, treatment coded) ×
    /// `reps`, with subject intercepts and a deterministic residual.
    fn balanced(g: usize, reps: usize) -> (DMatrix<f64>, Vec<f64>, Vec<usize>) {
        let mut rows = Vec::new();
        let (mut y, mut groups) = (Vec::new(), Vec::new());
        for s in 0..g {
            for cell in 0..4 {
                let (a, b) = ((cell & 1) as f64, (cell >> 1) as f64);
                for r in 0..reps {
                    rows.extend([1.0, a, b, a * b]);
                    let noise = ((s * 31 + cell * 7 + r * 3) as f64).sin();
                    y.push(10.0 + 2.0 * a - 1.0 * b + 0.5 * a * b + (s as f64 - 3.5) * 0.8 + noise);
                    groups.push(s);
                }
            }
        }
        (DMatrix::from_row_slice(y.len(), 4, &rows), y, groups)
    }

    #[test]
    fn balanced_within_effects_have_the_stratum_df() {
        // Satterthwaite's df of a within-subject contrast in a balanced
        // random-intercept design is the within stratum's N − G − (p − 1)
        let (x, y, g) = balanced(8, 3);
        let m = fit(&x, &y, &g).unwrap();
        assert!(m.tau2 > 0.0);
        for k in 1..4 {
            assert!(
                (m.df[k] - (96.0 - 8.0 - 3.0)).abs() < 1e-3,
                "{k}: {}",
                m.df[k]
            );
        }
        // the intercept mixes the strata
        assert!(m.df[0] > 7.0 && m.df[0] < 85.0);
    }

    #[test]
    fn a_rank_deficient_design_is_refused() {
        let (mut x, y, g) = balanced(4, 2);
        for r in 0..x.nrows() {
            x[(r, 3)] = x[(r, 1)];
        }
        assert_eq!(fit(&x, &y, &g), Err(LmmError::Singular));
    }
}
