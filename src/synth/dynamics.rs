//! The generator's own dynamics of its noise-free motion: Newton–Euler on
//! the segments' centres of mass, the exoskeleton's lever solved as a linear
//! system, the disc loads. Written from the definitions, not with
//! `crate::dynamics`, whose chain, lever and reaction these truths check;
//! only the model's parameters (the pipeline's) are shared.

use super::{
    JOINT, MARKERS, Pipeline, SubjectParams, TrialGeometry, Truth, Variable, window_peak_mean,
};
use crate::dynamics::exo::{ExoCfg, Side};
use crate::dynamics::integral_abs;

/// The generating motion's dynamics, at 10x the marker rate: the body's own
/// joint torques, the device and the disc loads, written here from the
/// definitions rather than with `dynamics` (whose chain, lever and reaction
/// they check): Newton–Euler on the segments' centres of mass
/// ([`newton_euler`]), the lever's statics as a 3 × 3 linear system, the
/// rod's end by the law of cosines. The model's parameters (anthropometry,
/// where the load acts, the device's geometry, the disc) are the pipeline's.
pub(super) struct TrueDynamics {
    /// Samples per second.
    fine: f64,
    /// The body's own torques per joint.
    tau: Vec<Vec<f64>>,
    /// The device's moment about J (zeros without it).
    moment: Vec<f64>,
    /// Chest and back traction (zeros without the device).
    chest: Vec<f64>,
    back: Vec<f64>,
    /// Disc compression, shear and intradiscal pressure.
    compression: Vec<f64>,
    shear: Vec<f64>,
    idp: Vec<f64>,
}

impl TrueDynamics {
    /// The erectors' share of the extensor moment at time `t` (s from the
    /// first frame): the device carries M_exo of the torque without it.
    pub(super) fn erector_share(&self, t: f64) -> f64 {
        let k = ((t * self.fine).round().max(0.0) as usize).min(self.moment.len() - 1);
        let total = self.tau[0][k] + self.moment[k];
        if total > 1.0 {
            (1.0 - self.moment[k] / total).clamp(0.5, 1.0)
        } else {
            1.0
        }
    }

    /// The true metrics over the true cycle.
    pub(super) fn truth(&self, p: &Pipeline, cycle: (f64, f64), truth: &mut Truth) {
        let fine = self.fine;
        let (from, to) = (
            (cycle.0 * fine).ceil() as usize,
            (cycle.1 * fine).floor() as usize + 1,
        );
        let joints = p.chain.joint_names();
        for (joint, t) in joints.iter().zip(&self.tau) {
            truth.push((
                Variable::PeakTorque(joint.clone()),
                window_peak_mean(t, fine, cycle).0,
            ));
        }
        truth.push((
            Variable::Clbl(joints[0].clone()),
            integral_abs(&self.tau[0], fine, from, to),
        ));
        let level = || crate::dynamics::spine::LEVEL.to_string();
        let (peak, mean) = window_peak_mean(&self.compression, fine, cycle);
        truth.push((Variable::PeakCompression(level()), peak));
        truth.push((Variable::MeanCompression(level()), mean));
        truth.push((
            Variable::CumCompression(level()),
            crate::dynamics::integral(&self.compression, fine, from, to),
        ));
        truth.push((
            Variable::PeakIdp(level()),
            window_peak_mean(&self.idp, fine, cycle).0,
        ));
        let w = &self.shear[from.min(self.shear.len())..to.min(self.shear.len())];
        let shear = w
            .iter()
            .fold(0.0f64, |m, &v| if v.abs() > m.abs() { v } else { m });
        truth.push((Variable::PeakShear(level()), shear));
        if p.exo.enabled() {
            let peak = |x: &[f64]| window_peak_mean(x, fine, cycle).0;
            truth.push((Variable::PeakExoForce("chest".into()), peak(&self.chest)));
            truth.push((Variable::PeakExoForce("back".into()), peak(&self.back)));
            truth.push((
                Variable::PeakExoMoment(joints[0].clone()),
                peak(&self.moment),
            ));
        }
    }
}

/// A force on a segment of the generating chain: its point and value per
/// sample.
struct External {
    segment: usize,
    at: Vec<[f64; 2]>,
    force: Vec<[f64; 2]>,
}

/// A point of segment `s` of the paths `pts` (`along` its direction,
/// `normal` to its left), per sample.
fn segment_point(pts: &[Vec<[f64; 2]>], s: usize, along: f64, normal: f64) -> Vec<[f64; 2]> {
    pts[s]
        .iter()
        .zip(&pts[s + 1])
        .map(|(a, b)| {
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            let (ux, uy) = ((b[0] - a[0]) / l, (b[1] - a[1]) / l);
            [
                a[0] + along * ux - normal * uy,
                a[1] + along * uy + normal * ux,
            ]
        })
        .collect()
}

/// Rotates `v` by `a` radians counter-clockwise.
fn turn(v: [f64; 2], a: f64) -> [f64; 2] {
    [
        v[0] * a.cos() - v[1] * a.sin(),
        v[0] * a.sin() + v[1] * a.cos(),
    ]
}

/// The lever's ends per sample, `(A4, A3)`: A4 by the law of cosines in the
/// triangle pivot–A4–A2 (sides l6, l5 and |A2 − pivot|), on the configured
/// side of pivot→A2; A3 at θ0 from A4 about the pivot.
fn lever_ends(e: &ExoCfg, pivot: &[[f64; 2]], a2: &[[f64; 2]]) -> Vec<([f64; 2], [f64; 2])> {
    let (l5, l6, l7) = (e.rod_m, e.lever_arm_back_m, e.lever_arm_spring_m);
    pivot
        .iter()
        .zip(a2)
        .map(|(&o, &b)| {
            let d = (b[0] - o[0]).hypot(b[1] - o[1]);
            let ang = ((l6 * l6 + d * d - l5 * l5) / (2.0 * l6 * d)).acos();
            let ang = if e.lever_side == Side::Left {
                ang
            } else {
                -ang
            };
            let r4 = turn([(b[0] - o[0]) / d, (b[1] - o[1]) / d], ang);
            let r3 = turn(r4, e.lever_angle_deg.to_radians());
            (
                [o[0] + l6 * r4[0], o[1] + l6 * r4[1]],
                [o[0] + l7 * r3[0], o[1] + l7 * r3[1]],
            )
        })
        .collect()
}

/// The back rod's pull Fb from the lever's equilibrium: the spring's −Ff
/// u31 at A3, the rod's −Fb u42 at A4 and the pivot's reaction R, forces and
/// moments about the origin balanced; unknowns (Fb, Rx, Ry).
fn rod_force(
    ff: f64,
    u31: [f64; 2],
    u42: [f64; 2],
    a3: [f64; 2],
    a4: [f64; 2],
    o: [f64; 2],
) -> f64 {
    let m = nalgebra::Matrix3::new(
        -u42[0],
        1.0,
        0.0,
        -u42[1],
        0.0,
        1.0,
        -(a4[0] * u42[1] - a4[1] * u42[0]),
        -o[1],
        o[0],
    );
    let rhs = nalgebra::Vector3::new(
        ff * u31[0],
        ff * u31[1],
        ff * (a3[0] * u31[1] - a3[1] * u31[0]),
    );
    m.lu().solve(&rhs).map_or(f64::NAN, |x| x[0])
}

/// The device's forces on the generating motion: `[chest, back]` as
/// external forces, and their magnitudes Ff, Fb. The spring's rest length
/// is its length at the first sample (the generating motion stands still
/// there).
fn true_device(
    p: &Pipeline,
    pts: &[Vec<[f64; 2]>],
    thigh: [&[[f64; 2]]; 2],
) -> ([External; 2], Vec<f64>, Vec<f64>) {
    let e = &p.exo;
    let seg = |name: &str| {
        p.chain
            .segment
            .iter()
            .position(|s| s.name == name)
            .expect("a chain segment")
    };
    let (cs, bs) = (seg(&e.chest_pad.on), seg(&e.back_pad.on));
    let a1 = segment_point(pts, cs, e.chest_pad.along_m, e.chest_pad.normal_m);
    let a2 = segment_point(pts, bs, e.back_pad.along_m, e.back_pad.normal_m);
    let pair = vec![thigh[0].to_vec(), thigh[1].to_vec()];
    let pivot = segment_point(&pair, 0, e.pivot.along_m, e.pivot.normal_m);
    let lever = lever_ends(e, &pivot, &a2);
    let unit = |from: [f64; 2], to: [f64; 2]| {
        let l = (to[0] - from[0]).hypot(to[1] - from[1]);
        ([(to[0] - from[0]) / l, (to[1] - from[1]) / l], l)
    };
    let rest = unit(lever[0].1, a1[0]).1;
    let (mut chest, mut back) = (Vec::new(), Vec::new());
    let (mut f1, mut f2) = (Vec::new(), Vec::new());
    for k in 0..a1.len() {
        let (a4, a3) = lever[k];
        let (u31, len) = unit(a3, a1[k]);
        let (u42, _) = unit(a4, a2[k]);
        let mut ff = e.spring_n_per_m * (rest - len);
        if e.compression_only {
            ff = ff.max(0.0);
        }
        let fb = rod_force(ff, u31, u42, a3, a4, pivot[k]);
        chest.push(ff);
        back.push(fb);
        f1.push([ff * u31[0], ff * u31[1]]);
        f2.push([fb * u42[0], fb * u42[1]]);
    }
    let external = |segment, at, force| External { segment, at, force };
    ([external(cs, a1, f1), external(bs, a2, f2)], chest, back)
}

/// The true dynamics of one trial (see [`TrueDynamics`]).
pub(super) fn true_dynamics(
    sp: &SubjectParams,
    p: &Pipeline,
    geometry: &TrialGeometry<'_>,
    rate: f64,
    load: f64,
    exo: bool,
) -> TrueDynamics {
    let (t0, timing) = (geometry.t0, geometry.timing);
    let fine = 10.0 * rate;
    let nf = (timing.total * fine).round() as usize;
    let frames: Vec<[[f64; 2]; 12]> = (0..nf).map(|f| geometry.at(t0 + f as f64 / fine)).collect();
    let path = |k: usize| -> Vec<[f64; 2]> { frames.iter().map(|g| g[k]).collect() };
    let marker = |name: &str| {
        MARKERS
            .iter()
            .position(|m| *m == name)
            .expect("a generated marker")
    };
    // the chain from the joint centre J, then the pipeline's other points
    let mut pts = vec![path(JOINT)];
    pts.extend(p.chain.points[1..].iter().map(|pt| path(marker(pt))));
    let (ext, chest, back) = if p.exo.enabled() && exo {
        let thigh = [
            path(marker(&p.exo.pivot.on[0])),
            path(marker(&p.exo.pivot.on[1])),
        ];
        let (ext, c, b) = true_device(p, &pts, [&thigh[0], &thigh[1]]);
        (ext.into_iter().collect(), c, b)
    } else {
        (Vec::new(), vec![0.0; nf], vec![0.0; nf])
    };
    let body = NewtonEuler::new(&pts, fine, &p.chain, sp.subject.mass_kg, load);
    let tau = body.torques(&ext);
    let moment: Vec<f64> = (0..nf)
        .map(|k| {
            ext.iter()
                .map(|e| {
                    let r = [e.at[k][0] - pts[0][k][0], e.at[k][1] - pts[0][k][1]];
                    r[0] * e.force[k][1] - r[1] * e.force[k][0]
                })
                .sum::<f64>()
        })
        .collect();
    let reaction = body.reaction(&ext);
    let lumbar = true_lumbar_deg(&frames);
    let (compression, shear, idp) = true_disc(p, &pts, &tau[0], &reaction, &lumbar);
    TrueDynamics {
        fine,
        tau,
        moment,
        chest,
        back,
        compression,
        shear,
        idp,
    }
}

/// The lumbar angle of the generating motion (S1 -> T12 on PSIS -> ASIS,
/// zeroed at the first sample), degrees.
fn true_lumbar_deg(frames: &[[[f64; 2]; 12]]) -> Vec<f64> {
    let incl = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]).atan2(b[1] - a[1]);
    let ang = |g: &[[f64; 2]; 12]| incl(g[2], g[1]) - incl(g[3], g[4]);
    let rest = ang(&frames[0]);
    frames
        .iter()
        .map(|g| (ang(g) - rest).to_degrees())
        .collect()
}

/// Disc compression, shear and pressure from the body's torque at J, the
/// reaction on the chain and the lumbar angle, as `[spine]` defines them.
fn true_disc(
    p: &Pipeline,
    pts: &[Vec<[f64; 2]>],
    tau: &[f64],
    reaction: &[[f64; 2]],
    lumbar_deg: &[f64],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let sc = &p.spine;
    let tilt = sc.disc_angle_deg.to_radians();
    let part = &sc.rhythm_pct;
    let l5s1 = part[part.len() - 1] / part[1..].iter().sum::<f64>();
    let (mut c, mut sh, mut idp) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..tau.len() {
        let (a, b) = (pts[0][k], pts[1][k]);
        let q = (b[1] - a[1]).atan2(b[0] - a[0]) + tilt;
        let (e, n) = ([q.cos(), q.sin()], [-q.sin(), q.cos()]);
        let muscle = if tau[k] >= 0.0 {
            tau[k] / sc.extensor_arm_m
        } else {
            -tau[k] / sc.flexor_arm_m
        };
        let r = reaction[k];
        let comp = muscle + r[0] * e[0] + r[1] * e[1];
        let pr = comp / sc.disc_area_mm2;
        let th = lumbar_deg[k] * l5s1;
        c.push(comp);
        sh.push(r[0] * n[0] + r[1] * n[1]);
        idp.push(crate::dynamics::spine::idp(pr, th));
    }
    (c, sh, idp)
}

/// Second central difference of `x` sampled at `fs` (the ends copy their
/// neighbours).
fn second_difference(x: &[f64], fs: f64) -> Vec<f64> {
    let n = x.len();
    let mut d: Vec<f64> = (0..n)
        .map(|k| {
            if k == 0 || k + 1 == n {
                f64::NAN
            } else {
                (x[k + 1] - 2.0 * x[k] + x[k - 1]) * fs * fs
            }
        })
        .collect();
    if n > 2 {
        d[0] = d[1];
        d[n - 1] = d[n - 2];
    }
    d
}

/// One rigid segment of the generating motion, as Newton–Euler needs it.
struct Body {
    mass: f64,
    inertia: f64,
    /// Centre of mass, per sample.
    com: Vec<[f64; 2]>,
    /// Its acceleration, per sample.
    acc: Vec<[f64; 2]>,
    /// Angular acceleration, per sample.
    alpha: Vec<f64>,
}

/// Second differences of a planar path, per coordinate.
fn accel(xy: &[[f64; 2]], fs: f64) -> Vec<[f64; 2]> {
    let ax = second_difference(&xy.iter().map(|p| p[0]).collect::<Vec<_>>(), fs);
    let ay = second_difference(&xy.iter().map(|p| p[1]).collect::<Vec<_>>(), fs);
    ax.into_iter().zip(ay).map(|(x, y)| [x, y]).collect()
}

/// Segment `s` from path `a` to path `b`: mass, inertia about its COM, COM
/// path and accelerations (the angle unwrapped before it is differenced).
fn body(
    s: &crate::dynamics::SegmentCfg,
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    fs: f64,
    body_kg: f64,
    scale: f64,
) -> Body {
    use crate::dynamics::{Inertia, Mass};
    let len = ((b[0][0] - a[0][0]).powi(2) + (b[0][1] - a[0][1]).powi(2)).sqrt();
    let mass = match s.mass {
        Mass::Fraction(f) => f * body_kg,
        Mass::Kg(kg) => kg * scale,
    };
    let inertia = match s.inertia {
        Inertia::RadiusOfGyration(r) => mass * (r * len).powi(2),
        Inertia::Kgm2(i) => i * scale,
    };
    let f = s.com_fraction;
    let com: Vec<[f64; 2]> = a
        .iter()
        .zip(b)
        .map(|(p, q)| [p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1])])
        .collect();
    let mut angle: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(p, q)| (q[1] - p[1]).atan2(q[0] - p[0]))
        .collect();
    for k in 1..angle.len() {
        let d = angle[k] - angle[k - 1];
        angle[k] -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
    }
    Body {
        mass,
        inertia,
        acc: accel(&com, fs),
        com,
        alpha: second_difference(&angle, fs),
    }
}

/// Planar Newton–Euler on the generating chain, positive counter-clockwise
/// (x anterior, y up: extension). For joint i, τ_i = Σ_{j ≥ i} [I_j α_j +
/// (c_j − P_i) × m_j (a_j − g)] + (P_L − P_i) × m_L (a_L − g) − Σ_k (r_k −
/// P_i) × F_k over the external forces F_k at r_k on segments ≥ i, with c_j
/// at `com_fraction` along segment j, α_j and the accelerations by second
/// differences of the positions (not of the angles), and the load m_L at the
/// tip or at its point of a segment (weight only without `load_inertia`).
/// The reaction of the base on the chain is F_j = Σ_j m_j (a_j − g) + m_L
/// (a_L − g) − Σ_k F_k.
struct NewtonEuler<'a> {
    pts: &'a [Vec<[f64; 2]>],
    bodies: Vec<Body>,
    /// The load's point per sample and its force m_L (a_L − g) there.
    load_at: Vec<[f64; 2]>,
    load_force: Vec<[f64; 2]>,
    /// The segment carrying the load.
    load_segment: usize,
    /// Gravitational acceleration, m/s².
    g: f64,
}

impl<'a> NewtonEuler<'a> {
    fn new(
        pts: &'a [Vec<[f64; 2]>],
        fs: f64,
        chain: &crate::dynamics::ChainCfg,
        body_kg: f64,
        load_kg: f64,
    ) -> Self {
        use crate::dynamics::LoadAt;
        let g = chain.gravity;
        let scale = chain.reference_mass_kg.map_or(1.0, |r| body_kg / r);
        let bodies: Vec<Body> = chain
            .segment
            .iter()
            .enumerate()
            .map(|(j, s)| body(s, &pts[j], &pts[j + 1], fs, body_kg, scale))
            .collect();
        let n = bodies.len();
        let (load_segment, load_at, m) = match &chain.load_at {
            LoadAt::None => (n - 1, pts[n].clone(), 0.0),
            LoadAt::Tip => (n - 1, pts[n].clone(), load_kg),
            LoadAt::Point(pt) => {
                let j = chain.segment_index(&pt.on).expect("a chain segment");
                (j, segment_point(pts, j, pt.along_m, pt.normal_m), load_kg)
            }
        };
        let acc = if chain.load_inertia {
            accel(&load_at, fs)
        } else {
            vec![[0.0, 0.0]; load_at.len()]
        };
        let load_force = acc.iter().map(|a| [m * a[0], m * (a[1] + g)]).collect();
        NewtonEuler {
            pts,
            bodies,
            load_at,
            load_force,
            load_segment,
            g,
        }
    }

    /// τ per joint and sample.
    fn torques(&self, ext: &[External]) -> Vec<Vec<f64>> {
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let g = |b: &Body, k: usize| [b.mass * b.acc[k][0], b.mass * (b.acc[k][1] + self.g)];
        (0..self.bodies.len())
            .map(|i| {
                (0..self.load_at.len())
                    .map(|k| {
                        let p = self.pts[i][k];
                        let r = |c: [f64; 2]| [c[0] - p[0], c[1] - p[1]];
                        let segments: f64 = self.bodies[i..]
                            .iter()
                            .map(|b| b.inertia * b.alpha[k] + cross(r(b.com[k]), g(b, k)))
                            .sum();
                        let load = if self.load_segment >= i {
                            cross(r(self.load_at[k]), self.load_force[k])
                        } else {
                            0.0
                        };
                        let device: f64 = ext
                            .iter()
                            .filter(|e| e.segment >= i)
                            .map(|e| cross(r(e.at[k]), e.force[k]))
                            .sum();
                        segments + load - device
                    })
                    .collect()
            })
            .collect()
    }

    /// F_j per sample.
    fn reaction(&self, ext: &[External]) -> Vec<[f64; 2]> {
        let g = self.g;
        (0..self.load_at.len())
            .map(|k| {
                let mut r = self.load_force[k];
                for b in &self.bodies {
                    r[0] += b.mass * b.acc[k][0];
                    r[1] += b.mass * (b.acc[k][1] + g);
                }
                for e in ext {
                    r[0] -= e.force[k][0];
                    r[1] -= e.force[k][1];
                }
                r
            })
            .collect()
    }
}

/// [`NewtonEuler`]'s torques without device forces (for the tests).
#[cfg(test)]
pub(super) fn newton_euler(
    pts: &[Vec<[f64; 2]>],
    fs: f64,
    chain: &crate::dynamics::ChainCfg,
    body_kg: f64,
    load_kg: f64,
) -> Vec<Vec<f64>> {
    NewtonEuler::new(pts, fs, chain, body_kg, load_kg).torques(&[])
}
