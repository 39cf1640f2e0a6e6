//! Properties of the filters and envelopes that any correct implementation has:
//! linearity, DC rejection of the band-pass, zero-phase symmetry under time
//! reversal, and a moving RMS that does not drift over ten minutes.

use proptest::prelude::*;
use spinelab::signal::PadType;
use spinelab::signal::butterworth::{Band, butter};
use spinelab::signal::envelope::{half_window, moving_rms, moving_rms_direct};
use spinelab::signal::filtfilt::{Padding, sosfiltfilt};

use crate::common::lcg_signal;

fn signal(len: usize, seed: u64) -> Vec<f64> {
    lcg_signal(len, seed)
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// 40 cases from a fixed seed: every run tests the same inputs, so a failure
/// reproduces (and a pass is not luck of the draw); `PROPTEST_RNG_SEED` picks
/// another seed by hand.
fn config() -> ProptestConfig {
    let seed = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5EED_1AB5);
    ProptestConfig {
        cases: 40,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn filtfilt_is_linear(seed_a in 0u64..1000, seed_b in 1000u64..2000, alpha in -3.0f64..3.0, order in 1usize..6) {
        let sos = butter(order, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let (a, b) = (signal(800, seed_a), signal(800, seed_b));
        let mix: Vec<f64> = a.iter().zip(&b).map(|(x, y)| alpha * x + y).collect();
        let fa = sosfiltfilt(&sos, &a, Padding::default()).unwrap();
        let fb = sosfiltfilt(&sos, &b, Padding::default()).unwrap();
        let fm = sosfiltfilt(&sos, &mix, Padding::default()).unwrap();
        let scale = max_abs(&fm).max(1.0);
        for i in 0..800 {
            prop_assert!((fm[i] - (alpha * fa[i] + fb[i])).abs() < 1e-12 * scale);
        }
    }

    #[test]
    fn bandpass_rejects_dc(level in -10.0f64..10.0, order in 1usize..9) {
        let sos = butter(order, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let x = vec![level; 2000];
        let y = sosfiltfilt(&sos, &x, Padding::default()).unwrap();
        prop_assert!(max_abs(&y) < 1e-9 * level.abs().max(1.0));
        // an offset added to a signal changes nothing but rounding
        let s = signal(2000, 7);
        let shifted: Vec<f64> = s.iter().map(|v| v + level).collect();
        let (a, b) = (sosfiltfilt(&sos, &s, Padding::default()).unwrap(), sosfiltfilt(&sos, &shifted, Padding::default()).unwrap());
        for i in 200..1800 {
            prop_assert!((a[i] - b[i]).abs() < 1e-9 * level.abs().max(1.0));
        }
    }

    #[test]
    fn zero_phase_commutes_with_time_reversal(seed in 0u64..5000, kind in 0usize..3) {
        // filtering a reversed signal gives the reversed result. The initial
        // conditions sit at the forward pass's start, so near the two ends the
        // results differ by a start-up transient; it decays with the slowest pole
        // (for the 8-pole band-pass at 2000 Hz, below 1e-9 of the signal after ~2500
        // samples), so the interior must agree to rounding.
        let pad = Padding { kind: [PadType::Odd, PadType::Even, PadType::Constant][kind], len: None };
        let sos = butter(4, Band::Bandpass(20.0, 450.0), 2000.0).unwrap();
        let n = 8000;
        let x = signal(n, seed);
        let mut rev = x.clone();
        rev.reverse();
        let y = sosfiltfilt(&sos, &x, pad).unwrap();
        let mut yr = sosfiltfilt(&sos, &rev, pad).unwrap();
        yr.reverse();
        let scale = max_abs(&y);
        for i in 3000..n - 3000 {
            prop_assert!((y[i] - yr[i]).abs() < 1e-9 * scale, "i={} {} vs {}", i, y[i], yr[i]);
        }
    }

    #[test]
    fn lowpass_passes_a_slow_sine(f in 0.1f64..1.0, cutoff in 5.0f64..10.0) {
        let sos = butter(2, Band::Lowpass(cutoff), 200.0).unwrap();
        let x: Vec<f64> = (0..2000).map(|i| (2.0 * std::f64::consts::PI * f * i as f64 / 200.0).sin()).collect();
        let y = sosfiltfilt(&sos, &x, Padding::default()).unwrap();
        // |H|^2 = 1 / (1 + (f/fc)^4) for a 2nd-order Butterworth run twice
        let gain = 1.0 / (1.0 + (f / cutoff).powi(4));
        for i in 400..1600 {
            prop_assert!((y[i] - gain * x[i]).abs() < 2e-3);
        }
    }
}

#[test]
fn moving_rms_does_not_drift_over_ten_minutes() {
    let fs = 2000.0;
    let n = 600 * fs as usize;
    let h = half_window(50.0, fs);
    // bursts of 1 V amid 10 uV noise: the hardest case for a running sum
    let base = signal(n, 99);
    let x: Vec<f64> = base
        .iter()
        .enumerate()
        .map(|(i, v)| if (i / 50_000) % 7 == 3 { *v } else { v * 1e-5 })
        .collect();
    let fast = moving_rms(&x, h);
    let direct = moving_rms_direct(&x, h);
    let mut worst: f64 = 0.0;
    for (a, b) in fast.iter().zip(&direct) {
        worst = worst.max((a - b).abs() / b.abs());
    }
    println!("moving RMS over 10 min: largest relative difference from the direct sum {worst:e}");
    assert!(worst < 1e-12, "{worst}");
}

/// One value of a random design: a plain number, a constant, a hole or an
/// infinity (issue 34 item 6).
fn design_value(kind: u8, x: f64) -> f64 {
    match kind % 6 {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => 5.0,
        _ => x,
    }
}

proptest! {
    #![proptest_config(config())]

    /// Random designs with holes, constants and infinities (1–4 subjects,
    /// one or two loads, 1–3 repetitions, conditions missing) go through
    /// every table, every model and the rendering of the tables without a
    /// panic: a degenerate case is a row without a statistic, or an error.
    #[test]
    fn statistics_never_panic_on_degenerate_designs(
        cells in proptest::collection::vec((0u8..4, any::<bool>(), 0u8..2, 1u32..4, 0u8..12, -50.0f64..50.0), 0..40)
    ) {
        use spinelab::stats::metrics::MetricRow;
        let p = spinelab::pipeline::Pipeline::default();
        let rows: Vec<MetricRow> = cells
            .iter()
            .map(|&(s, exo, load, rep, kind, x)| MetricRow {
                subject: format!("S{s}"),
                trial: format!("{}_{}kg_{rep}", if exo { "exo" } else { "noexo" }, 8 * load),
                exo,
                load_kg: 8.0 * f64::from(load),
                repetition: rep,
                cycle: Some(1),
                variable: if kind % 2 == 0 { "peak_pct_mvc_TES".into() } else { "frp_present_TES".into() },
                unit: "%MVC".into(),
                value: design_value(kind / 2, x),
            })
            .collect();
        if let Ok((tables, _)) = spinelab::run::study_tables(&rows, &p) {
            let models = spinelab::run::study_models(&rows, &p);
            let _ = spinelab::report::render_tables(&tables, &models, &rows, &p);
        }
    }
}
