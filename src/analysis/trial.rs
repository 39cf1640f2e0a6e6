//! One task trial through every stage: EMG, kinematics, dynamics, metrics and
//! curves. Pure: takes the ingested trial, the session's MVC references and
//! the planned filters, returns a [`TrialResult`].
//!
//! Windows: each metric is computed over the whole trial (the row without a
//! cycle) and over every cycle found on the cycle angle (rows with the cycle
//! number). A cycle's window is the samples from its onset to its end on each
//! signal's own time base ([`cycles::window`]). The tables read the cycle
//! rows (mean over cycles, then repetitions), so the whole-trial rows of
//! `trials.csv` are for inspection only. The spectra follow
//! `emg.spectrum_window` (see [`crate::emg`]): per cycle by default, with
//! the line-noise flag over all cycles pooled; the other quality flags are
//! over the whole recording.
//!
//! A muscle without an MVC reference (`None` in `mvc`) has no %MVC metrics,
//! curve or above-100 % flag; its peak time (read off the envelope, which
//! peaks where its %MVC would), spectra and quality flags are kept.

use crate::dynamics::{self, Dynamics, integral_abs};
use std::ops::Range;

use crate::emg::{self, EmgDesign, Quality, SpectrumWindow};
use crate::kinematics::{self, KinematicsOut, StandingRef, cycles};
use crate::model::{Signal, Subject, Trial, TrialMeta, Variable};
use crate::outcome::{QcItem, QcRow, TrialCurves, TrialError, TrialResult, TrialSignals};
use crate::pipeline::Pipeline;
use crate::signal::butterworth::Sos;
use crate::stats::metrics::MetricRow;

/// The filters a trial needs, at its own rates.
#[derive(Debug, Clone, Copy)]
pub struct Designs<'a> {
    /// EMG chain at the EMG rate.
    pub emg: &'a EmgDesign,
    /// Marker low-pass at the marker rate.
    pub markers: &'a Sos,
}

/// The envelopes of the pipeline's muscles of a trial (band-passed too when
/// `keep_filtered`, for the spectra and quality flags), and the indices of
/// the muscles' channels in `signal`.
pub fn emg_envelopes(
    signal: &Signal,
    muscles: &[String],
    cfg: &emg::EmgCfg,
    d: &EmgDesign,
    keep_filtered: bool,
) -> Result<(emg::Envelopes, Vec<usize>), emg::EmgError> {
    let idx = emg::resolve_muscles(signal, muscles, cfg)?;
    let e = emg::envelopes(signal, &idx, muscles, d, keep_filtered)?;
    Ok((e, idx))
}

/// What the stages computed for one trial, before metrics are read off.
struct Stages {
    raw_idx: Vec<usize>,
    filtered: Signal,
    envelope: Signal,
    pct: Signal,
    above: Vec<usize>,
    has_mvc: Vec<bool>,
    kin: KinematicsOut,
    /// Torques, device forces and disc loads, when the chain's points are
    /// usable.
    dynamics: Option<Dynamics>,
    /// The base torque and compression with the base moved (the
    /// sensitivity to the joint centre's place).
    shifted: Vec<Shifted>,
}

/// How far the sensitivity moves the chain's base along w, m.
pub const BASE_SHIFT_M: f64 = 0.02;

/// The base torque and compression with the chain's base moved by
/// [`BASE_SHIFT_M`] ventral or dorsal (along −w or +w of the first marker
/// segment); NaN where the moved chain cannot be built.
struct Shifted {
    /// `ventral2cm` or `dorsal2cm`.
    name: &'static str,
    tau: Vec<f64>,
    compression: Vec<f64>,
}

fn run_stages(
    trial: &Trial,
    subject: &Subject,
    p: &Pipeline,
    d: Designs<'_>,
    mvc: &[Option<f64>],
    zero: Option<&StandingRef>,
) -> Result<Stages, TrialError> {
    let signal = trial
        .emg
        .as_ref()
        .ok_or(TrialError::Missing("EMG/analog section"))?;
    let markers = trial
        .markers
        .as_ref()
        .ok_or(TrialError::Missing("marker trajectories"))?;
    let (e, raw_idx) = emg_envelopes(signal, &p.emg.muscles, &p.emg, d.emg, true)?;
    let (filtered, envelope) = (e.filtered.expect("kept"), e.envelope);
    let refs: Vec<f64> = mvc.iter().map(|r| r.unwrap_or(f64::NAN)).collect();
    let (pct, above) = emg::normalise(envelope.clone(), &refs);
    let has_mvc = mvc.iter().map(Option::is_some).collect();
    let kin = kinematics::process_with(markers, p.kinematics(), d.markers, zero)?;
    let (dynamics, shifted) = dynamics_of(&kin, subject, p, &trial.meta)?;
    Ok(Stages {
        raw_idx,
        filtered,
        envelope,
        pct,
        above,
        has_mvc,
        kin,
        dynamics,
        shifted,
    })
}

fn dynamics_of(
    kin: &KinematicsOut,
    subject: &Subject,
    p: &Pipeline,
    meta: &crate::model::TrialMeta,
) -> Result<(Option<Dynamics>, Vec<Shifted>), TrialError> {
    let usable = !p.chain.segment.is_empty()
        && p.chain
            .points
            .iter()
            .all(|pt| !kin.bad_markers.contains(pt));
    if !usable {
        return Ok((None, Vec::new()));
    }
    let lumbar = if p.rhythm.lumbar.is_empty() {
        "lumbar"
    } else {
        &p.rhythm.lumbar
    };
    let trial = dynamics::DynTrial {
        subject,
        planar: &kin.planar,
        standing: kin.standing_frames,
        load_kg: meta.load_kg,
        exo: meta.exo,
        lumbar_deg: kin.angle(lumbar).map(|a| a.values.as_slice()),
    };
    let d = dynamics::analyse(p.dynamics(), trial)?;
    let frames = kin.planar.frames();
    let shifted = [("ventral2cm", -BASE_SHIFT_M), ("dorsal2cm", BASE_SHIFT_M)]
        .into_iter()
        .map(|(name, dw)| {
            let mut chain = p.chain.clone();
            chain.base_offset.normal_m += dw;
            let cfg = dynamics::DynCfg {
                chain: &chain,
                ..p.dynamics()
            };
            match dynamics::analyse(cfg, trial) {
                Ok(mut m) => Shifted {
                    name,
                    tau: m.torques.tau.swap_remove(0),
                    compression: m.spine.compression_n,
                },
                Err(_) => Shifted {
                    name,
                    tau: vec![f64::NAN; frames],
                    compression: vec![f64::NAN; frames],
                },
            }
        })
        .collect();
    Ok((Some(d), shifted))
}

/// Run one task trial.
pub fn process_trial(
    trial: &Trial,
    subject: &Subject,
    p: &Pipeline,
    d: Designs<'_>,
    mvc: &[Option<f64>],
    zero: Option<&StandingRef>,
    want_signals: bool,
) -> Result<TrialResult, TrialError> {
    let s = run_stages(trial, subject, p, d, mvc, zero)?;
    let meta = &trial.meta;
    let mut metrics = Vec::new();
    let rows = &mut |cycle: Option<u32>, v: Variable, value: f64| {
        metrics.push(MetricRow::of(meta, cycle, &v, value));
    };
    let coverage = emg_coverage(&s, meta)?;
    window_metrics(&s, p, None, None, true, rows);
    for (k, c) in s.kin.cycles.iter().enumerate() {
        let whole = coverage[k] >= 1.0;
        window_metrics(&s, p, Some(k as u32 + 1), Some(c), whole, rows);
    }
    let mut qc = coverage_rows(&meta.id, &s, &coverage);
    qc.extend(marker_span_row(&meta.id, trial));
    qc.extend(spectra_and_quality(trial, &s, p, d.emg, rows));
    qc.extend(posture_exclusions(&meta.id, &s.kin, p));
    Ok(TrialResult {
        meta: meta.clone(),
        metrics,
        qc,
        curves: curves_of(&s, p, &coverage),
        signals: want_signals.then(|| signals_of(&s, p)),
    })
}

/// The EMG's span on the markers' clock: its first and last sample, s.
fn emg_span(e: &Signal) -> (f64, f64) {
    let last = e.len().saturating_sub(1) as f64 / e.rate_hz;
    (e.start_s, e.start_s + last)
}

/// The share of each cycle's time window `[t_onset, t_end]` that the EMG's
/// span covers (half a sample's slack at either end), 0 to 1. An error when
/// the trial has cycles and the EMG covers none of them: an offset or a
/// file that does not belong to the markers.
fn emg_coverage(s: &Stages, meta: &TrialMeta) -> Result<Vec<f64>, TrialError> {
    let (from, to) = emg_span(&s.pct);
    let slack = 0.5 / s.pct.rate_hz;
    let share = |c: &cycles::Cycle| {
        let span = c.t_end - c.t_onset;
        let covered = c.t_end.min(to + slack) - c.t_onset.max(from - slack);
        if !(span > 0.0) {
            return 1.0;
        }
        (covered / span).clamp(0.0, 1.0)
    };
    let shares: Vec<f64> = s.kin.cycles.iter().map(share).collect();
    let (Some(first), Some(last)) = (s.kin.cycles.first(), s.kin.cycles.last()) else {
        return Ok(shares);
    };
    if shares.iter().all(|&f| f == 0.0) {
        return Err(TrialError::NoEmgCoverage {
            emg_from_s: from,
            emg_to_s: to,
            offset_s: meta.emg.as_ref().map_or(0.0, |(_, o)| *o),
            cycles_from_s: first.t_onset,
            cycles_to_s: last.t_end,
        });
    }
    Ok(shares)
}

/// A flagged `emg_coverage` row for each cycle the EMG covers in part.
fn coverage_rows(trial: &str, s: &Stages, coverage: &[f64]) -> Vec<QcRow> {
    let (from, to) = emg_span(&s.pct);
    s.kin
        .cycles
        .iter()
        .zip(coverage)
        .enumerate()
        .filter(|(_, (_, f))| **f < 1.0)
        .map(|(k, (c, &f))| QcRow {
            trial: trial.to_string(),
            item: QcItem::EmgCoverage,
            name: format!("cycle {}", k + 1),
            value: f,
            flag: true,
            note: format!(
                "cycle {} ({:.3}–{:.3} s): the EMG ({from:.3}–{to:.3} s) covers {:.1} % of it",
                k + 1,
                c.t_onset,
                c.t_end,
                100.0 * f
            ),
        })
        .collect()
}

/// The largest distance between two markers' mean positions (gaps left
/// out), m; NaN without two markers with a position.
fn marker_span_m(m: &crate::model::Markers) -> f64 {
    let means: Vec<[f64; 3]> = m
        .positions
        .iter()
        .filter_map(|track| {
            let valid: Vec<&[f64; 3]> = track.iter().filter(|p| p[0].is_finite()).collect();
            (!valid.is_empty()).then(|| {
                let n = valid.len() as f64;
                [0, 1, 2].map(|k| valid.iter().map(|p| p[k]).sum::<f64>() / n)
            })
        })
        .collect();
    let mut span = f64::NAN;
    for (i, a) in means.iter().enumerate() {
        for b in &means[i + 1..] {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            span = if span.is_nan() { d } else { span.max(d) };
        }
    }
    span
}

/// The `marker_span_m` row: the markers' span, flagged outside
/// [`crate::outcome::MARKER_SPAN_M`] (a person's markers span ~0.5–2 m).
fn marker_span_row(trial_id: &str, trial: &Trial) -> Option<QcRow> {
    let m = trial.markers.as_ref()?;
    let span = marker_span_m(m);
    if span.is_nan() {
        return None;
    }
    let (lo, hi) = crate::outcome::MARKER_SPAN_M;
    let flag = !(span >= lo && span <= hi);
    let note = if flag {
        format!(
            "the markers span {} m, implausible for a person (expected {lo}–{hi} m): the positions' unit was probably read wrongly (metres taken as mm, or mm as m); declare it in the file's header (`T12_x [m]`) or the pipeline",
            crate::format::num(span)
        )
    } else {
        String::new()
    };
    Some(QcRow {
        trial: trial_id.to_string(),
        item: QcItem::MarkerSpan,
        name: String::new(),
        value: span,
        flag,
        note,
    })
}

/// A sink of metric values: (cycle, variable, value).
type Rows<'a> = &'a mut dyn FnMut(Option<u32>, Variable, f64);

/// The EMG's metrics over envelope samples `[e_from, e_to)`: peak, its
/// time and mean %MVC per muscle (only the peak's time without an MVC), and
/// the co-contraction indices of each pair with both MVCs.
fn emg_metrics(
    s: &Stages,
    p: &Pipeline,
    cycle: Option<u32>,
    (e_from, e_to): (usize, usize),
    rows: Rows<'_>,
) {
    let pct = &s.pct;
    for (k, (m, ch)) in p.emg.muscles.iter().zip(&pct.channels).enumerate() {
        if s.has_mvc[k] {
            let (peak, t_peak, mean) =
                emg::peak_and_mean(&ch.data, pct.rate_hz, pct.start_s, e_from, e_to);
            rows(cycle, Variable::PeakPctMvc(m.clone()), peak);
            rows(cycle, Variable::PeakTime(m.clone()), t_peak);
            rows(cycle, Variable::MeanPctMvc(m.clone()), mean);
        } else {
            let env = &s.envelope;
            let data = &env.channels[k].data;
            let (_, t_peak, _) = emg::peak_and_mean(data, env.rate_hz, env.start_s, e_from, e_to);
            rows(cycle, Variable::PeakTime(m.clone()), t_peak);
        }
    }
    for ([a, b], (ia, ib)) in p.emg.cocontraction.iter().zip(pair_indices(p)) {
        if !(s.has_mvc[ia] && s.has_mvc[ib]) {
            continue; // no %MVC for one of the two: said once by the MVC warning
        }
        let (x, y) = (&pct.channels[ia].data, &pct.channels[ib].data);
        let (w, r) = emg::cocontraction::indices(&x[e_from..e_to], &y[e_from..e_to]);
        let pair = format!("{a}_{b}");
        rows(cycle, Variable::CciWinter(pair.clone()), w);
        rows(cycle, Variable::CciRudolph(pair), r);
    }
}

/// The metrics of one window: the whole trial (`c` = `None`) or one cycle;
/// the EMG's only where it covers the whole window (`emg_covers`).
fn window_metrics(
    s: &Stages,
    p: &Pipeline,
    cycle: Option<u32>,
    c: Option<&cycles::Cycle>,
    emg_covers: bool,
    rows: Rows<'_>,
) {
    let (mr, ms, frames) = (
        s.kin.planar.rate_hz,
        s.kin.planar.start_s,
        s.kin.planar.frames(),
    );
    let pct = &s.pct;
    let (e_from, e_to) = c.map_or((0, pct.len()), |c| {
        cycles::window(c, pct.rate_hz, pct.start_s, pct.len())
    });
    let (k_from, k_to) = c.map_or((0, frames), |c| cycles::window(c, mr, ms, frames));
    if let Some(c) = c {
        rows(cycle, Variable::CycleDuration, c.t_end - c.t_onset);
    }
    if emg_covers {
        emg_metrics(s, p, cycle, (e_from, e_to), rows);
    }
    if let Some(c) = c {
        if emg_covers {
            relaxation_metrics(s, p, cycle, c, rows);
        }
        rhythm_metrics(s, p, cycle, c, rows);
    }
    for a in &s.kin.angles {
        let seg = &a.values[k_from.min(a.values.len())..k_to.min(a.values.len())];
        let (min, max) = min_max(seg);
        rows(cycle, Variable::PeakAngle(a.name.clone()), max);
        if cycle.is_some() {
            rows(cycle, Variable::RangeAngle(a.name.clone()), max - min);
        }
    }
    for name in &s.kin.excluded_angles {
        rows(cycle, Variable::PeakAngle(name.clone()), f64::NAN);
    }
    if let Some(d) = &s.dynamics {
        dynamics_metrics(s, d, (k_from, k_to), mr, cycle, rows);
    }
}

/// The torques', the device's and the disc's metrics over marker frames
/// `[from, to)`, with the ±2 cm base-shift analyses' peaks.
fn dynamics_metrics(
    s: &Stages,
    d: &Dynamics,
    (k_from, k_to): (usize, usize),
    mr: f64,
    cycle: Option<u32>,
    rows: Rows<'_>,
) {
    for (j, tau) in d.joints.iter().zip(&d.torques.tau) {
        let (_, max) = min_max(&tau[k_from..k_to.min(tau.len())]);
        rows(cycle, Variable::PeakTorque(j.clone()), max);
    }
    let clbl = integral_abs(&d.torques.tau[0], mr, k_from, k_to);
    rows(cycle, Variable::Clbl(d.joints[0].clone()), clbl);
    load_metrics(d, (k_from, k_to), mr, cycle, rows);
    let level = dynamics::spine::LEVEL;
    for sh in &s.shifted {
        let tau = peak_of(&sh.tau[k_from..k_to.min(sh.tau.len())]);
        let c = peak_of(&sh.compression[k_from..k_to.min(sh.compression.len())]);
        let torque = Variable::SensPeakTorque(format!("{}_{}", d.joints[0], sh.name));
        rows(cycle, torque, tau);
        let compression = Variable::SensPeakCompression(format!("{level}_{}", sh.name));
        rows(cycle, compression, c);
    }
}

/// The device's and the disc's metrics over marker frames `[from, to)`.
fn load_metrics(
    d: &Dynamics,
    (from, to): (usize, usize),
    rate: f64,
    cycle: Option<u32>,
    rows: Rows<'_>,
) {
    use dynamics::spine::LEVEL;
    fn w(x: &[f64], from: usize, to: usize) -> &[f64] {
        &x[from.min(x.len())..to.min(x.len())]
    }
    let peak = |x: &[f64]| peak_of(w(x, from, to));
    if let Some(e) = &d.device {
        rows(
            cycle,
            Variable::PeakExoForce("chest".into()),
            peak(&e.chest_n),
        );
        rows(
            cycle,
            Variable::PeakExoForce("back".into()),
            peak(&e.back_n),
        );
        rows(
            cycle,
            Variable::PeakExoMoment(d.joints[0].clone()),
            peak(&e.moment_nm),
        );
    }
    let sp = &d.spine;
    let c = w(&sp.compression_n, from, to);
    let mean = c.iter().sum::<f64>() / c.len() as f64;
    rows(
        cycle,
        Variable::PeakCompression(LEVEL.into()),
        peak(&sp.compression_n),
    );
    rows(cycle, Variable::MeanCompression(LEVEL.into()), mean);
    rows(
        cycle,
        Variable::CumCompression(LEVEL.into()),
        dynamics::integral(&sp.compression_n, rate, from, to),
    );
    let shear = w(&sp.shear_n, from, to)
        .iter()
        .fold(f64::NAN, |m: f64, &v| {
            if m.is_nan() || v.abs() > m.abs() {
                v
            } else {
                m
            }
        });
    rows(cycle, Variable::PeakShear(LEVEL.into()), shear);
    rows(cycle, Variable::PeakIdp(LEVEL.into()), peak(&sp.idp_mpa));
}

/// The `[rhythm]` of cycle `c`: the lumbar share of trunk flexion at each
/// `at_pct`, and the peak L5–S1 flexion (seed 003's partition of the
/// lumbar angle).
fn rhythm_metrics(s: &Stages, p: &Pipeline, cycle: Option<u32>, c: &cycles::Cycle, rows: Rows<'_>) {
    let r = &p.rhythm;
    let (Some(trunk), Some(lumbar)) = (s.kin.angle(&r.trunk), s.kin.angle(&r.lumbar)) else {
        return;
    };
    let (mr, ms) = (s.kin.planar.rate_hz, s.kin.planar.start_s);
    let n = trunk.values.len().min(lumbar.values.len());
    let frame = |t: f64| (((t - ms) * mr).round().max(0.0) as usize).min(n.saturating_sub(1));
    let (i0, im, ie) = (frame(c.t_onset), frame(c.t_max), frame(c.t_end));
    if im <= i0 {
        return;
    }
    let shares =
        crate::kinematics::rhythm::lumbar_shares(&trunk.values, &lumbar.values, i0, im, &r.at_pct);
    for (&at, v) in r.at_pct.iter().zip(shares) {
        rows(
            cycle,
            Variable::LumbarShare(crate::format::num(at).trim_end_matches(".0").to_string()),
            v,
        );
    }
    let (_, peak) = min_max(&lumbar.values[i0..=ie]);
    rows(
        cycle,
        Variable::PeakAngle("l5s1".into()),
        peak * r.l5s1_fraction(),
    );
}

/// Flexion–relaxation of each `emg.flexion_relaxation` muscle in cycle `c`
/// ([`emg::relaxation`]): the FRR, whether there is silence, and its onset
/// and cessation as the trunk and lumbar angles and as cycle %.
fn relaxation_metrics(
    s: &Stages,
    p: &Pipeline,
    cycle: Option<u32>,
    c: &cycles::Cycle,
    rows: Rows<'_>,
) {
    use emg::relaxation::{Phases, Series, relaxation};
    let fr = &p.emg.flexion_relaxation;
    let Some(angle) = s.kin.angle(&p.cycles.signal) else {
        return;
    };
    let (mr, ms) = (s.kin.planar.rate_hz, s.kin.planar.start_s);
    fn series(values: &[f64], rate_hz: f64, start_s: f64) -> Series<'_> {
        Series {
            values,
            rate_hz,
            start_s,
        }
    }
    let phases = Phases {
        onset: c.t_onset,
        max: c.t_max,
        end: c.t_end,
    };
    let pct = &s.pct;
    for m in &fr.muscles {
        let Some(k) = p
            .emg
            .muscles
            .iter()
            .position(|x| x == m)
            .filter(|&k| s.has_mvc[k])
        else {
            continue;
        };
        let env = Series {
            values: &pct.channels[k].data,
            rate_hz: pct.rate_hz,
            start_s: pct.start_s,
        };
        let r = relaxation(env, series(&angle.values, mr, ms), phases, fr);
        rows(cycle, Variable::Frr(m.clone()), r.frr);
        rows(
            cycle,
            Variable::FrpPresent(m.clone()),
            f64::from(u8::from(r.silence.is_some())),
        );
        let (on, off) = r.silence.unwrap_or((f64::NAN, f64::NAN));
        for a in s
            .kin
            .angles
            .iter()
            .filter(|a| a.name == "trunk" || a.name == "lumbar")
        {
            let at = |t: f64| {
                if t.is_nan() {
                    f64::NAN
                } else {
                    series(&a.values, mr, ms).at(t)
                }
            };
            let key = format!("{m}_{}", a.name);
            rows(cycle, Variable::SilenceOnsetAngle(key.clone()), at(on));
            rows(cycle, Variable::SilenceEndAngle(key), at(off));
        }
        rows(cycle, Variable::SilenceOnsetPct(m.clone()), phases.pct(on));
        rows(cycle, Variable::SilenceEndPct(m.clone()), phases.pct(off));
    }
}

/// The channel indices of each `emg.cocontraction` pair (validated to name
/// muscles of `emg.muscles`).
fn pair_indices(p: &Pipeline) -> Vec<(usize, usize)> {
    let at = |m: &String| p.emg.muscles.iter().position(|x| x == m).unwrap_or(0);
    p.emg
        .cocontraction
        .iter()
        .map(|[a, b]| (at(a), at(b)))
        .collect()
}

/// The `[qc]` posture limits a trial exceeds, as flagged `excluded` rows (the
/// peak of the angle over the whole recording; a NaN peak is not judged).
fn posture_exclusions(trial: &str, kin: &KinematicsOut, p: &Pipeline) -> Vec<QcRow> {
    let mut out = Vec::new();
    for (angle, key, limit) in p.qc.limits() {
        let Some(a) = kin.angles.iter().find(|a| a.name == angle) else {
            continue;
        };
        let (_, peak) = min_max(&a.values);
        if peak > limit {
            out.push(QcRow {
                trial: trial.to_string(),
                item: QcItem::Excluded,
                name: angle.to_string(),
                value: peak,
                flag: true,
                note: format!(
                    "peak {angle} {peak:.1} deg > {key} = {limit}: the trial enters no table"
                ),
            });
        }
    }
    out
}

/// The largest value of `x`, NaN when it has none but NaN.
fn peak_of(x: &[f64]) -> f64 {
    let (_, max) = min_max(x);
    if max == f64::NEG_INFINITY {
        f64::NAN
    } else {
        max
    }
}

fn min_max(x: &[f64]) -> (f64, f64) {
    let max = x.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
    let min = x.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    (min, max)
}

/// A window of the spectra: the metric rows' cycle (`None` for one row per
/// trial) and its sample ranges of the filtered EMG.
type SpectrumRow = (Option<u32>, Vec<Range<usize>>);

/// The spectra's windows of a trial as sample ranges of the filtered EMG:
/// the metric rows and the ranges of the line-noise flag.
fn spectrum_windows(s: &Stages, w: SpectrumWindow) -> (Vec<SpectrumRow>, Vec<Range<usize>>) {
    let f = &s.filtered;
    let cycles: Vec<Range<usize>> = s
        .kin
        .cycles
        .iter()
        .map(|c| {
            let (a, b) = cycles::window(c, f.rate_hz, f.start_s, f.len());
            a..b
        })
        .collect();
    match w {
        SpectrumWindow::Trial => {
            let all: Vec<Range<usize>> = std::iter::once(0..f.len()).collect();
            (vec![(None, all.clone())], all)
        }
        SpectrumWindow::Active => (vec![(None, cycles.clone())], cycles),
        SpectrumWindow::Cycle => {
            let rows = (1..)
                .zip(&cycles)
                .map(|(k, r)| (Some(k), vec![r.clone()]))
                .collect();
            (rows, cycles)
        }
    }
}

/// The spectra (as metrics, over the pipeline's spectrum window) and the QC
/// rows of a trial.
fn spectra_and_quality(
    trial: &Trial,
    s: &Stages,
    p: &Pipeline,
    d: &EmgDesign,
    rows: Rows<'_>,
) -> Vec<QcRow> {
    let signal = trial.emg.as_ref().expect("checked by run_stages");
    let id = &trial.meta.id;
    let (windows, flag_window) = spectrum_windows(s, p.emg.spectrum_window);
    let mut qc = Vec::new();
    for (k, m) in p.emg.muscles.iter().enumerate() {
        let f = &s.filtered.channels[k].data;
        let mut line_ratio = None;
        for (cycle, ranges) in &windows {
            let sp = emg::spectrum(f, d, ranges);
            rows(*cycle, Variable::Mdf(m.clone()), sp.mdf_hz);
            rows(*cycle, Variable::Mnf(m.clone()), sp.mnf_hz);
            if *ranges == flag_window {
                line_ratio = Some(sp.line_ratio); // trial, active: the same spectrum
            }
        }
        let line_ratio = line_ratio.unwrap_or_else(|| emg::spectrum(f, d, &flag_window).line_ratio);
        let q = emg::quality(&signal.channels[s.raw_idx[k]].data, line_ratio, &p.emg);
        let above = s.has_mvc[k].then_some(s.above[k]);
        qc.extend(emg_flags(id, m, &q, above, p.emg.line_hz));
    }
    let row = |item, name: &str, value, flag, note: String| QcRow {
        trial: id.clone(),
        item,
        name: name.to_string(),
        value,
        flag,
        note,
    };
    for (name, n) in &s.kin.filled {
        qc.push(row(
            QcItem::FilledFrames,
            name,
            *n as f64,
            false,
            String::new(),
        ));
    }
    for f in &s.kin.flags {
        qc.push(row(QcItem::UnfilledGap, "", f64::NAN, true, f.clone()));
    }
    let n = s.kin.cycles.len() as f64;
    let none = s.kin.cycles.is_empty();
    let note = match (&s.kin.no_cycle, none) {
        (Some(why), _) => format!("{why}: the trial is in no per-cycle table"),
        (None, true) => format!(
            "no cycle found on `{}`: the trial is in no per-cycle table",
            p.cycles.signal
        ),
        (None, false) => String::new(),
    };
    qc.push(row(QcItem::Cycles, "", n, none, note));
    qc
}

/// The EMG QC rows of one muscle (the above-100 % count only with an MVC
/// reference), from a table of (item, value, flag, note when flagged).
fn emg_flags(
    trial: &str,
    muscle: &str,
    q: &Quality,
    above: Option<usize>,
    line_hz: f64,
) -> Vec<QcRow> {
    let above = above.map(|n| {
        (
            QcItem::Above100Pct,
            n as f64,
            n > 0,
            "samples above 100 %MVC".to_string(),
        )
    });
    [
        (QcItem::EmgSdV, q.sd_v, q.flat, "flat channel".to_string()),
        (
            QcItem::EmgClipFraction,
            q.clip_fraction,
            q.clipping,
            "clipping".into(),
        ),
        (
            QcItem::EmgLineRatio,
            q.line_ratio,
            q.line_noise,
            format!("{line_hz} Hz line noise"),
        ),
    ]
    .into_iter()
    .chain(above)
    .map(|(item, value, flag, note)| QcRow {
        trial: trial.to_string(),
        item,
        name: muscle.to_string(),
        value,
        flag,
        note: if flag { note } else { String::new() },
    })
    .collect()
}

fn curves_of(s: &Stages, p: &Pipeline, coverage: &[f64]) -> TrialCurves {
    let kin = &s.kin;
    let (points, warp) = (p.cycles.points, p.cycles.warp);
    let (mr, ms) = (kin.planar.rate_hz, kin.planar.start_s);
    let mut variables = Vec::new();
    let mut values = Vec::new();
    // an EMG curve (`emg`) of a cycle the EMG covers in part is all NaN
    // (the QC row `emg_coverage` says why); the ensembles leave it out
    let mut add = |v: Variable, x: &[f64], rate: f64, start: f64, emg: bool| {
        variables.push(v);
        values.push(
            kin.cycles
                .iter()
                .zip(coverage)
                .map(|(c, &f)| match emg && f < 1.0 {
                    true => vec![f64::NAN; points],
                    false => cycles::normalise(x, rate, start, c, points, warp),
                })
                .collect(),
        );
    };
    for a in &kin.angles {
        add(Variable::Angle(a.name.clone()), &a.values, mr, ms, false);
    }
    let r = &p.rhythm;
    if let Some(share) = lumbar_share(kin, r) {
        add(
            Variable::LumbarShareCurve(r.lumbar.clone()),
            &share,
            mr,
            ms,
            false,
        );
    }
    let pct = &s.pct;
    for (m, ch) in p.emg.muscles.iter().zip(&pct.channels) {
        add(
            Variable::PctMvc(m.clone()),
            &ch.data,
            pct.rate_hz,
            pct.start_s,
            true,
        );
    }
    for (v, x) in cocontraction_curves(s, p) {
        add(v, &x, pct.rate_hz, pct.start_s, true);
    }
    if let Some(d) = &s.dynamics {
        for (j, tau) in d.joints.iter().zip(&d.torques.tau) {
            add(Variable::Torque(j.clone()), tau, mr, ms, false);
        }
        for (v, x) in load_columns(d) {
            if !matches!(v, Variable::Shear(_)) {
                add(v, x, mr, ms, false);
            }
        }
    }
    TrialCurves { variables, values }
}

/// The rhythm as a curve: 100 lumbar / trunk, both zeroed on standing,
/// NaN where the trunk is within 1° of standing (inside an angle-defined
/// cycle the trunk is above cycles.onset_deg).
fn lumbar_share(
    kin: &crate::kinematics::KinematicsOut,
    r: &crate::kinematics::rhythm::RhythmCfg,
) -> Option<Vec<f64>> {
    let (trunk, lumbar) = (kin.angle(&r.trunk)?, kin.angle(&r.lumbar)?);
    let share = trunk.values.iter().zip(&lumbar.values);
    Some(
        share
            .map(|(&t, &l)| {
                if t.abs() >= 1.0 {
                    100.0 * l / t
                } else {
                    f64::NAN
                }
            })
            .collect(),
    )
}

/// Rudolph's and Winter's co-contraction per %MVC sample, for each pair
/// with both MVCs.
fn cocontraction_curves(s: &Stages, p: &Pipeline) -> Vec<(Variable, Vec<f64>)> {
    let pct = &s.pct;
    let mut out = Vec::new();
    for ([a, b], (ia, ib)) in p.emg.cocontraction.iter().zip(pair_indices(p)) {
        if !(s.has_mvc[ia] && s.has_mvc[ib]) {
            continue;
        }
        let (x, y) = (&pct.channels[ia].data, &pct.channels[ib].data);
        let per_sample = |f: fn(f64, f64) -> f64| -> Vec<f64> {
            x.iter().zip(y).map(|(&u, &v)| f(u, v)).collect()
        };
        let pair = format!("{a}_{b}");
        let rudolph = per_sample(emg::cocontraction::rudolph);
        out.push((Variable::Cocontraction(pair.clone()), rudolph));
        let winter = per_sample(emg::cocontraction::winter);
        out.push((Variable::CocontractionWinter(pair), winter));
    }
    out
}

/// The device's and the disc's series of a trial, by their variables.
fn load_columns(d: &Dynamics) -> Vec<(Variable, &[f64])> {
    use dynamics::spine::LEVEL;
    let mut out: Vec<(Variable, &[f64])> = Vec::new();
    if let Some(e) = &d.device {
        out.push((Variable::ExoForce("chest".into()), &e.chest_n));
        out.push((Variable::ExoForce("back".into()), &e.back_n));
        out.push((Variable::ExoMoment(d.joints[0].clone()), &e.moment_nm));
    }
    let sp = &d.spine;
    out.push((Variable::Compression(LEVEL.into()), &sp.compression_n));
    out.push((Variable::Shear(LEVEL.into()), &sp.shear_n));
    out.push((Variable::Idp(LEVEL.into()), &sp.idp_mpa));
    out
}

fn signals_of(s: &Stages, p: &Pipeline) -> TrialSignals {
    let kin = &s.kin;
    let n = kin.planar.frames();
    let time: Vec<f64> = (0..n)
        .map(|f| kin.planar.start_s + f as f64 / kin.planar.rate_hz)
        .collect();
    let mut columns = vec![(Variable::Time, time.clone())];
    for a in &kin.angles {
        columns.push((Variable::Angle(a.name.clone()), a.values.clone()));
    }
    if let Some(d) = &s.dynamics {
        // the chain's own angles: the first from the base point
        for (seg, q) in p.chain.segment.iter().zip(&d.q) {
            columns.push((Variable::SegmentAngle(seg.name.clone()), q.clone()));
        }
    } else if let Some(idx) = p
        .chain
        .points
        .iter()
        .map(|pt| kin.planar.index(pt))
        .collect::<Option<Vec<_>>>()
    {
        for (i, seg) in p.chain.segment.iter().enumerate() {
            let q = kinematics::angles::segment_angle(&kin.planar, idx[i], idx[i + 1]);
            columns.push((Variable::SegmentAngle(seg.name.clone()), q));
        }
    }
    if let Some(d) = &s.dynamics {
        for (j, tau) in d.joints.iter().zip(&d.torques.tau) {
            columns.push((Variable::Torque(j.clone()), tau.clone()));
        }
        for (v, x) in load_columns(d) {
            columns.push((v, x.to_vec()));
        }
    }
    let env = &s.envelope;
    for (m, ch) in p.emg.muscles.iter().zip(&env.channels) {
        let at = |&t: &f64| cycles::sample_at(&ch.data, env.rate_hz, env.start_s, t);
        columns.push((Variable::Envelope(m.clone()), time.iter().map(at).collect()));
    }
    TrialSignals { columns }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Markers, TrialKind};

    fn trial_with(scale: f64) -> Trial {
        // a person's markers: C7 1.45 m up, S1 1.0 m, a knee 0.5 m, a toe
        let at = [
            [0.0, 0.0, 1.45],
            [0.0, -0.1, 1.0],
            [0.05, 0.0, 0.5],
            [0.2, 0.0, 0.05],
        ];
        let positions = at.iter().map(|p| vec![p.map(|v| v * scale); 10]).collect();
        Trial {
            meta: TrialMeta {
                subject: "S01".into(),
                id: "t".into(),
                file: "t.csv".into(),
                kind: TrialKind::Task,
                exo: false,
                load_kg: 0.0,
                repetition: 1,
                emg: None,
                window_s: None,
            },
            emg: None,
            markers: Some(Markers {
                rate_hz: 100.0,
                first_frame: 1,
                start_s: 0.0,
                names: ["C7", "S1", "KNEE", "TOE"].map(String::from).to_vec(),
                descriptions: Vec::new(),
                events: Vec::new(),
                positions,
            }),
        }
    }

    /// Issue 38 case 10: markers in metres read as millimetres (every
    /// position 1000x too small) span ~1.4 mm, flagged with the span; a
    /// person's markers in metres are not.
    #[test]
    fn markers_of_an_implausible_span_are_flagged_with_it() {
        let ok = marker_span_row("t", &trial_with(1.0)).unwrap();
        let want = (0.2f64.powi(2) + 1.4f64.powi(2)).sqrt(); // C7 to the toe
        assert!(!ok.flag && (ok.value - want).abs() < 1e-12, "{}", ok.value);
        let mm = marker_span_row("t", &trial_with(1e-3)).unwrap();
        assert!(mm.flag, "{mm:?}");
        assert!(
            mm.note.starts_with("the markers span 0.0014"),
            "{}",
            mm.note
        );
        assert!(marker_span_row("t", &trial_with(1e3)).unwrap().flag);
    }
}
