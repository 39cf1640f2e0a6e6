//! One-sample Kolmogorov–Smirnov test against the standard normal, with the exact
//! two-sided p-value for every n.
//!
//! Written here because `statrs` (0.19) returns NaN for 144 <= n < 170 and fails
//! for n >= 170 or any tie. The distribution of D_n follows Simard & L'Ecuyer
//! (2011) region by region, as `scipy.stats.kstwo` does, so the p-values equal
//! `scipy.stats.kstest(z, 'norm', method='exact')`:
//! - Ruben–Gambino closed forms for n·d <= 1 and n·d >= n - 1;
//! - twice the one-sided Smirnov tail (Birnbaum–Tingey sum, exact) for d >= 0.5
//!   and in the far tail;
//! - the Durbin matrix (Marsaglia, Tsang & Wang 2003) elsewhere, exact up to
//!   rounding;
//! - the Pelz–Good asymptotic series only where scipy uses it (n > 140 in the
//!   body of the distribution).

use statrs::function::gamma::ln_gamma;

/// KS statistic and p-value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KsResult {
    /// D = max(D+, D-).
    pub statistic: f64,
    /// Two-sided p-value.
    pub p_value: f64,
}

/// Standard normal CDF (full precision, see [`super::normal`]).
pub fn norm_cdf(x: f64) -> f64 {
    super::normal::cdf(x)
}

/// The two-sided KS statistic of a sample against a continuous CDF:
/// `max_i max(i/n - F(x_(i)), F(x_(i)) - (i-1)/n)`.
pub fn ks_statistic(x: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
    let mut s: Vec<f64> = x.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len() as f64;
    let mut d: f64 = 0.0;
    for (i, &v) in s.iter().enumerate() {
        let f = cdf(v);
        let plus = (i as f64 + 1.0) / n - f;
        let minus = f - i as f64 / n;
        d = d.max(plus).max(minus);
    }
    d
}

/// The KS statistic of z-scored data (mean and sample SD, ddof = 1) against the
/// standard normal; `None` for fewer than `min_n` values or zero variance. Shared
/// by the exact KS test and the Lilliefors test, which differ only in the p-value.
pub fn normal_statistic(x: &[f64], min_n: usize) -> Option<f64> {
    let sd = super::describe::sd(x);
    if x.len() < min_n.max(2) || !(sd > 0.0) {
        return None;
    }
    Some(ks_statistic(&super::describe::zscore(x), norm_cdf))
}

/// KS normality test on z-scored data (mean and sample SD with ddof = 1), exact
/// two-sided p-value. NaN for n < 2 or zero variance.
pub fn ks_normal_exact(x: &[f64]) -> KsResult {
    match normal_statistic(x, 2) {
        Some(d) => KsResult {
            statistic: d,
            p_value: kolmogorov_sf(x.len(), d),
        },
        None => KsResult {
            statistic: f64::NAN,
            p_value: f64::NAN,
        },
    }
}

fn clip01(p: f64) -> f64 {
    p.clamp(0.0, 1.0)
}

/// P(D_n >= d) for the two-sided one-sample statistic (as `scipy.stats.kstwo.sf`).
pub fn kolmogorov_sf(n: usize, d: f64) -> f64 {
    kolmogorov(n, d, false)
}

/// P(D_n <= d) (as `scipy.stats.kstwo.cdf`).
pub fn kolmogorov_cdf(n: usize, d: f64) -> f64 {
    kolmogorov(n, d, true)
}

fn select(cdf_p: f64, sf_p: f64, cdf: bool) -> f64 {
    clip01(if cdf { cdf_p } else { sf_p })
}

fn kolmogorov(n: usize, x: f64, cdf: bool) -> f64 {
    if n == 0 || x.is_nan() {
        return f64::NAN;
    }
    if x >= 1.0 {
        return select(1.0, 0.0, cdf);
    }
    if x <= 0.0 {
        return select(0.0, 1.0, cdf);
    }
    let nf = n as f64;
    let t = nf * x;
    if t <= 1.0 {
        if t <= 0.5 {
            return select(0.0, 1.0, cdf);
        }
        let prob = if n <= 140 {
            (1..=n)
                .map(|i| i as f64 * (1.0 / nf) * (2.0 * t - 1.0))
                .product::<f64>()
        } else {
            (ln_gamma(nf + 1.0) - nf * nf.ln() + nf * (2.0 * t - 1.0).ln()).exp()
        };
        return select(prob, 1.0 - prob, cdf);
    }
    if t >= nf - 1.0 {
        let prob = 2.0 * (1.0 - x).powf(nf);
        return select(1.0 - prob, prob, cdf);
    }
    if x >= 0.5 {
        let prob = 2.0 * smirnov_sf(n, x);
        return select(1.0 - prob, prob, cdf);
    }
    let nxsq = t * x;
    if n <= 140 {
        if nxsq <= 4.0 {
            let prob = durbin_cdf(n, x);
            return select(prob, 1.0 - prob, cdf);
        }
        let prob = 2.0 * smirnov_sf(n, x);
        return select(1.0 - prob, prob, cdf);
    }
    if !cdf {
        if nxsq >= 370.0 {
            return 0.0;
        }
        if nxsq >= 2.2 {
            return clip01(2.0 * smirnov_sf(n, x));
        }
    }
    let cdf_p = if nxsq >= 18.0 {
        1.0
    } else if n <= 100_000 && nf * x.powf(1.5) <= 1.4 {
        durbin_cdf(n, x)
    } else {
        pelz_good_cdf(n, x)
    };
    select(cdf_p, 1.0 - cdf_p, cdf)
}

/// One-sided Smirnov tail P(D+_n >= d), Birnbaum & Tingey (1951):
/// `d * sum_{j=0}^{floor(n(1-d))} C(n,j) (d + j/n)^(j-1) (1 - d - j/n)^(n-j)`,
/// all terms positive, summed in log space.
pub fn smirnov_sf(n: usize, d: f64) -> f64 {
    if d <= 0.0 {
        return 1.0;
    }
    if d >= 1.0 {
        return 0.0;
    }
    let nf = n as f64;
    let jmax = (nf * (1.0 - d)).floor() as usize;
    let ln_n_fact = ln_gamma(nf + 1.0);
    let mut sum = 0.0;
    for j in 0..=jmax.min(n) {
        let jf = j as f64;
        let a = d + jf / nf;
        let b = 1.0 - d - jf / nf;
        if b <= 0.0 && j < n {
            continue;
        }
        let ln_c = ln_n_fact - ln_gamma(jf + 1.0) - ln_gamma(nf - jf + 1.0);
        let ln_term = ln_c + (jf - 1.0) * a.ln() + if j < n { (nf - jf) * b.ln() } else { 0.0 };
        sum += ln_term.exp();
    }
    clip01(d * sum)
}

/// Row-major square matrix product.
fn matmul(a: &[f64], b: &[f64], m: usize) -> Vec<f64> {
    let mut c = vec![0.0; m * m];
    for i in 0..m {
        for k in 0..m {
            let aik = a[i * m + k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..m {
                c[i * m + j] += aik * b[k * m + j];
            }
        }
    }
    c
}

/// Keep a matrix in range: scale by a power of two, returning the exponent.
fn renormalise(a: &mut [f64]) -> i64 {
    let max = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if max > 1e100 || (max < 1e-100 && max > 0.0) {
        let e = max.log2().floor() as i64;
        let s = (-e as f64).exp2();
        for v in a.iter_mut() {
            *v *= s;
        }
        e
    } else {
        0
    }
}

/// P(D_n < d) by the Durbin matrix method in the form of Marsaglia, Tsang & Wang
/// (2003): with k = floor(n d) + 1, m = 2k - 1, h = k - n d, the k-th diagonal
/// element of H^n times n!/n^n.
pub fn durbin_cdf(n: usize, d: f64) -> f64 {
    let nf = n as f64;
    let nd = nf * d;
    let k = nd.floor() as usize + 1;
    let m = 2 * k - 1;
    let h = k as f64 - nd;
    let mut hm = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            if i + 1 >= j {
                hm[i * m + j] = 1.0;
            }
        }
    }
    for i in 0..m {
        hm[i * m] -= h.powi(i as i32 + 1);
        hm[(m - 1) * m + i] -= h.powi((m - i) as i32);
    }
    if 2.0 * h - 1.0 > 0.0 {
        hm[(m - 1) * m] += (2.0 * h - 1.0).powi(m as i32);
    }
    for i in 0..m {
        for j in 0..m {
            if i + 1 > j {
                let g = i + 1 - j;
                let mut f = 1.0;
                for q in 1..=g {
                    f *= q as f64;
                }
                hm[i * m + j] /= f;
            }
        }
    }
    // H^n by binary powering, tracking a power-of-two exponent
    let mut result: Option<(Vec<f64>, i64)> = None;
    let mut base = (hm, 0i64);
    let mut e = n;
    while e > 0 {
        if e & 1 == 1 {
            result = Some(match result {
                None => base.clone(),
                Some((r, re)) => {
                    let mut p = matmul(&r, &base.0, m);
                    let s = renormalise(&mut p);
                    (p, re + base.1 + s)
                }
            });
        }
        e >>= 1;
        if e > 0 {
            let mut sq = matmul(&base.0, &base.0, m);
            let s = renormalise(&mut sq);
            base = (sq, 2 * base.1 + s);
        }
    }
    let (q, mut exp2) = result.expect("n >= 1");
    let mut s = q[(k - 1) * m + (k - 1)];
    for i in 1..=n {
        s *= i as f64 / nf;
        if s < 1e-120 {
            s *= 2f64.powi(400);
            exp2 -= 400;
        }
    }
    clip01(s * (exp2 as f64).exp2())
}

/// The Pelz–Good (1976) asymptotic series for P(D_n <= d), used only where scipy
/// uses it (n > 140, away from both tails).
pub fn pelz_good_cdf(n: usize, x: f64) -> f64 {
    use std::f64::consts::PI;
    let nf = n as f64;
    let z = nf.sqrt() * x;
    let (z2, z3, z4, z6) = (z * z, z * z * z, z.powi(4), z.powi(6));
    let pi2 = PI * PI;
    let pi4 = pi2 * pi2;
    let pi6 = pi4 * pi2;
    let qlog = -pi2 / 8.0 / z2;
    if qlog < f64::MIN_POSITIVE.ln() {
        return 0.0;
    }
    let q = qlog.exp();
    let k1a = -z2;
    let k1b = pi2 / 4.0;
    let k2a = 6.0 * z6 + 2.0 * z4;
    let k2b = (2.0 * z4 - 5.0 * z2) * pi2 / 4.0;
    let k2c = pi4 * (1.0 - 2.0 * z2) / 16.0;
    let k3d = pi6 * (5.0 - 30.0 * z2) / 64.0;
    let k3c = pi4 * (-60.0 * z2 + 212.0 * z4) / 16.0;
    let k3b = pi2 * (135.0 * z4 - 96.0 * z6) / 4.0;
    let k3a = -30.0 * z6 - 90.0 * z.powi(8);
    let mut kk = [0.0f64; 4];
    let maxk = (16.0 * z / PI).ceil() as i64;
    // Horner over the odd integers m = 2k - 1 of sum c_m q^(m^2)
    for k in (1..=maxk).rev() {
        let m = (2 * k - 1) as f64;
        let (m2, m4, m6) = (m * m, m.powi(4), m.powi(6));
        let qp = q.powf(8.0 * k as f64);
        let coeffs = [
            1.0,
            k1a + k1b * m2,
            k2a + k2b * m2 + k2c * m4,
            k3a + k3b * m2 + k3c * m4 + k3d * m6,
        ];
        for i in 0..4 {
            kk[i] = kk[i] * qp + coeffs[i];
        }
    }
    let sqrt2pi = (2.0 * PI).sqrt();
    let div = [z, 6.0 * z4, 72.0 * z.powi(7), 6480.0 * z.powi(10)];
    for i in 0..4 {
        kk[i] = kk[i] * q * sqrt2pi / div[i];
    }
    // the sums over all integers k of K2 and K3
    let q = (-pi2 / 2.0 / z2).exp();
    let sqrt3z = 3f64.sqrt() * z;
    let mut k2extra = 0.0;
    let mut k3extra = 0.0;
    for k in (1..=maxk).rev() {
        let kf = k as f64;
        let ksq = kf * kf;
        let qpow = q.powf(ksq);
        k2extra += ksq * qpow;
        let kpi = PI * kf;
        k3extra += (sqrt3z + kpi) * (sqrt3z - kpi) * ksq * qpow;
    }
    kk[2] += k2extra * pi2 * sqrt2pi / (-36.0 * z3);
    kk[3] += k3extra * pi2 * sqrt2pi / (216.0 * z6);
    let mut total = 0.0;
    for (i, v) in kk.iter().enumerate() {
        total += v / nf.powf(i as f64 / 2.0);
    }
    clip01(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms() {
        // n = 1: D = max(F, 1 - F) >= 1/2, P(D >= d) = 2(1 - d)
        assert!((kolmogorov_sf(1, 0.7) - 0.6).abs() < 1e-15);
        // Ruben-Gambino lower tail: P(D_n <= d) = n!/n^n (2nd - 1)^n for nd <= 1
        let n = 5;
        let d = 0.15;
        let want =
            (1..=n).product::<usize>() as f64 / 5f64.powi(5) * (2.0 * 5.0 * d - 1.0f64).powi(5);
        assert!((kolmogorov_cdf(n, d) - want).abs() < 1e-15);
        assert_eq!(kolmogorov_sf(10, 0.0), 1.0);
        assert_eq!(kolmogorov_sf(10, 1.0), 0.0);
    }

    #[test]
    fn durbin_equals_smirnov_where_they_meet() {
        // for d >= 0.5 the two-sided tail is exactly twice the one-sided tail
        for n in [3, 7, 20] {
            for d in [0.5, 0.6, 0.8] {
                let a = 1.0 - durbin_cdf(n, d);
                let b = 2.0 * smirnov_sf(n, d);
                assert!((a - b).abs() < 1e-12, "n={n} d={d}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn large_n_is_finite_and_monotone() {
        let mut last = 1.0;
        for i in 1..60 {
            let d = i as f64 * 0.002;
            let p = kolmogorov_sf(1000, d);
            assert!(p.is_finite() && p <= last + 1e-12, "d={d} p={p}");
            last = p;
        }
    }
}
