//! Dynamics: planar marker trajectories -> segment angles q, q̇, q̈ -> Gordon's
//! inverse dynamics -> joint torques, peaks and the cumulative low-back load;
//! the exoskeleton's forces ([`exo`]) and the disc loads ([`spine`]).
//!
//! - The chain starts at the base point: the base marker (`chain.points[0]`)
//!   moved by `chain.base_offset`, in the frame of the marker segment from the
//!   base marker to the next chain point (u along it, w = u rotated +90°,
//!   posterior when upright). The torque at the base is about that point:
//!   the L5/S1 joint centre as the offset defines it, not the skin marker.
//!   The offset is rigid in that frame: it assumes the base marker moves with
//!   the first segment.
//! - Segment i runs from chain point i to point i+1 (proximal to distal);
//!   its length is the mean distance over the standing phase; q_i is its
//!   angle from the horizontal (see [`gordon`] for every sign).
//! - Derivatives are central differences of the low-pass-filtered angles.
//! - The base point moves: its measured acceleration enters as the effective
//!   gravity g_eff = (0, −g) − a_base.
//! - The trial's hand load acts at the distal tip (`load_at = "tip"`) or at a
//!   point of a segment (`load_at = { on, along_m, normal_m }`): its weight,
//!   plus its inertial force −m a (that point's acceleration relative to the
//!   base, and g_eff) when `chain.load_inertia` is set.
//! - With the exoskeleton, its pad forces are point forces on their segments:
//!   τ at the base is then the body's own torque (muscles and passive
//!   tissues), the torque without the device minus M_exo.
//! - Torques are in N m, positive = extensor; CLBL = ∫|τ_base| dt (trapezoidal,
//!   N m s), per cycle and per trial.

pub mod config;
pub mod exo;
pub mod frame;
pub mod gordon;
#[cfg(test)]
mod hand_tests;
pub mod spine;

pub use config::{ChainCfg, Inertia, LoadAt, Mass, Offset, SegmentCfg, SegmentPoint};
pub use exo::{Device, ExoCfg, ExoModel};
pub use spine::{SpineCfg, SpineLoad};

use crate::kinematics::angles::{derivatives, unwrap};
use crate::kinematics::plane::Planar;
use crate::model::Subject;
use frame::{offset, sub, unit};
use gordon::{ChainMotion, PointForce, Segment, Torques};

/// A chain that cannot be built or a device that cannot be placed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynError {
    /// A chain point or a device marker is not among the markers.
    #[error("chain point `{0}` is not available (missing or with unfillable gaps)")]
    MissingPoint(String),
    /// A segment of zero length.
    #[error("chain segment `{0}` has zero length over the standing phase")]
    ZeroLength(String),
    /// The exoskeleton's back rod cannot reach its lever at this time (s).
    #[error(
        "the exoskeleton cannot be assembled at t = {0:.3} s: the back rod (exo.rod_m) and the lever arm (exo.lever_arm_back_m) do not reach between the pivot and the back pad"
    )]
    Unreachable(f64),
}

/// Where the hand load acts on a resolved chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Load {
    /// No load.
    None,
    /// `kg` at the distal tip.
    Tip(f64),
    /// `kg` at (along, normal) of a segment.
    Point {
        /// Segment index.
        segment: usize,
        /// Along u, m.
        along: f64,
        /// Along w, m.
        normal: f64,
        /// Mass, kg.
        kg: f64,
    },
}

/// The resolved chain of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// Inertial parameters.
    pub segments: Vec<Segment>,
    /// Segment names.
    pub names: Vec<String>,
    /// Joint names (`tau_<joint>_nm`).
    pub joints: Vec<String>,
    /// The hand load.
    pub load: Load,
}

/// The chain's points per frame: the base point (the base marker moved by
/// `base_offset`), then the other chain markers.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainPaths {
    /// `points[i][f]`, m.
    pub points: Vec<Vec<[f64; 2]>>,
    /// Marker rate, Hz.
    pub rate_hz: f64,
}

/// The chain's points among the planar markers, the base moved by
/// `cfg.base_offset`.
pub fn chain_paths(cfg: &ChainCfg, planar: &Planar) -> Result<ChainPaths, DynError> {
    let mut points: Vec<Vec<[f64; 2]>> = Vec::with_capacity(cfg.points.len());
    for p in &cfg.points {
        let k = planar
            .index(p)
            .ok_or_else(|| DynError::MissingPoint(p.clone()))?;
        points.push(planar.points[k].clone());
    }
    let o = cfg.base_offset;
    if (o.along_m != 0.0 || o.normal_m != 0.0) && points.len() > 1 {
        let base: Vec<[f64; 2]> = points[0]
            .iter()
            .zip(&points[1])
            .map(|(&a, &b)| offset(a, unit(sub(b, a)), o.along_m, o.normal_m))
            .collect();
        points[0] = base;
    }
    Ok(ChainPaths {
        points,
        rate_hz: planar.rate_hz,
    })
}

/// The mean length of the path segment a–b over the first `standing` frames.
fn standing_length(a: &[[f64; 2]], b: &[[f64; 2]], standing: usize) -> f64 {
    let k = standing.clamp(1, a.len().max(1)).min(a.len());
    (0..k).map(|f| frame::norm(sub(b[f], a[f]))).sum::<f64>() / k.max(1) as f64
}

/// Build the chain's segments from the configuration, the subject and the
/// standing-phase geometry.
pub fn build_chain(
    cfg: &ChainCfg,
    subject: &Subject,
    paths: &ChainPaths,
    standing: usize,
    load_kg: f64,
) -> Result<Chain, DynError> {
    let scale = cfg.reference_mass_kg.map_or(1.0, |r| subject.mass_kg / r);
    let mut segments = Vec::with_capacity(cfg.segment.len());
    for (i, s) in cfg.segment.iter().enumerate() {
        let length = standing_length(&paths.points[i], &paths.points[i + 1], standing);
        if !(length > 1e-6) {
            return Err(DynError::ZeroLength(s.name.clone()));
        }
        let mass = match s.mass {
            Mass::Kg(m) => m * scale,
            Mass::Fraction(f) => f * subject.mass_kg,
        };
        let inertia = match s.inertia {
            Inertia::Kgm2(i) => i * scale,
            Inertia::RadiusOfGyration(r) => mass * (r * length).powi(2),
        };
        segments.push(Segment {
            mass,
            inertia,
            length,
            com: s.com_fraction * length,
        });
    }
    let load = match &cfg.load_at {
        _ if load_kg == 0.0 => Load::None,
        LoadAt::None => Load::None,
        LoadAt::Tip => Load::Tip(load_kg),
        LoadAt::Point(p) => Load::Point {
            segment: cfg.segment_index(&p.on).unwrap_or(0),
            along: p.along_m,
            normal: p.normal_m,
            kg: load_kg,
        },
    };
    Ok(Chain {
        segments,
        names: cfg.segment.iter().map(|s| s.name.clone()).collect(),
        joints: cfg.joint_names(),
        load,
    })
}

/// The angle of the path a→b from the horizontal, unwrapped.
fn path_angle(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<f64> {
    let mut out: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(pa, pb)| (pb[1] - pa[1]).atan2(pb[0] - pa[0]))
        .collect();
    unwrap(&mut out);
    out
}

/// Segment angles and their derivatives from the chain's paths, the
/// effective gravity and the hand load.
pub fn motion(cfg: &ChainCfg, chain: &Chain, paths: &ChainPaths) -> ChainMotion {
    let rate = paths.rate_hz;
    let n = chain.segments.len();
    let (mut q, mut qd, mut qdd) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for i in 0..n {
        let a = path_angle(&paths.points[i], &paths.points[i + 1]);
        let (v, acc) = derivatives(&a, rate);
        q.push(a);
        qd.push(v);
        qdd.push(acc);
    }
    let base = &paths.points[0];
    let frames = base.len();
    let g = cfg.gravity;
    let g_eff: Vec<[f64; 2]> = if cfg.base_acceleration {
        let (_, ax) = derivatives(&base.iter().map(|p| p[0]).collect::<Vec<_>>(), rate);
        let (_, ay) = derivatives(&base.iter().map(|p| p[1]).collect::<Vec<_>>(), rate);
        (0..frames).map(|f| [-ax[f], -g - ay[f]]).collect()
    } else {
        vec![[0.0, -g]; frames]
    };
    let mut m = ChainMotion {
        q,
        qd,
        qdd,
        g_eff,
        tip_force: vec![[0.0, 0.0]; frames],
        point_forces: Vec::new(),
    };
    let at = match chain.load {
        Load::None => None,
        Load::Tip(kg) => Some((n - 1, chain.segments[n - 1].length, 0.0, kg)),
        Load::Point {
            segment,
            along,
            normal,
            kg,
        } => Some((segment, along, normal, kg)),
    };
    if let Some((j, along, normal, kg)) = at {
        let force: Vec<[f64; 2]> = (0..frames)
            .map(|f| {
                if !cfg.load_inertia {
                    return [0.0, -kg * g];
                }
                let a = frame::point_acceleration(&chain.segments, &m, (j, along, normal), f);
                [kg * (m.g_eff[f][0] - a[0]), kg * (m.g_eff[f][1] - a[1])]
            })
            .collect();
        if matches!(chain.load, Load::Tip(_)) {
            m.tip_force = force;
        } else {
            m.point_forces.push(PointForce {
                segment: j,
                along,
                normal,
                force,
            });
        }
    }
    m
}

/// Torques of a trial.
pub fn torques(chain: &Chain, m: &ChainMotion) -> Torques {
    gordon::inverse_dynamics(&chain.segments, m)
}

/// The sections the dynamics read.
#[derive(Debug, Clone, Copy)]
pub struct DynCfg<'a> {
    /// `[chain]`.
    pub chain: &'a ChainCfg,
    /// `[exo]`.
    pub exo: &'a ExoCfg,
    /// `[spine]`.
    pub spine: &'a SpineCfg,
}

/// One trial's inputs to the dynamics.
#[derive(Debug, Clone, Copy)]
pub struct DynTrial<'a> {
    /// The subject (mass).
    pub subject: &'a Subject,
    /// The planar markers.
    pub planar: &'a Planar,
    /// Frames of the standing phase.
    pub standing: usize,
    /// Hand load, kg.
    pub load_kg: f64,
    /// Whether the exoskeleton is worn.
    pub exo: bool,
    /// The lumbar angle (T12–S1 on the pelvis), degrees, per frame.
    pub lumbar_deg: Option<&'a [f64]>,
}

/// What the dynamics give for one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    /// Joint names.
    pub joints: Vec<String>,
    /// The chain's segment angles q_i, rad, per frame.
    pub q: Vec<Vec<f64>>,
    /// Joint torques (the body's own).
    pub torques: Torques,
    /// The device's forces: `None` without an `[exo]` model; zeros on a trial
    /// without the exoskeleton.
    pub device: Option<Device>,
    /// The L5/S1 disc loads.
    pub spine: SpineLoad,
}

/// The device's forces on a trial (zeros when it is not worn).
fn device_of(
    cfg: DynCfg<'_>,
    t: DynTrial<'_>,
    chain: &Chain,
    paths: &ChainPaths,
    m: &ChainMotion,
) -> Result<Device, DynError> {
    let frames = paths.points[0].len();
    let e = cfg.exo;
    let pads = [&e.back_pad, &e.chest_pad].map(|p| cfg.chain.segment_index(&p.on).unwrap_or(0));
    if !t.exo {
        let zero = |segment: usize, pt: &SegmentPoint| PointForce {
            segment,
            along: pt.along_m,
            normal: pt.normal_m,
            force: vec![[0.0, 0.0]; frames],
        };
        return Ok(Device {
            chest_n: vec![0.0; frames],
            back_n: vec![0.0; frames],
            moment_nm: vec![0.0; frames],
            forces: [zero(pads[1], &e.chest_pad), zero(pads[0], &e.back_pad)],
        });
    }
    let marker = |name: &String| {
        t.planar
            .index(name)
            .map(|k| t.planar.points[k].as_slice())
            .ok_or_else(|| DynError::MissingPoint(name.clone()))
    };
    let g = exo::Geometry {
        cfg: e,
        pads,
        segs: &chain.segments,
        base: &paths.points[0],
        thigh: [marker(&e.pivot.on[0])?, marker(&e.pivot.on[1])?],
    };
    g.forces(m, t.standing, (t.planar.rate_hz, t.planar.start_s))
}

/// The chain, the device and the disc loads of one trial.
pub fn analyse(cfg: DynCfg<'_>, t: DynTrial<'_>) -> Result<Dynamics, DynError> {
    let paths = chain_paths(cfg.chain, t.planar)?;
    let chain = build_chain(cfg.chain, t.subject, &paths, t.standing, t.load_kg)?;
    let mut m = motion(cfg.chain, &chain, &paths);
    let device = if cfg.exo.enabled() {
        let d = device_of(cfg, t, &chain, &paths, &m)?;
        m.point_forces.extend(d.forces.iter().cloned());
        Some(d)
    } else {
        None
    };
    let torques = torques(&chain, &m);
    let fj = spine::joint_reaction(&chain.segments, &m);
    let spine = spine::loads(cfg.spine, &torques.tau[0], &fj, &m, t.lumbar_deg);
    Ok(Dynamics {
        joints: chain.joints.clone(),
        q: m.q,
        torques,
        device,
        spine,
    })
}

/// ∫|x| dt over samples `[from, to)` by the trapezoidal rule.
pub fn integral_abs(x: &[f64], rate_hz: f64, from: usize, to: usize) -> f64 {
    trapezoid(x, rate_hz, from, to, f64::abs)
}

/// ∫x dt over samples `[from, to)` by the trapezoidal rule.
pub fn integral(x: &[f64], rate_hz: f64, from: usize, to: usize) -> f64 {
    trapezoid(x, rate_hz, from, to, |v| v)
}

/// ∫f(x) dt over samples `[from, to)` by the trapezoidal rule; 0 for fewer
/// than two samples.
fn trapezoid(x: &[f64], rate_hz: f64, from: usize, to: usize, f: fn(f64) -> f64) -> f64 {
    let to = to.min(x.len());
    if to <= from + 1 {
        return 0.0;
    }
    x[from..to]
        .windows(2)
        .map(|w| (f(w[0]) + f(w[1])) / 2.0)
        .sum::<f64>()
        / rate_hz
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_of_a_constant_and_a_ramp() {
        assert!((integral_abs(&[2.0; 101], 100.0, 0, 101) - 2.0).abs() < 1e-12);
        let ramp: Vec<f64> = (0..=100).map(|i| -(i as f64)).collect();
        assert!((integral_abs(&ramp, 1.0, 0, 101) - 5000.0).abs() < 1e-9);
    }
}
