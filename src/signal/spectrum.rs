//! Power spectra: Welch's method as `scipy.signal.welch` with its defaults
//! (periodic Hann window, constant detrend per segment, one-sided density
//! scaling, mean over segments), and the EMG fatigue indicators.
//!
//! - median frequency: the frequency below which half of the power lies, by
//!   linear interpolation of the cumulative sum of the PSD bins;
//! - mean power frequency: Σ f P(f) / Σ P(f).
//!
//! Windows, detrending and averaging are ours; the FFT is `realfft`.

use realfft::RealFftPlanner;

/// A one-sided power spectral density.
#[derive(Debug, Clone, PartialEq)]
pub struct Psd {
    /// Bin frequencies, Hz.
    pub freqs: Vec<f64>,
    /// Density, V²/Hz.
    pub psd: Vec<f64>,
}

/// Welch PSD of `x` at `fs` with segments of `nperseg` samples overlapping by
/// `noverlap` (scipy's default is nperseg / 2). A signal shorter than a segment
/// is one segment of its own length, as scipy does.
pub fn welch(x: &[f64], fs: f64, nperseg: usize, noverlap: Option<usize>) -> Psd {
    let nperseg = nperseg.min(x.len()).max(1);
    let noverlap = noverlap.unwrap_or(nperseg / 2).min(nperseg - 1);
    let step = nperseg - noverlap;
    let nseg = if x.len() >= nperseg {
        (x.len() - noverlap) / step
    } else {
        0
    };
    let win: Vec<f64> = (0..nperseg)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / nperseg as f64).cos())
        .collect();
    let wsum2: f64 = win.iter().map(|w| w * w).sum();
    let scale = 1.0 / (fs * wsum2);
    let nfreq = nperseg / 2 + 1;
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(nperseg);
    let mut input = fft.make_input_vec();
    let mut spec = fft.make_output_vec();
    let mut acc = vec![0.0; nfreq];
    for s in 0..nseg {
        let seg = &x[s * step..s * step + nperseg];
        let mean = seg.iter().sum::<f64>() / nperseg as f64;
        for (i, v) in input.iter_mut().enumerate() {
            *v = (seg[i] - mean) * win[i];
        }
        fft.process(&mut input, &mut spec)
            .expect("buffer sizes match the plan");
        for (a, c) in acc.iter_mut().zip(&spec) {
            *a += c.norm_sqr() * scale;
        }
    }
    let even = nperseg.is_multiple_of(2);
    for (k, a) in acc.iter_mut().enumerate() {
        *a /= nseg.max(1) as f64;
        let edge = k == 0 || (even && k == nfreq - 1);
        if !edge {
            *a *= 2.0;
        }
    }
    Psd {
        freqs: (0..nfreq).map(|k| k as f64 * fs / nperseg as f64).collect(),
        psd: acc,
    }
}

/// Median power frequency, Hz.
pub fn median_frequency(p: &Psd) -> f64 {
    let total: f64 = p.psd.iter().sum();
    if !(total > 0.0) {
        return f64::NAN;
    }
    let half = total / 2.0;
    let mut cum = 0.0;
    for (k, v) in p.psd.iter().enumerate() {
        let next = cum + v;
        if next >= half {
            if k == 0 || *v == 0.0 {
                return p.freqs[k];
            }
            let frac = (half - cum) / v;
            return p.freqs[k - 1] + frac * (p.freqs[k] - p.freqs[k - 1]);
        }
        cum = next;
    }
    *p.freqs.last().unwrap_or(&f64::NAN)
}

/// Mean power frequency, Hz.
pub fn mean_frequency(p: &Psd) -> f64 {
    let total: f64 = p.psd.iter().sum();
    if !(total > 0.0) {
        return f64::NAN;
    }
    p.freqs.iter().zip(&p.psd).map(|(f, v)| f * v).sum::<f64>() / total
}

/// Fraction of the power within ±`half_width` Hz of the harmonics of `line_hz`
/// below `up_to_hz`.
pub fn line_noise_ratio(p: &Psd, line_hz: f64, half_width: f64, up_to_hz: f64) -> f64 {
    let total: f64 = p.psd.iter().sum();
    if !(total > 0.0) {
        return f64::NAN;
    }
    let near = |f: f64| {
        let h = (f / line_hz).round();
        h >= 1.0 && h * line_hz <= up_to_hz && (f - h * line_hz).abs() <= half_width
    };
    p.freqs
        .iter()
        .zip(&p.psd)
        .filter(|(f, _)| near(**f))
        .map(|(_, v)| v)
        .sum::<f64>()
        / total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_power_sits_at_its_frequency() {
        let fs = 1000.0;
        let x: Vec<f64> = (0..4096)
            .map(|i| (2.0 * std::f64::consts::PI * 125.0 * i as f64 / fs).sin())
            .collect();
        let p = welch(&x, fs, 256, None);
        let k = p
            .psd
            .iter()
            .enumerate()
            .fold(0, |b, (i, v)| if *v > p.psd[b] { i } else { b });
        assert_eq!(p.freqs[k], 125.0);
        // Parseval: the density integrates to the variance 1/2
        let power: f64 = p.psd.iter().sum::<f64>() * fs / 256.0;
        assert!((power - 0.5).abs() < 0.01, "{power}");
        assert!((mean_frequency(&p) - 125.0).abs() < 1.0);
        assert!((median_frequency(&p) - 125.0).abs() < 4.0);
        assert!(line_noise_ratio(&p, 125.0, 1.0, 400.0) > 0.4);
    }
}
