//! A synthetic study with known truth, in the formats a lab has.
//!
//! Per subject: a session folder with `session.toml` (trials found by the
//! default file-name pattern), task trials `{exo,noexo}_{load}kg_{rep}.csv` as
//! Vicon Nexus CSV exports (Devices: EMG TES/LES/RA at 2000 Hz in V;
//! Trajectories: the seed 000 markers at 200 Hz in mm with `Sxx:` prefixes), and
//! one MVC trial per muscle. `truth.json` holds what the pipeline should recover.
//!
//! The model:
//! - a stoop: standing 0.75 s, 2 s flexion, 2 s extension, standing 0.75 s, with
//!   a C³ smooth-step profile; the trunk's inclination change is split between
//!   pelvis tilt (hip) and lumbar flexion by a subject-specific share, with a
//!   little thoracic flexion and knee flexion; legs in a parallel plane;
//! - the sagittal plane turned to a subject-specific heading (exact rational
//!   rotations) in a Z-up lab frame; 0.3 mm marker noise; a few occlusion gaps;
//! - EMG = σ_MVC · a(t) · n(t) with n band-limited noise (20–300 Hz), a(t) the
//!   activation as a fraction of MVC: erector spinae bursts in flexion and early
//!   extension with flexion–relaxation near full flexion, a small rectus
//!   abdominis burst; 50 Hz interference (1 % of the MVC plateau on the
//!   erectors, 4 % on RA) and a baseline offset;
//! - flexion–relaxation: the erectors fall silent (0.8 % of MVC) between a
//!   stoop fraction chosen per subject in flexion (~0.82 of the excursion)
//!   and one in extension (~0.86), with linear ramps (`envelope`);
//! - the exoskeleton scales activation per subject around LES −7 %, RA −16 %,
//!   TES 0 % (seed 000's reported effects), and the erectors supply only the
//!   body's share of the extensor moment (`dynamics`); 8 kg raises the
//!   bursts;
//! - a subject's activation gain per muscle (SD 20 %) and a trial's about it
//!   (SD 10 %, the repetition noise): the repetitions' ICC is the ratio of
//!   these variances with the conditions' effects, and `truth.json` keeps
//!   every repetition's true values (`repetitions`) to compute it.
//!
//! The truth uses the pipeline's windows, not the whole recording: each value
//! is over the trial's true cycle (the noise-free trunk angle above
//! `cycles.onset_deg`), as the tables read the per-cycle rows; the MVC truth is
//! the plateau σ_MVC, the EMG RMS at full activation.
//!
//! Deterministic for a seed: a SplitMix64 generator, normal deviates as the sum
//! of 12 uniforms (no transcendental functions in the noise).

use std::fmt::Write;
use std::path::PathBuf;

use serde_json::json;

use crate::model::Subject;
use crate::model::Variable;
use crate::pipeline::Pipeline;
use crate::signal::butterworth::{Band, butter};
use crate::signal::filtfilt::sosfilt;

mod dynamics;
mod envelope;
use dynamics::true_dynamics;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthOptions {
    /// Number of subjects.
    pub subjects: usize,
    /// Seed.
    pub seed: u64,
    /// Repetitions per condition.
    pub reps: u32,
    /// Hand loads, kg.
    pub loads: Vec<f64>,
    /// Camera rate, Hz.
    pub marker_rate: f64,
    /// EMG rate, Hz.
    pub emg_rate: f64,
    /// Duration of the flexion phase, and of the extension phase, s.
    pub phase_s: f64,
    /// Standing before and after the stoop, s.
    pub standing_s: f64,
    /// One MVC trial per subject for all muscles (`mvc_all.csv`) instead of one
    /// per muscle.
    pub single_mvc: bool,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            subjects: 8,
            seed: 1,
            reps: 6,
            loads: vec![0.0, 8.0],
            marker_rate: 200.0,
            emg_rate: 2000.0,
            phase_s: 2.0,
            standing_s: 0.75,
            single_mvc: false,
        }
    }
}

/// The generated files (relative paths) and the truth document.
#[derive(Debug, Clone)]
pub struct SynthStudy {
    /// Files to write.
    pub files: Vec<(PathBuf, Vec<u8>)>,
}

/// SplitMix64.
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / 9_007_199_254_740_992.0
    }
    /// Approximately standard normal (Irwin–Hall of 12 uniforms).
    fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
}

/// The muscles and their bursts: (name, MVC SD in V, standing activation,
/// flexion burst, extension burst, load gain at 8 kg, population exo effect).
const MUSCLES: [(&str, f64, f64, f64, f64, f64, f64); 3] = [
    ("TES", 4.0e-4, 0.04, 0.16, 0.30, 1.35, 0.0),
    ("LES", 5.0e-4, 0.05, 0.22, 0.42, 1.45, -0.07),
    ("RA", 2.5e-4, 0.03, 0.05, 0.03, 1.10, -0.16),
];

/// The mains interference per muscle, amplitude as a fraction of its MVC
/// plateau (its RMS in %MVC is 100 / √2 times this): small on the erectors,
/// whose silence it must not fill, larger on RA, whose spectrum it biases.
const LINE: [f64; 3] = [0.01, 0.01, 0.04];

/// The SD of a trial's activation gain about its subject's (the repetition
/// noise), and of a subject's gain about 1 (fractions).
const REPETITION_SD: f64 = 0.10;
const SUBJECT_SD: f64 = 0.20;

const MARKERS: [&str; 11] = [
    "T7", "T12", "S1", "PSIS", "ASIS", "HIP", "THIGH", "KNEE", "SHANK", "ANKLE", "TOE",
];

/// Subject-level parameters.
#[derive(Debug, Clone)]
struct SubjectParams {
    subject: Subject,
    lumbar_share: f64,
    trunk_max_deg: f64,
    knee_max_deg: f64,
    /// Heading as an exact rotation (cos, sin).
    heading: (f64, f64),
    origin: (f64, f64),
    mvc_sd: [f64; 3],
    exo_effect: [f64; 3],
    /// The subject's activation gain per muscle (about 1, SD `SUBJECT_SD`).
    act_gain: [f64; 3],
    /// The erectors' silence: from the stoop fraction `.0` of the trial's
    /// excursion in flexion to `.1` in extension.
    silence: (f64, f64),
}

/// C³ smooth step 0 -> 1.
fn smooth_step(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * u * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u * u * u)
}

/// Timeline of a trial.
#[derive(Debug, Clone, Copy)]
struct Timing {
    stand: f64,
    flex: f64,
    ext: f64,
    total: f64,
}

impl Timing {
    /// Stoop profile s(t) in [0, 1] and the cycle phase in [0, 1] (NaN outside).
    fn at(&self, t: f64) -> (f64, f64) {
        let t1 = self.stand;
        let t2 = t1 + self.flex;
        let t3 = t2 + self.ext;
        if t < t1 || t > t3 {
            (0.0, f64::NAN)
        } else if t <= t2 {
            (
                smooth_step((t - t1) / self.flex),
                0.5 * (t - t1) / self.flex,
            )
        } else {
            (
                1.0 - smooth_step((t - t2) / self.ext),
                0.5 + 0.5 * (t - t2) / self.ext,
            )
        }
    }
}

/// The generator's distance from the L5/S1 joint centre J to the S1 skin
/// marker, m. The marker sits dorsal of J such that J–S1 is perpendicular to
/// S1–T12 (S1 on the circle over the diameter J–T12), so the seed pipeline's
/// `chain.base_offset` (6 cm ventral, perpendicular to S1–T12) finds J.
pub const SKIN_TO_JOINT_M: f64 = 0.06;

/// Index of the L5/S1 joint centre after the 11 markers of
/// [`planar_markers`] (not written to any file).
const JOINT: usize = 11;

/// Planar positions (x anterior, y up; metres) of the seed markers at stoop
/// s, and last the L5/S1 joint centre J. The lumbar spine runs from J (fixed
/// in the pelvis) to the T12 skin marker; the S1 skin marker rides with it,
/// dorsal of J ([`SKIN_TO_JOINT_M`]).
fn planar_markers(h: f64, lumbar_share: f64, trunk: f64, knee: f64) -> [[f64; 2]; 12] {
    let rot = |th: f64, p: [f64; 2]| {
        [
            p[0] * th.cos() + p[1] * th.sin(),
            -p[0] * th.sin() + p[1] * th.cos(),
        ]
    };
    let add = |a: [f64; 2], b: [f64; 2]| [a[0] + b[0], a[1] + b[1]];
    let dir = |incl: f64, l: f64| [l * incl.sin(), l * incl.cos()];
    let ankle = [0.0, 0.039 * h];
    let toe = [0.13 * h, 0.015 * h];
    let k2 = knee / 2.0;
    let knee_p = add(ankle, dir(k2, 0.246 * h));
    let hip = add(knee_p, dir(-k2, 0.245 * h));
    let pelvis = (1.0 - lumbar_share) * trunk;
    let lumbar = lumbar_share * trunk;
    let asis = add(hip, rot(pelvis, [0.029 * h, 0.046 * h]));
    let psis = add(hip, rot(pelvis, [-0.086 * h, 0.057 * h]));
    let joint = add(hip, rot(pelvis, [-0.046 * h, 0.034 * h]));
    let t12 = add(joint, dir(-20f64.to_radians() + pelvis + lumbar, 0.128 * h));
    // Thales: the angle at S1 over the diameter J–T12 is right when S1 is
    // rotated from J->T12 towards the back by phi, cos phi = c / |J T12|
    let (l, c) = (0.128 * h, SKIN_TO_JOINT_M);
    let u = [(t12[0] - joint[0]) / l, (t12[1] - joint[1]) / l];
    let (cos, sin) = (c / l, (1.0 - (c / l).powi(2)).sqrt());
    let s1 = [
        joint[0] + c * (cos * u[0] - sin * u[1]),
        joint[1] + c * (cos * u[1] + sin * u[0]),
    ];
    let t7 = add(
        t12,
        dir(-5f64.to_radians() + pelvis + 1.08 * lumbar, 0.075 * h),
    );
    let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    [
        t7,
        t12,
        s1,
        psis,
        asis,
        hip,
        mid(hip, knee_p),
        knee_p,
        mid(knee_p, ankle),
        ankle,
        toe,
        joint,
    ]
}

/// Lateral offsets of the markers from the midsagittal plane (m): legs lateral.
const LATERAL: [f64; 11] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.09, 0.10, 0.10, 0.08, 0.07, 0.07];

fn activation(m: usize, phase: f64, load_kg: f64) -> f64 {
    let (_, _, stand, flex, ext, gain, _) = MUSCLES[m];
    if phase.is_nan() {
        return stand;
    }
    let g = |c: f64, w: f64| (-((phase - c) / w).powi(2)).exp();
    let load = 1.0 + (gain - 1.0) * (load_kg / 8.0);
    if m == 2 {
        // rectus abdominis: a small burst around maximum flexion
        stand + load * (flex * g(0.5, 0.12) + ext * g(0.8, 0.1))
    } else {
        // erector spinae: eccentric burst in flexion, flexion-relaxation near the
        // bottom, concentric burst in early extension
        stand + load * (flex * g(0.27, 0.09) + ext * g(0.68, 0.08))
    }
}

fn subjects(opts: &SynthOptions, rng: &mut Rng) -> Vec<SubjectParams> {
    let headings = [
        (0.6, 0.8),
        (1.0, 0.0),
        (5.0 / 13.0, 12.0 / 13.0),
        (-0.8, 0.6),
        (15.0 / 17.0, 8.0 / 17.0),
        (0.0, -1.0),
        (-7.0 / 25.0, -24.0 / 25.0),
        (0.8, -0.6),
    ];
    (0..opts.subjects)
        .map(|i| {
            let height = 1.75 + 0.06 * rng.normal();
            let mass = 72.0 + 8.0 * rng.normal();
            SubjectParams {
                subject: Subject {
                    id: format!("S{:02}", i + 1),
                    mass_kg: (mass * 10.0).round() / 10.0,
                    height_m: (height * 100.0).round() / 100.0,
                },
                lumbar_share: 0.45 + 0.05 * rng.normal(),
                trunk_max_deg: 92.0 + 6.0 * rng.normal(),
                knee_max_deg: 6.0 + 1.5 * rng.normal(),
                heading: headings[i % headings.len()],
                origin: (0.5 * rng.normal(), 0.5 * rng.normal()),
                mvc_sd: [0, 1, 2].map(|m| MUSCLES[m].1 * (1.0 + 0.15 * rng.normal())),
                exo_effect: [0, 1, 2].map(|m| MUSCLES[m].6 + [0.02, 0.02, 0.04][m] * rng.normal()),
                act_gain: [0, 1, 2].map(|_| 1.0 + SUBJECT_SD * rng.normal()),
                silence: (
                    (0.82 + 0.02 * rng.normal()).clamp(0.76, 0.86),
                    (0.86 + 0.02 * rng.normal()).clamp(0.80, 0.90),
                ),
            }
        })
        .collect()
}

/// Band-limited unit-variance noise of `n` samples.
fn emg_noise(n: usize, fs: f64, rng: &mut Rng) -> Vec<f64> {
    let sos = butter(2, Band::Bandpass(20.0, 300.0), fs).expect("a valid band");
    let white: Vec<f64> = (0..n + 400).map(|_| rng.normal()).collect();
    let mut y = sosfilt(&sos, &white);
    y.drain(..400);
    let sd = crate::stats::describe::sd(&y);
    for v in y.iter_mut() {
        *v /= sd;
    }
    y
}

/// A trial's samples, rendered as a Vicon Nexus CSV export once every trial
/// is drawn (the drawing is sequential, for one random stream; the text is
/// formatted in parallel).
struct ViconData {
    subject: String,
    emg: Vec<Vec<f64>>,
    emg_rate: f64,
    markers: Vec<Vec<[f64; 3]>>,
    rate: f64,
    first_frame: i64,
}

impl ViconData {
    fn render(&self) -> Vec<u8> {
        vicon_csv(
            &self.subject,
            &self.emg,
            self.emg_rate,
            &self.markers,
            self.rate,
            self.first_frame,
        )
    }
}

/// A file of the study: its bytes, or a trial still to be rendered.
enum Content {
    Bytes(Vec<u8>),
    Vicon(ViconData),
}

/// A Vicon Nexus CSV export with a Devices and a Trajectories section.
#[allow(clippy::too_many_arguments)]
fn vicon_csv(
    subject: &str,
    emg: &[Vec<f64>],
    emg_rate: f64,
    markers: &[Vec<[f64; 3]>],
    rate: f64,
    first_frame: i64,
) -> Vec<u8> {
    let per = (emg_rate / rate).round() as usize;
    let frames = markers[0].len();
    let mut s = String::with_capacity(frames * (per * 48 + 300));
    s.push_str("Devices\r\n");
    let _ = write!(s, "{emg_rate}\r\n");
    s.push_str(",,Noraxon Ultium EMG,,\r\nFrame,Sub Frame,TES,LES,RA\r\n,,V,V,V\r\n");
    for f in 0..frames {
        for k in 0..per {
            let i = f * per + k;
            let _ = write!(
                s,
                "{},{k},{:.4e},{:.4e},{:.4e}\r\n",
                first_frame + f as i64,
                emg[0][i],
                emg[1][i],
                emg[2][i]
            );
        }
    }
    s.push_str("\r\nTrajectories\r\n");
    let _ = write!(s, "{rate}\r\n,");
    for m in MARKERS {
        let _ = write!(s, ",{subject}:{m},,");
    }
    s.push_str("\r\nFrame,Sub Frame");
    for _ in MARKERS {
        s.push_str(",X,Y,Z");
    }
    s.push_str("\r\n,");
    for _ in MARKERS {
        s.push_str(",mm,mm,mm");
    }
    s.push_str("\r\n");
    for f in 0..frames {
        let _ = write!(s, "{},0", first_frame + f as i64);
        for traj in markers {
            let p = traj[f];
            if p[0].is_nan() {
                s.push_str(",,,");
            } else {
                let _ = write!(
                    s,
                    ",{:.3},{:.3},{:.3}",
                    p[0] * 1000.0,
                    p[1] * 1000.0,
                    p[2] * 1000.0
                );
            }
        }
        s.push_str("\r\n");
    }
    s.into_bytes()
}

/// Generate a study.
pub fn synthesize(opts: &SynthOptions) -> SynthStudy {
    let mut rng = Rng(opts.seed ^ 0x5EED_5EED_5EED_5EED);
    let subjects = subjects(opts, &mut rng);
    let p = Pipeline::default();
    let mut files: Vec<(PathBuf, Content)> = Vec::new();
    let mut truth_subjects = Vec::new();
    let mut truth_conditions = Vec::new();
    for sp in &subjects {
        let dir = PathBuf::from(&sp.subject.id);
        files.push((
            dir.join("session.toml"),
            Content::Bytes(session_toml(opts, sp)),
        ));
        files.extend(mvc_trials(sp, opts, &mut rng));
        truth_subjects.push(subject_truth(sp));
        for &load in &opts.loads {
            for exo in [false, true] {
                let (trials, cond) = condition_trials(sp, opts, &p, load, exo, &mut rng);
                files.extend(trials);
                truth_conditions.push(cond);
            }
        }
    }
    files.push((
        PathBuf::from("truth.json"),
        Content::Bytes(truth_json(opts, truth_subjects, truth_conditions)),
    ));
    files.push((
        PathBuf::from("study.toml"),
        Content::Bytes(format!("# synthetic study (spinelab synth --subjects {} --seed {})\nname = \"synthetic lumbar-exo study\"\n", opts.subjects, opts.seed).into_bytes()),
    ));
    use rayon::prelude::*;
    let files = files
        .into_par_iter()
        .map(|(path, c)| match c {
            Content::Bytes(b) => (path, b),
            Content::Vicon(v) => (path, v.render()),
        })
        .collect();
    SynthStudy { files }
}

/// The `session.toml` of a synthetic subject.
fn session_toml(opts: &SynthOptions, sp: &SubjectParams) -> Vec<u8> {
    let sid = &sp.subject.id;
    let toml = format!(
        "# synthetic subject (spinelab synth, seed {})\nsubject = \"{sid}\"\nmass_kg = {}\nheight_m = {}\n",
        opts.seed, sp.subject.mass_kg, sp.subject.height_m
    );
    toml.into_bytes()
}

/// A subject's MVC trials, in order: one per muscle, or one for all.
fn mvc_trials(sp: &SubjectParams, opts: &SynthOptions, rng: &mut Rng) -> Vec<(PathBuf, Content)> {
    let sid = &sp.subject.id;
    let dir = PathBuf::from(sid);
    // MVC trials: 3 s (2 s when shortened), a plateau of full activation for
    // the target muscle(s)
    let targets: Vec<(String, Vec<usize>)> = if opts.single_mvc {
        vec![("all".into(), vec![0, 1, 2])]
    } else {
        (0..3)
            .map(|m| (MUSCLES[m].0.to_string(), vec![m]))
            .collect()
    };
    let mvc_s = if opts.phase_s < 2.0 { 2.0 } else { 3.0 };
    let mut files = Vec::new();
    for (name, muscles) in targets {
        let n_frames = (mvc_s * opts.marker_rate) as usize;
        let n = n_frames * (opts.emg_rate / opts.marker_rate).round() as usize;
        let emg = mvc_emg(sp, opts, &muscles, mvc_s, n, rng);
        let markers = still_markers(sp, n_frames, rng);
        files.push((
            dir.join(format!("mvc_{name}.csv")),
            Content::Vicon(ViconData {
                subject: sid.clone(),
                emg,
                emg_rate: opts.emg_rate,
                markers,
                rate: opts.marker_rate,
                first_frame: 1,
            }),
        ));
    }
    files
}

/// The three EMG channels of an MVC trial of `n` samples lasting `mvc_s`.
fn mvc_emg(
    sp: &SubjectParams,
    opts: &SynthOptions,
    muscles: &[usize],
    mvc_s: f64,
    n: usize,
    rng: &mut Rng,
) -> Vec<Vec<f64>> {
    (0..3)
        .map(|c| {
            let noise = emg_noise(n, opts.emg_rate, rng);
            (0..n)
                .map(|i| {
                    let t = i as f64 / opts.emg_rate;
                    let a = if muscles.contains(&c) {
                        smooth_step((t - 0.3) / 0.3)
                            * (1.0 - smooth_step((t - (mvc_s - 0.6)) / 0.3))
                    } else {
                        0.05
                    };
                    sp.mvc_sd[c] * a.max(0.02) * noise[i] + 2e-4
                })
                .collect()
        })
        .collect()
}

/// A subject's entry in `truth.json`.
fn subject_truth(sp: &SubjectParams) -> serde_json::Value {
    json!({
        "subject": sp.subject.id,
        "mass_kg": sp.subject.mass_kg,
        "height_m": sp.subject.height_m,
        "lumbar_share": sp.lumbar_share,
        "trunk_max_deg": sp.trunk_max_deg,
        "exo_effect_pct": {"TES": 100.0 * sp.exo_effect[0], "LES": 100.0 * sp.exo_effect[1], "RA": 100.0 * sp.exo_effect[2]},
        "mvc_plateau_v": {"TES": sp.mvc_sd[0], "LES": sp.mvc_sd[1], "RA": sp.mvc_sd[2]},
        "activation_gain": {"TES": sp.act_gain[0], "LES": sp.act_gain[1], "RA": sp.act_gain[2]},
        "silence_stoop_fraction": {"flexion": sp.silence.0, "extension": sp.silence.1},
    })
}

/// The repetitions of one condition: their files and the condition's truth.
fn condition_trials(
    sp: &SubjectParams,
    opts: &SynthOptions,
    p: &Pipeline,
    load: f64,
    exo: bool,
    rng: &mut Rng,
) -> (Vec<(PathBuf, Content)>, serde_json::Value) {
    let dir = PathBuf::from(&sp.subject.id);
    let mut files = Vec::new();
    let mut acc: Vec<(Variable, Vec<f64>)> = Vec::new();
    for rep in 1..=opts.reps {
        let (bytes, truth) = task_trial(sp, opts, p, load, exo, rep, rng);
        let name = format!(
            "{}_{}kg_{rep}.csv",
            if exo { "exo" } else { "noexo" },
            crate::format::fixed(load, 0)
        );
        files.push((dir.join(name), Content::Vicon(bytes)));
        for (k, v) in truth {
            match acc.iter_mut().find(|(n, _)| *n == k) {
                Some((_, vals)) => vals.push(v),
                None => acc.push((k, vec![v])),
            }
        }
    }
    (files, condition_truth(&sp.subject.id, exo, load, acc))
}

/// A condition's entry in `truth.json`: the means over its repetitions.
fn condition_truth(
    sid: &str,
    exo: bool,
    load: f64,
    acc: Vec<(Variable, Vec<f64>)>,
) -> serde_json::Value {
    let mut cond = serde_json::Map::new();
    cond.insert("subject".into(), json!(sid));
    cond.insert("exo".into(), json!(exo));
    cond.insert("load_kg".into(), json!(load));
    let mut reps = serde_json::Map::new();
    for (k, vals) in acc {
        cond.insert(
            k.to_string(),
            json!(vals.iter().sum::<f64>() / vals.len() as f64),
        );
        reps.insert(k.to_string(), json!(vals));
    }
    cond.insert("repetitions".into(), serde_json::Value::Object(reps));
    serde_json::Value::Object(cond)
}

/// The text of `truth.json`.
fn truth_json(
    opts: &SynthOptions,
    truth_subjects: Vec<serde_json::Value>,
    truth_conditions: Vec<serde_json::Value>,
) -> Vec<u8> {
    let truth = json!({
        "generator": format!("spinelab {} synth", env!("CARGO_PKG_VERSION")),
        "seed": opts.seed,
        "options": {"subjects": opts.subjects, "reps": opts.reps, "loads": opts.loads, "marker_rate_hz": opts.marker_rate, "emg_rate_hz": opts.emg_rate},
        "population_exo_effect_pct": {"TES": 100.0 * MUSCLES[0].6, "LES": 100.0 * MUSCLES[1].6, "RA": 100.0 * MUSCLES[2].6},
        "notes": "Per condition: means over repetitions of the true per-trial values, each over the trial's true cycle: from where the noise-free trunk angle rises through the pipeline's cycles.onset_deg to where it falls through it again (the pipeline's cycle window; cycle_duration_s is its length). Angles are the generating geometry's (deg, zeroed on standing); peak_pct_mvc and mean_pct_mvc are the true activation's peak and mean in % of the MVC plateau (mvc_plateau_v per subject: the EMG RMS at full activation, before the 20-450 Hz band-pass); torques come from a Newton-Euler solution written in the generator (centre-of-mass accelerations by second differences of the noise-free positions at 10x the marker rate; not spinelab's Gordon chain) with the default pipeline's anthropometry and load; the device, the disc loads and the erectors' share likewise. The silence (frp_present, silence_onset/end as trunk and lumbar angles and cycle %) and the co-contraction indices are read from the noise-free envelope, the RMS of activation and mains (synth::envelope). `repetitions` holds each repetition's true values in order.",
        "subjects": truth_subjects,
        "conditions": truth_conditions,
    });
    let mut text = serde_json::to_string_pretty(&truth).expect("JSON");
    text.push('\n');
    text.into_bytes()
}

/// Lab coordinates of planar marker positions.
fn to_lab(sp: &SubjectParams, planar: &[[f64; 2]; 12]) -> [[f64; 3]; 11] {
    let (c, s) = sp.heading;
    let (ox, oy) = sp.origin;
    let mut out = [[0.0; 3]; 11];
    for (k, p) in planar.iter().take(11).enumerate() {
        let lat = LATERAL[k];
        out[k] = [p[0] * c - lat * s + ox, p[0] * s + lat * c + oy, p[1]];
    }
    out
}

fn still_markers(sp: &SubjectParams, frames: usize, rng: &mut Rng) -> Vec<Vec<[f64; 3]>> {
    let lab = to_lab(
        sp,
        &planar_markers(sp.subject.height_m, sp.lumbar_share, 0.0, 0.0),
    );
    (0..11)
        .map(|k| {
            (0..frames)
                .map(|_| lab[k].map(|v| v + 3e-4 * rng.normal()))
                .collect()
        })
        .collect()
}

type Truth = Vec<(Variable, f64)>;

/// One task trial: its samples (for its Vicon CSV export) and its true values.
fn task_trial(
    sp: &SubjectParams,
    opts: &SynthOptions,
    p: &Pipeline,
    load: f64,
    exo: bool,
    rep: u32,
    rng: &mut Rng,
) -> (ViconData, Truth) {
    let timing = trial_timing(opts, rng);
    let (amp, knee_amp) = trial_amplitudes(sp, load, exo, rng);
    let rate = opts.marker_rate;
    let frames = (timing.total * rate).round() as usize;
    let per = (opts.emg_rate / rate).round() as usize;
    let n = frames * per;
    let first_frame: i64 = if rep.is_multiple_of(2) { 1 } else { 101 };
    let t0 = (first_frame - 1) as f64 / rate;
    let geometry = TrialGeometry {
        sp,
        timing,
        t0,
        amp,
        knee_amp,
    };
    // markers with noise and occlusion gaps
    let mut markers = noisy_markers(&geometry, frames, rate, rng);
    occlude(&mut markers, &timing, rate, frames, rng);
    // the true cycle: the noise-free trunk angle above the pipeline's onset
    let cycle = true_cycle(&geometry, p.cycles.onset_deg);
    let mut truth: Truth = vec![(Variable::CycleDuration, cycle.1 - cycle.0)];
    // the body's torques and the device first: with the exoskeleton the
    // erectors supply only the body's own share of the extensor moment
    let dynamics = true_dynamics(sp, p, &geometry, rate, load, exo);
    let trial = TrialEmg {
        geometry: &geometry,
        dynamics: &dynamics,
        cycle,
        load,
        exo,
        n,
    };
    let emg = trial_emg(sp, opts, p, &trial, &mut truth, rng);
    true_angles(&geometry, &mut truth);
    dynamics.truth(p, cycle, &mut truth);
    (
        ViconData {
            subject: sp.subject.id.clone(),
            emg,
            emg_rate: opts.emg_rate,
            markers,
            rate,
            first_frame,
        },
        truth,
    )
}

/// What the EMG of one task trial depends on.
struct TrialEmg<'a> {
    geometry: &'a TrialGeometry<'a>,
    dynamics: &'a dynamics::TrueDynamics,
    cycle: (f64, f64),
    load: f64,
    exo: bool,
    /// Samples.
    n: usize,
}

/// The three muscles' EMG of a task trial, with their truths: peak and
/// mean %MVC, the erectors' silence and the co-contraction indices. With
/// the exoskeleton the erectors supply only the body's own share of the
/// extensor moment.
fn trial_emg(
    sp: &SubjectParams,
    opts: &SynthOptions,
    p: &Pipeline,
    trial: &TrialEmg<'_>,
    truth: &mut Truth,
    rng: &mut Rng,
) -> Vec<Vec<f64>> {
    let TrialEmg {
        geometry,
        dynamics,
        cycle,
        load,
        exo,
        n,
    } = *trial;
    let share = |m: usize, t: f64| {
        if m < 2 {
            dynamics.erector_share(t)
        } else {
            1.0
        }
    };
    let mut emg = Vec::with_capacity(3);
    let mut acts = Vec::with_capacity(3);
    for m in 0..3 {
        let muscle = Muscle {
            m,
            load,
            exo,
            share: &|t| share(m, t),
            silence: (m < 2).then_some(sp.silence),
        };
        let (data, act) = muscle_emg(sp, opts, &geometry.timing, muscle, n, rng);
        let (peak, mean) = window_peak_mean(&act, opts.emg_rate, cycle);
        truth.push((Variable::PeakPctMvc(MUSCLES[m].0.into()), 100.0 * peak));
        truth.push((Variable::MeanPctMvc(MUSCLES[m].0.into()), 100.0 * mean));
        emg.push(data);
        acts.push(act);
    }
    let envelopes: Vec<envelope::Envelope<'_>> = (0..3)
        .map(|m| envelope::Envelope {
            muscle: MUSCLES[m].0,
            activation: &acts[m],
            line: LINE[m],
            rate_hz: opts.emg_rate,
        })
        .collect();
    for env in &envelopes[..2] {
        envelope::silence_truth(geometry, env, cycle, &p.emg.flexion_relaxation, truth);
    }
    envelope::cocontraction_truth(&envelopes, &p.emg.cocontraction, cycle, truth);
    emg
}

/// The true cycle (onset, end), s from the first frame: where the noise-free
/// trunk angle (S1 -> T7 inclination from standing) crosses `onset_deg` up
/// and then down. The angle grows with the stoop s alone, so the crossing is
/// the s* where it equals `onset_deg` (bisection), reached once on the way
/// down and once on the way up of the smooth step (bisection again).
fn true_cycle(geometry: &TrialGeometry<'_>, onset_deg: f64) -> (f64, f64) {
    let sp = geometry.sp;
    let h = sp.subject.height_m;
    let incl = |s: f64| {
        let g = planar_markers(
            h,
            sp.lumbar_share,
            (geometry.amp * s).to_radians(),
            (geometry.knee_amp * s).to_radians(),
        );
        (g[0][0] - g[2][0]).atan2(g[0][1] - g[2][1])
    };
    let rest = incl(0.0);
    let above = |s: f64| (incl(s) - rest).to_degrees() >= onset_deg;
    if !above(1.0) {
        return (f64::NAN, f64::NAN);
    }
    let s_star = bisect(0.0, 1.0, above);
    let t = geometry.timing;
    let u_on = bisect(0.0, 1.0, |u| smooth_step(u) >= s_star);
    let u_off = bisect(0.0, 1.0, |u| 1.0 - smooth_step(u) < s_star);
    (t.stand + t.flex * u_on, t.stand + t.flex + t.ext * u_off)
}

/// The smallest x in [lo, hi] where the monotone `pred` turns true, to the
/// last bit.
fn bisect(mut lo: f64, mut hi: f64, pred: impl Fn(f64) -> bool) -> f64 {
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if pred(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// Peak and mean of `x` (sampled at `fs` from the first frame) over the
/// samples of the window `(from_s, to_s)`, as the pipeline's cycle window.
fn window_peak_mean(x: &[f64], fs: f64, (from_s, to_s): (f64, f64)) -> (f64, f64) {
    let from = (from_s * fs).ceil() as usize;
    let to = ((to_s * fs).floor() as usize + 1).min(x.len());
    let w = &x[from.min(to)..to];
    let peak = w.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
    (peak, w.iter().sum::<f64>() / w.len() as f64)
}

/// A trial's timeline, with jittered flexion and extension durations.
fn trial_timing(opts: &SynthOptions, rng: &mut Rng) -> Timing {
    let flex = opts.phase_s * (1.0 + 0.04 * rng.normal());
    let ext = opts.phase_s * (1.0 + 0.04 * rng.normal());
    let stand = opts.standing_s;
    Timing {
        stand,
        flex,
        ext,
        total: stand + flex + ext + stand,
    }
}

/// A trial's trunk and knee amplitudes (deg), jittered around the subject's.
fn trial_amplitudes(sp: &SubjectParams, load: f64, exo: bool, rng: &mut Rng) -> (f64, f64) {
    let amp = sp.trunk_max_deg
        * (1.0 + 0.03 * rng.normal())
        * if load > 0.0 { 0.97 } else { 1.0 }
        * if exo { 0.98 } else { 1.0 };
    let knee_amp = sp.knee_max_deg * (1.0 + 0.05 * rng.normal());
    (amp, knee_amp)
}

/// The noise-free planar geometry of one trial over time.
struct TrialGeometry<'a> {
    /// The subject.
    sp: &'a SubjectParams,
    /// The trial's timeline.
    timing: Timing,
    /// Time of the first frame, s.
    t0: f64,
    /// Trunk amplitude, deg.
    amp: f64,
    /// Knee amplitude, deg.
    knee_amp: f64,
}

impl TrialGeometry<'_> {
    /// The noise-free angles (trunk, lumbar, hip, knee, ankle; deg, zeroed
    /// on standing, as the pipeline defines them) at `t` s from the first
    /// frame.
    fn angles_deg(&self, t: f64) -> [f64; 5] {
        let incl = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]).atan2(b[1] - a[1]);
        let ang = |g: &[[f64; 2]; 12]| {
            let pel = incl(g[3], g[4]);
            [
                incl(g[2], g[0]),
                incl(g[2], g[1]) - pel,
                pel - incl(g[5], g[7]),
                -(incl(g[5], g[7]) - incl(g[7], g[9]) - std::f64::consts::TAU),
                incl(g[9], g[7]) - incl(g[9], g[10]),
            ]
        };
        let (a0, a1) = (ang(&self.at(self.t0)), ang(&self.at(self.t0 + t)));
        let (pi, tau) = (std::f64::consts::PI, std::f64::consts::TAU);
        [0, 1, 2, 3, 4].map(|k| ((a1[k] - a0[k] + pi).rem_euclid(tau) - pi).to_degrees())
    }

    /// Planar marker positions at time `t` (s; the first frame is at `t0`).
    fn at(&self, t: f64) -> [[f64; 2]; 12] {
        let (s, _) = self.timing.at(t - self.t0);
        planar_markers(
            self.sp.subject.height_m,
            self.sp.lumbar_share,
            (self.amp * s).to_radians(),
            (self.knee_amp * s).to_radians(),
        )
    }
}

/// Lab marker trajectories of a trial with 0.3 mm noise, frame by frame.
fn noisy_markers(
    geometry: &TrialGeometry<'_>,
    frames: usize,
    rate: f64,
    rng: &mut Rng,
) -> Vec<Vec<[f64; 3]>> {
    let mut markers: Vec<Vec<[f64; 3]>> = (0..11).map(|_| Vec::with_capacity(frames)).collect();
    for f in 0..frames {
        let lab = to_lab(geometry.sp, &geometry.at(geometry.t0 + f as f64 / rate));
        for k in 0..11 {
            markers[k].push(lab[k].map(|v| v + 3e-4 * rng.normal()));
        }
    }
    markers
}

/// Perhaps (40 %) an occlusion gap in one leg marker during the stoop.
fn occlude(
    markers: &mut [Vec<[f64; 3]>],
    timing: &Timing,
    rate: f64,
    frames: usize,
    rng: &mut Rng,
) {
    if rng.uniform() < 0.4 {
        let k = [6usize, 8, 10, 7][(rng.uniform() * 4.0) as usize % 4];
        let len = 4 + (rng.uniform() * 12.0) as usize;
        let start = (rate * (timing.stand + 0.3 + (timing.flex + timing.ext - 0.6) * rng.uniform()))
            as usize;
        for f in start..(start + len).min(frames - 10) {
            markers[k][f] = [f64::NAN; 3];
        }
    }
}

/// One muscle of a task trial: its index, the trial's load and device, and
/// the share of its activation the body's own torque leaves it at a time
/// (s from the first frame).
#[derive(Clone, Copy)]
struct Muscle<'a> {
    m: usize,
    load: f64,
    exo: bool,
    share: &'a dyn Fn(f64) -> f64,
    /// The silence's stoop fractions (erectors only).
    silence: Option<(f64, f64)>,
}

/// One muscle's EMG of a task trial and its true activation (fraction of MVC)
/// at every sample: the per-subject exoskeleton effect and, for the erectors
/// with the device, the body's share of the extensor moment.
fn muscle_emg(
    sp: &SubjectParams,
    opts: &SynthOptions,
    timing: &Timing,
    muscle: Muscle<'_>,
    n: usize,
    rng: &mut Rng,
) -> (Vec<f64>, Vec<f64>) {
    let Muscle {
        m,
        load,
        exo,
        share,
        silence,
    } = muscle;
    let noise = emg_noise(n, opts.emg_rate, rng);
    let rep_gain = 1.0 + REPETITION_SD * rng.normal();
    let gain = rep_gain * sp.act_gain[m] * if exo { 1.0 + sp.exo_effect[m] } else { 1.0 };
    let phase_line = rng.uniform() * 6.0;
    let act: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / opts.emg_rate;
            let (stoop, phase) = timing.at(t);
            let a = activation(m, phase, load);
            let a = silence.map_or(a, |edges| envelope::silenced(a, stoop, phase, edges));
            gain * share(t) * a
        })
        .collect();
    let data: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / opts.emg_rate;
            let line =
                LINE[m] * sp.mvc_sd[m] * (2.0 * std::f64::consts::PI * 50.0 * t + phase_line).sin();
            sp.mvc_sd[m] * act[i] * noise[i] + line + 2e-4
        })
        .collect();
    (data, act)
}

/// True peak angles (trunk, lumbar, hip, knee, ankle) from the noise-free
/// geometry.
fn true_angles(geometry: &TrialGeometry<'_>, truth: &mut Truth) {
    let timing = geometry.timing;
    let peak = geometry.angles_deg(timing.stand + timing.flex);
    for (name, d) in ["trunk", "lumbar", "hip", "knee", "ankle"].iter().zip(peak) {
        truth.push((Variable::PeakAngle(name.to_string()), d));
    }
}

#[cfg(test)]
mod tests {
    use super::dynamics::newton_euler;
    use super::*;

    #[test]
    fn newton_euler_gives_the_static_and_the_rotating_moments() {
        // two segments leaning forward, held still: each joint carries the
        // weights beyond it times their lever arms, plus the tip load's
        let chain = crate::dynamics::ChainCfg {
            load_at: crate::dynamics::LoadAt::Tip,
            ..Default::default()
        };
        let (body, load, n) = (70.0, 8.0, 50);
        let p0 = [0.0, 1.0];
        let p1 = [0.2, 1.15];
        let p2 = [0.3, 1.2];
        let pts = vec![vec![p0; n], vec![p1; n], vec![p2; n]];
        let tau = newton_euler(&pts, 100.0, &chain, body, load);
        let g = chain.gravity;
        let m: Vec<f64> = chain
            .segment
            .iter()
            .map(|s| match s.mass {
                crate::dynamics::Mass::Fraction(f) => f * body,
                crate::dynamics::Mass::Kg(kg) => kg,
            })
            .collect();
        let f: Vec<f64> = chain.segment.iter().map(|s| s.com_fraction).collect();
        let com_x = [f[0] * p1[0], p1[0] + f[1] * (p2[0] - p1[0])];
        let want0 = g * (m[0] * com_x[0] + m[1] * com_x[1] + load * p2[0]);
        let want1 = g * (m[1] * (com_x[1] - p1[0]) + load * (p2[0] - p1[0]));
        assert!(
            (tau[0][25] - want0).abs() < 1e-9 * want0,
            "{} vs {want0}",
            tau[0][25]
        );
        assert!(
            (tau[1][25] - want1).abs() < 1e-9 * want1,
            "{} vs {want1}",
            tau[1][25]
        );
        // one segment spun at a constant rate about its fixed base, no
        // gravity, no load: the torque is zero (I alpha = 0, and the
        // centripetal force points at the base)
        let one = crate::dynamics::ChainCfg {
            points: vec!["A".into(), "B".into()],
            joints: vec!["A".into()],
            segment: chain.segment[..1].to_vec(),
            gravity: 0.0,
            load_at: crate::dynamics::LoadAt::None,
            ..chain.clone()
        };
        let w = 2.0;
        let spin: Vec<[f64; 2]> = (0..400)
            .map(|k| {
                let a = w * k as f64 / 1000.0;
                [0.4 * a.cos(), 0.4 * a.sin()]
            })
            .collect();
        let t = newton_euler(&[vec![[0.0, 0.0]; 400], spin], 1000.0, &one, body, 0.0);
        assert!(
            t[0][1..399].iter().all(|v| v.abs() < 1e-6),
            "{:?}",
            &t[0][..5]
        );
    }

    #[test]
    fn deterministic_for_a_seed() {
        let o = SynthOptions {
            subjects: 1,
            reps: 1,
            loads: vec![8.0],
            ..SynthOptions::default()
        };
        let a = synthesize(&o);
        let b = synthesize(&o);
        assert_eq!(a.files.len(), b.files.len());
        for (x, y) in a.files.iter().zip(&b.files) {
            assert_eq!(x, y);
        }
        let c = synthesize(&SynthOptions { seed: 2, ..o });
        assert_ne!(a.files[1].1, c.files[1].1);
    }

    #[test]
    fn the_exo_effect_is_in_the_truth() {
        let o = SynthOptions {
            subjects: 2,
            reps: 1,
            loads: vec![0.0],
            ..SynthOptions::default()
        };
        let s = synthesize(&o);
        let truth = &s
            .files
            .iter()
            .find(|(p, _)| p == &PathBuf::from("truth.json"))
            .unwrap()
            .1;
        let v: serde_json::Value = serde_json::from_slice(truth).unwrap();
        assert_eq!(v["conditions"].as_array().unwrap().len(), 4);
        // the population effect truth.json states is the centre of the
        // subject effects the generator draws: 4000 subjects' mean within
        // 4 standard errors of it (SE = 0.04/sqrt(4000) = 0.06 points at most)
        let many = SynthOptions {
            subjects: 4000,
            ..SynthOptions::default()
        };
        let drawn = subjects(&many, &mut Rng(99));
        for (m, name) in ["TES", "LES", "RA"].iter().enumerate() {
            let e: Vec<f64> = drawn.iter().map(|s| 100.0 * s.exo_effect[m]).collect();
            let (mean, sd) = (
                crate::stats::describe::mean(&e),
                crate::stats::describe::sd(&e),
            );
            let stated = v["population_exo_effect_pct"][name].as_f64().unwrap();
            let se = sd / (e.len() as f64).sqrt();
            assert!(
                (mean - stated).abs() < 4.0 * se,
                "{name}: {mean} vs {stated}"
            );
            // and each subject's own effect is in the truth file as drawn
            let first = v["subjects"][0]["exo_effect_pct"][name].as_f64().unwrap();
            assert!(first.is_finite() && (first - stated).abs() < 5.0 * sd);
        }
    }
}
