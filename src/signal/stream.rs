//! The zero-phase band-pass and the centred moving RMS over a stream of
//! blocks, in memory bounded by the block and the filter's settling length
//! whatever the recording's length, equal to the whole-signal chain
//! ([`super::filtfilt::sosfiltfilt`] then [`super::envelope::moving_rms`])
//! to ~1e-15 of the signal's scale (tested to 1e-12 of its RMS).
//!
//! Per channel:
//! - The forward pass is causal and carried from block to block. It starts
//!   once the first `padlen + 1` samples are in (the left extension is made
//!   of them) with the whole-signal filter's state `sosfilt_zi · ext[0]`,
//!   and it ends, at the end of the stream, over the right extension made of
//!   the last `padlen + 1` samples: both ends are exactly the whole-signal
//!   filter's.
//! - The backward pass is exact only from the end. Before it, each block's
//!   backward run starts at the newest forward output with the steady state
//!   `sosfilt_zi · y` (the whole-signal filter's own start rule) and runs back
//!   over everything not yet final; its error is a zero-input response of
//!   the filter, which dies away as the impulse response does, so outputs
//!   more than [`settle_len`] samples behind the start are final. The start
//!   is then repeated from the next block's newest output: the last
//!   `settle_len` samples of each run are computed twice (overhead
//!   `settle_len` / block).
//! - `settle_len` comes from the filter's poles: r, the largest pole radius,
//!   gives the time constant 1 / (1 − r); the settling length is where the
//!   cascade's impulse response has fallen below 1e-16 of its peak and
//!   stays there for five time constants (for the 4th-order 20–450 Hz
//!   band-pass at 2 kHz, r ≈ 0.97 and ~1600 samples).
//! - The RMS of sample i needs the band-passed samples i − h … i + h: it is
//!   formed, with the whole-signal kernel, on a slice of final samples over
//!   which every emitted window is complete (windows are cut only at the
//!   recording's own ends, as the whole-signal RMS cuts them).
//!
//! Non-finite samples are an error naming the sample (0-based, over the
//! whole stream); a stream not longer than the padding is too short, as the
//! whole-signal filter says.

use std::collections::VecDeque;

use super::butterworth::Sos;
use super::envelope::moving_rms;
use super::filtfilt::{FilterError, PadType, Padding, extend, padlen, sosfilt_zi};

/// What the stream emits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamOutput {
    /// The zero-phase band-passed signal.
    Bandpass,
    /// Its absolute value.
    Rectified,
    /// Its centred moving RMS with half window `h` samples.
    Rms(usize),
}

/// The largest pole radius of the sections (the slowest mode).
fn pole_radius(sos: &Sos) -> f64 {
    let radius = |a1: f64, a2: f64| {
        let disc = a1 * a1 - 4.0 * a2;
        if disc < 0.0 {
            a2.sqrt()
        } else {
            let s = disc.sqrt();
            ((-a1 + s) / 2.0).abs().max(((-a1 - s) / 2.0).abs())
        }
    };
    sos.sections
        .iter()
        .map(|s| radius(s[4], s[5]))
        .fold(0.0, f64::max)
}

/// One step of the cascade (direct form II transposed, as the whole-signal
/// filter, but with separate multiplies and adds: `mul_add` is a library
/// call on the baseline target, and the stream is held to 1e-12, not to
/// the kernel's bits).
fn step(sos: &Sos, state: &mut [[f64; 2]], x: f64) -> f64 {
    let mut v = x;
    for (s, st) in sos.sections.iter().zip(state.iter_mut()) {
        let (b0, b1, b2, a1, a2) = (s[0], s[1], s[2], s[4], s[5]);
        let y = b0 * v + st[0];
        st[0] = -a1 * y + (b1 * v + st[1]);
        st[1] = -a2 * y + b2 * v;
        v = y;
    }
    v
}

/// The samples after which the filter's transients are below 1e-16 of its
/// impulse response's peak (see the module docs); at least 1.
pub fn settle_len(sos: &Sos) -> usize {
    let r = pole_radius(sos).min(1.0 - 1e-9);
    let tau = (1.0 / (1.0 - r)).ceil() as usize;
    let mut state = vec![[0.0; 2]; sos.len()];
    let (mut peak, mut last_loud) = (0.0f64, 0usize);
    let cap = 200 * tau + 1000;
    for k in 0..cap {
        let y = step(sos, &mut state, if k == 0 { 1.0 } else { 0.0 }).abs();
        peak = peak.max(y);
        if y > 1e-16 * peak {
            last_loud = k;
        } else if k - last_loud > 5 * tau {
            break;
        }
    }
    last_loud + 1
}

/// One channel's stream state.
#[derive(Debug, Clone)]
struct Lane {
    /// Samples taken so far.
    n_in: usize,
    /// The first `padlen + 1` samples, until the forward pass starts.
    pending: Vec<f64>,
    /// The forward pass' section states (`None`: not started).
    forward: Option<Vec<[f64; 2]>>,
    /// The last `padlen + 1` samples (the right extension is made of them).
    tail: VecDeque<f64>,
    /// Forward outputs for samples `y0 ..`.
    y: VecDeque<f64>,
    y0: usize,
    /// Final band-passed samples `z0 ..`.
    z: VecDeque<f64>,
    z0: usize,
    /// Output samples emitted.
    emitted: usize,
}

/// The zero-phase chain over a stream of blocks of one or more channels.
#[derive(Debug, Clone)]
pub struct ZeroPhaseStream {
    sos: Sos,
    zi: Vec<[f64; 2]>,
    kind: PadType,
    edge: usize,
    settle: usize,
    output: StreamOutput,
    lanes: Vec<Lane>,
}

impl ZeroPhaseStream {
    /// A stream of `channels` channels through the zero-phase `sos` with
    /// padding `pad`, emitting `output`.
    pub fn new(sos: &Sos, pad: Padding, output: StreamOutput, channels: usize) -> Self {
        let edge = padlen(sos, pad);
        let lane = Lane {
            n_in: 0,
            pending: Vec::new(),
            forward: None,
            tail: VecDeque::new(),
            y: VecDeque::new(),
            y0: 0,
            z: VecDeque::new(),
            z0: 0,
            emitted: 0,
        };
        ZeroPhaseStream {
            sos: sos.clone(),
            zi: sosfilt_zi(sos),
            kind: pad.kind,
            edge,
            settle: settle_len(sos),
            output,
            lanes: vec![lane; channels],
        }
    }

    /// The settling length in use (samples).
    pub fn settle(&self) -> usize {
        self.settle
    }

    /// Takes the next block of every channel (equal lengths) and returns
    /// the output samples that became final, per channel (equal lengths).
    /// `Err((channel, error))` on a non-finite sample.
    pub fn push(&mut self, block: &[&[f64]]) -> Result<Vec<Vec<f64>>, (usize, FilterError)> {
        assert_eq!(block.len(), self.lanes.len(), "one block per channel");
        for (c, x) in block.iter().enumerate() {
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                let index = self.lanes[c].n_in + i;
                return Err((c, FilterError::NotFinite { index }));
            }
        }
        // channels are independent: one task each
        use rayon::prelude::*;
        let mut lanes = std::mem::take(&mut self.lanes);
        let this = &*self;
        let out = lanes
            .par_iter_mut()
            .zip(block.par_iter())
            .map(|(lane, x)| {
                this.take(lane, x);
                this.settle_backward(lane, false);
                this.emit(lane, false)
            })
            .collect();
        self.lanes = lanes;
        Ok(out)
    }

    /// Ends the stream: the right extension, the exact backward pass from
    /// the end, and the remaining outputs per channel.
    pub fn finish(mut self) -> Result<Vec<Vec<f64>>, (usize, FilterError)> {
        let mut lanes = std::mem::take(&mut self.lanes);
        let mut out = Vec::with_capacity(lanes.len());
        for (c, lane) in lanes.iter_mut().enumerate() {
            let too_short =
                (self.kind != PadType::None && lane.n_in <= self.edge) || lane.n_in == 0;
            if too_short {
                let e = FilterError::TooShort {
                    len: lane.n_in,
                    padlen: self.edge,
                };
                return Err((c, e));
            }
            if lane.forward.is_none() {
                self.start_forward(lane);
            }
            self.settle_backward(lane, true);
            out.push(self.emit(lane, true));
        }
        Ok(out)
    }

    /// Appends raw samples: to the pending head until the forward pass can
    /// start, then through the forward pass.
    fn take(&self, lane: &mut Lane, x: &[f64]) {
        lane.tail.extend(x);
        let excess = lane.tail.len().saturating_sub(self.edge + 1);
        lane.tail.drain(..excess);
        lane.n_in += x.len();
        if lane.forward.is_none() {
            lane.pending.extend_from_slice(x);
            if lane.pending.len() > self.edge {
                self.start_forward(lane);
            }
            return;
        }
        let state = lane.forward.as_mut().expect("started");
        for &v in x {
            lane.y.push_back(step(&self.sos, state, v));
        }
    }

    /// Starts the forward pass over the left extension and the pending
    /// samples, with the whole-signal filter's initial state.
    fn start_forward(&self, lane: &mut Lane) {
        let head = std::mem::take(&mut lane.pending);
        // the whole-signal extension of the first samples, its left part
        let ext = &extend(&head[..=self.edge], self.edge, self.kind)[..self.edge];
        let x0 = ext.first().copied().unwrap_or(head[0]);
        let mut state: Vec<[f64; 2]> = self.zi.iter().map(|z| [z[0] * x0, z[1] * x0]).collect();
        for &v in ext {
            step(&self.sos, &mut state, v);
        }
        for &v in &head {
            lane.y.push_back(step(&self.sos, &mut state, v));
        }
        lane.forward = Some(state);
    }

    /// Runs the backward pass from the newest forward output (or, at the
    /// end, from the end of the right extension) back over the samples not
    /// yet final, and keeps those that are.
    fn settle_backward(&self, lane: &mut Lane, at_end: bool) {
        let end = lane.y0 + lane.y.len();
        if at_end {
            // the whole-signal extension of the last samples, its right part
            let tail: Vec<f64> = lane.tail.iter().copied().collect();
            let ext = extend(&tail, self.edge, self.kind);
            let state = lane.forward.as_mut().expect("started");
            for &v in &ext[self.edge + tail.len()..] {
                lane.y.push_back(step(&self.sos, state, v));
            }
        }
        let fwd = lane.y.make_contiguous();
        let from = lane.z0 + lane.z.len();
        let last = if at_end {
            end
        } else {
            end.saturating_sub(self.settle)
        };
        if last <= from || fwd.is_empty() {
            return;
        }
        let y_last = *fwd.last().expect("outputs");
        let mut state: Vec<[f64; 2]> = self
            .zi
            .iter()
            .map(|z| [z[0] * y_last, z[1] * y_last])
            .collect();
        let mut back = Vec::with_capacity(fwd.len());
        for &v in fwd.iter().rev() {
            back.push(step(&self.sos, &mut state, v));
        }
        back.reverse();
        // back[k] is sample y0 + k; keep [from, last)
        lane.z.extend(&back[from - lane.y0..last - lane.y0]);
        // the forward outputs before `last` are no longer needed (at the
        // end, with the extension's, none are)
        let drop = (last - lane.y0).min(lane.y.len());
        lane.y.drain(..drop);
        lane.y0 = last;
    }

    /// The outputs that became final, and the final samples the next ones
    /// no longer need dropped.
    fn emit(&self, lane: &mut Lane, at_end: bool) -> Vec<f64> {
        let z_end = lane.z0 + lane.z.len();
        let out: Vec<f64> = match self.output {
            StreamOutput::Bandpass | StreamOutput::Rectified => {
                let rect = self.output == StreamOutput::Rectified;
                let v: Vec<f64> = lane
                    .z
                    .iter()
                    .skip(lane.emitted - lane.z0)
                    .map(|&x| if rect { x.abs() } else { x })
                    .collect();
                lane.emitted = z_end;
                v
            }
            StreamOutput::Rms(h) => {
                let upto = if at_end {
                    z_end
                } else {
                    z_end.saturating_sub(h)
                };
                if upto <= lane.emitted {
                    return Vec::new();
                }
                let a0 = lane.emitted.saturating_sub(h).max(lane.z0);
                let b0 = (upto + h).min(z_end);
                let slice: Vec<f64> = lane.z.range(a0 - lane.z0..b0 - lane.z0).copied().collect();
                let rms = moving_rms(&slice, h);
                let v = rms[lane.emitted - a0..upto - a0].to_vec();
                lane.emitted = upto;
                v
            }
        };
        let keep_from = match self.output {
            StreamOutput::Rms(h) => lane.emitted.saturating_sub(h),
            _ => lane.emitted,
        };
        let drop = keep_from.saturating_sub(lane.z0).min(lane.z.len());
        lane.z.drain(..drop);
        lane.z0 += drop;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::butterworth::{Band, butter};
    use crate::signal::envelope::moving_rms;
    use crate::signal::filtfilt::sosfiltfilt;

    fn signal(n: usize, seed: u64) -> Vec<f64> {
        // a deterministic test signal: bursts of two tones and noise on an
        // offset, with a silent stretch (the RMS's small values)
        let mut s = seed;
        (0..n)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                let t = i as f64 / 2000.0;
                let burst = if (i / 3000) % 3 == 2 { 1e-3 } else { 1.0 };
                0.3 + burst * (u + (2.0 * std::f64::consts::PI * 80.0 * t).sin())
            })
            .collect()
    }

    fn streamed(x: &[f64], sos: &Sos, pad: Padding, out: StreamOutput, block: usize) -> Vec<f64> {
        let mut st = ZeroPhaseStream::new(sos, pad, out, 1);
        let mut got = Vec::new();
        for b in x.chunks(block) {
            got.extend(st.push(&[b]).unwrap().remove(0));
        }
        got.extend(st.finish().unwrap().remove(0));
        got
    }

    #[test]
    fn the_settling_length_follows_the_slowest_pole() {
        let sos = butter(4, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let l = settle_len(&sos);
        println!(
            "settling length {l} samples, slowest pole radius {}",
            pole_radius(&sos)
        );
        assert!((800..4000).contains(&l), "{l}");
        // a wider low edge settles sooner
        let quick = butter(4, Band::Bandpass(100.0, 450.0), 2000.0).unwrap();
        assert!(settle_len(&quick) < l);
    }

    #[test]
    fn streamed_blocks_equal_the_whole_signal() {
        let sos = butter(4, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let x = signal(40_000, 3);
        let pad = Padding::default();
        let whole = sosfiltfilt(&sos, &x, pad).unwrap();
        let env = moving_rms(&whole, 50);
        let scale = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        // blocks shorter than the settling length, than the RMS window, odd
        // sizes that put block ends inside windows, one block
        for block in [37, 101, 1000, 4097, 40_000] {
            for (out, want) in [
                (StreamOutput::Bandpass, &whole),
                (StreamOutput::Rms(50), &env),
            ] {
                let got = streamed(&x, &sos, pad, out, block);
                assert_eq!(got.len(), x.len(), "{block} {out:?}");
                let worst = got
                    .iter()
                    .zip(want.iter())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(worst < 1e-12 * scale, "{block} {out:?}: {worst:e}");
                println!(
                    "block {block} {out:?}: largest |difference| {:.1e} of the RMS",
                    worst / scale
                );
            }
        }
    }

    #[test]
    fn every_padding_matches_and_short_streams_are_refused() {
        let sos = butter(2, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let x = signal(5_000, 9);
        for kind in [
            PadType::Odd,
            PadType::Even,
            PadType::Constant,
            PadType::None,
        ] {
            let pad = Padding { kind, len: None };
            let whole = sosfiltfilt(&sos, &x, pad).unwrap();
            let got = streamed(&x, &sos, pad, StreamOutput::Rectified, 333);
            let worst = got
                .iter()
                .zip(&whole)
                .map(|(a, b)| (a - b.abs()).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-12, "{kind:?}: {worst:e}");
        }
        let short = vec![1.0; 10];
        let mut st = ZeroPhaseStream::new(&sos, Padding::default(), StreamOutput::Bandpass, 1);
        st.push(&[&short]).unwrap();
        assert!(matches!(
            st.finish(),
            Err((0, FilterError::TooShort { len: 10, .. }))
        ));
        let mut st = ZeroPhaseStream::new(&sos, Padding::default(), StreamOutput::Bandpass, 2);
        st.push(&[&x[..100], &x[..100]]).unwrap();
        let bad = [1.0, f64::NAN];
        let e = st.push(&[&x[..2], &bad]).unwrap_err();
        assert_eq!(e, (1, FilterError::NotFinite { index: 101 }));
    }
}
