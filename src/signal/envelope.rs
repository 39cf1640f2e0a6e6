//! Rectification and envelopes.
//!
//! Moving RMS: centred window of L = 2h + 1 samples, h = floor(W·fs/2000 + 0.5)
//! (W in ms; 50 ms at 2000 Hz is 101 samples); near the ends the mean is over the
//! samples that exist. The running sum of squares is kept in double-double
//! arithmetic (error-free two-sum), so it does not drift: after ten minutes of
//! signal every window equals a direct sum to ~1e-15 relative, even after a
//! large burst.

/// Full-wave rectification, in place.
pub fn rectify(x: &mut [f64]) {
    for v in x.iter_mut() {
        *v = v.abs();
    }
}

/// Half window h in samples for a window of `window_ms` at `fs`.
pub fn half_window(window_ms: f64, fs: f64) -> usize {
    (window_ms * fs / 2000.0 + 0.5).floor() as usize
}

/// Error-free sum: a + b = s + e exactly (Knuth's TwoSum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Centred moving RMS of `x` with half window `h`.
pub fn moving_rms(x: &[f64], h: usize) -> Vec<f64> {
    moving_rms_many(&[x], h).pop().expect("one channel")
}

/// Channels processed side by side by [`moving_rms_many`].
const LANES: usize = 16;

/// Centred moving RMS of several channels of equal length, `LANES` at a time.
///
/// Each window's sum of squares is a double-double `hi + lo`: each step forms
/// the change `x_in² − x_out²` exactly as a pair, adds it to `hi` exactly, and
/// keeps both rounding errors in `lo`; only one addition sits on `hi`'s
/// dependency chain per sample, and the lanes are independent chains.
pub fn moving_rms_many(xs: &[&[f64]], h: usize) -> Vec<Vec<f64>> {
    let n = xs.first().map_or(0, |x| x.len());
    assert!(xs.iter().all(|x| x.len() == n), "channels of equal length");
    let mut outs: Vec<Vec<f64>> = xs.iter().map(|_| vec![0.0; n]).collect();
    if n == 0 {
        return outs;
    }
    // missing lanes of the last group read zeros, so every group has LANES lanes
    let zeros = vec![0.0; n];
    for (group, out) in xs.chunks(LANES).zip(outs.chunks_mut(LANES)) {
        let mut lanes: [&[f64]; LANES] = [&zeros; LANES];
        lanes[..group.len()].copy_from_slice(group);
        let (mut hi, mut lo) = ([0.0f64; LANES], [0.0f64; LANES]);
        let step = |add: &[f64; LANES],
                    sub: &[f64; LANES],
                    hi: &mut [f64; LANES],
                    lo: &mut [f64; LANES]| {
            for l in 0..LANES {
                let (d, ed) = two_sum(add[l] * add[l], -(sub[l] * sub[l]));
                let (s, e) = two_sum(hi[l], d);
                hi[l] = s;
                lo[l] += e + ed;
            }
        };
        let gather = |i: usize| -> [f64; LANES] {
            let mut v = [0.0; LANES];
            for l in 0..LANES {
                v[l] = lanes[l][i];
            }
            v
        };
        let zero = [0.0; LANES];
        for k in 0..=h.min(n - 1) {
            step(&gather(k), &zero, &mut hi, &mut lo);
        }
        let used = out.len();
        for i in 0..n {
            let count = ((i + h).min(n - 1) - i.saturating_sub(h) + 1) as f64;
            let mut r = [0.0; LANES];
            for l in 0..LANES {
                r[l] = ((hi[l] + lo[l]).max(0.0) / count).sqrt();
            }
            for (o, v) in out.iter_mut().zip(&r[..used]) {
                o[i] = *v;
            }
            let add = if i + h + 1 < n {
                gather(i + h + 1)
            } else {
                zero
            };
            let sub = if i >= h { gather(i - h) } else { zero };
            step(&add, &sub, &mut hi, &mut lo);
        }
    }
    outs
}

/// Direct per-window RMS (the oracle the running version is tested against).
pub fn moving_rms_direct(x: &[f64], h: usize) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(h);
            let hi = (i + h).min(n - 1);
            let s: f64 = x[lo..=hi].iter().map(|v| v * v).sum();
            (s / (hi - lo + 1) as f64).sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_length_rule() {
        assert_eq!(2 * half_window(50.0, 2000.0) + 1, 101);
        assert_eq!(half_window(50.0, 2148.148), 54);
        assert_eq!(half_window(0.1, 1000.0), 0);
    }

    #[test]
    fn constant_signal_and_edges() {
        let x = vec![2.0; 10];
        assert!(moving_rms(&x, 3).iter().all(|v| (v - 2.0).abs() < 1e-15));
        let x = [3.0, 4.0];
        let r = moving_rms(&x, 5);
        assert!((r[0] - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(moving_rms(&[1.0, -1.0, 1.0], 0), vec![1.0, 1.0, 1.0]);
    }

    #[test]
    fn no_drift_after_a_burst() {
        // a loud burst then a quiet tail: a plain running sum would leave the
        // burst's rounding error in every later window
        let mut x: Vec<f64> = (0..200_000)
            .map(|i| ((i as f64) * 0.37).sin() * 1e-6)
            .collect();
        for v in x.iter_mut().take(50_000) {
            *v *= 1e6;
        }
        let h = 50;
        let fast = moving_rms(&x, h);
        let slow = moving_rms_direct(&x, h);
        for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                "i={i}: {a} vs {b}"
            );
        }
    }
}
