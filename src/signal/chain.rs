//! Zero-phase band-pass and centred moving RMS in one go.
//!
//! The same numbers as [`sosfiltfilt_from`](super::filtfilt::sosfiltfilt_from)
//! followed by [`moving_rms_in_place`](super::envelope::moving_rms_in_place),
//! bit for bit, with fewer passes over memory: the envelope is formed from
//! each block of the backward filter pass while it is still in cache, and each
//! channel's largest envelope sample (the `peak` MVC reference) is kept on the
//! way. On a long recording that saves the RMS pass, the peak pass and the
//! finiteness scan (the forward pass checks each block as it reads it).
//! Channels run as lane groups side by side in SIMD registers; more than 8
//! run as groups of 8 on the pool's threads (a group's arithmetic per channel
//! is the same whatever its width, so the bits do not depend on the threads).

use rayon::prelude::*;

use super::butterworth::Sos;
use super::envelope::RmsBackward;
use super::filtfilt::{
    EarliestBad, FilterError, LANES, Padding, Prepared, Sink, check_lengths, deinterleave,
    filtfilt_with,
};

/// Envelopes of a group of channels, and optionally their band-passed signal.
#[derive(Debug, Clone, PartialEq)]
pub struct FilteredRms {
    /// The zero-phase band-passed channels, when asked for.
    pub filtered: Option<Vec<Vec<f64>>>,
    /// The centred moving RMS of each band-passed channel.
    pub envelope: Vec<Vec<f64>>,
    /// Per channel, the largest envelope sample and the index of its first
    /// occurrence (as [`crate::emg::peak`] gives them).
    pub peaks: Vec<(f64, usize)>,
}

/// The backward pass's frames into the moving RMS; the band-passed frames
/// written back into the filtered buffer when they are kept, the envelope
/// into `env` then, else over the filtered buffer itself.
struct RmsSink<'a, const N: usize> {
    rms: RmsBackward<N>,
    env: Option<&'a mut [Vec<f64>]>,
}

impl<const N: usize> Sink<N> for RmsSink<'_, N> {
    #[inline(always)]
    fn block(&mut self, group: &mut [Vec<f64>], start: usize, frames: &[[f64; N]]) {
        match self.env.as_deref_mut() {
            Some(env) => {
                deinterleave(frames, group, start);
                self.rms.push(start, frames, env);
            }
            None => self.rms.push(start, frames, group),
        }
    }
}

/// Zero-phase filter `channels` (equal lengths) with `sos` and `pad`, as
/// `scipy.signal.sosfiltfilt`, and take the centred moving RMS with half
/// window `h` of the result; `keep_filtered` also returns the band-passed
/// signal. On error, the index of the offending channel with the error (the
/// earliest NaN or infinity in time, the lowest channel among equals).
pub fn sosfiltfilt_rms_from(
    sos: &Sos,
    channels: &[&[f64]],
    pad: Padding,
    h: usize,
    keep_filtered: bool,
) -> Result<FilteredRms, (usize, FilterError)> {
    let edge = check_lengths(channels, sos, pad)?;
    let n = channels[0].len();
    let fresh = || -> Vec<Vec<f64>> { channels.iter().map(|_| vec![0.0; n]).collect() };
    let mut work = fresh();
    let mut env = if keep_filtered { Some(fresh()) } else { None };
    let peaks = grouped(
        sos,
        Some(channels),
        &mut work,
        env.as_deref_mut(),
        edge,
        pad,
        h,
    )?;
    Ok(match env {
        Some(envelope) => FilteredRms {
            filtered: Some(work),
            envelope,
            peaks,
        },
        None => FilteredRms {
            filtered: None,
            envelope: work,
            peaks,
        },
    })
}

/// The band-pass and RMS of every channel in place: `channels` hold the
/// raw samples and are overwritten by their envelopes; returns each
/// channel's peak (as [`sosfiltfilt_rms_from`], the same bits and the same
/// error, without the fresh memory of a second copy of the signal). On
/// error no channel is modified.
pub fn sosfiltfilt_rms_in_place(
    sos: &Sos,
    channels: &mut [Vec<f64>],
    pad: Padding,
    h: usize,
) -> Result<Vec<(f64, usize)>, (usize, FilterError)> {
    let refs: Vec<&[f64]> = channels.iter().map(|x| &x[..]).collect();
    let edge = check_lengths(&refs, sos, pad)?;
    // the forward pass checks only what it reads from a separate input, so
    // the samples are checked first, before any is overwritten: the
    // earliest bad sample, the lowest channel among equals
    let first_bad = refs
        .par_iter()
        .enumerate()
        .filter_map(|(c, x)| x.iter().position(|v| !v.is_finite()).map(|i| (i, c)))
        .min();
    if let Some((index, c)) = first_bad {
        return Err((c, FilterError::NotFinite { index }));
    }
    grouped(sos, None, channels, None, edge, pad, h)
}

/// The lane groups of `work` (the input itself when `src` is `None`) run on
/// the pool; each channel's peak in order, or the earliest bad sample.
fn grouped(
    sos: &Sos,
    src: Option<&[&[f64]]>,
    work: &mut [Vec<f64>],
    env: Option<&mut [Vec<f64>]>,
    edge: usize,
    pad: Padding,
    h: usize,
) -> Result<Vec<(f64, usize)>, (usize, FilterError)> {
    let prep = Prepared::new(sos);
    let width = group_width(work.len());
    let mut env_groups: Vec<Option<&mut [Vec<f64>]>> = match env {
        Some(e) => e.chunks_mut(width).map(Some).collect(),
        None => work.chunks(width).map(|_| None).collect(),
    };
    let groups: Vec<GroupResult> = work
        .par_chunks_mut(width)
        .zip(env_groups.par_iter_mut())
        .enumerate()
        .map(|(g, (group, env))| {
            let src = src.map(|s| &s[g * width..g * width + group.len()]);
            let mut peaks = Vec::with_capacity(group.len());
            let env = env.take();
            let r = if group.len() <= 8 {
                run::<8>(&prep, src, group, edge, pad, h, env, &mut peaks)
            } else {
                run::<LANES>(&prep, src, group, edge, pad, h, env, &mut peaks)
            };
            (peaks, r)
        })
        .collect();
    let mut peaks = Vec::with_capacity(work.len());
    let mut bad = EarliestBad::default();
    for (g, (p, r)) in groups.into_iter().enumerate() {
        peaks.extend(p);
        bad.note(g * width, r);
    }
    bad.into_result()?;
    Ok(peaks)
}

/// Channels per lane group: [`LANES`], or 8 when more than 8 channels could
/// keep two threads busy (a 16-channel recording runs as two groups of 8 on
/// two cores instead of one group of 16 on one; each channel's arithmetic is
/// the same in either).
fn group_width(channels: usize) -> usize {
    if channels > 8 && rayon::current_num_threads() > 1 {
        8
    } else {
        LANES
    }
}

/// A lane group's peaks, and its earliest bad sample (lane, index), if any.
type GroupResult = (Vec<(f64, usize)>, Result<(), (usize, usize)>);

/// One group of at most `N` channels.
fn run<const N: usize>(
    prep: &Prepared,
    src: Option<&[&[f64]]>,
    group: &mut [Vec<f64>],
    edge: usize,
    pad: Padding,
    h: usize,
    env: Option<&mut [Vec<f64>]>,
    peaks: &mut Vec<(f64, usize)>,
) -> Result<(), (usize, usize)> {
    let n = group[0].len();
    let sink = RmsSink::<N> {
        rms: RmsBackward::new(n, h),
        env,
    };
    let sink = filtfilt_with::<N, _>(prep, src, group, edge, pad.kind, sink)?;
    debug_assert!(sink.rms.done());
    peaks.extend_from_slice(&sink.rms.peak[..group.len()]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emg::peak;
    use crate::signal::PadType;
    use crate::signal::butterworth::{Band, butter};
    use crate::signal::envelope::moving_rms_in_place;
    use crate::signal::filtfilt::sosfiltfilt_from;

    fn channels(k: usize, n: usize) -> Vec<Vec<f64>> {
        (0..k)
            .map(|c| {
                (0..n)
                    .map(|i| {
                        (((i * (13 + 2 * c)) % 89) as f64 - 44.0) * 1e-4 + (i as f64 * 0.3).sin()
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_fused_chain_gives_the_bits_of_the_two_passes() {
        // one thread (lane groups of 16) and two (groups of 8 side by side)
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads);
            pool.build()
                .unwrap()
                .install(fused_chain_against_two_passes);
        }
    }

    fn fused_chain_against_two_passes() {
        // lane groups of 8 and 16 and a second group; RMS blocks shorter than,
        // equal to and longer than the filter's frame blocks; signals whose
        // last RMS block is partial; every padding type
        let sos = butter(4, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        for (k, n) in [(1, 200), (3, 1000), (9, 777), (16, 4099), (17, 300)] {
            let base = channels(k, n);
            let refs: Vec<&[f64]> = base.iter().map(|x| &x[..]).collect();
            for kind in [
                PadType::Odd,
                PadType::Even,
                PadType::Constant,
                PadType::None,
            ] {
                let pad = Padding { kind, len: None };
                let filtered = sosfiltfilt_from(&sos, &refs, pad).unwrap();
                for h in [0, 1, 7, 31, 50, 64, 150, 2 * n] {
                    let mut env = filtered.clone();
                    moving_rms_in_place(&mut env, h);
                    let fused = sosfiltfilt_rms_from(&sos, &refs, pad, h, false).unwrap();
                    assert_eq!(fused.envelope, env, "k={k} n={n} h={h} {kind:?}");
                    assert!(fused.filtered.is_none());
                    let peaks: Vec<(f64, usize)> = env.iter().map(|e| peak(e)).collect();
                    assert_eq!(fused.peaks, peaks);
                    let kept = sosfiltfilt_rms_from(&sos, &refs, pad, h, true).unwrap();
                    assert_eq!(kept.filtered.as_ref(), Some(&filtered));
                    assert_eq!(kept.envelope, env);
                    assert_eq!(kept.peaks, peaks);
                    let mut own = base.clone();
                    let own_peaks = sosfiltfilt_rms_in_place(&sos, &mut own, pad, h).unwrap();
                    assert_eq!((own, own_peaks), (env, peaks), "in place k={k} n={n} h={h}");
                }
            }
        }
    }

    #[test]
    fn signals_of_one_to_a_few_samples() {
        // no padding: a single frame block, RMS windows wider than the signal
        let sos = butter(2, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let pad = Padding {
            kind: PadType::None,
            len: None,
        };
        for (k, n) in [(1, 1), (3, 2), (8, 3), (16, 5)] {
            let base = channels(k, n);
            let refs: Vec<&[f64]> = base.iter().map(|x| &x[..]).collect();
            let filtered = sosfiltfilt_from(&sos, &refs, pad).unwrap();
            for h in [0, 1, 5] {
                let mut env = filtered.clone();
                moving_rms_in_place(&mut env, h);
                let fused = sosfiltfilt_rms_from(&sos, &refs, pad, h, true).unwrap();
                assert_eq!(fused.envelope, env, "k={k} n={n} h={h}");
                assert_eq!(fused.filtered.as_ref(), Some(&filtered));
            }
        }
    }

    #[test]
    fn the_first_peak_wins_among_equal_samples() {
        // a constant signal through an all-pass-like section: every RMS sample
        // inside the window's reach of both ends is the same
        let sos = Sos {
            sections: vec![[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]],
        };
        let x = [vec![2.0; 50]];
        let refs: Vec<&[f64]> = x.iter().map(|v| &v[..]).collect();
        let pad = Padding {
            kind: PadType::None,
            len: None,
        };
        let r = sosfiltfilt_rms_from(&sos, &refs, pad, 3, false).unwrap();
        assert_eq!(r.peaks, vec![(2.0, 0)]);
    }

    #[test]
    fn a_bad_sample_is_found_at_its_place_in_any_channel() {
        let sos = butter(2, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let mut x = channels(11, 3000);
        x[7][2500] = f64::NAN;
        x[3][2600] = f64::INFINITY;
        x[9][2500] = f64::NEG_INFINITY;
        let refs: Vec<&[f64]> = x.iter().map(|v| &v[..]).collect();
        let e = sosfiltfilt_rms_from(&sos, &refs, Padding::default(), 50, false).unwrap_err();
        assert_eq!(e, (7, FilterError::NotFinite { index: 2500 }));
        let e = sosfiltfilt_from(&sos, &refs, Padding::default()).unwrap_err();
        assert_eq!(e, (7, FilterError::NotFinite { index: 2500 }));
        // in the padding's reach at the end, and in a second lane group
        let mut y = channels(20, 300);
        y[18][299] = f64::NAN;
        let refs: Vec<&[f64]> = y.iter().map(|v| &v[..]).collect();
        let e = sosfiltfilt_rms_from(&sos, &refs, Padding::default(), 5, true).unwrap_err();
        assert_eq!(e, (18, FilterError::NotFinite { index: 299 }));
        for mut own in [x, y] {
            let want = {
                let refs: Vec<&[f64]> = own.iter().map(|v| &v[..]).collect();
                sosfiltfilt_rms_from(&sos, &refs, Padding::default(), 5, false).unwrap_err()
            };
            let before = own.clone();
            let e = sosfiltfilt_rms_in_place(&sos, &mut own, Padding::default(), 5).unwrap_err();
            assert_eq!(e, want);
            assert!(
                own.iter()
                    .flatten()
                    .zip(before.iter().flatten())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }
}
