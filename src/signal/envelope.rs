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
    let mut ring = vec![[0.0; N]; size];
    let mut out = [[0.0; N]; RMS_BLOCK];
    let mut loaded = 0;
    let mut i0 = 0;
    while i0 < n {
        let i1 = (i0 + block).min(n);
        let need = (i1 - 1 + h).min(n - 1) + 1;
        load_squares(group, &mut ring, loaded, need);
        loaded = need;
        rms_block(&ring, n, h, i0, i1, &mut out);
        for (l, x) in group.iter_mut().enumerate() {
            for (v, o) in x[i0..i1].iter_mut().zip(&out) {
                *v = o[l];
            }
        }
        i0 = i1;
    }
}

/// The RMS of the windows centred on `i0..i1` (one block, at most
/// [`RMS_BLOCK`]) from the squares in `ring` (sample `j` at `j % ring.len()`,
/// every sample of `[i0 - h, i1 + h)` inside `0..n` present), into `out`.
///
/// The core `[lo(i1 - 1), hi(i0)]` is covered by every window of the block and
/// summed once; each window adds its squares right of the core (summed
/// outwards, with `i`) and left of it (likewise): `((left + core) + right)`.
/// The blocks are aligned to multiples of the block length from sample 0,
/// whichever order they are computed in, so every caller gets the same bits.
#[inline(always)]
fn rms_block<const N: usize>(
    ring: &[[f64; N]],
    n: usize,
    h: usize,
    i0: usize,
    i1: usize,
    out: &mut [[f64; N]; RMS_BLOCK],
) {
    let mask = ring.len() - 1;
    let lo = |i: usize| i.saturating_sub(h);
    let hi = |i: usize| (i + h).min(n - 1);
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
}

/// The moving RMS of [`moving_rms_in_place`] fed with frames of `N`
/// interleaved channels from the last sample to the first, as the backward
/// pass of a zero-phase filter makes them, so that the envelope is formed
/// while the band-passed samples are still in cache (no pass of its own over
/// memory). The blocks and sums are those of [`moving_rms_in_place`], so the
/// results are the same bits. It also keeps each channel's largest envelope
/// sample and its first index.
#[derive(Debug)]
pub(crate) struct RmsBackward<const N: usize> {
    n: usize,
    h: usize,
    block: usize,
    ring: Vec<[f64; N]>,
    /// The next block to form, from the top: `[i0, i0 + block)`, clipped.
    next: Option<usize>,
    out: [[f64; N]; RMS_BLOCK],
    /// Largest sample and its first index, per lane.
    pub(crate) peak: [(f64, usize); N],
}

impl<const N: usize> RmsBackward<N> {
    /// For signals of `n > 0` samples and half window `h`.
    pub(crate) fn new(n: usize, h: usize) -> Self {
        let block = RMS_BLOCK.min(2 * h + 1);
        RmsBackward {
            n,
            h,
            block,
            ring: vec![[0.0; N]; (block + 2 * h + 2).next_power_of_two()],
            next: Some((n - 1) / block * block),
            out: [[0.0; N]; RMS_BLOCK],
            peak: [(f64::NEG_INFINITY, 0); N],
        }
    }

    /// Frames `start..start + frames.len()` (the next ones down); every
    /// envelope block they complete is written into `dest[lane]` (which may be
    /// the buffer the frames came from: only samples at or above `start` are
    /// written).
    #[inline(always)]
    pub(crate) fn push(&mut self, start: usize, frames: &[[f64; N]], dest: &mut [Vec<f64>]) {
        let mask = self.ring.len() - 1;
        for (k, f) in frames.iter().enumerate().rev() {
            let j = start + k;
            let sq = &mut self.ring[j & mask];
            for l in 0..N {
                sq[l] = f[l] * f[l];
            }
            while let Some(i0) = self.next {
                if j > i0.saturating_sub(self.h) {
                    break;
                }
                self.emit(i0, dest);
                self.next = i0.checked_sub(self.block);
            }
        }
    }

    #[inline(always)]
    fn emit(&mut self, i0: usize, dest: &mut [Vec<f64>]) {
        let i1 = (i0 + self.block).min(self.n);
        rms_block(&self.ring, self.n, self.h, i0, i1, &mut self.out);
        for (l, x) in dest.iter_mut().enumerate() {
            let (mut m, mut at) = self.peak[l];
            for (i, (v, o)) in x[i0..i1].iter_mut().zip(&self.out).enumerate().rev() {
                *v = o[l];
                if o[l] >= m {
                    m = o[l];
                    at = i0 + i;
                }
            }
            self.peak[l] = (m, at);
        }
    }

    /// True when every block has been written.
    pub(crate) fn done(&self) -> bool {
        self.next.is_none()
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
