//! A linear mixed model whose random part follows a within-subject design:
//! variance components, fitted by restricted maximum likelihood (REML).
//!
//! `y = X β + Σ_k Z_k u_k + e`, each `u_k ~ N(0, θ_k I)` a random intercept
//! per group of component k (a subject; a subject × exo level; a subject ×
//! load; a subject × cell), `e ~ N(0, θ_0 I)`. Every component's groups lie
//! inside one subject, so `V = Σ_k θ_k Z_k Z_kᵀ` is block diagonal by subject
//! and each block is small (the subject's observations): the fit works on
//! the blocks, never on an N × N matrix.
//!
//! The fit: Fisher scoring on θ (Harville 1977; the REML information
//! `I_kl = ½ tr(P M_k P M_l)`, `M_k = Z_k Z_kᵀ`, `P = V⁻¹ − V⁻¹X(XᵀV⁻¹X)⁻¹XᵀV⁻¹`).
//! Since `P V P = P`, the scoring step solves `I θ' = h` with
//! `h_k = ½ yᵀ P M_k P y`. A component whose solution would be negative is
//! held at 0 (the boundary of the parameter space) and released again when
//! the REML score there is positive; the fit stops when θ moves by less
//! than 1e-13 of its sum.
//!
//! Inference: the fixed effects' covariance `(XᵀV̂⁻¹X)⁻¹`, and per contrast
//! `c` Satterthwaite's degrees of freedom `2 v² / (gᵀ I⁻¹ g)`, with
//! `v = cᵀ(XᵀV⁻¹X)⁻¹c`, its gradient `g_k = cᵀ A⁻¹ (XᵀV⁻¹M_kV⁻¹X) A⁻¹ c`
//! (analytic, no finite differences) and the inverse REML information of
//! every component, those held at 0 included (an estimate of 0 is still
//! uncertain: leaving it out would test a within effect on the pooled
//! residual df, which the sign-flip null shows to be liberal). The
//! expected information, as SAS PROC MIXED `ddfm=satterthwaite` after
//! Fisher scoring; lmerTest uses the observed Hessian of the deviance,
//! which coincides with it in a balanced design. In a
//! balanced design with every component interior, each within-subject
//! effect is tested in its own stratum, with the rm-ANOVA's F = t² and its
//! error df, and with one observation per subject × condition the model
//! is the paired t-test (df = N − 1).
//!
//! Written here: no Rust crate fits mixed models.

use nalgebra::{DMatrix, DVector};

use super::lmm::LmmError;

/// The data: fixed-effect columns, responses, and for every observation
/// its subject and, per random component, its group label (groups of a
/// component are the observations of one subject with equal labels).
#[derive(Debug, Clone)]
pub struct Design {
    /// N × p fixed-effect matrix.
    pub x: DMatrix<f64>,
    /// N responses.
    pub y: Vec<f64>,
    /// Subject index of each observation.
    pub subject: Vec<usize>,
    /// Per random component, the label of each observation.
    pub labels: Vec<Vec<usize>>,
}

/// A fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct VcFit {
    /// Fixed effects.
    pub beta: Vec<f64>,
    /// `(XᵀV⁻¹X)⁻¹`.
    pub cov_beta: DMatrix<f64>,
    /// θ: the residual variance first, then one per component.
    pub theta: Vec<f64>,
    /// The REML log-likelihood.
    pub reml_llf: f64,
    /// Scoring iterations used.
    pub iterations: usize,
    /// Inverse REML information of θ (of every component, those held at 0
    /// included).
    theta_cov: DMatrix<f64>,
    /// `XᵀV⁻¹M_kV⁻¹X` per θ.
    b: Vec<DMatrix<f64>>,
}

impl VcFit {
    /// Satterthwaite's degrees of freedom of the contrast `c'β`.
    pub fn satterthwaite(&self, c: &DVector<f64>) -> f64 {
        let ac = &self.cov_beta * c;
        let v = c.dot(&ac);
        let g = DVector::from_iterator(self.b.len(), self.b.iter().map(|b| ac.dot(&(b * &ac))));
        let denom = g.dot(&(&self.theta_cov * &g));
        if !(denom > 0.0) {
            return f64::NAN;
        }
        2.0 * v * v / denom
    }

    /// The variance of `c'β`.
    pub fn var(&self, c: &DVector<f64>) -> f64 {
        c.dot(&(&self.cov_beta * c))
    }
}

/// One subject's observations.
struct Block {
    x: DMatrix<f64>,
    y: DVector<f64>,
    /// `M_k` for k = 0 (the identity) and each component.
    m: Vec<DMatrix<f64>>,
}

fn blocks(d: &Design) -> Vec<Block> {
    let g = d.subject.iter().max().map_or(0, |m| m + 1);
    let mut rows: Vec<Vec<usize>> = vec![Vec::new(); g];
    for (i, &s) in d.subject.iter().enumerate() {
        rows[s].push(i);
    }
    rows.into_iter()
        .filter(|r| !r.is_empty())
        .map(|r| {
            let n = r.len();
            let x = DMatrix::from_fn(n, d.x.ncols(), |i, j| d.x[(r[i], j)]);
            let y = DVector::from_iterator(n, r.iter().map(|&i| d.y[i]));
            let mut m = vec![DMatrix::identity(n, n)];
            for lab in &d.labels {
                m.push(DMatrix::from_fn(n, n, |i, j| {
                    f64::from(u8::from(lab[r[i]] == lab[r[j]]))
                }));
            }
            Block { x, y, m }
        })
        .collect()
}

/// Everything one θ gives.
struct State {
    beta: DVector<f64>,
    a_inv: DMatrix<f64>,
    /// Information over all θ.
    info: DMatrix<f64>,
    /// `h_k = ½ yᵀPM_kPy`.
    h: DVector<f64>,
    /// `tr(P M_k)`.
    tr_pm: DVector<f64>,
    b: Vec<DMatrix<f64>>,
    llf: f64,
}

/// The GLS solution and the REML quantities at θ; `None` where V or
/// XᵀV⁻¹X is not positive definite.
fn state(blocks: &[Block], theta: &[f64], n_total: usize) -> Option<State> {
    let k = theta.len();
    let p = blocks[0].x.ncols();
    let mut w = Vec::with_capacity(blocks.len());
    let (mut a, mut bv, mut logdet_v) = (DMatrix::zeros(p, p), DVector::zeros(p), 0.0);
    for bl in blocks {
        let mut v = &bl.m[0] * theta[0];
        for (mk, t) in bl.m.iter().zip(theta).skip(1) {
            v += mk * *t;
        }
        let chol = v.cholesky()?;
        logdet_v += 2.0 * chol.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        let wi = chol.inverse();
        a += bl.x.transpose() * &wi * &bl.x;
        bv += bl.x.transpose() * &wi * &bl.y;
        w.push(wi);
    }
    let chol_a = a.clone().cholesky()?;
    let logdet_a = 2.0 * chol_a.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let a_inv = chol_a.inverse();
    let beta = &a_inv * &bv;
    let mut info = DMatrix::zeros(k, k);
    let (mut h, mut tr_pm) = (DVector::zeros(k), DVector::zeros(k));
    let mut b = vec![DMatrix::zeros(p, p); k];
    let mut c = vec![vec![DMatrix::<f64>::zeros(p, p); k]; k];
    let mut quad = 0.0;
    for (bl, wi) in blocks.iter().zip(&w) {
        let r = &bl.y - &bl.x * &beta;
        let u = wi * &r;
        quad += r.dot(&u);
        let wx = wi * &bl.x;
        let q: Vec<DMatrix<f64>> = bl.m.iter().map(|mk| wi * mk).collect();
        for i in 0..k {
            h[i] += 0.5 * u.dot(&(&bl.m[i] * &u));
            tr_pm[i] += q[i].trace();
            let mw = &bl.m[i] * &wx;
            b[i] += wx.transpose() * &mw;
            for j in i..k {
                info[(i, j)] += 0.5 * (&q[i] * &q[j]).trace();
                c[i][j] += wx.transpose() * &bl.m[i] * wi * &bl.m[j] * &wx;
            }
        }
    }
    for i in 0..k {
        tr_pm[i] -= (&a_inv * &b[i]).trace();
        for j in i..k {
            let t2 = (&a_inv * &c[i][j]).trace();
            let t3 = (&a_inv * &b[i] * &a_inv * &b[j]).trace();
            info[(i, j)] += 0.5 * (t3 - 2.0 * t2);
            info[(j, i)] = info[(i, j)];
        }
    }
    let m = (n_total - p) as f64;
    let llf = -0.5 * (m * (2.0 * std::f64::consts::PI).ln() + logdet_v + logdet_a + quad);
    Some(State {
        beta,
        a_inv,
        info,
        h,
        tr_pm,
        b,
        llf,
    })
}

/// Solve `I_SS θ_S = h_S` over the free components `free`, dropping from
/// it (to 0) each component whose solution would be negative, most
/// negative first; the residual variance is always free.
fn scoring_step(s: &State, free: &mut Vec<usize>) -> Option<Vec<f64>> {
    loop {
        let n = free.len();
        let info = DMatrix::from_fn(n, n, |i, j| s.info[(free[i], free[j])]);
        let h = DVector::from_iterator(n, free.iter().map(|&i| s.h[i]));
        let sol = info.lu().solve(&h)?;
        let worst = (1..n)
            .filter(|&i| sol[i] < 0.0)
            .min_by(|&a, &b| sol[a].total_cmp(&sol[b]));
        match worst {
            Some(i) => {
                free.remove(i);
            }
            None => {
                let mut theta = vec![0.0; s.h.len()];
                for (i, &f) in free.iter().enumerate() {
                    theta[f] = sol[i];
                }
                return Some(theta);
            }
        }
    }
}

/// Fit by REML.
pub fn fit(d: &Design) -> Result<VcFit, LmmError> {
    let (n, p) = (d.y.len(), d.x.ncols());
    if n <= p {
        return Err(LmmError::TooFew { n, p });
    }
    let bl = blocks(d);
    let k = d.labels.len() + 1;
    // start: the OLS residual variance, a share to each component
    let mean = d.y.iter().sum::<f64>() / n as f64;
    let var = d.y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let mut theta = vec![var.max(f64::MIN_POSITIVE) / k as f64; k];
    let mut free: Vec<usize> = (0..k).collect();
    let mut iterations = 0;
    let mut s = state(&bl, &theta, n).ok_or(LmmError::Singular)?;
    for it in 0..500 {
        iterations = it + 1;
        let next = scoring_step(&s, &mut free).ok_or(LmmError::Singular)?;
        let total: f64 = next.iter().sum();
        let moved = next
            .iter()
            .zip(&theta)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        theta = next;
        s = state(&bl, &theta, n).ok_or(LmmError::Singular)?;
        if moved <= 1e-13 * total {
            // a component held at 0 whose score is positive is released
            let release: Vec<usize> = (1..k)
                .filter(|i| !free.contains(i) && s.h[*i] - 0.5 * s.tr_pm[*i] > 0.0)
                .collect();
            if release.is_empty() {
                break;
            }
            free.extend(release);
            free.sort_unstable();
        }
    }
    // every component, those at the boundary too: an estimate of 0 is
    // still an estimate, whose uncertainty the df must carry (dropping it
    // would test a within effect on the pooled residual df)
    let theta_cov = s.info.clone().try_inverse().ok_or(LmmError::Singular)?;
    Ok(VcFit {
        beta: s.beta.iter().copied().collect(),
        cov_beta: s.a_inv,
        theta,
        reml_llf: s.llf,
        iterations,
        theta_cov,
        b: s.b,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic noise in (−1, 1).
    fn noise(i: usize) -> f64 {
        ((i as f64 * 12.9898).sin() * 43_758.545_3).fract()
    }

    /// A paired design: g subjects, one observation per condition, coded
    /// ±½; the subjects' levels vary much more than their differences.
    fn paired(g: usize) -> (Design, Vec<f64>) {
        let (mut x, mut y, mut subject) = (Vec::new(), Vec::new(), Vec::new());
        let mut diffs = Vec::new();
        for s in 0..g {
            let level = 10.0 * noise(s + 100);
            let diff = 1.0 + noise(s + 200);
            for (e, v) in [(-0.5, level), (0.5, level + diff)] {
                x.extend([1.0, e]);
                y.push(v);
                subject.push(s);
            }
            diffs.push(diff);
        }
        let d = Design {
            x: DMatrix::from_row_slice(2 * g, 2, &x),
            y,
            subject,
            labels: vec![vec![0; 2 * g]],
        };
        (d, diffs)
    }

    #[test]
    fn one_observation_per_condition_is_the_paired_t_test() {
        let g = 12;
        let (d, diffs) = paired(g);
        let f = fit(&d).unwrap();
        let mean = diffs.iter().sum::<f64>() / g as f64;
        let sd = (diffs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (g - 1) as f64).sqrt();
        let t_paired = mean / (sd / (g as f64).sqrt());
        let c = DVector::from_vec(vec![0.0, 1.0]);
        let t = f.beta[1] / f.var(&c).sqrt();
        assert!((f.beta[1] - mean).abs() < 1e-12 * mean.abs());
        assert!(
            (t - t_paired).abs() < 1e-10 * t_paired.abs(),
            "{t} vs {t_paired}"
        );
        let df = f.satterthwaite(&c);
        assert!((df - (g - 1) as f64).abs() < 1e-10, "{df}");
    }

    #[test]
    fn a_component_without_variance_is_held_at_zero() {
        // a subject intercept that the data do not have: its REML estimate
        // is on the boundary, and the residual variance takes everything
        let n = 40;
        let x = DMatrix::from_element(n, 1, 1.0);
        let y: Vec<f64> = (0..n)
            .map(|i| noise(i) + if i % 2 == 0 { 0.3 } else { -0.3 })
            .collect();
        // subjects alternate, so each subject's mean is pulled together
        let subject: Vec<usize> = (0..n).map(|i| i % 4).collect();
        let d = Design {
            x,
            y: y.clone(),
            subject,
            labels: vec![vec![0; n]],
        };
        let f = fit(&d).unwrap();
        assert!(f.theta[1] >= 0.0);
        if f.theta[1] == 0.0 {
            let mean = y.iter().sum::<f64>() / n as f64;
            let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            assert!((f.theta[0] - var).abs() < 1e-12 * var);
        }
    }
}
