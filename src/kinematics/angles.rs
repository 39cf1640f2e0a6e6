//! Sagittal angles.
//!
//! - Inclination of a segment a -> b from the vertical: θ = atan2(Δx, Δy) in the
//!   sagittal plane (x anterior, y up), positive when b is anterior of a — forward
//!   lean, i.e. flexion for a trunk segment pointing up. Unwrapped in time.
//! - A joint angle is the inclination of its segment minus that of
//!   `relative_to`, optionally sign-flipped so that flexion is positive, and
//!   zeroed on the mean over the standing phase. Outputs are degrees.
//! - Absolute segment angles for the dynamics are measured from the horizontal,
//!   counter-clockwise with the subject facing +x: q = atan2(Δy, Δx) (radians,
//!   unwrapped); an upright segment has q = 90°, and flexion lowers q.

use super::plane::Planar;

/// Remove 2π jumps from a sequence of angles.
pub fn unwrap(a: &mut [f64]) {
    let tau = 2.0 * std::f64::consts::PI;
    let mut offset = 0.0;
    for i in 1..a.len() {
        let raw = a[i] + offset;
        let d = raw - a[i - 1];
        if d > std::f64::consts::PI {
            offset -= tau * ((d + std::f64::consts::PI) / tau).floor();
        } else if d < -std::f64::consts::PI {
            offset += tau * ((-d + std::f64::consts::PI) / tau).floor();
        }
        a[i] += offset;
    }
}

/// Inclination from the vertical of segment a -> b, radians, unwrapped.
pub fn inclination(p: &Planar, a: usize, b: usize) -> Vec<f64> {
    let mut out: Vec<f64> = p.points[a]
        .iter()
        .zip(&p.points[b])
        .map(|(pa, pb)| (pb[0] - pa[0]).atan2(pb[1] - pa[1]))
        .collect();
    unwrap(&mut out);
    out
}

/// Absolute segment angle from the horizontal, radians, unwrapped.
pub fn segment_angle(p: &Planar, a: usize, b: usize) -> Vec<f64> {
    let mut out: Vec<f64> = p.points[a]
        .iter()
        .zip(&p.points[b])
        .map(|(pa, pb)| (pb[1] - pa[1]).atan2(pb[0] - pa[0]))
        .collect();
    unwrap(&mut out);
    out
}

/// `x` in degrees brought into (−180, 180] by whole turns; a value already
/// there is returned unchanged (bit for bit).
pub fn wrap_deg(x: f64) -> f64 {
    if x > -180.0 && x <= 180.0 || !x.is_finite() {
        return x;
    }
    let y = x - 360.0 * ((x - 180.0) / 360.0).ceil();
    if y <= -180.0 { y + 360.0 } else { y }
}

/// Subtract the mean of the first `standing` samples.
pub fn zero_on(x: &mut [f64], standing: usize) {
    let k = standing.clamp(1, x.len().max(1));
    let m = x[..k].iter().sum::<f64>() / k as f64;
    for v in x.iter_mut() {
        *v -= m;
    }
}

/// First and second derivatives by central differences (one-sided at the ends).
pub fn derivatives(x: &[f64], rate_hz: f64) -> (Vec<f64>, Vec<f64>) {
    let d = |v: &[f64]| -> Vec<f64> {
        let n = v.len();
        (0..n)
            .map(|i| {
                if n < 2 {
                    0.0
                } else if i == 0 {
                    (v[1] - v[0]) * rate_hz
                } else if i == n - 1 {
                    (v[n - 1] - v[n - 2]) * rate_hz
                } else {
                    (v[i + 1] - v[i - 1]) * rate_hz / 2.0
                }
            })
            .collect()
    };
    let v = d(x);
    let a = d(&v);
    (v, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_the_range_and_the_bits() {
        for (x, want) in [
            (190.0, -170.0),
            (540.0, 180.0),
            (-190.0, 170.0),
            (-180.0, 180.0),
            (-540.0, 180.0),
            (359.5, -0.5),
            (-357.7, 2.3000000000000114),
        ] {
            assert_eq!(wrap_deg(x), want, "{x}");
        }
        for x in [0.1, -179.999, 180.0, 12.345678901234567] {
            assert_eq!(wrap_deg(x).to_bits(), x.to_bits());
        }
    }

    #[test]
    fn unwrap_removes_jumps() {
        let mut a = vec![3.0, 3.1, -3.1, -3.0, 3.1];
        unwrap(&mut a);
        assert!(a.windows(2).all(|w| (w[1] - w[0]).abs() < 0.5), "{a:?}");
    }

    #[test]
    fn derivatives_of_a_parabola_are_exact_inside() {
        let x: Vec<f64> = (0..20).map(|i| (i as f64 * 0.1).powi(2)).collect();
        let (v, a) = derivatives(&x, 10.0);
        assert!((v[5] - 1.0).abs() < 1e-12);
        assert!((a[8] - 2.0).abs() < 1e-9);
    }
}
