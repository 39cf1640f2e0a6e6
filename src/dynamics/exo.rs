//! `[exo]`: seed 000's traction exoskeleton (§2.2, equations 1–6) on the
//! measured posture, as point forces on the chain.
//!
//! Sagittal coordinates as the chain (x anterior, y up); for a segment from P
//! to Q, u = unit(Q − P) and w = u rotated +90° = (−u_y, u_x); cross(a, b) =
//! a_x b_y − a_y b_x. The device is massless and rigid, in the sagittal
//! plane; both sides together.
//!
//! - A1 (chest pad) and A2 (back pad) are points of chain segments
//!   ([`SegmentPoint`]: from the segment's joint point P_s, along u_s and
//!   w_s with the chain's rigid lengths); A5 (the lever pivot) is a point of
//!   a marker pair (`pivot.on`, the thigh HIP→KNEE), from its first marker.
//! - The lever A4–A5–A3 is rigid: l6 = |A5A4| (`lever_arm_back_m`), l7 =
//!   |A5A3| (`lever_arm_spring_m`), θ0 from A5→A4 to A5→A3 (counter-clockwise
//!   positive); the back rod A4–A2 has length l5 (`rod_m`).
//! - A4 is the intersection of the circles (A5, l6) and (A2, l5) on the side
//!   `lever_side` of the line A5→A2 (`left`: cross(A2 − A5, A4 − A5) > 0);
//!   A3 = A5 + l7 rot(θ0) unit(A4 − A5).
//! - Spring length l8 = |A1 − A3|; rest length l_s0 its mean over the
//!   standing phase (`spring_rest = "standing"`) or a length in m. Chest
//!   traction Ff = k (l_s0 − l8), 0 where negative when `compression_only`.
//! - u31 = unit(A1 − A3), u42 = unit(A2 − A4); the lever's moment balance
//!   about A5 gives the back traction Fb = −Ff cross(A3 − A5, u31) /
//!   cross(A4 − A5, u42) (seed equation 6 in vector form).
//! - On the body: F1 = Ff u31 at A1, F2 = Fb u42 at A2; the device's moment
//!   about the chain base (L5/S1) is M_exo = cross(A1 − P_0, F1) + cross(A2 −
//!   P_0, F2), positive = extensor. It acts on trials with `exo = true`.

use serde::{Deserialize, Serialize};

use super::DynError;
use super::config::{ChainCfg, SegmentPoint};
use super::frame::{axis, cross, joint_points, norm, offset, sub, unit};
use super::gordon::{ChainMotion, PointForce, Segment};
use crate::config::Problems;

/// The device model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExoModel {
    /// No device forces (the dynamics ignore the exoskeleton).
    None,
    /// Seed 000's lever with one compression spring.
    TractionLever,
}

/// Which side of the line A5→A2 the lever's back arm end A4 lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// cross(A2 − A5, A4 − A5) > 0.
    Left,
    /// cross(A2 − A5, A4 − A5) < 0.
    Right,
}

/// The spring's rest length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RestFile", into = "RestFile")]
pub enum SpringRest {
    /// The mean length over the standing phase.
    Standing,
    /// A length, m.
    Length(f64),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum RestFile {
    Word(String),
    Length(f64),
}

impl TryFrom<RestFile> for SpringRest {
    type Error = String;
    fn try_from(f: RestFile) -> Result<SpringRest, String> {
        match f {
            RestFile::Word(w) if w == "standing" => Ok(SpringRest::Standing),
            RestFile::Word(w) => Err(format!(
                "spring_rest `{w}`: expected \"standing\" or a length in m"
            )),
            RestFile::Length(l) => Ok(SpringRest::Length(l)),
        }
    }
}

impl From<SpringRest> for RestFile {
    fn from(r: SpringRest) -> RestFile {
        match r {
            SpringRest::Standing => RestFile::Word("standing".into()),
            SpringRest::Length(l) => RestFile::Length(l),
        }
    }
}

/// A point of a marker pair: from the first marker along u = unit(second −
/// first) and w = u rotated +90°.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerPoint {
    /// The two markers.
    pub on: [String; 2],
    /// Along u, m.
    pub along_m: f64,
    /// Along w, m.
    pub normal_m: f64,
}

/// `[exo]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExoCfg {
    /// `none` or `traction-lever`.
    pub model: ExoModel,
    /// Spring stiffness, both sides together, N/m.
    pub spring_n_per_m: f64,
    /// Rest length.
    pub spring_rest: SpringRest,
    /// The spring pushes only (no force where it would be stretched).
    pub compression_only: bool,
    /// l6 = |A5A4|, m.
    pub lever_arm_back_m: f64,
    /// l7 = |A5A3|, m.
    pub lever_arm_spring_m: f64,
    /// θ0, from A5→A4 to A5→A3, counter-clockwise positive, degrees.
    pub lever_angle_deg: f64,
    /// l5 = |A4A2|, m.
    pub rod_m: f64,
    /// Side of A4.
    pub lever_side: Side,
    /// A5.
    pub pivot: MarkerPoint,
    /// A2.
    pub back_pad: SegmentPoint,
    /// A1.
    pub chest_pad: SegmentPoint,
}

impl Default for ExoCfg {
    /// Off; the geometry is the seed pipeline's plausible one (see
    /// `pipelines/lumbar-exo.toml`): not the seed's drawing, which gives no
    /// dimensions, but a lever that with seed 000's optimal spring (1233 N/m)
    /// gives the synthetic 8 kg stoop the magnitudes of seed 000 §4.1.
    fn default() -> Self {
        ExoCfg {
            model: ExoModel::None,
            spring_n_per_m: 1233.0,
            spring_rest: SpringRest::Standing,
            compression_only: true,
            lever_arm_back_m: 0.15,
            lever_arm_spring_m: 0.075,
            lever_angle_deg: 125.0,
            rod_m: 0.24,
            lever_side: Side::Right,
            pivot: MarkerPoint {
                on: ["HIP".into(), "KNEE".into()],
                along_m: 0.0,
                normal_m: 0.05,
            },
            back_pad: SegmentPoint {
                on: "lumbar".into(),
                along_m: 0.11,
                normal_m: 0.01,
            },
            chest_pad: SegmentPoint {
                on: "thorax_hat".into(),
                along_m: 0.15,
                normal_m: -0.17,
            },
        }
    }
}

impl ExoCfg {
    /// Whether the device acts.
    pub fn enabled(&self) -> bool {
        self.model != ExoModel::None
    }

    /// Check the section against the chain (its pads name chain segments).
    pub fn validate(&self, chain: &ChainCfg, p: &mut Problems<'_>) {
        if !self.enabled() {
            return;
        }
        p.require(!chain.segment.is_empty(), "exo.model", || {
            "the traction lever needs a [chain]".into()
        });
        chain.check_point(&self.back_pad, "exo.back_pad", p);
        chain.check_point(&self.chest_pad, "exo.chest_pad", p);
        for (key, v) in [
            ("exo.lever_arm_back_m", self.lever_arm_back_m),
            ("exo.lever_arm_spring_m", self.lever_arm_spring_m),
            ("exo.rod_m", self.rod_m),
        ] {
            p.require(v > 0.0 && v.is_finite(), key, || {
                format!("a zero-length or negative lever or rod: {v} m (must be > 0)")
            });
        }
        let k = self.spring_n_per_m;
        p.require(k >= 0.0 && k.is_finite(), "exo.spring_n_per_m", || {
            format!("must be >= 0, got {k}")
        });
        if let SpringRest::Length(l) = self.spring_rest {
            p.require(l > 0.0 && l.is_finite(), "exo.spring_rest", || {
                format!("a rest length must be > 0 m, got {l}")
            });
        }
        p.require(
            self.lever_angle_deg.is_finite(),
            "exo.lever_angle_deg",
            || "must be finite".into(),
        );
        let [a, b] = &self.pivot.on;
        p.require(
            !a.is_empty() && !b.is_empty() && a != b,
            "exo.pivot.on",
            || format!("needs two different markers, got [{a:?}, {b:?}]"),
        );
    }
}

/// The device's forces on one trial, per marker frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Device {
    /// Chest traction Ff, N.
    pub chest_n: Vec<f64>,
    /// Back traction Fb, N.
    pub back_n: Vec<f64>,
    /// M_exo about the chain base, N m (extensor positive).
    pub moment_nm: Vec<f64>,
    /// F1 at A1 and F2 at A2, as point forces on their segments.
    pub forces: [PointForce; 2],
}

/// The device's points at one frame.
struct Points {
    a1: [f64; 2],
    a2: [f64; 2],
    a3: [f64; 2],
    a4: [f64; 2],
    a5: [f64; 2],
}

/// A4: the intersection of the circles (A5, l6) and (A2, l5) on `side` of
/// the line A5→A2; `None` when they do not meet.
pub fn lever_end(a5: [f64; 2], a2: [f64; 2], l6: f64, l5: f64, side: Side) -> Option<[f64; 2]> {
    let d = norm(sub(a2, a5));
    if !(d > 0.0) || d > l6 + l5 || d < (l6 - l5).abs() {
        return None;
    }
    let e = unit(sub(a2, a5));
    let along = (l6 * l6 - l5 * l5 + d * d) / (2.0 * d);
    let h = (l6 * l6 - along * along).max(0.0).sqrt();
    let h = if side == Side::Left { h } else { -h };
    Some(offset(a5, e, along, h))
}

/// The resolved geometry of the device on one trial's chain.
#[derive(Debug)]
pub struct Geometry<'a> {
    /// The section.
    pub cfg: &'a ExoCfg,
    /// Segment indices of the back and chest pads.
    pub pads: [usize; 2],
    /// The chain's segments.
    pub segs: &'a [Segment],
    /// The chain base per frame.
    pub base: &'a [[f64; 2]],
    /// The pivot's marker pair per frame.
    pub thigh: [&'a [[f64; 2]]; 2],
}

impl Geometry<'_> {
    fn points(&self, m: &ChainMotion, f: usize) -> Option<Points> {
        let c = self.cfg;
        let p = joint_points(self.segs, m, self.base[f], f);
        let pad =
            |s: usize, pt: &SegmentPoint| offset(p[s], axis(m, s, f), pt.along_m, pt.normal_m);
        let a2 = pad(self.pads[0], &c.back_pad);
        let a1 = pad(self.pads[1], &c.chest_pad);
        let [h, k] = self.thigh;
        let u = unit(sub(k[f], h[f]));
        let a5 = offset(h[f], u, c.pivot.along_m, c.pivot.normal_m);
        let a4 = lever_end(a5, a2, c.lever_arm_back_m, c.rod_m, c.lever_side)?;
        let (s, co) = c.lever_angle_deg.to_radians().sin_cos();
        let e = unit(sub(a4, a5));
        let r = [co * e[0] - s * e[1], s * e[0] + co * e[1]];
        let a3 = offset(a5, r, c.lever_arm_spring_m, 0.0);
        Some(Points { a1, a2, a3, a4, a5 })
    }

    /// The device forces over all frames; frame times for the error are
    /// `start_s + f / rate_hz`. `standing` frames set the spring's rest
    /// length when `spring_rest = "standing"`.
    pub fn forces(
        &self,
        m: &ChainMotion,
        standing: usize,
        (rate_hz, start_s): (f64, f64),
    ) -> Result<Device, DynError> {
        let frames = self.base.len();
        let mut pts = Vec::with_capacity(frames);
        for f in 0..frames {
            let p = self
                .points(m, f)
                .ok_or(DynError::Unreachable(start_s + f as f64 / rate_hz))?;
            pts.push(p);
        }
        let l8: Vec<f64> = pts.iter().map(|p| norm(sub(p.a1, p.a3))).collect();
        let rest = match self.cfg.spring_rest {
            SpringRest::Length(l) => l,
            SpringRest::Standing => {
                let k = standing.clamp(1, frames.max(1)).min(frames);
                l8[..k].iter().sum::<f64>() / k.max(1) as f64
            }
        };
        let mut out = Device {
            chest_n: Vec::with_capacity(frames),
            back_n: Vec::with_capacity(frames),
            moment_nm: Vec::with_capacity(frames),
            forces: [
                pad_force(self.pads[1], &self.cfg.chest_pad),
                pad_force(self.pads[0], &self.cfg.back_pad),
            ],
        };
        for (f, (p, l)) in pts.iter().zip(&l8).enumerate() {
            let mut ff = self.cfg.spring_n_per_m * (rest - l);
            if self.cfg.compression_only {
                ff = ff.max(0.0);
            }
            let (u31, u42) = (unit(sub(p.a1, p.a3)), unit(sub(p.a2, p.a4)));
            let lever = cross(sub(p.a4, p.a5), u42);
            if ff != 0.0 && lever.abs() < 1e-12 {
                return Err(DynError::Unreachable(start_s + f as f64 / rate_hz));
            }
            let fb = if ff == 0.0 {
                0.0
            } else {
                -ff * cross(sub(p.a3, p.a5), u31) / lever
            };
            let (f1, f2) = ([ff * u31[0], ff * u31[1]], [fb * u42[0], fb * u42[1]]);
            let base = self.base[f];
            out.moment_nm
                .push(cross(sub(p.a1, base), f1) + cross(sub(p.a2, base), f2));
            out.chest_n.push(ff);
            out.back_n.push(fb);
            out.forces[0].force.push(f1);
            out.forces[1].force.push(f2);
        }
        Ok(out)
    }
}

/// The point force of a pad on `segment`, with no samples yet.
fn pad_force(segment: usize, pt: &SegmentPoint) -> PointForce {
    PointForce {
        segment,
        along: pt.along_m,
        normal: pt.normal_m,
        force: Vec::new(),
    }
}
