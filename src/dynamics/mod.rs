//! Dynamics: planar marker trajectories -> segment angles q, q̇, q̈ -> Gordon's
//! inverse dynamics -> joint torques, peaks and the cumulative low-back load.
//!
//! - Segment i runs from chain point i to point i+1 (pipeline `chain.points`,
//!   proximal to distal); its length is the mean distance over the standing
//!   phase; q_i is its angle from the horizontal (see [`gordon`] for every sign).
//! - Derivatives are central differences of the low-pass-filtered angles.
//! - The base point (point 0) moves: its measured acceleration enters as the
//!   effective gravity g_eff = (0, −g) − a_base.
//! - The trial's hand load acts at the distal tip: its weight, plus its inertial
//!   force −m a_tip when `chain.load_inertia` is set.
//! - Torques are in N m, positive = extensor; CLBL = ∫|τ_base| dt (trapezoidal,
//!   N m s), per cycle and per trial.

pub mod config;
pub mod gordon;

pub use config::{ChainCfg, Inertia, LoadAt, Mass, SegmentCfg};

use crate::kinematics::angles::{derivatives, segment_angle};
use crate::kinematics::plane::Planar;
use crate::model::Subject;
use gordon::{ChainMotion, Segment, Torques};

/// A chain that cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynError {
    /// A chain point is not among the markers.
    #[error("chain point `{0}` is not available (missing or with unfillable gaps)")]
    MissingPoint(String),
    /// A segment of zero length.
    #[error("chain segment `{0}` has zero length over the standing phase")]
    ZeroLength(String),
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
    /// Hand load at the tip, kg.
    pub load_kg: f64,
}

/// The chain points among the planar markers, resolved once.
fn point_indices(cfg: &ChainCfg, planar: &Planar) -> Result<Vec<usize>, DynError> {
    cfg.points
        .iter()
        .map(|p| {
            planar
                .index(p)
                .ok_or_else(|| DynError::MissingPoint(p.clone()))
        })
        .collect()
}

/// Build the chain's segments from the configuration, the subject and the
/// standing-phase geometry.
pub fn build_chain(
    cfg: &ChainCfg,
    subject: &Subject,
    planar: &Planar,
    standing: usize,
    load_kg: f64,
) -> Result<Chain, DynError> {
    let idx = point_indices(cfg, planar)?;
    let scale = cfg.reference_mass_kg.map_or(1.0, |r| subject.mass_kg / r);
    let mut segments = Vec::with_capacity(cfg.segment.len());
    for (i, s) in cfg.segment.iter().enumerate() {
        let (a, b) = (&planar.points[idx[i]], &planar.points[idx[i + 1]]);
        let k = standing.clamp(1, a.len());
        let length = (0..k)
            .map(|f| ((b[f][0] - a[f][0]).powi(2) + (b[f][1] - a[f][1]).powi(2)).sqrt())
            .sum::<f64>()
            / k as f64;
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
    Ok(Chain {
        segments,
        names: cfg.segment.iter().map(|s| s.name.clone()).collect(),
        joints: cfg.joint_names(),
        load_kg: if cfg.load_at == LoadAt::Tip {
            load_kg
        } else {
            0.0
        },
    })
}

/// Segment angles and their derivatives from the planar points.
pub fn motion(cfg: &ChainCfg, chain: &Chain, planar: &Planar) -> Result<ChainMotion, DynError> {
    let idx = point_indices(cfg, planar)?;
    let rate = planar.rate_hz;
    let n = chain.segments.len();
    let mut q = Vec::with_capacity(n);
    let mut qd = Vec::with_capacity(n);
    let mut qdd = Vec::with_capacity(n);
    for i in 0..n {
        let a = segment_angle(planar, idx[i], idx[i + 1]);
        let (v, acc) = derivatives(&a, rate);
        q.push(a);
        qd.push(v);
        qdd.push(acc);
    }
    let frames = planar.frames();
    let g = cfg.gravity;
    let g_eff: Vec<[f64; 2]> = if cfg.base_acceleration {
        let base = &planar.points[idx[0]];
        let (_, ax) = derivatives(&base.iter().map(|p| p[0]).collect::<Vec<_>>(), rate);
        let (_, ay) = derivatives(&base.iter().map(|p| p[1]).collect::<Vec<_>>(), rate);
        (0..frames).map(|f| [-ax[f], -g - ay[f]]).collect()
    } else {
        vec![[0.0, -g]; frames]
    };
    let tip_force: Vec<[f64; 2]> = (0..frames)
        .map(|f| {
            let m = chain.load_kg;
            if m == 0.0 {
                return [0.0, 0.0];
            }
            if !cfg.load_inertia {
                return [0.0, -m * g];
            }
            // tip acceleration relative to the base
            let (mut ax, mut ay) = (0.0, 0.0);
            for i in 0..n {
                let l = chain.segments[i].length;
                let (s, c) = q[i][f].sin_cos();
                ax += l * (-s * qdd[i][f] - c * qd[i][f] * qd[i][f]);
                ay += l * (c * qdd[i][f] - s * qd[i][f] * qd[i][f]);
            }
            [m * (g_eff[f][0] - ax), m * (g_eff[f][1] - ay)]
        })
        .collect();
    Ok(ChainMotion {
        q,
        qd,
        qdd,
        g_eff,
        tip_force,
        point_forces: Vec::new(),
    })
}

/// Torques of a trial.
pub fn torques(chain: &Chain, m: &ChainMotion) -> Torques {
    gordon::inverse_dynamics(&chain.segments, m)
}

/// ∫|x| dt over samples `[from, to)` by the trapezoidal rule.
pub fn integral_abs(x: &[f64], rate_hz: f64, from: usize, to: usize) -> f64 {
    let to = to.min(x.len());
    if to <= from + 1 {
        return 0.0;
    }
    x[from..to]
        .windows(2)
        .map(|w| (w[0].abs() + w[1].abs()) / 2.0)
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
