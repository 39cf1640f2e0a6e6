//! Kinematics on a known planar motion: analytic angles rotated into a Z-up lab
//! frame with an arbitrary heading; gaps cut into it; cycles at known times.
//! Tolerances: angles 0.05° (noise-free input, 6 Hz filter on a ~0.4 Hz
//! motion); gap filling 0.5 mm; cycle times one frame.

use spinelab::kinematics::{self, gaps};
use spinelab::model::Markers;
use spinelab::pipeline::Pipeline;
use spinelab::signal::butterworth::{Band, butter};

const RATE: f64 = 200.0;

/// Analytic segment inclinations (rad, flexion positive) at time t: pelvis tilt,
/// lumbar flexion, knee flexion.
fn motion(t: f64) -> (f64, f64, f64) {
    let g = (-(t - 3.0).powi(2) / (2.0 * 0.6f64.powi(2))).exp();
    (
        50f64.to_radians() * g,
        35f64.to_radians() * g,
        8f64.to_radians() * g,
    )
}

/// Planar marker positions for (pelvis, lumbar, knee) and the true angles
/// (trunk, lumbar, hip, knee, ankle) in degrees before zeroing; the foot
/// (ANKLE -> TOE) stays on the floor, so the ankle angle is the shank's tilt.
fn planar(pelvis: f64, lumbar: f64, knee: f64) -> (Vec<(&'static str, [f64; 2])>, [f64; 5]) {
    let dir = |incl: f64, l: f64| [l * incl.sin(), l * incl.cos()];
    let add = |a: [f64; 2], b: [f64; 2]| [a[0] + b[0], a[1] + b[1]];
    let ankle = [0.0, 0.07];
    let knee_p = add(ankle, dir(knee / 2.0, 0.43));
    let hip = add(knee_p, dir(-knee / 2.0, 0.43));
    let rot = |th: f64, p: [f64; 2]| {
        [
            p[0] * th.cos() + p[1] * th.sin(),
            -p[0] * th.sin() + p[1] * th.cos(),
        ]
    };
    let asis = add(hip, rot(pelvis, [0.05, 0.08]));
    let psis = add(hip, rot(pelvis, [-0.15, 0.10]));
    let s1 = add(hip, rot(pelvis, [-0.14, 0.08]));
    let t12 = add(s1, dir(pelvis + lumbar, 0.19));
    let t7 = add(t12, dir(pelvis + lumbar, 0.13));
    let pts = vec![
        ("T7", t7),
        ("T12", t12),
        ("S1", s1),
        ("PSIS", psis),
        ("ASIS", asis),
        ("HIP", hip),
        ("KNEE", knee_p),
        ("ANKLE", ankle),
        ("TOE", [0.2, 0.02]),
    ];
    let deg = |v: f64| v.to_degrees();
    (
        pts,
        [
            deg(pelvis + lumbar),
            deg(lumbar),
            deg(pelvis + knee / 2.0),
            deg(knee),
            deg(knee / 2.0),
        ],
    )
}

/// Lab markers: heading ψ, lateral offsets for the legs, Z up; and the true
/// zeroed angles per frame.
fn lab(frames: usize, heading: f64) -> (Markers, Vec<[f64; 5]>) {
    let (c, s) = (heading.cos(), heading.sin());
    let mut names = Vec::new();
    let mut positions: Vec<Vec<[f64; 3]>> = Vec::new();
    let mut truth = Vec::new();
    let (_, zero) = planar(motion(0.0).0, motion(0.0).1, motion(0.0).2);
    for f in 0..frames {
        let t = f as f64 / RATE;
        let (p, l, k) = motion(t);
        let (pts, ang) = planar(p, l, k);
        if f == 0 {
            names = pts.iter().map(|(n, _)| n.to_string()).collect();
            positions = vec![Vec::with_capacity(frames); pts.len()];
        }
        for (i, (name, xy)) in pts.iter().enumerate() {
            let lat = if ["HIP", "KNEE", "ANKLE", "TOE"].contains(name) {
                0.1
            } else {
                0.0
            };
            positions[i].push([xy[0] * c - lat * s + 2.0, xy[0] * s + lat * c - 1.0, xy[1]]);
        }
        truth.push([
            ang[0] - zero[0],
            ang[1] - zero[1],
            ang[2] - zero[2],
            ang[3] - zero[3],
            ang[4] - zero[4],
        ]);
    }
    (
        Markers {
            descriptions: Vec::new(),
            events: Vec::new(),
            rate_hz: RATE,
            first_frame: 1,
            start_s: 0.0,
            names,
            positions,
        },
        truth,
    )
}

fn pipeline() -> Pipeline {
    let mut p = Pipeline::default();
    p.chain.points.clear();
    p.chain.joints.clear();
    p.chain.segment.clear();
    p
}

#[test]
fn angles_of_a_known_motion_in_a_turned_lab_frame() {
    let p = pipeline();
    let lowpass = butter(
        p.markers.lowpass_order,
        Band::Lowpass(p.markers.lowpass_hz),
        RATE,
    )
    .unwrap();
    for heading in [0.0, 0.7, 2.5, -2.0] {
        let (m, truth) = lab(1200, heading);
        let k = kinematics::process(&m, p.kinematics(), &lowpass).unwrap();
        let mut worst: f64 = 0.0;
        for (j, name) in ["trunk", "lumbar", "hip", "knee", "ankle"]
            .iter()
            .enumerate()
        {
            let a = k.angle(name).unwrap();
            for (f, t) in truth.iter().enumerate() {
                worst = worst.max((a.values[f] - t[j]).abs());
            }
        }
        println!("heading {heading}: largest angle error {worst:.2e} deg");
        assert!(worst < 0.05, "heading {heading}: {worst} deg");
    }
}

#[test]
fn gaps_are_filled_within_half_a_millimetre_and_reported() {
    let p = pipeline();
    let (mut m, _) = lab(1200, 0.7);
    let truth = m.clone();
    let cuts = [
        (0usize, 300usize, 20usize),
        (1, 550, 12),
        (4, 610, 7),
        (6, 700, 20),
    ];
    for &(k, start, len) in &cuts {
        for f in start..start + len {
            m.positions[k][f] = [f64::NAN; 3];
        }
    }
    let mut worst: f64 = 0.0;
    let mut filled_m = m.clone();
    for &(k, start, len) in &cuts {
        let r = gaps::fill_marker(&mut filled_m, k, p.markers.max_gap_frames);
        assert_eq!(r.filled, len);
        assert!(r.unfilled.is_empty());
        for f in start..start + len {
            for a in 0..3 {
                worst = worst.max((filled_m.positions[k][f][a] - truth.positions[k][f][a]).abs());
            }
        }
    }
    println!("gap filling: largest error {:.3} mm", worst * 1000.0);
    assert!(worst < 0.5e-3, "{worst} m");
    // through the whole stage: the QC counts per marker
    let lowpass = butter(2, Band::Lowpass(6.0), RATE).unwrap();
    let k = kinematics::process(&m, p.kinematics(), &lowpass).unwrap();
    let count = |name: &str| {
        k.filled
            .iter()
            .find(|(n, _)| n == name)
            .map(|x| x.1)
            .unwrap()
    };
    assert_eq!(count("T7"), 20);
    assert_eq!(count("T12"), 12);
    assert_eq!(count("ASIS"), 7);
    assert_eq!(count("KNEE"), 20);
    // one frame more than the limit fails the trial with marker, frames and times
    let mut long = truth.clone();
    for f in 400..421 {
        long.positions[1][f] = [f64::NAN; 3];
    }
    let e = kinematics::process(&long, p.kinematics(), &lowpass).unwrap_err();
    assert_eq!(
        e.to_string(),
        "marker `T12`: gap of 21 frames, frames 401-421 (2.000-2.100 s) (longest fillable: 20 frames, markers.max_gap_frames)"
    );
    // two markers with such gaps: both named (issue 38 case 13)
    let mut two = long.clone();
    for f in 500..530 {
        two.positions[6][f] = [f64::NAN; 3];
    }
    let e = kinematics::process(&two, p.kinematics(), &lowpass)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("marker `T12`: gap of 21 frames")
            && e.contains("marker `KNEE`: gap of 30 frames"),
        "{e}"
    );
    // every marker missing from the file is named, not only the first
    let mut gone = truth.clone();
    for name in gone.names.iter_mut() {
        if name == "T12" || name == "KNEE" {
            name.push_str("_renamed");
        }
    }
    let e = kinematics::process(&gone, p.kinematics(), &lowpass)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("marker `T12` (file label `T12`)")
            && e.contains("marker `KNEE` (file label `KNEE`)")
            && e.contains("are not in the file"),
        "{e}"
    );
    // a gap at the start of the trial
    let mut edge = truth.clone();
    for f in 0..3 {
        edge.positions[2][f] = [f64::NAN; 3];
    }
    let e = kinematics::process(&edge, p.kinematics(), &lowpass).unwrap_err();
    assert!(
        e.to_string()
            .contains("marker `S1`: gap of 3 frames at the start of the trial"),
        "{e}"
    );
    // flag mode: the trial goes on without the angles that need the marker
    let mut flag = p.clone();
    flag.markers.on_long_gap = spinelab::kinematics::LongGap::Flag;
    let mut knee_gap = truth.clone();
    for f in 400..460 {
        knee_gap.positions[6][f] = [f64::NAN; 3];
    }
    let k = kinematics::process(&knee_gap, flag.kinematics(), &lowpass).unwrap();
    assert_eq!(k.excluded_angles, vec!["ankle", "hip", "knee"]);
    assert_eq!(k.flags.len(), 1);
}

#[test]
fn cycles_are_found_at_the_known_times() {
    let p = pipeline();
    let lowpass = butter(2, Band::Lowpass(6.0), RATE).unwrap();
    let (m, truth) = lab(1200, 0.3);
    let k = kinematics::process(&m, p.kinematics(), &lowpass).unwrap();
    assert_eq!(k.cycles.len(), 1);
    let c = k.cycles[0];
    // the analytic trunk angle: crossings of 5 deg and the maximum at t = 3 s
    let trunk: Vec<f64> = truth.iter().map(|t| t[0]).collect();
    let on = trunk.iter().position(|v| *v > 5.0).unwrap() as f64 / RATE;
    let end = trunk.iter().rposition(|v| *v > 5.0).unwrap() as f64 / RATE;
    println!(
        "cycle: onset {:.4} s (truth {on:.4}), max {:.4} s (truth 3.0), end {:.4} s (truth {end:.4})",
        c.t_onset, c.t_max, c.t_end
    );
    assert!((c.t_onset - on).abs() <= 1.0 / RATE);
    assert!((c.t_max - 3.0).abs() <= 1.0 / RATE);
    assert!((c.t_end - end).abs() <= 1.0 / RATE);
}

#[test]
fn a_static_trial_gives_the_zero() {
    // a trial whose "standing" start is already 4 deg flexed in the lumbar spine (below the 5 deg cycle onset):
    // zeroed on its own first 0.5 s the offset disappears, zeroed on a static
    // upright trial it stays
    let p = pipeline();
    let lowpass = butter(2, Band::Lowpass(6.0), RATE).unwrap();
    let still = |pelvis: f64, lumbar: f64, frames: usize| -> Markers {
        let (pts, _) = planar(pelvis, lumbar, 0.0);
        Markers {
            descriptions: Vec::new(),
            events: Vec::new(),
            rate_hz: RATE,
            first_frame: 1,
            start_s: 0.0,
            names: pts.iter().map(|(n, _)| n.to_string()).collect(),
            positions: pts
                .iter()
                .map(|(_, xy)| vec![[xy[0], 0.0, xy[1]]; frames])
                .collect(),
        }
    };
    let upright =
        kinematics::static_reference(&still(0.0, 0.0, 400), p.kinematics(), &lowpass).unwrap();
    let (mut m, truth) = lab(1200, 0.0);
    // bend the lumbar spine 4 deg more in every frame
    let extra = 4f64.to_radians();
    for f in 0..1200 {
        let (pe, l, k) = motion(f as f64 / RATE);
        let (pts, _) = planar(pe, l + extra, k);
        for (i, (_, xy)) in pts.iter().enumerate() {
            let lat = if i >= 5 { 0.1 } else { 0.0 };
            m.positions[i][f] = [xy[0], lat, xy[1]];
        }
    }
    let own = kinematics::process(&m, p.kinematics(), &lowpass).unwrap();
    let with_static =
        kinematics::process_with(&m, p.kinematics(), &lowpass, Some(&upright)).unwrap();
    let lumbar =
        |k: &spinelab::kinematics::KinematicsOut| k.angle("lumbar").unwrap().values.clone();
    let (a, b) = (lumbar(&own), lumbar(&with_static));
    for f in [0usize, 600, 1199] {
        assert!(
            (a[f] - truth[f][1]).abs() < 0.05,
            "own zero: {} vs {}",
            a[f],
            truth[f][1]
        );
        assert!(
            (b[f] - (truth[f][1] + 4.0)).abs() < 0.05,
            "static zero: {} vs {}",
            b[f],
            truth[f][1] + 4.0
        );
    }
}

#[test]
fn a_thigh_across_the_180_deg_cut_between_static_and_task_trial() {
    // static: knee 1.15 deg flexed, the thigh (HIP -> KNEE, pointing down)
    // just on the +180 side of atan2; task: it starts 1.15 deg the other way,
    // on the -180 side. Hip and knee relative to the static trial must be the
    // true differences, not 360 deg off.
    let p = pipeline();
    let lowpass = butter(2, Band::Lowpass(6.0), RATE).unwrap();
    let k0 = 0.02;
    let markers = |frames: usize, at: &dyn Fn(usize) -> (f64, f64, f64)| -> Markers {
        let mut names = Vec::new();
        let mut positions: Vec<Vec<[f64; 3]>> = Vec::new();
        for f in 0..frames {
            let (pe, l, k) = at(f);
            let (pts, _) = planar(pe, l, k);
            if f == 0 {
                names = pts.iter().map(|(n, _)| n.to_string()).collect();
                positions = vec![Vec::with_capacity(frames); pts.len()];
            }
            for (i, (_, xy)) in pts.iter().enumerate() {
                let lat = if i >= 5 { 0.1 } else { 0.0 };
                positions[i].push([xy[0], lat, xy[1]]);
            }
        }
        Markers {
            descriptions: Vec::new(),
            events: Vec::new(),
            rate_hz: RATE,
            first_frame: 1,
            start_s: 0.0,
            names,
            positions,
        }
    };
    let upright =
        kinematics::static_reference(&markers(400, &|_| (0.0, 0.0, k0)), p.kinematics(), &lowpass)
            .unwrap();
    let task_at = |f: usize| {
        let (pe, l, k) = motion(f as f64 / RATE);
        (pe, l, k - k0)
    };
    let m = markers(1200, &task_at);
    let k = kinematics::process_with(&m, p.kinematics(), &lowpass, Some(&upright)).unwrap();
    let (_, still) = planar(0.0, 0.0, k0);
    for f in [0usize, 600, 1199] {
        let (pe, l, kk) = task_at(f);
        let (_, truth) = planar(pe, l, kk);
        for (name, j) in [("hip", 2), ("knee", 3)] {
            let got = k.angle(name).unwrap().values[f];
            let want = truth[j] - still[j];
            assert!(
                (got - want).abs() < 0.05,
                "{name} at frame {f}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn events_at_the_angle_cycle_give_the_same_cycle() {
    // the known motion's angle cycle, then the same trial with a Start and an
    // End event at its crossings and `[cycles] source = "events"`: the same
    // onset, end, maximum and its time (the same frames between them)
    let mut p = pipeline();
    let lowpass = butter(2, Band::Lowpass(6.0), RATE).unwrap();
    let (mut m, _) = lab(1200, 0.7);
    let by_angle = kinematics::process(&m, p.kinematics(), &lowpass)
        .unwrap()
        .cycles;
    assert_eq!(by_angle.len(), 1);
    let c = by_angle[0];
    let ev = |label: &str, time_s: f64| spinelab::model::Event {
        context: "General".into(),
        label: label.into(),
        time_s,
    };
    m.events = vec![ev("Start", c.t_onset), ev("End", c.t_end)];
    p.cycles.source = spinelab::kinematics::config::CycleSource::Events;
    p.cycles.start_event = "General Start".into();
    p.cycles.end_event = "End".into();
    let by_events = kinematics::process(&m, p.kinematics(), &lowpass)
        .unwrap()
        .cycles;
    assert_eq!(by_events, by_angle);
    // events that mark nothing: no cycle (the trial is kept and flagged),
    // and the reason lists the events the trial has
    m.events = vec![ev("End", 0.5), ev("Foot Off", 1.0)];
    let k = kinematics::process(&m, p.kinematics(), &lowpass).unwrap();
    assert!(k.cycles.is_empty());
    let e = k.no_cycle.unwrap();
    assert!(
        e.contains("no cycle from event `General Start` to event `End`"),
        "{e}"
    );
    assert!(
        e.ends_with("the file's events: General End, General Foot Off"),
        "{e}"
    );
}
