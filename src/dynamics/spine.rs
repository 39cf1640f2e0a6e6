//! `[spine]`: the load on the L5/S1 disc from the chain's torque and joint
//! reaction, with one equivalent muscle, and seed 003's intradiscal-pressure
//! regression.
//!
//! - Joint reaction of the pelvis on the upper body (the chain above the
//!   base): F_j = Σ m_i a_Ci − Σ m_i g_eff − F_tip − Σ F_k, with a_Ci the
//!   centres of mass' accelerations relative to the base, g_eff the effective
//!   gravity and F_k every point force on the chain (the hand load at a
//!   point, the exoskeleton's pads).
//! - Disc axis e = u of the first chain segment rotated by `disc_angle_deg`
//!   (counter-clockwise positive); n = e rotated +90° (posterior when
//!   upright).
//! - One equivalent muscle along e: F_m = τ_L5 / `extensor_arm_m` when τ_L5 ≥
//!   0, else −τ_L5 / `flexor_arm_m`; τ_L5 is the body's own torque (the
//!   device's moment already taken off). Compression C = F_m + F_j·e; shear
//!   S = F_j·n (N).
//! - Disc pressure (seed 003, Ghezelbash et al. 2016): P = C / `disc_area_mm2`
//!   (MPa) and θ the L5–S1 flexion = lumbar angle × (last entry of
//!   `rhythm_pct`) / (sum of its entries after the first), the lumbar angle
//!   spanning T12–S1 and the partition T11–T12 … L5–S1; IDP = −1.556e−2 +
//!   1.255 P + 1.243e−2 θ + 3.988e−2 P² − 1.212e−2 P θ + 1.669e−3 θ² (MPa, θ
//!   in degrees). The regression comes from a finite-element model of
//!   another subject and was fitted over the levels it modelled: an
//!   estimate, not a measurement.

use serde::{Deserialize, Serialize};

use super::frame::{axis, perp, point_acceleration};
use super::gordon::{ChainMotion, Segment};
use crate::config::Problems;

/// The disc level the loads are named after (`compression_L5S1_n`).
pub const LEVEL: &str = "L5S1";

/// `[spine]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpineCfg {
    /// Moment arm of the equivalent extensor, m.
    pub extensor_arm_m: f64,
    /// Moment arm of the equivalent flexor, m.
    pub flexor_arm_m: f64,
    /// Disc axis from the first chain segment, degrees (counter-clockwise).
    pub disc_angle_deg: f64,
    /// L5/S1 disc cross-sectional area, mm².
    pub disc_area_mm2: f64,
    /// Seed 003's partition of the lumbar angle, T11–T12 … L5–S1, %.
    pub rhythm_pct: Vec<f64>,
}

impl Default for SpineCfg {
    fn default() -> Self {
        // Moment arms: 5 cm for the erector spinae and 8 cm for the
        // abdominals are the round values of single-equivalent-muscle models
        // of the low back (e.g. Chaffin and Andersson's Occupational
        // Biomechanics), as the model gives them. Disc area: 1800
        // mm², a round adult value inside the range of lumbar endplate areas
        // reported in the literature (about 1500–2000 mm²); set the
        // subject's own where it is known.
        SpineCfg {
            extensor_arm_m: 0.05,
            flexor_arm_m: 0.08,
            disc_angle_deg: 0.0,
            disc_area_mm2: 1800.0,
            rhythm_pct: vec![6.0, 10.9, 14.1, 13.2, 16.9, 20.1, 18.7],
        }
    }
}

impl SpineCfg {
    /// Check the section.
    pub fn validate(&self, p: &mut Problems<'_>) {
        for (key, v) in [
            ("spine.extensor_arm_m", self.extensor_arm_m),
            ("spine.flexor_arm_m", self.flexor_arm_m),
            ("spine.disc_area_mm2", self.disc_area_mm2),
        ] {
            p.require(v > 0.0 && v.is_finite(), key, || {
                format!("must be > 0, got {v}")
            });
        }
        p.require(
            self.disc_angle_deg.is_finite(),
            "spine.disc_angle_deg",
            || "must be finite".into(),
        );
        let r = &self.rhythm_pct;
        p.require(
            r.len() >= 2 && r.iter().all(|v| *v >= 0.0) && r[1..].iter().sum::<f64>() > 0.0,
            "spine.rhythm_pct",
            || {
                format!(
                    "needs at least two shares >= 0 with a positive sum after the first, got {r:?}"
                )
            },
        );
    }

    /// L5–S1's share of the lumbar angle.
    pub fn l5s1_fraction(&self) -> f64 {
        crate::kinematics::rhythm::l5s1_fraction_of(&self.rhythm_pct)
    }
}

/// The disc loads per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SpineLoad {
    /// Compression C, N.
    pub compression_n: Vec<f64>,
    /// Shear S, N (positive along n: posterior when upright).
    pub shear_n: Vec<f64>,
    /// Intradiscal pressure, MPa (NaN without the lumbar angle).
    pub idp_mpa: Vec<f64>,
}

/// F_j per frame: the reaction of the base on the chain (see the module
/// docs).
pub fn joint_reaction(segs: &[Segment], m: &ChainMotion) -> Vec<[f64; 2]> {
    (0..m.g_eff.len())
        .map(|f| {
            let g = m.g_eff[f];
            let mut r = [-m.tip_force[f][0], -m.tip_force[f][1]];
            for (i, s) in segs.iter().enumerate() {
                let a = point_acceleration(segs, m, (i, s.com, 0.0), f);
                r[0] += s.mass * (a[0] - g[0]);
                r[1] += s.mass * (a[1] - g[1]);
            }
            for pf in &m.point_forces {
                r[0] -= pf.force[f][0];
                r[1] -= pf.force[f][1];
            }
            r
        })
        .collect()
}

/// Seed 003's IDP regression: `p` the nominal pressure (MPa), `theta` the
/// L5–S1 flexion (degrees).
pub fn idp(p: f64, theta: f64) -> f64 {
    -1.556e-2 + 1.255 * p + 1.243e-2 * theta + 3.988e-2 * p * p - 1.212e-2 * p * theta
        + 1.669e-3 * theta * theta
}

/// The disc loads from the body's torque at the base `tau`, the joint
/// reaction `fj`, the chain's motion (its first segment's angle) and the
/// lumbar angle in degrees (when the pipeline has it).
pub fn loads(
    cfg: &SpineCfg,
    tau: &[f64],
    fj: &[[f64; 2]],
    m: &ChainMotion,
    lumbar_deg: Option<&[f64]>,
) -> SpineLoad {
    let (s, c) = cfg.disc_angle_deg.to_radians().sin_cos();
    let share = cfg.l5s1_fraction();
    let mut out = SpineLoad {
        compression_n: Vec::with_capacity(tau.len()),
        shear_n: Vec::with_capacity(tau.len()),
        idp_mpa: Vec::with_capacity(tau.len()),
    };
    for (f, (&t, r)) in tau.iter().zip(fj).enumerate() {
        let u = axis(m, 0, f);
        let e = [c * u[0] - s * u[1], s * u[0] + c * u[1]];
        let n = perp(e);
        let muscle = if t >= 0.0 {
            t / cfg.extensor_arm_m
        } else {
            -t / cfg.flexor_arm_m
        };
        let comp = muscle + r[0] * e[0] + r[1] * e[1];
        out.compression_n.push(comp);
        out.shear_n.push(r[0] * n[0] + r[1] * n[1]);
        let theta = lumbar_deg
            .and_then(|l| l.get(f))
            .map_or(f64::NAN, |l| l * share);
        out.idp_mpa.push(idp(comp / cfg.disc_area_mm2, theta));
    }
    out
}
