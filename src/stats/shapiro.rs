//! Shapiro–Wilk W test, Royston's algorithm AS R94 (1995), n = 3..5000.
//!
//! Written here because no maintained Rust crate has it. The constants and the
//! approximations (the AS 111 normal quantile, the AS 66 normal tail, the
//! polynomial fits of Royston 1992) are those of the published algorithm, which
//! is what `scipy.stats.shapiro` runs, so W and p agree with scipy to rounding.

/// W statistic and p-value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapiroResult {
    /// W in (0, 1].
    pub w: f64,
    /// p-value.
    pub p_value: f64,
}

const C1: [f64; 6] = [0.0, 0.221157, -0.147981, -2.071190, 4.434685, -2.706056];
const C2: [f64; 6] = [0.0, 0.042981, -0.293762, -1.752461, 5.682633, -3.582633];
const C3: [f64; 4] = [0.5440, -0.39978, 0.025054, -6.714e-4];
const C4: [f64; 4] = [1.3822, -0.77857, 0.062767, -0.0020322];
const C5: [f64; 4] = [-1.5861, -0.31082, -0.083751, 0.0038915];
const C6: [f64; 3] = [-0.4803, -0.082676, 0.0030302];
const G: [f64; 2] = [-2.273, 0.459];
const SMALL: f64 = 1e-19;

/// The AS R94 polynomial: `c[0] + c[1] x + ... + c[k-1] x^(k-1)`.
fn poly(c: &[f64], x: f64) -> f64 {
    let nord = c.len();
    let mut res = c[0];
    if nord == 1 {
        return res;
    }
    let mut p = x * c[nord - 1];
    if nord == 2 {
        return res + p;
    }
    for j in (1..nord - 1).rev() {
        p = (p + c[j]) * x;
    }
    res += p;
    res
}

/// Normal quantile, algorithm AS 111 (Beasley & Springer 1977), about 7 digits —
/// the accuracy the Shapiro–Wilk coefficients were fitted with.
fn ppnd(p: f64) -> f64 {
    const A: [f64; 4] = [
        2.50662823884,
        -18.61500062529,
        41.39119773534,
        -25.44106049637,
    ];
    const B: [f64; 4] = [
        -8.47351093090,
        23.08336743743,
        -21.06224101826,
        3.13082909833,
    ];
    const C: [f64; 4] = [-2.78718931138, -2.29796479134, 4.85014127135, 2.32121276858];
    const D: [f64; 2] = [3.54388924762, 1.63706781897];
    let q = p - 0.5;
    if q.abs() <= 0.42 {
        let r = q * q;
        return q * (((A[3] * r + A[2]) * r + A[1]) * r + A[0])
            / ((((B[3] * r + B[2]) * r + B[1]) * r + B[0]) * r + 1.0);
    }
    let mut r = if q > 0.0 { 1.0 - p } else { p };
    if r <= 0.0 {
        return 0.0;
    }
    r = (-r.ln()).sqrt();
    let v = (((C[3] * r + C[2]) * r + C[1]) * r + C[0]) / ((D[1] * r + D[0]) * r + 1.0);
    if q < 0.0 { -v } else { v }
}

/// Upper normal tail, algorithm AS 66 (Hill 1973).
fn alnorm_upper(x: f64) -> f64 {
    let (mut z, mut upper) = (x, true);
    if !(z > 0.0) {
        upper = false;
        z = -z;
    }
    if !(z <= 7.0 || (upper && z <= 38.0)) {
        return if upper { 0.0 } else { 1.0 };
    }
    let y = 0.5 * z * z;
    let temp = if z <= 1.28 {
        0.5 - z
            * (0.398942280444
                - 0.399903438504 * y
                    / (y + 5.75885480458
                        - 29.8213557808
                            / (y + 2.62433121679 + 48.6959930692 / (y + 5.92885724438))))
    } else {
        0.398942280385 * (-y).exp()
            / (z - 3.8052e-8
                + 1.00000615302
                    / (z + 3.98064794e-4
                        + 1.98615381364
                            / (z - 0.151679116635
                                + 5.29330324926
                                    / (z + 4.8385912808
                                        - 15.1508972451
                                            / (z + 0.742380924027
                                                + 30.789933034 / (z + 3.99019417011))))))
    };
    if upper { temp } else { 1.0 - temp }
}

/// The AS R94 coefficients a_1..a_{n/2} of the ordered sample (n >= 3).
fn coefficients(n: usize) -> Vec<f64> {
    let nn2 = n / 2;
    let an = n as f64;
    let mut a = vec![0.0; nn2];
    if n == 3 {
        a[0] = std::f64::consts::FRAC_1_SQRT_2;
    } else {
        let an25 = an + 0.25;
        let mut summ2 = 0.0;
        for (i, ai) in a.iter_mut().enumerate() {
            let m = ppnd((i as f64 + 1.0 - 0.375) / an25);
            *ai = m;
            summ2 += m * m;
        }
        summ2 *= 2.0;
        let ssumm2 = summ2.sqrt();
        let rsn = 1.0 / an.sqrt();
        let a1 = poly(&C1, rsn) - a[0] / ssumm2;
        let (i1, fac) = if n > 5 {
            let a2 = -a[1] / ssumm2 + poly(&C2, rsn);
            let fac = ((summ2 - 2.0 * a[0] * a[0] - 2.0 * a[1] * a[1])
                / (1.0 - 2.0 * a1 * a1 - 2.0 * a2 * a2))
                .sqrt();
            a[1] = a2;
            (2, fac)
        } else {
            let fac = ((summ2 - 2.0 * a[0] * a[0]) / (1.0 - 2.0 * a1 * a1)).sqrt();
            (1, fac)
        };
        a[0] = a1;
        for ai in a.iter_mut().skip(i1) {
            *ai *= -1.0 / fac;
        }
    }
    a
}

/// W as the squared correlation of the sorted, shifted data `y` with the
/// coefficients `a`; returns (W, 1 − W).
fn w_statistic(y: &[f64], a: &[f64], range: f64) -> (f64, f64) {
    let n = y.len();
    let an = n as f64;
    let coef = |i: usize, j: usize| -> f64 {
        if i == j {
            0.0
        } else if i < j {
            -a[i.min(j)]
        } else {
            a[i.min(j)]
        }
    };
    let mut sx = y[0] / range;
    let mut sa = -a[0];
    let mut j = n - 2;
    for i in 1..n {
        sx += y[i] / range;
        if i != j {
            sa += coef(i, j);
        }
        j = j.wrapping_sub(1);
    }
    sa /= an;
    sx /= an;
    let (mut ssa, mut ssx, mut sax) = (0.0, 0.0, 0.0);
    let mut j = n - 1;
    for i in 0..n {
        let asa = if i != j { coef(i, j) - sa } else { -sa };
        let xsx = y[i] / range - sx;
        ssa += asa * asa;
        ssx += xsx * xsx;
        sax += asa * xsx;
        j = j.wrapping_sub(1);
    }
    let ssassx = (ssa * ssx).sqrt();
    let w1 = (ssassx - sax) * (ssassx + sax) / (ssa * ssx);
    (1.0 - w1, w1)
}

/// The p-value of W for sample size n (exact for n = 3, Royston's
/// approximations otherwise), given `w1` = 1 − W as computed.
fn w_p_value(n: usize, w: f64, w1: f64) -> ShapiroResult {
    let an = n as f64;
    if n == 3 {
        if w < 0.75 {
            return ShapiroResult {
                w: 0.75,
                p_value: 0.0,
            };
        }
        let pw = 1.0 - 6.0 / std::f64::consts::PI * w.sqrt().acos();
        return ShapiroResult { w, p_value: pw };
    }
    let mut yy = w1.ln();
    let xx = an.ln();
    let (m, s) = if n <= 11 {
        let gamma = poly(&G, an);
        if yy >= gamma {
            return ShapiroResult { w, p_value: SMALL };
        }
        yy = -(gamma - yy).ln();
        (poly(&C3, an), poly(&C4, an).exp())
    } else {
        (poly(&C5, xx), poly(&C6, xx).exp())
    };
    ShapiroResult {
        w,
        p_value: alnorm_upper((yy - m) / s),
    }
}

/// Shapiro–Wilk test. NaN for n < 3 or zero range; n > 5000 is computed but
/// outside the range the p-value approximation was fitted on.
pub fn shapiro(x: &[f64]) -> ShapiroResult {
    let n = x.len();
    let nan = ShapiroResult {
        w: f64::NAN,
        p_value: f64::NAN,
    };
    if n < 3 || x.iter().any(|v| !v.is_finite()) {
        return nan;
    }
    let mut y: Vec<f64> = x.to_vec();
    y.sort_by(f64::total_cmp);
    // shift by a central value: W is shift invariant, the arithmetic is better
    let shift = x[n / 2];
    for v in y.iter_mut() {
        *v -= shift;
    }
    let a = coefficients(n);
    let range = y[n - 1] - y[0];
    if range < SMALL {
        return nan;
    }
    let (w, w1) = w_statistic(&y, &a, range);
    w_p_value(n, w, w1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn n3_is_exact() {
        // equally spaced: W = 1, p = 1
        let r = shapiro(&[1.0, 2.0, 3.0]);
        assert!((r.w - 1.0).abs() < 1e-12, "{r:?}");
        assert!((r.p_value - 1.0).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn degenerate_inputs_are_nan() {
        assert!(shapiro(&[1.0, 2.0]).w.is_nan());
        assert!(shapiro(&[2.0, 2.0, 2.0, 2.0]).p_value.is_nan());
    }

    #[test]
    fn quantile_and_tail_are_consistent() {
        for p in [0.01, 0.2, 0.5, 0.7, 0.99] {
            let z = ppnd(p);
            assert!((1.0 - alnorm_upper(z) - p).abs() < 1e-6, "p={p}");
        }
    }
}
