//! Filtering with second-order sections: one forward pass (`scipy.signal.sosfilt`)
//! and zero-phase forward-backward filtering (`scipy.signal.sosfiltfilt`).
//!
//! Zero-phase semantics, exactly scipy's defaults:
//! - `ntaps = 2 n_sections + 1 - min(#(b2 == 0), #(a2 == 0))`, padding
//!   `padlen = 3 ntaps` samples at both ends unless given;
//! - odd extension `2 x[0] - x[padlen..1]` (also even, constant, none);
//! - initial state `sosfilt_zi(sos) * ext[0]` forward and `* y[-1]` backward;
//! - a signal not longer than the padding is an error.
//!
//! Sections are direct form II transposed. The multi-channel kernel runs
//! [`LANES`] channels side by side so that independent recurrences fill the
//! pipeline; each channel's arithmetic is exactly the scalar sequence (no
//! reassociation), so results do not depend on how channels are grouped.

use biquad::{Biquad, Coefficients, DirectForm2Transposed};

use super::butterworth::Sos;
use crate::pipeline::config::PadType;

/// Channels filtered together by the kernel.
pub const LANES: usize = 16;

/// A signal that cannot be filtered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// Too short for the padding.
    #[error("the signal has {len} samples, not more than the filter padding of {padlen} samples")]
    TooShort {
        /// Samples.
        len: usize,
        /// Padding.
        padlen: usize,
    },
    /// A NaN or infinite sample.
    #[error("sample {index} is not a finite number")]
    NotFinite {
        /// 0-based index of the first bad sample.
        index: usize,
    },
}

/// Zero-phase filter options (pipeline `emg.padtype`, `emg.padlen`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Padding {
    /// Extension type.
    pub kind: PadType,
    /// Length; `None` = 3 * ntaps.
    pub len: Option<usize>,
}

impl Default for Padding {
    fn default() -> Self {
        Padding {
            kind: PadType::Odd,
            len: None,
        }
    }
}

/// The padding length scipy uses for `sos`.
pub fn default_padlen(sos: &Sos) -> usize {
    let n = sos.len();
    let zb = sos.sections.iter().filter(|s| s[2] == 0.0).count();
    let za = sos.sections.iter().filter(|s| s[5] == 0.0).count();
    3 * (2 * n + 1 - zb.min(za))
}

/// The padding length used with these options.
pub fn padlen(sos: &Sos, pad: Padding) -> usize {
    match (pad.kind, pad.len) {
        (PadType::None, _) => 0,
        (_, Some(l)) => l,
        (_, None) => default_padlen(sos),
    }
}

/// One forward pass from zero initial state, through the `biquad` crate's
/// direct form II transposed sections.
pub fn sosfilt(sos: &Sos, x: &[f64]) -> Vec<f64> {
    let mut stages: Vec<DirectForm2Transposed<f64>> = sos
        .sections
        .iter()
        .map(|s| {
            DirectForm2Transposed::<f64>::new(Coefficients {
                a1: s[4],
                a2: s[5],
                b0: s[0],
                b1: s[1],
                b2: s[2],
            })
        })
        .collect();
    x.iter()
        .map(|&v| stages.iter_mut().fold(v, |acc, st| st.run(acc)))
        .collect()
}

/// Steady-state initial conditions of each section for a unit step
/// (`scipy.signal.sosfilt_zi`).
pub fn sosfilt_zi(sos: &Sos) -> Vec<[f64; 2]> {
    let mut scale = 1.0;
    sos.sections
        .iter()
        .map(|s| {
            let (b0, b1, b2, a1, a2) = (s[0], s[1], s[2], s[4], s[5]);
            // solve (I - A^T) zi = b[1:] - a[1:] b0 for the companion matrix A
            let bb0 = b1 - a1 * b0;
            let bb1 = b2 - a2 * b0;
            let z0 = (bb0 + bb1) / (1.0 + a1 + a2);
            let z1 = bb1 - a2 * z0;
            let zi = [scale * z0, scale * z1];
            scale *= (b0 + b1 + b2) / (1.0 + a1 + a2);
            zi
        })
        .collect()
}

/// The odd/even/constant extension of `x` by `n` samples at both ends.
pub fn extend(x: &[f64], n: usize, kind: PadType) -> Vec<f64> {
    let len = x.len();
    let mut out = Vec::with_capacity(len + 2 * n);
    let (first, last) = (x[0], x[len - 1]);
    match kind {
        PadType::None => return x.to_vec(),
        PadType::Odd => {
            out.extend((1..=n).rev().map(|i| 2.0 * first - x[i]));
            out.extend_from_slice(x);
            out.extend((1..=n).map(|i| 2.0 * last - x[len - 1 - i]));
        }
        PadType::Even => {
            out.extend((1..=n).rev().map(|i| x[i]));
            out.extend_from_slice(x);
            out.extend((1..=n).map(|i| x[len - 1 - i]));
        }
        PadType::Constant => {
            out.extend(std::iter::repeat_n(first, n));
            out.extend_from_slice(x);
            out.extend(std::iter::repeat_n(last, n));
        }
    }
    out
}

/// Check the length and the samples of one channel.
pub fn check(x: &[f64], sos: &Sos, pad: Padding) -> Result<usize, FilterError> {
    let edge = padlen(sos, pad);
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(FilterError::NotFinite { index });
    }
    if pad.kind != PadType::None && x.len() <= edge {
        return Err(FilterError::TooShort {
            len: x.len(),
            padlen: edge,
        });
    }
    if x.is_empty() {
        return Err(FilterError::TooShort {
            len: 0,
            padlen: edge,
        });
    }
    Ok(edge)
}

/// Zero-phase filtering of one channel, as `scipy.signal.sosfiltfilt`.
pub fn sosfiltfilt(sos: &Sos, x: &[f64], pad: Padding) -> Result<Vec<f64>, FilterError> {
    let mut out = vec![x.to_vec()];
    sosfiltfilt_many(sos, &mut out, pad).map_err(|(_, e)| e)?;
    Ok(out.pop().expect("one channel"))
}

/// Zero-phase filtering of several channels in place. On error, returns the
/// index of the offending channel with the error; no channel is modified then.
pub fn sosfiltfilt_many(
    sos: &Sos,
    channels: &mut [Vec<f64>],
    pad: Padding,
) -> Result<(), (usize, FilterError)> {
    let mut edge = 0;
    for (c, x) in channels.iter().enumerate() {
        edge = check(x, sos, pad).map_err(|e| (c, e))?;
    }
    let zi = sosfilt_zi(sos);
    let coef: Vec<[f64; 5]> = sos
        .sections
        .iter()
        .map(|s| [s[0], s[1], s[2], s[4], s[5]])
        .collect();
    // 8 lanes for up to 8 channels (a 3-muscle trial runs 8 lanes, not 16),
    // 16 beyond. Not 4: the AVX-512 code LLVM makes for 4 lanes ran ~30x
    // slower per sample than the 8-lane code here (rustc 1.95; the profile
    // shows 512-bit multiplies feeding 256-bit subtractions stalling, cause not
    // pinned down), and 8 lanes cost the same instructions on AVX-512.
    let arch = pulp::Arch::new();
    for group in channels.chunks_mut(LANES) {
        let (coef, zi, kind) = (&coef[..], &zi[..], pad.kind);
        match group.len() {
            1..=8 => arch.dispatch(Group::<8> {
                coef,
                zi,
                group,
                edge,
                kind,
            }),
            _ => arch.dispatch(Group::<LANES> {
                coef,
                zi,
                group,
                edge,
                kind,
            }),
        }
    }
    Ok(())
}

/// One pass of the cascade over interleaved frames (`frames[i][lane]`), in
/// place, forward or backward in time. Each lane's arithmetic is the scalar
/// direct form II transposed sequence; the lanes only share instructions.
#[inline(always)]
fn cascade<const N: usize>(
    coef: &[[f64; 5]],
    state: &mut [[[f64; N]; 2]],
    frames: &mut [[f64; N]],
    backward: bool,
) {
    if backward {
        for x in frames.iter_mut().rev() {
            step(coef, x, state);
        }
    } else {
        for x in frames.iter_mut() {
            step(coef, x, state);
        }
    }
}

/// One frame through every section (a function, not a closure, so that it
/// inlines into the vector-width variants of [`Group`]).
#[inline(always)]
fn step<const N: usize>(coef: &[[f64; 5]], x: &mut [f64; N], state: &mut [[[f64; N]; 2]]) {
    let mut v = *x;
    for (c, st) in coef.iter().zip(state.iter_mut()) {
        let [b0, b1, b2, a1, a2] = *c;
        let [s0, s1] = st;
        for l in 0..N {
            let y = b0 * v[l] + s0[l];
            s0[l] = b1 * v[l] - a1 * y + s1[l];
            s1[l] = b2 * v[l] - a2 * y;
            v[l] = y;
        }
    }
    *x = v;
}

/// Initial state of every section and lane: `zi * x0[lane]`.
fn set_state<const N: usize>(state: &mut [[[f64; N]; 2]], zi: &[[f64; 2]], x0: &[f64; N]) {
    for (st, z) in state.iter_mut().zip(zi) {
        for l in 0..N {
            st[0][l] = z[0] * x0[l];
            st[1][l] = z[1] * x0[l];
        }
    }
}

/// The padded sample `i` (0-based in the extended signal) of `x`.
#[inline(always)]
fn extended(x: &[f64], i: usize, edge: usize, kind: PadType) -> f64 {
    let n = x.len();
    if i < edge {
        let k = edge - i; // 1..=edge
        match kind {
            PadType::Odd => 2.0 * x[0] - x[k],
            PadType::Even => x[k],
            PadType::Constant | PadType::None => x[0],
        }
    } else if i < edge + n {
        x[i - edge]
    } else {
        let k = i - edge - n + 1; // 1..=edge
        match kind {
            PadType::Odd => 2.0 * x[n - 1] - x[n - 1 - k],
            PadType::Even => x[n - 1 - k],
            PadType::Constant | PadType::None => x[n - 1],
        }
    }
}

/// One group of channels, filtered by [`filtfilt_group`] compiled for the
/// widest vector instructions this CPU has (`pulp` picks them at run time:
/// AVX-512, AVX2 or the SSE2 baseline). Only the width changes: Rust never
/// fuses a multiply and an add, so every lane does the same roundings on every
/// machine and the results are bit-identical whichever path runs.
struct Group<'a, const N: usize> {
    coef: &'a [[f64; 5]],
    zi: &'a [[f64; 2]],
    group: &'a mut [Vec<f64>],
    edge: usize,
    kind: PadType,
}

impl<const N: usize> pulp::WithSimd for Group<'_, N> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        filtfilt_group::<N>(self.coef, self.zi, self.group, self.edge, self.kind);
    }
}

/// The samples of `group` through the cascade block by block, in place.
#[inline(always)]
fn run_blocks<const N: usize>(
    coef: &[[f64; 5]],
    state: &mut [[[f64; N]; 2]],
    group: &mut [Vec<f64>],
    frames: &mut [[f64; N]],
    backward: bool,
) {
    let n = group[0].len();
    let block = frames.len();
    let blocks = n.div_ceil(block);
    for k in 0..blocks {
        let b = if backward { blocks - 1 - k } else { k };
        let (start, end) = (b * block, ((b + 1) * block).min(n));
        let fr = &mut frames[..end - start];
        for (l, x) in group.iter().enumerate() {
            for (f, v) in fr.iter_mut().zip(&x[start..end]) {
                f[l] = *v;
            }
        }
        cascade(coef, state, fr, backward);
        for (l, x) in group.iter_mut().enumerate() {
            for (f, v) in fr.iter().zip(&mut x[start..end]) {
                *v = f[l];
            }
        }
    }
}

/// Bytes of the interleaved working block. Measured on the 16-channel,
/// 10-minute benchmark (AVX-512): 1 KB 0.10 s, 2-4 KB 0.09 s, 8 KB 0.11 s,
/// 16 KB 0.12-0.16 s, 64 KB 0.18 s for the in-place filtfilt.
const BLOCK_BYTES: usize = 4 * 1024;

/// Both passes over the samples of `group` (≤ `N` channels of equal length),
/// in place: blocks of samples are interleaved into a small frame buffer, run
/// through the cascade and written back, so no second copy of the signal is
/// made. The padding is run from its own small buffers; the backward pass's
/// output over the leading padding is never used, so it is not computed.
#[inline(always)]
fn filtfilt_group<const N: usize>(
    coef: &[[f64; 5]],
    zi: &[[f64; 2]],
    group: &mut [Vec<f64>],
    edge: usize,
    kind: PadType,
) {
    debug_assert!(!group.is_empty() && group.len() <= N);
    let n = group[0].len();
    let gather = |group: &[Vec<f64>], i: usize| {
        let mut f = [0.0; N];
        for (l, x) in group.iter().enumerate() {
            f[l] = x[i];
        }
        f
    };
    let mut left = vec![[0.0; N]; edge];
    let mut right = vec![[0.0; N]; edge];
    for (l, x) in group.iter().enumerate() {
        for i in 0..edge {
            left[i][l] = extended(x, i, edge, kind);
            right[i][l] = extended(x, edge + n + i, edge, kind);
        }
    }
    let mut frames = vec![[0.0; N]; (BLOCK_BYTES / (8 * N)).max(1)];
    let mut state = vec![[[0.0; N]; 2]; coef.len()];
    // forward from zi * ext[0]
    let first = left.first().copied().unwrap_or_else(|| gather(group, 0));
    set_state(&mut state, zi, &first);
    cascade(coef, &mut state, &mut left, false);
    run_blocks(coef, &mut state, group, &mut frames, false);
    cascade(coef, &mut state, &mut right, false);
    // backward from zi * y[-1]
    let last = right
        .last()
        .copied()
        .unwrap_or_else(|| gather(group, n - 1));
    set_state(&mut state, zi, &last);
    cascade(coef, &mut state, &mut right, true);
    run_blocks(coef, &mut state, group, &mut frames, true);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::butterworth::{Band, butter};

    #[test]
    fn zi_gives_a_steady_step_response() {
        let sos = butter(4, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let zi = sosfilt_zi(&sos);
        // filtering a constant from the steady state stays at the DC gain (0)
        let mut state: Vec<[f64; 2]> = zi.clone();
        for _ in 0..10 {
            let mut x = 1.0;
            for (s, st) in sos.sections.iter().zip(state.iter_mut()) {
                let y = s[0] * x + st[0];
                st[0] = s[1] * x - s[4] * y + st[1];
                st[1] = s[2] * x - s[5] * y;
                x = y;
            }
            assert!(x.abs() < 1e-12);
        }
    }

    #[test]
    fn grouping_blocks_and_padding_do_not_change_results() {
        // 1..17 channels run as 4-, 8- and 16-lane groups over several blocks;
        // every padding type, against the one-channel path
        let sos = butter(2, Band::Lowpass(6.0), 200.0).unwrap();
        let base: Vec<f64> = (0..1500).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        for kind in [
            PadType::Odd,
            PadType::Even,
            PadType::Constant,
            PadType::None,
        ] {
            let pad = Padding { kind, len: None };
            let single = sosfiltfilt(&sos, &base, pad).unwrap();
            for k in [1, 3, 5, 11, 17] {
                let mut many: Vec<Vec<f64>> = (0..k).map(|_| base.clone()).collect();
                sosfiltfilt_many(&sos, &mut many, pad).unwrap();
                for ch in &many {
                    assert_eq!(ch, &single, "{kind:?} k={k}");
                }
            }
        }
    }

    #[test]
    fn errors_name_lengths_and_samples() {
        let sos = butter(4, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        assert_eq!(default_padlen(&sos), 27);
        let e = sosfiltfilt(&sos, &[0.0; 27], Padding::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the signal has 27 samples, not more than the filter padding of 27 samples"
        );
        let mut x = vec![0.0; 100];
        x[42] = f64::NAN;
        assert_eq!(
            sosfiltfilt(&sos, &x, Padding::default()).unwrap_err(),
            FilterError::NotFinite { index: 42 }
        );
    }
}
