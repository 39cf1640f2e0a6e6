//! One trial through every stage: EMG, kinematics, dynamics, metrics and curves.
//! Pure: takes the ingested trial and the session's MVC references, returns
//! values; the runner writes them.

use crate::dynamics::{self, integral_abs};
use crate::emg::{self, EmgDesign};
use crate::kinematics::{self, KinematicsOut, cycles};
use crate::model::{Signal, Subject, Trial};
use crate::pipeline::config::Pipeline;
use crate::signal::butterworth::Sos;
use crate::stats::metrics::MetricRow;

/// Why one trial failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrialError {
    /// EMG stage.
    #[error("EMG: {0}")]
    Emg(#[from] emg::EmgError),
    /// Kinematics stage.
    #[error("kinematics: {0}")]
    Kinematics(#[from] kinematics::KinError),
    /// Dynamics stage.
    #[error("dynamics: {0}")]
    Dynamics(#[from] dynamics::DynError),
    /// The file lacks a stream the pipeline needs.
    #[error("the file has no {0}")]
    Missing(&'static str),
}

/// A QC entry of `qc.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct QcRow {
    /// Trial id.
    pub trial: String,
    /// What (`filled_frames`, `emg_flat`, `above_100_pct`, ...).
    pub item: String,
    /// Marker, muscle or joint.
    pub name: String,
    /// Its value.
    pub value: f64,
    /// Flagged?
    pub flag: bool,
    /// Words.
    pub note: String,
}

/// Normalised curves of one trial: `values[variable][cycle][point]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialCurves {
    /// Variable names with units (`lumbar_deg`, `LES_pct_mvc`, `tau_L5_nm`).
    pub variables: Vec<String>,
    /// Per variable, per cycle, the normalised curve.
    pub values: Vec<Vec<Vec<f64>>>,
}

/// Everything a trial produces.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOutput {
    /// Rows of `trials.csv`.
    pub metrics: Vec<MetricRow>,
    /// Rows of `qc.csv`.
    pub qc: Vec<QcRow>,
    /// 101-point curves.
    pub curves: TrialCurves,
    /// Full-rate signals at the marker rate (for `--signals`): names and columns.
    pub signals: Option<(Vec<String>, Vec<Vec<f64>>)>,
}

/// Filters designed once per session (by rate).
#[derive(Debug, Clone, PartialEq)]
pub struct Designs {
    /// EMG chain at the EMG rate.
    pub emg: EmgDesign,
    /// Marker low-pass at the marker rate.
    pub markers: Sos,
}

/// The envelopes of the pipeline's muscles of a trial (band-passed too when
/// `keep_filtered`, for the spectra and quality flags), and the indices of
/// the muscles' channels in `signal`.
pub fn emg_envelopes(
    signal: &Signal,
    p: &Pipeline,
    d: &EmgDesign,
    keep_filtered: bool,
) -> Result<(emg::Envelopes, Vec<usize>), emg::EmgError> {
    let idx = emg::resolve_muscles(signal, &p.emg)?;
    let e = emg::envelopes(signal, &idx, &p.emg.muscles, d, keep_filtered)?;
    Ok((e, idx))
}

/// Run one task trial.
pub fn process_trial(
    trial: &Trial,
    subject: &Subject,
    p: &Pipeline,
    d: &Designs,
    mvc: &[f64],
    zero: Option<&kinematics::StandingRef>,
    want_signals: bool,
) -> Result<TrialOutput, TrialError> {
    let meta = &trial.meta;
    let signal = trial
        .emg
        .as_ref()
        .ok_or(TrialError::Missing("EMG/analog section"))?;
    let markers = trial
        .markers
        .as_ref()
        .ok_or(TrialError::Missing("marker trajectories"))?;
    let (e, raw_idx) = emg_envelopes(signal, p, &d.emg, true)?;
    let (filtered, env) = (e.filtered.expect("kept"), e.envelope);
    let (pct, above) = emg::normalise(env.clone(), mvc);
    let kin = kinematics::process_with(markers, p, &d.markers, zero)?;
    let mut metrics = Vec::new();
    let mut qc = Vec::new();
    let row = |cycle: Option<u32>, variable: String, unit: &str, value: f64| MetricRow {
        subject: meta.subject.clone(),
        trial: meta.id.clone(),
        exo: meta.exo,
        load_kg: meta.load_kg,
        repetition: meta.repetition,
        cycle,
        variable,
        unit: unit.to_string(),
        value,
    };
    let qc_row = |item: &str, name: &str, value: f64, flag: bool, note: String| QcRow {
        trial: meta.id.clone(),
        item: item.into(),
        name: name.into(),
        value,
        flag,
        note,
    };

    // dynamics, when the chain's points are usable
    let chain_ok = !p.chain.segment.is_empty()
        && p.chain
            .points
            .iter()
            .all(|pt| !kin.bad_markers.contains(pt));
    let torques = if chain_ok {
        let chain = dynamics::build_chain(
            &p.chain,
            subject,
            &kin.planar,
            kin.standing_frames,
            meta.load_kg,
        )?;
        let motion = dynamics::motion(&p.chain, &chain, &kin.planar)?;
        Some((chain.joints.clone(), dynamics::torques(&chain, &motion)))
    } else {
        None
    };

    let mr = kin.planar.rate_hz;
    let ms = kin.planar.start_s;
    let frames = kin.planar.frames();
    // whole-trial and per-cycle metrics
    let mut windows: Vec<(Option<u32>, Option<&cycles::Cycle>)> = vec![(None, None)];
    for (k, c) in kin.cycles.iter().enumerate() {
        windows.push((Some(k as u32 + 1), Some(c)));
    }
    for (cycle, c) in &windows {
        let (e_from, e_to) = match c {
            Some(c) => cycles::window(c, pct.rate_hz, pct.start_s, pct.len()),
            None => (0, pct.len()),
        };
        let (k_from, k_to) = match c {
            Some(c) => cycles::window(c, mr, ms, frames),
            None => (0, frames),
        };
        if let Some(c) = c {
            metrics.push(row(
                *cycle,
                "cycle_duration_s".into(),
                "s",
                c.t_end - c.t_onset,
            ));
        }
        for (m, ch) in p.emg.muscles.iter().zip(&pct.channels) {
            let (peak, t_peak, mean) =
                emg::peak_and_mean(&ch.data, pct.rate_hz, pct.start_s, e_from, e_to);
            metrics.push(row(*cycle, format!("peak_pct_mvc_{m}"), "%MVC", peak));
            metrics.push(row(*cycle, format!("peak_time_s_{m}"), "s", t_peak));
            metrics.push(row(*cycle, format!("mean_pct_mvc_{m}"), "%MVC", mean));
        }
        for a in &kin.angles {
            let seg = &a.values[k_from.min(a.values.len())..k_to.min(a.values.len())];
            let max = seg.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
            let min = seg.iter().fold(f64::INFINITY, |m, v| m.min(*v));
            metrics.push(row(*cycle, format!("peak_{}_deg", a.name), "deg", max));
            if cycle.is_some() {
                metrics.push(row(
                    *cycle,
                    format!("range_{}_deg", a.name),
                    "deg",
                    max - min,
                ));
            }
        }
        for name in &kin.excluded_angles {
            metrics.push(row(*cycle, format!("peak_{name}_deg"), "deg", f64::NAN));
        }
        if let Some((joints, t)) = &torques {
            for (j, tau) in joints.iter().zip(&t.tau) {
                let seg = &tau[k_from..k_to.min(tau.len())];
                let max = seg.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
                metrics.push(row(*cycle, format!("peak_tau_{j}_nm"), "N m", max));
            }
            metrics.push(row(
                *cycle,
                format!("clbl_{}_nms", joints[0]),
                "N m s",
                integral_abs(&t.tau[0], mr, k_from, k_to),
            ));
        }
    }
    // spectra and quality, whole trial
    for (k, m) in p.emg.muscles.iter().enumerate() {
        let f = &filtered.channels[k].data;
        let (mdf, mnf) = emg::spectral_frequencies(f, filtered.rate_hz, &p.emg);
        metrics.push(row(None, format!("mdf_hz_{m}"), "Hz", mdf));
        metrics.push(row(None, format!("mnf_hz_{m}"), "Hz", mnf));
        let q = emg::quality(&signal.channels[raw_idx[k]].data, f, signal.rate_hz, &p.emg);
        qc.push(qc_row(
            "emg_sd_v",
            m,
            q.sd_v,
            q.flat,
            if q.flat {
                "flat channel".into()
            } else {
                String::new()
            },
        ));
        qc.push(qc_row(
            "emg_clip_fraction",
            m,
            q.clip_fraction,
            q.clipping,
            if q.clipping {
                "clipping".into()
            } else {
                String::new()
            },
        ));
        qc.push(qc_row(
            "emg_line_ratio",
            m,
            q.line_ratio,
            q.line_noise,
            if q.line_noise {
                format!("{} Hz line noise", p.emg.line_hz)
            } else {
                String::new()
            },
        ));
        qc.push(qc_row(
            "above_100_pct",
            m,
            above[k] as f64,
            above[k] > 0,
            if above[k] > 0 {
                "samples above 100 %MVC".into()
            } else {
                String::new()
            },
        ));
    }
    for (name, n) in &kin.filled {
        qc.push(qc_row(
            "filled_frames",
            name,
            *n as f64,
            false,
            String::new(),
        ));
    }
    for f in &kin.flags {
        qc.push(qc_row("unfilled_gap", "", f64::NAN, true, f.clone()));
    }
    qc.push(qc_row(
        "cycles",
        "",
        kin.cycles.len() as f64,
        false,
        String::new(),
    ));

    let curves = curves_of(&kin, &pct, torques.as_ref(), p);
    let signals = want_signals.then(|| signals_of(&kin, &env, torques.as_ref(), p));
    Ok(TrialOutput {
        metrics,
        qc,
        curves,
        signals,
    })
}

fn curves_of(
    kin: &KinematicsOut,
    pct: &Signal,
    torques: Option<&(Vec<String>, dynamics::gordon::Torques)>,
    p: &Pipeline,
) -> TrialCurves {
    let (points, warp) = (p.cycles.points, p.cycles.warp);
    let mr = kin.planar.rate_hz;
    let ms = kin.planar.start_s;
    let mut variables = Vec::new();
    let mut values = Vec::new();
    let norm = |x: &[f64], rate: f64, start: f64| -> Vec<Vec<f64>> {
        kin.cycles
            .iter()
            .map(|c| cycles::normalise(x, rate, start, c, points, warp))
            .collect()
    };
    for a in &kin.angles {
        variables.push(format!("{}_deg", a.name));
        values.push(norm(&a.values, mr, ms));
    }
    for (m, ch) in p.emg.muscles.iter().zip(&pct.channels) {
        variables.push(format!("{m}_pct_mvc"));
        values.push(norm(&ch.data, pct.rate_hz, pct.start_s));
    }
    if let Some((joints, t)) = torques {
        for (j, tau) in joints.iter().zip(&t.tau) {
            variables.push(format!("tau_{j}_nm"));
            values.push(norm(tau, mr, ms));
        }
    }
    TrialCurves { variables, values }
}

fn signals_of(
    kin: &KinematicsOut,
    env: &Signal,
    torques: Option<&(Vec<String>, dynamics::gordon::Torques)>,
    p: &Pipeline,
) -> (Vec<String>, Vec<Vec<f64>>) {
    let n = kin.planar.frames();
    let time: Vec<f64> = (0..n)
        .map(|f| kin.planar.start_s + f as f64 / kin.planar.rate_hz)
        .collect();
    let mut names = vec!["time_s".to_string()];
    let mut cols = vec![time.clone()];
    for a in &kin.angles {
        names.push(format!("{}_deg", a.name));
        cols.push(a.values.clone());
    }
    if let Some(idx) = p
        .chain
        .points
        .iter()
        .map(|pt| kin.planar.index(pt))
        .collect::<Option<Vec<_>>>()
    {
        for (i, s) in p.chain.segment.iter().enumerate() {
            names.push(format!("q_{}_rad", s.name));
            cols.push(kinematics::angles::segment_angle(
                &kin.planar,
                idx[i],
                idx[i + 1],
            ));
        }
    }
    if let Some((joints, t)) = torques {
        for (j, tau) in joints.iter().zip(&t.tau) {
            names.push(format!("tau_{j}_nm"));
            cols.push(tau.clone());
        }
    }
    for (m, ch) in p.emg.muscles.iter().zip(&env.channels) {
        names.push(format!("{m}_envelope_v"));
        cols.push(
            time.iter()
                .map(|&t| cycles::sample_at(&ch.data, env.rate_hz, env.start_s, t))
                .collect(),
        );
    }
    (names, cols)
}
