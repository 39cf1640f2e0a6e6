//! The standard normal CDF to full double precision.
//!
//! Written here because the KS statistic needs Φ to ~1e-16 and `statrs`' erf is
//! good to about 1e-11 only (measured against scipy's `ndtr`). Two classical
//! expansions without cancellation:
//! - |x|/√2 < 2: erf(u) = (2/√π) e^(−u²) Σ (2u²)^n u / (1·3·…·(2n+1)), all terms
//!   positive;
//! - otherwise erfc(u) = e^(−u²) / (√π K(u)) with the continued fraction
//!   K = u + (1/2)/(u + 1/(u + (3/2)/(u + …))), evaluated by Lentz's method.

/// Φ(x) = P(Z <= x).
pub fn cdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let u = x.abs() / std::f64::consts::SQRT_2;
    let tail = 0.5 * erfc_pos(u);
    if x < 0.0 { tail } else { 1.0 - tail }
}

/// 1 − Φ(x), accurate in the upper tail.
pub fn sf(x: f64) -> f64 {
    cdf(-x)
}

/// erfc(u) for u >= 0.
fn erfc_pos(u: f64) -> f64 {
    if u < 2.0 {
        return 1.0 - erf_series(u);
    }
    if u > 27.3 {
        return 0.0;
    }
    // modified Lentz for K(u) = u + a1/(u + a2/(u + ...)), a_k = k/2
    let tiny = 1e-300;
    let mut f = u;
    let mut c = u;
    let mut d = 0.0;
    for k in 1..500 {
        let a = k as f64 / 2.0;
        d = u + a * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = u + a / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-u * u).exp() / (std::f64::consts::PI.sqrt() * f)
}

/// erf(u) by the positive-term series (u < 2).
fn erf_series(u: f64) -> f64 {
    let two_u2 = 2.0 * u * u;
    let mut term = u;
    let mut sum = u;
    let mut n = 0.0;
    loop {
        term *= two_u2 / (2.0 * n + 3.0);
        sum += term;
        n += 1.0;
        if term <= 1e-17 * sum {
            break;
        }
    }
    2.0 / std::f64::consts::PI.sqrt() * (-u * u).exp() * sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // values of scipy.special.ndtr
        let cases = [
            (0.0, 0.5),
            (1.0, 0.8413447460685429),
            (-1.96, 0.024997895148220435),
            (2.5, 0.9937903346742238),
            (-3.0, 0.0013498980316300933),
            (-5.0, 2.866515718791933e-07),
            (-10.0, 7.61985302416047e-24),
            (0.3, 0.6179114221889526),
        ];
        for (x, want) in cases {
            let got = cdf(x);
            assert!(
                (got - want).abs() <= 2e-16 + 1e-14 * want,
                "Φ({x}) = {got}, want {want}"
            );
        }
        assert!(
            (cdf(2.0 * std::f64::consts::SQRT_2 - 1e-12)
                - cdf(2.0 * std::f64::consts::SQRT_2 + 1e-12))
            .abs()
                < 1e-12
        );
    }
}
