//! The F distribution: upper tail and quantile (statrs' inverse polished by
//! Newton steps on the CDF, as [`super::ttest::t_upper_quantile`] does for t).

use statrs::distribution::{Continuous, ContinuousCDF, FisherSnedecor};

/// `P(F > f)` with `d1`, `d2` degrees of freedom; NaN when undefined.
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    match FisherSnedecor::new(d1, d2) {
        Ok(d) if f.is_finite() => d.sf(f.max(0.0)),
        Ok(_) if f == f64::INFINITY => 0.0,
        _ => f64::NAN,
    }
}

/// The `q` quantile of F(`d1`, `d2`) (`P(F <= x) = q`), to rounding.
pub fn f_quantile(q: f64, d1: f64, d2: f64) -> f64 {
    let Ok(d) = FisherSnedecor::new(d1, d2) else {
        return f64::NAN;
    };
    let mut x = d.inverse_cdf(q);
    for _ in 0..6 {
        let (err, dens) = (d.cdf(x) - q, d.pdf(x));
        if !(dens > 0.0) || err == 0.0 {
            break;
        }
        let step = err / dens;
        x -= step;
        if step.abs() <= 1e-15 * x.abs() {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // scipy.stats.f.ppf(0.975, 7, 24) = 2.8738081880378883
        assert!((f_quantile(0.975, 7.0, 24.0) - 2.8738081880378883).abs() < 1e-12);
        // scipy.stats.f.sf(4.0, 1, 7) = 0.08561932856297605
        assert!((f_sf(4.0, 1.0, 7.0) - 0.08561932856297605).abs() < 1e-14);
    }
}
