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
pub const LANES: usize = 8;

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
    for group in channels.chunks_mut(LANES) {
        filtfilt_group(sos, &zi, group, edge, pad.kind);
    }
    Ok(())
}

/// Run the cascade over `len` samples of up to LANES interleaved inputs.
/// `input(i)` yields sample i of every lane; outputs go to `out[lane][i]`.
#[inline(always)]
fn cascade<F: FnMut(usize) -> [f64; LANES]>(
    sos: &Sos,
    state: &mut [[[f64; LANES]; 2]],
    len: usize,
    mut input: F,
    out: &mut [Vec<f64>],
    lanes: usize,
) {
    let ns = sos.len();
    let coef: Vec<[f64; 5]> = sos
        .sections
        .iter()
        .map(|s| [s[0], s[1], s[2], s[4], s[5]])
        .collect();
    for i in 0..len {
        let mut x = input(i);
        for s in 0..ns {
            let [b0, b1, b2, a1, a2] = coef[s];
            let st = &mut state[s];
            let mut y = [0.0; LANES];
            for l in 0..LANES {
                y[l] = b0 * x[l] + st[0][l];
                st[0][l] = b1 * x[l] - a1 * y[l] + st[1][l];
                st[1][l] = b2 * x[l] - a2 * y[l];
            }
            x = y;
        }
        for l in 0..lanes {
            out[l][i] = x[l];
        }
    }
}

/// Initial state of every section and lane: `zi * x0(lane)`.
fn set_state(
    state: &mut [[[f64; LANES]; 2]],
    zi: &[[f64; 2]],
    x0: impl Fn(usize) -> f64,
    lanes: usize,
) {
    for (s, st) in state.iter_mut().enumerate() {
        for l in 0..lanes {
            let x = x0(l);
            st[0][l] = zi[s][0] * x;
            st[1][l] = zi[s][1] * x;
        }
    }
}

fn filtfilt_group(sos: &Sos, zi: &[[f64; 2]], group: &mut [Vec<f64>], edge: usize, kind: PadType) {
    let lanes = group.len();
    let n = group[0].len();
    let ext_len = n + 2 * edge;
    let exts: Vec<Vec<f64>> = group.iter().map(|x| extend(x, edge, kind)).collect();
    let ns = sos.len();
    // forward pass over the extended signals
    let mut state = vec![[[0.0; LANES]; 2]; ns];
    set_state(&mut state, zi, |l| exts[l][0], lanes);
    let mut fwd: Vec<Vec<f64>> = vec![vec![0.0; ext_len]; lanes];
    cascade(
        sos,
        &mut state,
        ext_len,
        |i| {
            let mut v = [0.0; LANES];
            for l in 0..lanes {
                v[l] = exts[l][i];
            }
            v
        },
        &mut fwd,
        lanes,
    );
    // backward pass over the reversed forward output
    set_state(&mut state, zi, |l| fwd[l][ext_len - 1], lanes);
    let mut bwd: Vec<Vec<f64>> = vec![vec![0.0; ext_len]; lanes];
    cascade(
        sos,
        &mut state,
        ext_len,
        |i| {
            let mut v = [0.0; LANES];
            for l in 0..lanes {
                v[l] = fwd[l][ext_len - 1 - i];
            }
            v
        },
        &mut bwd,
        lanes,
    );
    // reverse back and drop the padding
    for (l, x) in group.iter_mut().enumerate() {
        for (j, v) in x.iter_mut().enumerate() {
            *v = bwd[l][ext_len - 1 - (edge + j)];
        }
    }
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
    fn grouping_does_not_change_results() {
        let sos = butter(2, Band::Lowpass(6.0), 200.0).unwrap();
        let base: Vec<f64> = (0..500).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        let single = sosfiltfilt(&sos, &base, Padding::default()).unwrap();
        let mut many: Vec<Vec<f64>> = (0..11).map(|_| base.clone()).collect();
        sosfiltfilt_many(&sos, &mut many, Padding::default()).unwrap();
        for ch in &many {
            assert_eq!(ch, &single);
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
