//! Inverse dynamics of an open planar chain by Gordon's method, with the seed's
//! misprints corrected (DESIGN.md §4.3).
//!
//! Conventions:
//! - Segments i = 0..n-1, proximal to distal; segment 0 hangs from the base
//!   (e.g. the pelvis at L5/S1). Absolute angles q_i are measured from the
//!   horizontal, counter-clockwise, with x anterior (the subject faces +x) and y
//!   up; an upright segment has q = π/2 and flexion lowers q.
//! - Segment i: length l_i, mass m_i, central moment of inertia I_i, proximal
//!   joint to COM distance ρ_i along the segment (ρ may exceed l for lumped
//!   masses).
//! - Joint i is the proximal joint of segment i; τ_i is the torque of segment
//!   i-1 (the base for i = 0) on segment i, positive counter-clockwise — with the
//!   subject facing +x that is an extensor torque.
//! - With S_i = Σ_{k>i} m_k, γ_i = l_i S_i + m_i ρ_i, a_ij = l_min(i,j) γ_max(i,j):
//!   M_ii = I_i + m_i ρ_i² + l_i² S_i, M_ij = a_ij cos(q_i − q_j);
//!   velocity terms C_ij = a_ij sin(q_i − q_j) on q̇_j²;
//!   gravity G_i = γ_i (−g_x sin q_i + g_y cos q_i) for the effective gravity
//!   g_eff = (0, −g) − a_base; a force F at the tip: E_i = l_i (F_y cos q_i −
//!   F_x sin q_i); a force F at (along a, normal b) of segment j adds
//!   l_i n_i·F for i < j and (a n_j − b u_j)·F for i = j, with u = (cos q, sin q),
//!   n = (−sin q, cos q).
//! - M q̈ + C q̇² = T + G + E with T_i = τ_i − τ_{i+1}; back-substitution
//!   τ_{n-1} = T_{n-1}, τ_i = T_i + τ_{i+1}.

/// Inertial parameters of one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Mass, kg.
    pub mass: f64,
    /// Central moment of inertia about the sagittal axis, kg m².
    pub inertia: f64,
    /// Length (joint to joint), m.
    pub length: f64,
    /// Proximal joint to COM, m.
    pub com: f64,
}

/// A force applied at a point of a segment, per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PointForce {
    /// Segment index.
    pub segment: usize,
    /// Distance along the segment from its proximal joint, m.
    pub along: f64,
    /// Offset perpendicular to the segment (towards +n), m.
    pub normal: f64,
    /// Force (x, y) per frame, N.
    pub force: Vec<[f64; 2]>,
}

/// The kinematic state and loads per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainMotion {
    /// `q[i][f]`, rad.
    pub q: Vec<Vec<f64>>,
    /// `qd[i][f]`, rad/s.
    pub qd: Vec<Vec<f64>>,
    /// `qdd[i][f]`, rad/s².
    pub qdd: Vec<Vec<f64>>,
    /// Effective gravity per frame, m/s².
    pub g_eff: Vec<[f64; 2]>,
    /// Force at the distal tip per frame, N (zero when none).
    pub tip_force: Vec<[f64; 2]>,
    /// Other point forces.
    pub point_forces: Vec<PointForce>,
}

/// Joint torques and their parts, `[joint][frame]`, N m.
#[derive(Debug, Clone, PartialEq)]
pub struct Torques {
    /// τ = inertial + velocity + gravity + external.
    pub tau: Vec<Vec<f64>>,
    /// From M q̈.
    pub inertial: Vec<Vec<f64>>,
    /// From C q̇².
    pub velocity: Vec<Vec<f64>>,
    /// From −G.
    pub gravity: Vec<Vec<f64>>,
    /// From −E.
    pub external: Vec<Vec<f64>>,
}

/// S_i = Σ_{k>i} m_k and γ_i = l_i S_i + m_i ρ_i.
fn distal_mass_and_gamma(segs: &[Segment]) -> (Vec<f64>, Vec<f64>) {
    let n = segs.len();
    let mut s = vec![0.0; n];
    for i in (0..n.saturating_sub(1)).rev() {
        s[i] = s[i + 1] + segs[i + 1].mass;
    }
    let gamma = (0..n)
        .map(|i| segs[i].length * s[i] + segs[i].mass * segs[i].com)
        .collect();
    (s, gamma)
}

/// The frame-independent terms of the chain's equations of motion.
struct ChainTerms<'a> {
    /// The segments, proximal to distal.
    segs: &'a [Segment],
    /// γ_i = l_i S_i + m_i ρ_i.
    gamma: Vec<f64>,
    /// M_ii.
    diag: Vec<f64>,
}

impl<'a> ChainTerms<'a> {
    /// S_i, γ_i and M_ii of the chain.
    fn new(segs: &'a [Segment]) -> Self {
        let (s, gamma) = distal_mass_and_gamma(segs);
        let diag = (0..segs.len())
            .map(|i| mass_diagonal(&segs[i], s[i]))
            .collect();
        ChainTerms { segs, gamma, diag }
    }

    /// a_ij = l_min(i,j) γ_max(i,j).
    fn a(&self, i: usize, j: usize) -> f64 {
        self.segs[i.min(j)].length * self.gamma[i.max(j)]
    }
}

/// Row i of M q̈ and of C q̇² at frame `f`, for the angles `q` of that frame.
fn inertial_and_velocity(
    c: &ChainTerms,
    m: &ChainMotion,
    q: &[f64],
    i: usize,
    f: usize,
) -> (f64, f64) {
    let mut mi = 0.0;
    let mut ci = 0.0;
    for j in 0..q.len() {
        let qdd = m.qdd[j][f];
        if i == j {
            mi += c.diag[i] * qdd;
        } else {
            let d = q[i] - q[j];
            mi += c.a(i, j) * d.cos() * qdd;
            ci += c.a(i, j) * d.sin() * m.qd[j][f] * m.qd[j][f];
        }
    }
    (mi, ci)
}

/// E_i at frame `f`: the tip force `[fx, fy]` plus the point forces on
/// coordinate i, given cos q and sin q of that frame.
fn external_moment(
    segs: &[Segment],
    m: &ChainMotion,
    [fx, fy]: [f64; 2],
    (cq, sq): (&[f64], &[f64]),
    i: usize,
    f: usize,
) -> f64 {
    let mut e = segs[i].length * (fy * cq[i] - fx * sq[i]);
    for pf in &m.point_forces {
        let [px, py] = pf.force[f];
        if i < pf.segment {
            e += segs[i].length * (-sq[i] * px + cq[i] * py);
        } else if i == pf.segment {
            // a n_i - b u_i
            let dx = -pf.along * sq[i] - pf.normal * cq[i];
            let dy = pf.along * cq[i] - pf.normal * sq[i];
            e += dx * px + dy * py;
        }
    }
    e
}

/// Fills `generalised` with the generalised forces of frame `f`:
/// [M q̈, C q̇², −G, −E].
fn generalised_forces(c: &ChainTerms, m: &ChainMotion, f: usize, generalised: &mut [Vec<f64>; 4]) {
    let n = c.segs.len();
    let q: Vec<f64> = (0..n).map(|i| m.q[i][f]).collect();
    let (cq, sq): (Vec<f64>, Vec<f64>) = q.iter().map(|v| (v.cos(), v.sin())).unzip();
    let [gx, gy] = m.g_eff[f];
    let tip = m.tip_force[f];
    for i in 0..n {
        let (mi, ci) = inertial_and_velocity(c, m, &q, i, f);
        let g = c.gamma[i] * (-gx * sq[i] + gy * cq[i]);
        let e = external_moment(c.segs, m, tip, (&cq, &sq), i, f);
        generalised[0][i] = mi;
        generalised[1][i] = ci;
        generalised[2][i] = -g;
        generalised[3][i] = -e;
    }
}

/// Inverse dynamics over all frames.
pub fn inverse_dynamics(segs: &[Segment], m: &ChainMotion) -> Torques {
    let n = segs.len();
    let frames = m.g_eff.len();
    let c = ChainTerms::new(segs);
    let zeros = || vec![vec![0.0; frames]; n];
    let (mut inertial, mut velocity, mut gravity, mut external) =
        (zeros(), zeros(), zeros(), zeros());
    let mut generalised = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for f in 0..frames {
        generalised_forces(&c, m, f, &mut generalised);
        // back-substitute each part: tau_i = T_i + tau_{i+1}
        for (part, out) in
            generalised
                .iter()
                .zip([&mut inertial, &mut velocity, &mut gravity, &mut external])
        {
            let mut acc = 0.0;
            for i in (0..n).rev() {
                acc += part[i];
                out[i][f] = acc;
            }
        }
    }
    let tau = (0..n)
        .map(|i| {
            (0..frames)
                .map(|f| inertial[i][f] + velocity[i][f] + gravity[i][f] + external[i][f])
                .collect()
        })
        .collect();
    Torques {
        tau,
        inertial,
        velocity,
        gravity,
        external,
    }
}

/// The generalised mass matrix at angles `q` (row-major n×n), for forward
/// simulation and energy checks.
pub fn mass_matrix(segs: &[Segment], q: &[f64]) -> Vec<f64> {
    let n = segs.len();
    let (s, gamma) = distal_mass_and_gamma(segs);
    let mut mm = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            mm[i * n + j] = if i == j {
                mass_diagonal(&segs[i], s[i])
            } else {
                segs[i.min(j)].length * gamma[i.max(j)] * (q[i] - q[j]).cos()
            };
        }
    }
    mm
}

/// M_ii = I_i + m_i ρ_i² + l_i² S_i.
fn mass_diagonal(seg: &Segment, distal_mass: f64) -> f64 {
    seg.inertia + seg.mass * seg.com * seg.com + seg.length * seg.length * distal_mass
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(q: &[f64], g: f64) -> ChainMotion {
        ChainMotion {
            q: q.iter().map(|v| vec![*v]).collect(),
            qd: q.iter().map(|_| vec![0.0]).collect(),
            qdd: q.iter().map(|_| vec![0.0]).collect(),
            g_eff: vec![[0.0, -g]],
            tip_force: vec![[0.0, 0.0]],
            point_forces: vec![],
        }
    }

    #[test]
    fn horizontal_segment_holds_m_g_rho() {
        let seg = Segment {
            mass: 3.0,
            inertia: 0.1,
            length: 0.5,
            com: 0.2,
        };
        let t = inverse_dynamics(&[seg], &still(&[0.0], 9.81));
        assert!((t.tau[0][0] - 3.0 * 9.81 * 0.2).abs() < 1e-12);
        // pointing up: no gravity moment
        let t = inverse_dynamics(&[seg], &still(&[std::f64::consts::FRAC_PI_2], 9.81));
        assert!(t.tau[0][0].abs() < 1e-12);
    }

    #[test]
    fn horizontal_chain_with_tip_load() {
        let segs = [
            Segment {
                mass: 2.0,
                inertia: 0.0,
                length: 0.3,
                com: 0.15,
            },
            Segment {
                mass: 1.0,
                inertia: 0.0,
                length: 0.4,
                com: 0.1,
            },
        ];
        let mut m = still(&[0.0, 0.0], 9.81);
        m.tip_force = vec![[0.0, -50.0]];
        let t = inverse_dynamics(&segs, &m);
        let g = 9.81;
        // distal joint: its own weight at 0.1 plus the load at 0.4
        let tau1 = 1.0 * g * 0.1 + 50.0 * 0.4;
        let tau0 = 2.0 * g * 0.15 + 1.0 * g * (0.3 + 0.1) + 50.0 * 0.7;
        assert!((t.tau[1][0] - tau1).abs() < 1e-12, "{}", t.tau[1][0]);
        assert!((t.tau[0][0] - tau0).abs() < 1e-12, "{}", t.tau[0][0]);
        assert!((t.external[0][0] - 50.0 * 0.7).abs() < 1e-12);
    }
}
