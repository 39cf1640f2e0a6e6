//! Co-contraction of two muscles from their %MVC envelopes, over a window
//! of samples (a cycle or the whole trial):
//!
//! - Winter's co-contraction index (Winter 2009, *Biomechanics and Motor
//!   Control of Human Movement*, 4th ed., §10.4; Falconer & Winter 1985):
//!   `CCI = 2 Σ min(a, b) / Σ (a + b) × 100 %`, the common area of the two
//!   envelopes over their total (100 % when they are equal, 0 when one is
//!   silent); its per-sample form `200 min(a, b) / (a + b)` is its curve;
//! - Rudolph's index (Rudolph, Axe & Snyder-Mackler 2000, Knee Surg Sports
//!   Traumatol Arthrosc 8:262): per sample `(lower / higher) × (lower +
//!   higher)`, in %MVC, 0 where both are 0; its window value is the mean
//!   over the samples, its curve the per-sample value.
//!
//! Samples where either envelope is NaN (a muscle without MVC) are left
//! out; a window with none left gives NaN.

/// Winter's index of one sample pair, `200 min(a, b) / (a + b)` % (its
/// per-sample form, the curve; NaN where both are 0).
pub fn winter(a: f64, b: f64) -> f64 {
    if a + b > 0.0 {
        200.0 * a.min(b) / (a + b)
    } else {
        f64::NAN
    }
}

/// Rudolph's index of one sample pair.
pub fn rudolph(a: f64, b: f64) -> f64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    if hi <= 0.0 { 0.0 } else { lo / hi * (lo + hi) }
}

/// Winter's CCI (%) and the mean Rudolph index (%MVC) of `a` and `b`.
pub fn indices(a: &[f64], b: &[f64]) -> (f64, f64) {
    let (mut common, mut total, mut rud, mut n) = (0.0, 0.0, 0.0, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        if x.is_nan() || y.is_nan() {
            continue;
        }
        common += x.min(y);
        total += x + y;
        rud += rudolph(x, y);
        n += 1;
    }
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let winter = if total > 0.0 {
        200.0 * common / total
    } else {
        f64::NAN
    };
    (winter, rud / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_envelopes_cocontract_fully_and_a_silent_one_not_at_all() {
        let a = [10.0, 20.0, 30.0];
        let (w, r) = indices(&a, &a);
        assert_eq!(w, 100.0);
        assert_eq!(r, 40.0); // mean of 2a
        let (w, r) = indices(&a, &[0.0; 3]);
        assert_eq!((w, r), (0.0, 0.0));
        // by hand: min 5, 10; total 15 + 30 = 45: 2 × 15 / 45
        let (w, r) = indices(&[5.0, 20.0], &[10.0, 10.0]);
        assert!((w - 200.0 * 15.0 / 45.0).abs() < 1e-12);
        assert!((r - (0.5 * 15.0 + 0.5 * 30.0) / 2.0).abs() < 1e-12);
        assert!(indices(&[f64::NAN], &[1.0]).0.is_nan());
        assert_eq!(
            (winter(5.0, 10.0), winter(3.0, 3.0)),
            (200.0 * 5.0 / 15.0, 100.0)
        );
        assert!(winter(0.0, 0.0).is_nan());
    }
}
