//! Gordon's method checked four ways, each against something written here and
//! not against the code under test (each could catch every seed misprint: the
//! cos(q_i − q_j) coupling, the velocity terms, the sine in E, g in G):
//! (b) power balance, the energy from the centres of mass' velocities; (c) a
//! recursive Newton–Euler written here; (d) a forward simulation whose motion
//! comes from that Newton–Euler alone, inverted by the code under test; (e)
//! the whole marker path on an analytic stoop with an 8 kg hand load, against
//! the Newton–Euler with the load's analytic tip force.

use nalgebra::{DMatrix, DVector};
use spinelab::dynamics::gordon::{ChainMotion, PointForce, Segment, inverse_dynamics};
use spinelab::kinematics;
use spinelab::model::{Markers, Subject};
use spinelab::signal::butterworth::{Band, butter};

use crate::common::{Lcg, root};

/// The seed 002 Table 2 chain with the Table 2 lengths, uniform segments.
fn seed002() -> Vec<Segment> {
    [
        (5.2926, 0.00963, 0.07629),
        (5.0356, 0.00926, 0.07671),
        (9.4636, 0.06754, 0.151125),
        (5.5277, 0.01977, 0.10698),
        (2.4054, 0.00156, 0.04549),
    ]
    .iter()
    .map(|&(mass, inertia, length)| Segment {
        mass,
        inertia,
        length,
        com: length / 2.0,
    })
    .collect()
}

fn unit(q: f64) -> [f64; 2] {
    [q.cos(), q.sin()]
}

fn normal(q: f64) -> [f64; 2] {
    [-q.sin(), q.cos()]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Recursive Newton–Euler, distal to proximal, for one state.
fn newton_euler(
    segs: &[Segment],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    g: [f64; 2],
    tip: [f64; 2],
    pf: &[(usize, f64, f64, [f64; 2])],
) -> Vec<f64> {
    newton_euler_with_reaction(segs, q, qd, qdd, g, tip, pf).0
}

/// Recursive Newton–Euler, distal to proximal, for one state: the joint
/// torques and the force of the base on the first segment.
fn newton_euler_with_reaction(
    segs: &[Segment],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    g: [f64; 2],
    tip: [f64; 2],
    pf: &[(usize, f64, f64, [f64; 2])],
) -> (Vec<f64>, [f64; 2]) {
    let n = segs.len();
    // joint positions and accelerations (base fixed at the origin)
    let mut p = vec![[0.0; 2]; n + 1];
    let mut a = vec![[0.0; 2]; n + 1];
    for i in 0..n {
        let (u, nn) = (unit(q[i]), normal(q[i]));
        let l = segs[i].length;
        p[i + 1] = [p[i][0] + l * u[0], p[i][1] + l * u[1]];
        a[i + 1] = [
            a[i][0] + l * (qdd[i] * nn[0] - qd[i] * qd[i] * u[0]),
            a[i][1] + l * (qdd[i] * nn[1] - qd[i] * qd[i] * u[1]),
        ];
    }
    let mut tau = vec![0.0; n];
    // force of segment i+1 on segment i is -f_next; tip force acts on the last
    let mut f_next = [-tip[0], -tip[1]]; // "force from segment n on n-1" = minus the applied tip force
    let mut tau_next = 0.0;
    for i in (0..n).rev() {
        let (u, nn) = (unit(q[i]), normal(q[i]));
        let s = &segs[i];
        let c = [p[i][0] + s.com * u[0], p[i][1] + s.com * u[1]];
        let ac = [
            a[i][0] + s.com * (qdd[i] * nn[0] - qd[i] * qd[i] * u[0]),
            a[i][1] + s.com * (qdd[i] * nn[1] - qd[i] * qd[i] * u[1]),
        ];
        // external point forces on this segment
        let mut fe = [0.0; 2];
        let mut me = 0.0;
        for &(seg, along, off, f) in pf {
            if seg == i {
                let r = [
                    p[i][0] + along * u[0] + off * nn[0],
                    p[i][1] + along * u[1] + off * nn[1],
                ];
                fe[0] += f[0];
                fe[1] += f[1];
                me += cross([r[0] - c[0], r[1] - c[1]], f);
            }
        }
        // F_i - F_{i+1} + m g + fe = m a_c
        let f_i = [
            s.mass * ac[0] - s.mass * g[0] - fe[0] + f_next[0],
            s.mass * ac[1] - s.mass * g[1] - fe[1] + f_next[1],
        ];
        // tau_i - tau_{i+1} + (p_i - c) x F_i - (p_{i+1} - c) x F_{i+1} + me = I qdd
        let r_prox = [p[i][0] - c[0], p[i][1] - c[1]];
        let r_dist = [p[i + 1][0] - c[0], p[i + 1][1] - c[1]];
        tau[i] = s.inertia * qdd[i] + tau_next - cross(r_prox, f_i) + cross(r_dist, f_next) - me;
        f_next = f_i;
        tau_next = tau[i];
    }
    (tau, f_next)
}

fn one_frame(
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    g: [f64; 2],
    tip: [f64; 2],
    pf: &[(usize, f64, f64, [f64; 2])],
) -> ChainMotion {
    ChainMotion {
        q: q.iter().map(|v| vec![*v]).collect(),
        qd: qd.iter().map(|v| vec![*v]).collect(),
        qdd: qdd.iter().map(|v| vec![*v]).collect(),
        g_eff: vec![g],
        tip_force: vec![tip],
        point_forces: pf
            .iter()
            .map(|&(segment, along, normal, f)| PointForce {
                segment,
                along,
                normal,
                force: vec![f],
            })
            .collect(),
    }
}

/// A random chain state: n segments, joint angles, rates and accelerations,
/// gravity, a tip force and `pads` point forces; masses up to `mass`,
/// inertias up to `inertia`, pad offsets within ±`normal` m and forces
/// within ±`force` N per axis.
struct RandomState {
    segs: Vec<Segment>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    g: [f64; 2],
    tip: [f64; 2],
    pf: Vec<(usize, f64, f64, [f64; 2])>,
}

fn random_state(
    rng: &mut Lcg,
    n: usize,
    (mass, inertia): (f64, f64),
    pads: usize,
    (normal, force): (f64, f64),
) -> RandomState {
    let segs: Vec<Segment> = (0..n)
        .map(|_| {
            let length = rng.range(0.03, 0.5);
            Segment {
                mass: rng.range(0.1, mass),
                inertia: rng.range(0.0, inertia),
                length,
                com: rng.range(-0.2, 1.8) * length,
            }
        })
        .collect();
    let q = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
    let qd = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
    let qdd = (0..n).map(|_| rng.range(-50.0, 50.0)).collect();
    let g = [rng.range(-3.0, 3.0), rng.range(-12.0, -7.0)];
    let tip = [rng.range(-100.0, 100.0), rng.range(-100.0, 100.0)];
    let pf = (0..pads)
        .map(|_| {
            (
                ((rng.unit() * n as f64) as usize).min(n - 1),
                rng.range(0.0, 0.4),
                rng.range(-normal, normal),
                [rng.range(-force, force), rng.range(-force, force)],
            )
        })
        .collect();
    RandomState {
        segs,
        q,
        qd,
        qdd,
        g,
        tip,
        pf,
    }
}

#[test]
fn c_newton_euler_agrees_on_random_states() {
    let mut rng = Lcg(7);
    let mut worst: f64 = 0.0;
    for trial in 0..200 {
        let n = 1 + trial % 12;
        let RandomState {
            segs,
            q,
            qd,
            qdd,
            g,
            tip,
            pf,
        } = random_state(&mut rng, n, (10.0, 0.2), 2, (0.1, 80.0));
        let got = inverse_dynamics(&segs, &one_frame(&q, &qd, &qdd, g, tip, &pf));
        let want = newton_euler(&segs, &q, &qd, &qdd, g, tip, &pf);
        for i in 0..n {
            let d = (got.tau[i][0] - want[i]).abs();
            worst = worst.max(d);
            assert!(
                d < 1e-9,
                "n={n} joint {i}: Gordon {} vs Newton-Euler {}",
                got.tau[i][0],
                want[i]
            );
            let parts =
                got.inertial[i][0] + got.velocity[i][0] + got.gravity[i][0] + got.external[i][0];
            assert!((parts - got.tau[i][0]).abs() < 1e-9);
        }
    }
    println!(
        "(c) Newton-Euler: largest |difference| {worst:e} N m over 200 random states, n = 1..12"
    );
}

/// (f) The joint reaction of the disc loads (`dynamics::spine`) is the force
/// of the base on the first segment of the recursive Newton–Euler above,
/// with the tip force and point forces of random states.
#[test]
fn f_joint_reaction_agrees_with_newton_euler_on_random_states() {
    let mut rng = Lcg(11);
    let mut worst: f64 = 0.0;
    for trial in 0..200 {
        let n = 1 + trial % 6;
        let RandomState {
            segs,
            q,
            qd,
            qdd,
            g,
            tip,
            pf,
        } = random_state(&mut rng, n, (30.0, 0.5), 3, (0.2, 200.0));
        let got = spinelab::dynamics::spine::joint_reaction(
            &segs,
            &one_frame(&q, &qd, &qdd, g, tip, &pf),
        )[0];
        let (_, want) = newton_euler_with_reaction(&segs, &q, &qd, &qdd, g, tip, &pf);
        for k in 0..2 {
            let d = (got[k] - want[k]).abs();
            worst = worst.max(d);
            assert!(d < 1e-9, "n={n}: reaction {got:?} vs Newton-Euler {want:?}");
        }
    }
    println!("(f) joint reaction: largest |difference| {worst:e} N over 200 random states");
}

/// Energy of the chain from its centres of mass, not from the mass matrix
/// under test: kinetic Σ ½ m |v_c|² + ½ I q̇² (v_c from the joint velocities
/// and the segment's own rotation) plus potential in gravity (0, -g).
fn energy(segs: &[Segment], q: &[f64], qd: &[f64], g: f64) -> f64 {
    let n = segs.len();
    let mut ke = 0.0;
    let mut v_joint = [0.0; 2];
    for i in 0..n {
        let nn = normal(q[i]);
        let s = &segs[i];
        let v = [
            v_joint[0] + s.com * qd[i] * nn[0],
            v_joint[1] + s.com * qd[i] * nn[1],
        ];
        ke += 0.5 * s.mass * (v[0] * v[0] + v[1] * v[1]) + 0.5 * s.inertia * qd[i] * qd[i];
        v_joint = [
            v_joint[0] + s.length * qd[i] * nn[0],
            v_joint[1] + s.length * qd[i] * nn[1],
        ];
    }
    let mut pe = 0.0;
    let mut y = 0.0;
    for i in 0..n {
        pe += segs[i].mass * g * (y + segs[i].com * q[i].sin());
        y += segs[i].length * q[i].sin();
    }
    ke + pe
}

#[test]
fn b_power_balance_on_a_smooth_motion() {
    let segs = seed002();
    let n = segs.len();
    let g = 9.81;
    let qf = |i: usize, t: f64| 1.2 + 0.1 * i as f64 - 0.4 * (1.3 * t + 0.2 * i as f64).sin();
    let qdf = |i: usize, t: f64| -0.4 * 1.3 * (1.3 * t + 0.2 * i as f64).cos();
    let qddf = |i: usize, t: f64| 0.4 * 1.69 * (1.3 * t + 0.2 * i as f64).sin();
    let tip_f = |t: f64| [10.0 * t.cos(), -80.0 + 5.0 * t];
    let mut worst: f64 = 0.0;
    for k in 0..50 {
        let t = 0.1 + k as f64 * 0.07;
        let at = |t: f64| -> (Vec<f64>, Vec<f64>) {
            (
                (0..n).map(|i| qf(i, t)).collect(),
                (0..n).map(|i| qdf(i, t)).collect(),
            )
        };
        let (q, qd) = at(t);
        let qdd: Vec<f64> = (0..n).map(|i| qddf(i, t)).collect();
        let tau = inverse_dynamics(&segs, &one_frame(&q, &qd, &qdd, [0.0, -g], tip_f(t), &[])).tau;
        // joint power: sum tau_i (qd_i - qd_{i-1})
        let p_joint: f64 = (0..n)
            .map(|i| tau[i][0] * (qd[i] - if i == 0 { 0.0 } else { qd[i - 1] }))
            .sum();
        // dE/dt by a 5-point stencil
        let h = 1e-3;
        let e = |t: f64| {
            let (q, qd) = at(t);
            energy(&segs, &q, &qd, g)
        };
        let de = (-e(t + 2.0 * h) + 8.0 * e(t + h) - 8.0 * e(t - h) + e(t - 2.0 * h)) / (12.0 * h);
        // external power of the tip force: F . v_tip
        let mut v = [0.0; 2];
        for i in 0..n {
            let nn = normal(q[i]);
            v[0] += segs[i].length * qd[i] * nn[0];
            v[1] += segs[i].length * qd[i] * nn[1];
        }
        let f = tip_f(t);
        let p_ext = f[0] * v[0] + f[1] * v[1];
        let rel = (p_joint - (de - p_ext)).abs() / de.abs().max(p_joint.abs()).max(1.0);
        worst = worst.max(rel);
        assert!(
            rel < 1e-8,
            "t={t}: joint power {p_joint}, dE/dt - P_ext {}",
            de - p_ext
        );
    }
    println!("(b) power balance: largest relative residual {worst:e}");
}

#[test]
fn d_forward_simulation_is_inverted() {
    let segs = seed002();
    let n = segs.len();
    let g = [0.0, -9.81];
    // known joint torques: a slowly varying extensor pattern
    let tau_of = |t: f64| -> Vec<f64> {
        (0..n)
            .map(|i| (40.0 - 7.0 * i as f64) * (1.0 + 0.3 * (2.0 * t + i as f64).sin()))
            .collect()
    };
    let accel = |q: &[f64], qd: &[f64], t: f64| -> Vec<f64> {
        // the motion comes from this file's Newton–Euler alone (not from the
        // code under test): joint torques are affine in q̈, tau = bias + B q̈,
        // the bias at q̈ = 0 and column j of B the torques of a unit q̈_j
        // without gravity or velocity
        let zero = vec![0.0; n];
        let bias = newton_euler(&segs, q, qd, &zero, g, [0.0, 0.0], &[]);
        let mut b = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let col = newton_euler(&segs, q, &zero, &e, [0.0, 0.0], [0.0, 0.0], &[]);
            for i in 0..n {
                b[(i, j)] = col[i];
            }
        }
        let rhs: Vec<f64> = tau_of(t).iter().zip(&bias).map(|(t, b)| t - b).collect();
        let sol = b
            .lu()
            .solve(&DVector::from_vec(rhs))
            .expect("the chain's inertia is invertible");
        sol.iter().copied().collect()
    };
    let mut q: Vec<f64> = (0..n).map(|i| 1.3 + 0.05 * i as f64).collect();
    let mut qd = vec![0.0; n];
    let dt = 1e-3;
    let mut worst: f64 = 0.0;
    for step in 0..1500 {
        let t = step as f64 * dt;
        if step % 50 == 0 {
            let qdd = accel(&q, &qd, t);
            let got = inverse_dynamics(&segs, &one_frame(&q, &qd, &qdd, g, [0.0, 0.0], &[])).tau;
            for (i, want) in tau_of(t).iter().enumerate() {
                let d = (got[i][0] - want).abs();
                worst = worst.max(d);
                // round-off of the LU solve for q̈ (the chain's joint-space
                // inertia is far from diagonal): 1e-9 of the torque
                assert!(
                    d < 1e-9 * want.abs().max(1.0),
                    "t={t} joint {i}: {} vs {want}",
                    got[i][0]
                );
            }
        }
        // RK4 on (q, qd)
        let f = |q: &[f64], qd: &[f64], t: f64| (qd.to_vec(), accel(q, qd, t));
        let add = |a: &[f64], b: &[f64], h: f64| {
            a.iter().zip(b).map(|(x, y)| x + h * y).collect::<Vec<_>>()
        };
        let (k1q, k1v) = f(&q, &qd, t);
        let (k2q, k2v) = f(
            &add(&q, &k1q, dt / 2.0),
            &add(&qd, &k1v, dt / 2.0),
            t + dt / 2.0,
        );
        let (k3q, k3v) = f(
            &add(&q, &k2q, dt / 2.0),
            &add(&qd, &k2v, dt / 2.0),
            t + dt / 2.0,
        );
        let (k4q, k4v) = f(&add(&q, &k3q, dt), &add(&qd, &k3v, dt), t + dt);
        for i in 0..n {
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }
    println!("(d) forward simulation: torques recovered within {worst:e} N m");
}

/// A smooth step 0 -> 1 over [0, 1] (9th degree: continuous up to the 4th
/// derivative, so the filtered motion has no kinks to smear) and its first two
/// derivatives.
fn smooth_step(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let c = [126.0, -420.0, 540.0, -315.0, 70.0]; // u^5 .. u^9
    let (mut p, mut v, mut a) = (0.0, 0.0, 0.0);
    for (k, ck) in c.iter().enumerate() {
        let e = (k + 5) as i32;
        p += ck * u.powi(e);
        v += ck * e as f64 * u.powi(e - 1);
        a += ck * (e * (e - 1)) as f64 * u.powi(e - 2);
    }
    (p, v, a)
}

/// A stoop: standing 1 s, flexion 2 s, extension 2 s, standing 1 s. Returns the
/// angle offset from upright (rad, flexion positive) and its derivatives.
fn stoop(t: f64, amp: f64) -> (f64, f64, f64) {
    if (1.0..3.0).contains(&t) {
        let (p, v, a) = smooth_step((t - 1.0) / 2.0);
        (amp * p, amp * v / 2.0, amp * a / 4.0)
    } else if (3.0..5.0).contains(&t) {
        let (p, v, a) = smooth_step((t - 3.0) / 2.0);
        (amp * (1.0 - p), -amp * v / 2.0, -amp * a / 4.0)
    } else {
        (0.0, 0.0, 0.0)
    }
}

/// A band-limited stoop for the accuracy test: a Gaussian bump of width 0.6 s
/// peaking at 3 s (from 5 % to the peak in 1.4 s), standing before and after.
fn smooth_stoop(t: f64, amp: f64) -> (f64, f64, f64) {
    let sig = 0.6;
    let d = t - 3.0;
    let s = amp * (-d * d / (2.0 * sig * sig)).exp();
    (
        s,
        -s * d / (sig * sig),
        s * (d * d / sig.powi(4) - 1.0 / (sig * sig)),
    )
}

/// Markers of the seed 002 chain moving through `profile`, in a lab frame with
/// Z up and the subject facing `heading`; the pelvis slides back as the trunk
/// flexes. Returns the markers and the analytic state.
#[allow(clippy::type_complexity)]
fn chain_markers(
    profile: impl Fn(f64) -> (f64, f64, f64),
    frames: usize,
    rate: f64,
) -> (Markers, ChainMotion) {
    let segs = seed002();
    let n = segs.len();
    let heading: f64 = 0.7;
    let share = [0.30, 0.25, 0.20, 0.15, 0.10]; // of the trunk flexion, cumulative from L5
    let amp_ref = 80f64.to_radians();
    let names: Vec<String> = ["L5", "L3", "L1", "MAI", "T2", "C7", "PSIS", "ASIS"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut positions = vec![Vec::with_capacity(frames); names.len()];
    let mut q = vec![Vec::new(); n];
    let mut qd = vec![Vec::new(); n];
    let mut qdd = vec![Vec::new(); n];
    let mut g_eff = Vec::new();
    let lab = |x: f64, y: f64| [x * heading.cos() + 1.0, x * heading.sin() - 0.5, y + 0.95];
    for f in 0..frames {
        let t = f as f64 / rate;
        let (s, sd, sdd) = profile(t);
        let (bx, bxdd) = (-0.05 * s / amp_ref, -0.05 * sdd / amp_ref);
        let _ = sd;
        g_eff.push([-bxdd, -9.81]);
        let mut point = [bx, 0.0];
        positions[0].push(lab(point[0], point[1]));
        let mut cum = 0.0;
        for i in 0..n {
            cum += share[i];
            let a = std::f64::consts::FRAC_PI_2 - cum * s;
            q[i].push(a);
            qd[i].push(-cum * sd);
            qdd[i].push(-cum * sdd);
            point = [
                point[0] + segs[i].length * a.cos(),
                point[1] + segs[i].length * a.sin(),
            ];
            positions[i + 1].push(lab(point[0], point[1]));
        }
        positions[6].push(lab(bx - 0.06, 0.02));
        positions[7].push(lab(bx + 0.14, 0.0));
    }
    let markers = Markers {
        descriptions: Vec::new(),
        events: Vec::new(),
        rate_hz: rate,
        first_frame: 1,
        start_s: 0.0,
        names,
        positions,
    };
    let motion = ChainMotion {
        q,
        qd,
        qdd,
        g_eff,
        tip_force: vec![[0.0, 0.0]; frames],
        point_forces: vec![],
    };
    (markers, motion)
}

#[test]
fn note_inertial_and_velocity_parts_of_an_80_degree_stoop_in_2_s() {
    let amp = 80f64.to_radians();
    let (_, truth) = chain_markers(|t| stoop(t, amp), 1200, 200.0);
    let tau = inverse_dynamics(&seed002(), &truth);
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (g, i, v) = (
        max_abs(&tau.gravity[0]),
        max_abs(&tau.inertial[0]),
        max_abs(&tau.velocity[0]),
    );
    println!(
        "80 deg stoop in 2 s, L5, max |part|: gravity {g:.3} N m, inertial {i:.3} N m ({:.1} %), velocity {v:.4} N m ({:.2} %)",
        100.0 * i / g,
        100.0 * v / g
    );
    // the quasi-static model of the seed misses these parts; they are small but not nil
    assert!(i > 0.0 && i < 0.2 * g && v < 0.05 * g);
}

#[test]
fn e_marker_path_recovers_the_l5_torque() {
    let p = spinelab::run::read_pipeline(&root().join("pipelines/gordon-spine.toml")).unwrap();
    let segs = seed002();
    let rate = 200.0;
    let frames = 1200;
    let amp = 80f64.to_radians();
    let (markers, truth_motion) = chain_markers(|t| smooth_stoop(t, amp), frames, rate);
    let lowpass = butter(
        p.markers.lowpass_order,
        Band::Lowpass(p.markers.lowpass_hz),
        rate,
    )
    .unwrap();
    let kin = kinematics::process(&markers, p.kinematics(), &lowpass).unwrap();
    let subject = Subject {
        id: "S".into(),
        mass_kg: 72.5,
        height_m: 1.75,
    };
    // an 8 kg hand load at the tip (weight and inertial force): the truth is
    // this file's Newton–Euler on the analytic state with the load's force
    // m (g_eff − a_tip) at the tip, a_tip from the analytic q, q̇, q̈
    let load = 8.0;
    assert!(p.chain.load_inertia);
    let paths = spinelab::dynamics::chain_paths(&p.chain, &kin.planar).unwrap();
    let chain =
        spinelab::dynamics::build_chain(&p.chain, &subject, &paths, kin.standing_frames, load)
            .unwrap();
    for (got, want) in chain.segments.iter().zip(&segs) {
        assert!(
            (got.length - want.length).abs() < 1e-6,
            "length {} vs {}",
            got.length,
            want.length
        );
        assert!((got.mass - want.mass).abs() < 1e-12);
    }
    let motion = spinelab::dynamics::motion(&p.chain, &chain, &paths);
    let got = spinelab::dynamics::torques(&chain, &motion);
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    let n = segs.len();
    for f in 0..frames {
        let at = |v: &[Vec<f64>]| v.iter().map(|x| x[f]).collect::<Vec<f64>>();
        let (q, qd, qdd) = (
            at(&truth_motion.q),
            at(&truth_motion.qd),
            at(&truth_motion.qdd),
        );
        let mut a_tip = [0.0; 2];
        for i in 0..n {
            let (u, nn) = (unit(q[i]), normal(q[i]));
            let l = segs[i].length;
            a_tip[0] += l * (qdd[i] * nn[0] - qd[i] * qd[i] * u[0]);
            a_tip[1] += l * (qdd[i] * nn[1] - qd[i] * qd[i] * u[1]);
        }
        let g = truth_motion.g_eff[f];
        let tip = [load * (g[0] - a_tip[0]), load * (g[1] - a_tip[1])];
        let want = newton_euler(&segs, &q, &qd, &qdd, g, tip, &[])[0];
        worst = worst.max((got.tau[0][f] - want).abs());
        peak = peak.max(want.abs());
    }
    println!(
        "(e) marker path, 8 kg at the tip: L5 torque within {worst:e} N m of the analytic truth (peak {peak:.2} N m)"
    );
    assert!(worst < 5e-3, "L5 torque off by {worst} N m");
}

/// With the device, τ at the base is the torque without it minus the device's
/// moment about the joint, frame by frame, on a real trial of the fixture
/// study: M_exo from the pad forces' cross products, the torques from
/// Gordon's E terms of the same forces.
#[test]
fn g_the_device_moment_is_the_torque_it_takes() {
    use spinelab::ingest::vicon_csv::{ViconOptions, read_from};
    let p = spinelab::pipeline::Pipeline::default();
    let path = root().join("fixtures/study-small/S01/exo_8kg_1.csv");
    let text = std::fs::read(&path).unwrap();
    let v = read_from(text.as_slice(), &path, &ViconOptions::default()).unwrap();
    let markers = v.markers(&path).unwrap().expect("trajectories");
    let lowpass = butter(
        p.markers.lowpass_order,
        Band::Lowpass(p.markers.lowpass_hz),
        markers.rate_hz,
    )
    .unwrap();
    let kin = kinematics::process(&markers, p.kinematics(), &lowpass).unwrap();
    let subject = Subject {
        id: "S01".into(),
        mass_kg: 69.5,
        height_m: 1.8,
    };
    let trial = |exo: bool| spinelab::dynamics::DynTrial {
        subject: &subject,
        planar: &kin.planar,
        standing: kin.standing_frames,
        load_kg: 8.0,
        exo,
        lumbar_deg: kin.angle("lumbar").map(|a| a.values.as_slice()),
    };
    let with = spinelab::dynamics::analyse(p.dynamics(), trial(true)).unwrap();
    let without = spinelab::dynamics::analyse(p.dynamics(), trial(false)).unwrap();
    let m = &with.device.as_ref().unwrap().moment_nm;
    let peak = m.iter().fold(0.0f64, |a, v| a.max(*v));
    assert!(peak > 5.0, "the device acts: {peak} N m");
    let mut worst: f64 = 0.0;
    for f in 0..m.len() {
        let d = without.torques.tau[0][f] - with.torques.tau[0][f] - m[f];
        worst = worst.max(d.abs());
    }
    println!(
        "(g) tau(no device) - tau(device) - M_exo: largest {worst:e} N m (peak M_exo {peak:.2} N m)"
    );
    assert!(worst < 1e-9, "{worst}");
}
