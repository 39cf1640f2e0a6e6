//! The device and the disc loads on poses computed by hand.

use super::exo::{ExoCfg, ExoModel, MarkerPoint, Side, SpringRest};
use super::*;
use crate::kinematics::plane::Planar;
use crate::model::Subject;

/// A still, upright two-segment chain S1 (0, 0) – T12 (0, 0.2) – T7 (0, 0.35)
/// with a thigh HIP (0.05, −0.1) – KNEE (0.05, −0.5), `frames` frames.
fn upright(frames: usize) -> Planar {
    let at = |x: f64, y: f64| vec![[x, y]; frames];
    Planar {
        rate_hz: 100.0,
        start_s: 0.0,
        names: ["S1", "T12", "T7", "HIP", "KNEE"]
            .map(String::from)
            .to_vec(),
        points: vec![
            at(0.0, 0.0),
            at(0.0, 0.2),
            at(0.0, 0.35),
            at(0.05, -0.1),
            at(0.05, -0.5),
        ],
    }
}

/// The lever drawn by hand: pivot A5 = (0.05, −0.1), back arm to A4 =
/// (−0.05, −0.1), spring arm to A3 = (0.15, −0.1) (θ0 = 180°), rod A4–A2 up to
/// the back pad A2 = (−0.05, 0.1), spring A3–A1 up to the chest pad A1 =
/// (0.15, 0.3): 0.4 m long against a 0.5 m rest length.
fn lever() -> ExoCfg {
    ExoCfg {
        model: ExoModel::TractionLever,
        spring_n_per_m: 1000.0,
        spring_rest: SpringRest::Length(0.5),
        compression_only: true,
        lever_arm_back_m: 0.1,
        lever_arm_spring_m: 0.1,
        lever_angle_deg: 180.0,
        rod_m: 0.2,
        lever_side: Side::Left,
        pivot: MarkerPoint {
            on: ["HIP".into(), "KNEE".into()],
            along_m: 0.0,
            normal_m: 0.0,
        },
        // upright: u = (0, 1), w = (−1, 0)
        back_pad: SegmentPoint {
            on: "lumbar".into(),
            along_m: 0.1,
            normal_m: 0.05,
        },
        chest_pad: SegmentPoint {
            on: "thorax_hat".into(),
            along_m: 0.1,
            normal_m: -0.15,
        },
    }
}

fn chain() -> ChainCfg {
    ChainCfg {
        base_offset: Offset::default(),
        load_at: LoadAt::Tip,
        ..ChainCfg::default()
    }
}

fn subject() -> Subject {
    Subject {
        id: "S".into(),
        mass_kg: 70.0,
        height_m: 1.75,
    }
}

fn run(exo: &ExoCfg, worn: bool, load_kg: f64) -> Dynamics {
    let planar = upright(20);
    let (c, s) = (chain(), SpineCfg::default());
    let cfg = DynCfg {
        chain: &c,
        exo,
        spine: &s,
    };
    let t = DynTrial {
        subject: &subject(),
        planar: &planar,
        standing: 10,
        load_kg,
        exo: worn,
        lumbar_deg: Some(&[0.0; 20]),
    };
    analyse(cfg, t).unwrap()
}

#[test]
fn the_lever_drawn_by_hand() {
    let d = run(&lever(), true, 0.0);
    let e = d.device.as_ref().unwrap();
    // spring 0.1 m short: Ff = 100 N straight up; equal lever arms: Fb = 100 N
    assert!((e.chest_n[5] - 100.0).abs() < 1e-9, "{}", e.chest_n[5]);
    assert!((e.back_n[5] - 100.0).abs() < 1e-9, "{}", e.back_n[5]);
    // about the base: 0.15 m × 100 N forward, −0.05 m × 100 N behind
    assert!((e.moment_nm[5] - 10.0).abs() < 1e-9, "{}", e.moment_nm[5]);
    let [f1, f2] = &e.forces;
    assert!(f1.force[5][0].abs() < 1e-12 && (f1.force[5][1] - 100.0).abs() < 1e-9);
    assert!(f2.force[5][0].abs() < 1e-12 && (f2.force[5][1] - 100.0).abs() < 1e-9);
    // upright and still, every COM above the base: the body's own torque is
    // the device's moment, taken by the flexors
    assert!(
        (d.torques.tau[0][5] + 10.0).abs() < 1e-9,
        "{}",
        d.torques.tau[0][5]
    );
    // compression: the weight above L5/S1 (0.536 of 70 kg), less the 200 N
    // the pads lift, plus the flexor's 10 N m / 0.08 m
    let weight = (0.139 + 0.397) * 70.0 * 9.81;
    let want = weight - 200.0 + 10.0 / 0.08;
    let c = d.spine.compression_n[5];
    assert!((c - want).abs() < 1e-9, "{c} vs {want}");
    assert!(d.spine.shear_n[5].abs() < 1e-9);
}

#[test]
fn upright_and_still_the_disc_carries_the_weight_above_it() {
    let d = run(&ExoCfg::default(), false, 0.0);
    assert!(d.device.is_none());
    let weight = (0.139 + 0.397) * 70.0 * 9.81;
    assert!((d.spine.compression_n[3] - weight).abs() < 1e-9);
    assert!(d.torques.tau[0][3].abs() < 1e-9);
    // P = C / 1800 mm², θ = 0: seed 003's regression by hand
    let p = weight / 1800.0;
    let idp = -1.556e-2 + 1.255 * p + 3.988e-2 * p * p;
    assert!((d.spine.idp_mpa[3] - idp).abs() < 1e-12);
    // an 8 kg load held at T7, straight above: its weight too
    let d = run(&ExoCfg::default(), false, 8.0);
    assert!((d.spine.compression_n[3] - weight - 8.0 * 9.81).abs() < 1e-9);
}

#[test]
fn without_the_device_worn_it_exerts_nothing() {
    let d = run(&lever(), false, 0.0);
    let e = d.device.as_ref().unwrap();
    assert!(
        e.chest_n
            .iter()
            .chain(&e.back_n)
            .chain(&e.moment_nm)
            .all(|v| *v == 0.0)
    );
    assert!(d.torques.tau[0][5].abs() < 1e-9);
}

#[test]
fn a_stretched_spring_pulls_only_without_compression_only() {
    let mut e = lever();
    e.spring_rest = SpringRest::Length(0.3);
    let d = run(&e, true, 0.0);
    assert_eq!(d.device.as_ref().unwrap().chest_n[5], 0.0);
    e.compression_only = false;
    let d = run(&e, true, 0.0);
    assert!((d.device.as_ref().unwrap().chest_n[5] + 100.0).abs() < 1e-9);
}

#[test]
fn the_standing_rest_length_leaves_standing_free_of_force() {
    let mut e = lever();
    e.spring_rest = SpringRest::Standing;
    let d = run(&e, true, 0.0);
    assert!(d.device.unwrap().chest_n.iter().all(|v| v.abs() < 1e-9));
}

#[test]
fn a_rod_too_short_fails_with_the_time() {
    let mut e = lever();
    e.rod_m = 0.05; // |A5 A2| = 0.224 m > 0.1 + 0.05
    let planar = upright(20);
    let (c, s) = (chain(), SpineCfg::default());
    let t = DynTrial {
        subject: &subject(),
        planar: &planar,
        standing: 10,
        load_kg: 0.0,
        exo: true,
        lumbar_deg: None,
    };
    let cfg = DynCfg {
        chain: &c,
        exo: &e,
        spine: &s,
    };
    let err = analyse(cfg, t).unwrap_err();
    assert_eq!(err, DynError::Unreachable(0.0));
    assert!(err.to_string().contains("t = 0.000 s"), "{err}");
}

#[test]
fn the_base_offset_moves_the_joint_and_the_lever_arms() {
    // leaning 30° forward: the base moved 6 cm ventral (along −w) lies under
    // the chain, so the chain's first segment is longer and its angle changes
    let lean = 30f64.to_radians();
    let u = [lean.sin(), lean.cos()];
    let planar = Planar {
        rate_hz: 100.0,
        start_s: 0.0,
        names: ["S1", "T12", "T7"].map(String::from).to_vec(),
        points: vec![
            vec![[0.0, 0.0]; 5],
            vec![[0.2 * u[0], 0.2 * u[1]]; 5],
            vec![[0.35 * u[0], 0.35 * u[1]]; 5],
        ],
    };
    let mut c = chain();
    c.base_offset = Offset {
        along_m: 0.0,
        normal_m: -0.06,
    };
    let paths = chain_paths(&c, &planar).unwrap();
    // w = (−u_y, u_x): −0.06 w = 0.06 (u_y, −u_x), ventral and down
    let b = paths.points[0][0];
    assert!((b[0] - 0.06 * u[1]).abs() < 1e-15 && (b[1] + 0.06 * u[0]).abs() < 1e-15);
    let ch = build_chain(&c, &subject(), &paths, 5, 0.0).unwrap();
    assert!((ch.segments[0].length - 0.2f64.hypot(0.06)).abs() < 1e-12);
}
