//! Points fixed on the chain's segments: positions and accelerations from the
//! segment angles.
//!
//! Conventions (as [`super::gordon`]): x anterior, y up; segment s runs from
//! its joint point P_s along u_s = (cos q_s, sin q_s) with the rigid length
//! l_s, so P_{s+1} = P_s + l_s u_s; w_s = u_s rotated +90° = (−sin q_s,
//! cos q_s) (posterior for an upright segment). A point (a, b) of segment j
//! sits at P_j + a u_j + b w_j; relative to the base P_0 its acceleration is
//! Σ_{k<j} l_k (q̈_k w_k − q̇_k² u_k) + a (q̈_j w_j − q̇_j² u_j) −
//! b (q̈_j u_j + q̇_j² w_j).

use super::gordon::{ChainMotion, Segment};

/// The 2-D cross product a_x b_y − a_y b_x (positive counter-clockwise:
/// extension for a subject facing +x).
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// a − b.
pub fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// |a|.
pub fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// a / |a| (zero for a zero vector).
pub fn unit(a: [f64; 2]) -> [f64; 2] {
    let n = norm(a);
    if n > 0.0 {
        [a[0] / n, a[1] / n]
    } else {
        [0.0, 0.0]
    }
}

/// u rotated +90°: (−u_y, u_x).
pub fn perp(u: [f64; 2]) -> [f64; 2] {
    [-u[1], u[0]]
}

/// `origin` + `along` u + `normal` w, with w = [`perp`]\(u).
pub fn offset(origin: [f64; 2], u: [f64; 2], along: f64, normal: f64) -> [f64; 2] {
    let w = perp(u);
    [
        origin[0] + along * u[0] + normal * w[0],
        origin[1] + along * u[1] + normal * w[1],
    ]
}

/// u_s at frame `f`.
pub fn axis(m: &ChainMotion, s: usize, f: usize) -> [f64; 2] {
    let (sin, cos) = m.q[s][f].sin_cos();
    [cos, sin]
}

/// The chain's joint points P_0 … P_n at frame `f`, from the base point.
pub fn joint_points(segs: &[Segment], m: &ChainMotion, base: [f64; 2], f: usize) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(segs.len() + 1);
    let mut p = base;
    out.push(p);
    for (s, seg) in segs.iter().enumerate() {
        p = offset(p, axis(m, s, f), seg.length, 0.0);
        out.push(p);
    }
    out
}

/// The point (`along`, `normal`) of segment `j` at frame `f`, given the base.
pub fn point(
    segs: &[Segment],
    m: &ChainMotion,
    base: [f64; 2],
    (j, along, normal): (usize, f64, f64),
    f: usize,
) -> [f64; 2] {
    let p = joint_points(&segs[..j], m, base, f);
    offset(p[j], axis(m, j, f), along, normal)
}

/// The acceleration of the point (`along`, `normal`) of segment `j` relative
/// to the base, at frame `f`.
pub fn point_acceleration(
    segs: &[Segment],
    m: &ChainMotion,
    (j, along, normal): (usize, f64, f64),
    f: usize,
) -> [f64; 2] {
    // d²/dt² of a u + b w for a unit u at angle q: a (q̈ w − q̇² u) − b (q̈ u + q̇² w)
    let term = |s: usize, a: f64, b: f64| {
        let u = axis(m, s, f);
        let w = perp(u);
        let (qd, qdd) = (m.qd[s][f], m.qdd[s][f]);
        [
            a * (qdd * w[0] - qd * qd * u[0]) - b * (qdd * u[0] + qd * qd * w[0]),
            a * (qdd * w[1] - qd * qd * u[1]) - b * (qdd * u[1] + qd * qd * w[1]),
        ]
    };
    let mut acc = term(j, along, normal);
    for (k, seg) in segs.iter().enumerate().take(j) {
        let t = term(k, seg.length, 0.0);
        acc = [acc[0] + t[0], acc[1] + t[1]];
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motion(q: &[f64], qd: &[f64], qdd: &[f64]) -> ChainMotion {
        ChainMotion {
            q: q.iter().map(|v| vec![*v]).collect(),
            qd: qd.iter().map(|v| vec![*v]).collect(),
            qdd: qdd.iter().map(|v| vec![*v]).collect(),
            g_eff: vec![[0.0, -9.81]],
            tip_force: vec![[0.0, 0.0]],
            point_forces: vec![],
        }
    }

    fn seg(length: f64) -> Segment {
        Segment {
            mass: 1.0,
            inertia: 0.0,
            length,
            com: length / 2.0,
        }
    }

    #[test]
    fn an_upright_segment_has_w_posterior() {
        let m = motion(&[std::f64::consts::FRAC_PI_2], &[0.0], &[0.0]);
        let p = point(&[seg(0.3)], &m, [1.0, 2.0], (0, 0.1, 0.05), 0);
        assert!(
            (p[0] - 0.95).abs() < 1e-15 && (p[1] - 2.1).abs() < 1e-15,
            "{p:?}"
        );
    }

    #[test]
    fn acceleration_matches_second_differences_of_the_position() {
        // a two-segment chain moving smoothly; the analytic acceleration of a
        // point against a central second difference of its position
        let segs = [seg(0.4), seg(0.3)];
        let q = |t: f64| [1.2 + 0.3 * (2.0 * t).sin(), 1.5 - 0.2 * (3.0 * t).cos()];
        let (qd, qdd) = (
            |t: f64| [0.6 * (2.0 * t).cos(), 0.6 * (3.0 * t).sin()],
            |t: f64| [-1.2 * (2.0 * t).sin(), 1.8 * (3.0 * t).cos()],
        );
        let (t, h) = (0.37, 1e-4);
        let at = |t: f64| {
            let m = motion(&q(t), &[0.0; 2], &[0.0; 2]);
            point(&segs, &m, [0.0, 0.0], (1, 0.2, -0.07), 0)
        };
        let (a, b, c) = (at(t - h), at(t), at(t + h));
        let fd = [
            (a[0] - 2.0 * b[0] + c[0]) / (h * h),
            (a[1] - 2.0 * b[1] + c[1]) / (h * h),
        ];
        let m = motion(&q(t), &qd(t), &qdd(t));
        let acc = point_acceleration(&segs, &m, (1, 0.2, -0.07), 0);
        for k in 0..2 {
            assert!((acc[k] - fd[k]).abs() < 1e-5, "{acc:?} vs {fd:?}");
        }
    }
}
