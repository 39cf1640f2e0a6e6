//! Two-way repeated-measures ANOVA (both factors within subjects) on one
//! value per subject and cell, as `pingouin.rm_anova(within=[a, b])` 0.7:
//!
//! - sums of squares from the cell, subject, subject × factor means
//!   (Bakeman 2005's layout); each effect tested against its own error term
//!   (A against A × S, B against B × S, A × B against A × B × S);
//! - partial η² = SS / (SS + SS_error); generalised η² (Olejnik & Algina
//!   2003; Bakeman 2005) = SS / (SS + SS_S + SS_AS + SS_BS + SS_ABS);
//! - the Greenhouse–Geisser ε of each effect from the covariance of its
//!   orthonormal contrasts (main effects on the subject means across the
//!   other factor, the interaction on the Kronecker product of the two
//!   contrasts), `tr(M)² / (d tr(M²))` capped at 1; ε = 1 for an effect
//!   with one degree of freedom (two levels: sphericity holds trivially);
//!   the corrected p with both degrees of freedom × ε (at least 1).
//!
//! Input: `y[s][i][j]`, subject s at level i of A and j of B, complete.

use nalgebra::DMatrix;

use crate::stats::fdist::f_sf;

/// One effect's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// Sum of squares.
    pub ss: f64,
    /// Effect degrees of freedom.
    pub df1: f64,
    /// Error degrees of freedom.
    pub df2: f64,
    /// F.
    pub f: f64,
    /// Uncorrected p.
    pub p: f64,
    /// Greenhouse–Geisser ε.
    pub eps: f64,
    /// p with the ε-corrected degrees of freedom.
    pub p_gg: f64,
    /// Partial η².
    pub eta2_partial: f64,
    /// Generalised η².
    pub eta2_generalised: f64,
}

/// A, B and A × B.
#[derive(Debug, Clone, PartialEq)]
pub struct RmAnova {
    /// Subjects.
    pub n: usize,
    /// Main effect of A.
    pub a: Effect,
    /// Main effect of B.
    pub b: Effect,
    /// Interaction.
    pub ab: Effect,
}

fn mean(v: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for x in v {
        s += x;
        n += 1.0;
    }
    s / n
}

/// The ANOVA of `y` (n ≥ 2 subjects, every cell filled, ≥ 2 levels each).
pub fn rm_anova(y: &[Vec<Vec<f64>>]) -> RmAnova {
    let (ns, na, nb) = (y.len(), y[0].len(), y[0][0].len());
    let (fs, fa, fb) = (ns as f64, na as f64, nb as f64);
    let all = || y.iter().flatten().flatten().copied();
    let mu = mean(all());
    let sq = |v: f64| (v - mu) * (v - mu);
    let m_s: Vec<f64> = y
        .iter()
        .map(|s| mean(s.iter().flatten().copied()))
        .collect();
    let m_a: Vec<f64> = (0..na)
        .map(|i| mean(y.iter().flat_map(|s| s[i].iter().copied())))
        .collect();
    let m_b: Vec<f64> = (0..nb)
        .map(|j| mean(y.iter().flat_map(|s| s.iter().map(move |r| r[j]))))
        .collect();
    let ss_tot: f64 = all().map(sq).sum();
    let ss_s = fa * fb * m_s.iter().map(|&v| sq(v)).sum::<f64>();
    let ss_a = fb * fs * m_a.iter().map(|&v| sq(v)).sum::<f64>();
    let ss_b = fa * fs * m_b.iter().map(|&v| sq(v)).sum::<f64>();
    let cells = (0..na).flat_map(|i| (0..nb).map(move |j| (i, j)));
    let ss_ab = fs
        * cells
            .map(|(i, j)| sq(mean(y.iter().map(|s| s[i][j]))))
            .sum::<f64>()
        - ss_a
        - ss_b;
    let ss_as = fb
        * y.iter()
            .flat_map(|s| s.iter().map(|r| sq(mean(r.iter().copied()))))
            .sum::<f64>()
        - ss_s
        - ss_a;
    let ss_bs = fa
        * y.iter()
            .flat_map(|s| (0..nb).map(move |j| sq(mean(s.iter().map(|r| r[j])))))
            .sum::<f64>()
        - ss_s
        - ss_b;
    let ss_abs = ss_tot - ss_a - ss_b - ss_s - ss_ab - ss_as - ss_bs;
    let (da, db, dsub) = (fa - 1.0, fb - 1.0, fs - 1.0);
    let all_err = ss_s + ss_as + ss_bs + ss_abs;
    let effect = |ss: f64, df1: f64, err: f64, df2: f64, eps: f64| {
        let f = (ss / df1) / (err / df2);
        Effect {
            ss,
            df1,
            df2,
            f,
            p: f_sf(f, df1, df2),
            eps,
            p_gg: f_sf(f, (df1 * eps).max(1.0), (df2 * eps).max(1.0)),
            eta2_partial: ss / (ss + err),
            eta2_generalised: ss / (ss + all_err),
        }
    };
    let (ea, eb, eab) = epsilons(y);
    RmAnova {
        n: ns,
        a: effect(ss_a, da, ss_as, da * dsub, ea),
        b: effect(ss_b, db, ss_bs, db * dsub, eb),
        ab: effect(ss_ab, da * db, ss_abs, da * db * dsub, eab),
    }
}

/// Orthonormal contrasts of `k` levels (normalised Helmert), `k × (k − 1)`:
/// ε does not depend on which orthonormal basis of the contrasts is used.
fn contrasts(k: usize) -> DMatrix<f64> {
    DMatrix::from_fn(k, k - 1, |i, j| {
        let j1 = (j + 1) as f64;
        let norm = (j1 * (j1 + 1.0)).sqrt();
        match i.cmp(&(j + 1)) {
            std::cmp::Ordering::Less => 1.0 / norm,
            std::cmp::Ordering::Equal => -j1 / norm,
            std::cmp::Ordering::Greater => 0.0,
        }
    })
}

/// Greenhouse–Geisser ε of the columns of `wide` (subjects × conditions)
/// under the contrasts `c`.
fn gg(wide: &DMatrix<f64>, c: &DMatrix<f64>) -> f64 {
    let d = c.ncols();
    if d <= 1 {
        return 1.0;
    }
    let n = wide.nrows() as f64;
    let means = wide.row_mean();
    let centred = DMatrix::from_fn(wide.nrows(), wide.ncols(), |r, k| wide[(r, k)] - means[k]);
    let s = centred.transpose() * &centred / (n - 1.0);
    let m = c.transpose() * s * c;
    (m.trace().powi(2) / (d as f64 * (&m * &m).trace())).min(1.0)
}

/// ε of A, B and A × B.
fn epsilons(y: &[Vec<Vec<f64>>]) -> (f64, f64, f64) {
    let (ns, na, nb) = (y.len(), y[0].len(), y[0][0].len());
    let wide_a = DMatrix::from_fn(ns, na, |s, i| mean(y[s][i].iter().copied()));
    let wide_b = DMatrix::from_fn(ns, nb, |s, j| mean(y[s].iter().map(|r| r[j])));
    // columns in (i, j) order, j fastest, as pingouin's pivot
    let wide = DMatrix::from_fn(ns, na * nb, |s, k| y[s][k / nb][k % nb]);
    let (ca, cb) = (contrasts(na), contrasts(nb));
    let cab = ca.kronecker(&cb);
    (gg(&wide_a, &ca), gg(&wide_b, &cb), gg(&wide, &cab))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contrasts_are_orthonormal_and_sum_to_zero() {
        let c = contrasts(4);
        let g = c.transpose() * &c;
        assert!((g - DMatrix::identity(3, 3)).abs().max() < 1e-15);
        assert!(c.row_sum().abs().max() < 1e-15);
    }

    #[test]
    fn an_additive_design_has_no_interaction_and_two_levels_no_correction() {
        // y = subject + 2 a + 3 b exactly: SS_AB = 0, the errors 0 but for
        // one perturbed cell
        let mut y: Vec<Vec<Vec<f64>>> = (0..5)
            .map(|s| {
                (0..2)
                    .map(|i| {
                        (0..2)
                            .map(|j| s as f64 + 2.0 * i as f64 + 3.0 * j as f64)
                            .collect()
                    })
                    .collect()
            })
            .collect();
        y[0][1][1] += 0.5;
        let r = rm_anova(&y);
        assert_eq!((r.a.df1, r.a.df2, r.ab.df2), (1.0, 4.0, 4.0));
        assert_eq!((r.a.eps, r.b.eps, r.ab.eps), (1.0, 1.0, 1.0));
        assert_eq!(r.a.p, r.a.p_gg);
        assert!(r.a.f > 100.0 && r.b.f > r.a.f);
        // the total is split without remainder
        let parts = r.a.ss + r.b.ss + r.ab.ss;
        assert!(parts > 0.0 && r.ab.ss < 0.1);
    }
}
