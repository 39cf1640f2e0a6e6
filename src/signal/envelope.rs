//! Rectification and envelopes.
//!
//! Moving RMS: centred window of L = 2h + 1 samples, h = floor(W·fs/2000 + 0.5)
//! (W in ms; 50 ms at 2000 Hz is 101 samples); near the ends the mean is over the
//! samples that exist. Each window's sum of squares is put together from sums
//! of squares only (no running sum that subtracts the samples leaving the
//! window), so nothing cancels and nothing drifts: after ten minutes of signal,
//! even after a burst 10^6 times louder than the rest, every window equals a
//! direct sum to ~1e-15 relative (bound: (2h + 1) · 2^-53).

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

/// Centred moving RMS of `x` with half window `h`.
pub fn moving_rms(x: &[f64], h: usize) -> Vec<f64> {
    let mut v = vec![x.to_vec()];
    moving_rms_in_place(&mut v, h);
    v.pop().expect("one channel")
}

/// Channels processed side by side by [`moving_rms_in_place`].
const LANES: usize = 16;

/// Centred moving RMS of several channels of equal length.
pub fn moving_rms_many(xs: &[&[f64]], h: usize) -> Vec<Vec<f64>> {
    let mut v: Vec<Vec<f64>> = xs.iter().map(|x| x.to_vec()).collect();
    moving_rms_in_place(&mut v, h);
    v
}

/// Centred moving RMS of several channels of equal length, in place, up to
/// `LANES` channels side by side.
///
/// Outputs are formed in blocks of B = min(64, 2h + 1) samples. All windows of
/// a block share a core (the samples every one of them covers, summed once);
/// each window adds to it the squares it has on the left of the core, summed
/// outwards from the core, and those on the right, likewise. Every term is a
/// square, so the sum has no cancellation. The squares of the samples still in
/// a window are kept in a small ring, so the output can overwrite the input.
/// Rectifying first is not needed: `|x|² = x²` exactly.
pub fn moving_rms_in_place(xs: &mut [Vec<f64>], h: usize) {
    let n = xs.first().map_or(0, |x| x.len());
    assert!(xs.iter().all(|x| x.len() == n), "channels of equal length");
    if n == 0 {
        return;
    }
    let arch = pulp::Arch::new();
    for group in xs.chunks_mut(LANES) {
        match group.len() {
            1..=4 => arch.dispatch(Rms::<4> { group, h }),
            5..=8 => arch.dispatch(Rms::<8> { group, h }),
            _ => arch.dispatch(Rms::<LANES> { group, h }),
        }
    }
}

/// One group of channels for [`rms_group`], compiled for the widest vector
/// instructions of this CPU (as the filter kernel; the arithmetic is the same
/// on every path).
struct Rms<'a, const N: usize> {
    group: &'a mut [Vec<f64>],
    h: usize,
}

impl<const N: usize> pulp::WithSimd for Rms<'_, N> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        rms_group::<N>(self.group, self.h);
    }
}

/// Output samples per block of [`rms_group`].
const RMS_BLOCK: usize = 64;

/// Squares of samples `from..to` (zeros past the end) into the ring.
#[inline(always)]
fn load_squares<const N: usize>(group: &[Vec<f64>], ring: &mut [[f64; N]], from: usize, to: usize) {
    let n = group[0].len();
    let mask = ring.len() - 1;
    for (l, x) in group.iter().enumerate() {
        for j in from..to.min(n) {
            ring[j & mask][l] = x[j] * x[j];
        }
        for j in to.min(n).max(from)..to {
            ring[j & mask][l] = 0.0;
        }
    }
}

#[inline(always)]
fn rms_group<const N: usize>(group: &mut [Vec<f64>], h: usize) {
    let n = group[0].len();
    let block = RMS_BLOCK.min(2 * h + 1);
    // live squares: [i0 - h, i1 + h) for a block [i0, i1)
    let size = (block + 2 * h + 2).next_power_of_two();
    let mask = size - 1;
    let mut ring = vec![[0.0; N]; size];
    let mut out = [[0.0; N]; RMS_BLOCK];
    let lo = |i: usize| i.saturating_sub(h);
    let hi = |i: usize| (i + h).min(n - 1);
    let mut loaded = 0;
    let mut i0 = 0;
    while i0 < n {
        let i1 = (i0 + block).min(n);
        let need = hi(i1 - 1) + 1;
        load_squares(group, &mut ring, loaded, need);
        loaded = need;
        // the core: [lo(i1 - 1), hi(i0)], covered by every window of the block
        let mut core = [0.0; N];
        for j in lo(i1 - 1)..=hi(i0) {
            let sq = &ring[j & mask];
            for l in 0..N {
                core[l] += sq[l];
            }
        }
        // right of the core, outwards: out[k] = squares (hi(i0), hi(i)]
        let mut right = [0.0; N];
        for i in i0..i1 {
            if i > i0 && i + h < n {
                let sq = &ring[(i + h) & mask];
                for l in 0..N {
                    right[l] += sq[l];
                }
            }
            out[i - i0] = right;
        }
        // left of the core, outwards, and the window's mean square
        let mut left = [0.0; N];
        for i in (i0..i1).rev() {
            if i + 1 < i1 && i >= h {
                let sq = &ring[(i - h) & mask];
                for l in 0..N {
                    left[l] += sq[l];
                }
            }
            let count = (hi(i) - lo(i) + 1) as f64;
            let o = &mut out[i - i0];
            for l in 0..N {
                o[l] = (((left[l] + core[l]) + o[l]) / count).sqrt();
            }
        }
        for (l, x) in group.iter_mut().enumerate() {
            for (v, o) in x[i0..i1].iter_mut().zip(&out) {
                *v = o[l];
            }
        }
        i0 = i1;
    }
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
    fn grouping_and_windows_longer_than_a_block_do_not_change_results() {
        // 1, 3, 5, 9 and 17 channels run as 4-, 8- and 16-lane groups; windows
        // wider than the ring's block and wider than the signal
        let base: Vec<f64> = (0..700).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        for h in [0, 1, 50, 63, 64, 200, 699, 800] {
            let direct = moving_rms_direct(&base, h);
            let single = moving_rms(&base, h);
            for (a, b) in single.iter().zip(&direct) {
                assert!((a - b).abs() <= 1e-14 * b.abs().max(1e-300), "h={h}");
            }
            for k in [3, 5, 9, 17] {
                let mut many: Vec<Vec<f64>> = (0..k).map(|_| base.clone()).collect();
                moving_rms_in_place(&mut many, h);
                for ch in &many {
                    assert_eq!(ch, &single, "h={h} k={k}");
                }
            }
        }
    }

    #[test]
    fn every_length_and_window_against_the_direct_sum() {
        // last blocks that start within h of the end, windows longer than the
        // signal, blocks shorter than 64 (2h + 1 < 64), signals of one sample
        for n in (1..200).chain([255, 256, 257, 1000]) {
            let x: Vec<f64> = (0..n).map(|i| ((i * 29 % 17) as f64 - 8.0) * 0.1).collect();
            for h in [0, 1, 2, 5, 31, 32, 50, 63, 64, 100, 300] {
                let direct = moving_rms_direct(&x, h);
                for (i, (a, b)) in moving_rms(&x, h).iter().zip(&direct).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-14 * b.abs().max(1e-300),
                        "n={n} h={h} i={i}: {a} vs {b}"
                    );
                }
            }
        }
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
