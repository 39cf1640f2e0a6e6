//! Kinematics: markers -> gap fill -> low-pass -> sagittal plane -> angles ->
//! cycles.
//!
//! Conventions:
//! - Lab frame as in the file (Vicon: Z up); the sagittal plane is spanned by the
//!   pipeline's up axis and the anterior direction of the pelvis ([`plane`]).
//! - Angles are degrees in outputs, positive in flexion, zeroed on the mean of
//!   the standing phase at the start of the trial (`plane.standing_s`), or on
//!   the session's static trial when it has one; an angle relative to a
//!   static trial is wrapped into (−180°, 180°] (the two trials may sit on
//!   different branches of atan2 for a segment pointing down, as the thigh).
//! - Filtering is the zero-phase Butterworth of [`crate::signal`], the same code
//!   as for EMG (default 6 Hz, 2nd order per pass).
//! - Marker names are resolved once: pipeline names map to file labels through
//!   `markers.labels`; virtual markers are midpoints of resolved markers.

pub mod angles;
pub mod config;
pub mod cycles;
pub mod gaps;
pub mod plane;
pub mod rhythm;

use std::collections::BTreeSet;

pub use config::{
    AngleDef, Anterior, Axis, CyclesCfg, KinCfg, LongGap, MarkersCfg, PlaneCfg, QcCfg,
};

use crate::model::Markers;
use crate::signal::butterworth::Sos;
use crate::signal::filtfilt::{FilterError, Padding, sosfiltfilt_many};
use cycles::Cycle;
use gaps::GapRun;
use plane::{Planar, SagittalFrame};

/// Why the kinematics of a trial failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinError {
    /// A marker the pipeline needs is not in the file.
    #[error(
        "marker `{marker}` (file label `{label}`), needed by {needed_by}, is not in the file (markers: {available})"
    )]
    MissingMarker {
        /// Pipeline name.
        marker: String,
        /// Label looked up.
        label: String,
        /// What needs it.
        needed_by: String,
        /// What the file has.
        available: String,
    },
    /// Several markers the pipeline needs are not in the file: each named.
    #[error("{} are not in the file (markers: {available})", missing.join("; "))]
    MissingMarkers {
        /// `marker `X` (file label `Y`), needed by Z`, per marker.
        missing: Vec<String>,
        /// What the file has.
        available: String,
    },
    /// Gaps that cannot be filled: the first of every marker that has one.
    #[error(
        "{} (longest fillable: {max} frames, markers.max_gap_frames)",
        gaps.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
    )]
    Gap {
        /// The gaps, one per marker.
        gaps: Vec<GapRun>,
        /// The pipeline's limit.
        max: usize,
    },
    /// The marker trajectories cannot be filtered.
    #[error("marker `{marker}`: {source}")]
    Filter {
        /// Marker.
        marker: String,
        /// Why.
        source: FilterError,
    },
    /// The sagittal plane is not defined.
    #[error("cannot define the sagittal plane: {0}")]
    Plane(String),
    /// No complete cycle (the trial is kept, flagged, in no per-cycle
    /// table: [`KinematicsOut::no_cycle`] holds this text).
    #[error("no complete flexion-extension cycle: angle `{angle}` {}", no_cycle_cause(*onset_deg, *max_deg, *longest_s, *min_duration_s))]
    NoCycle {
        /// The cycle angle.
        angle: String,
        /// Threshold.
        onset_deg: f64,
        /// The angle's maximum.
        max_deg: f64,
        /// The longest excursion above the threshold that returned, s (0
        /// without one).
        longest_s: f64,
        /// `cycles.min_duration_s`.
        min_duration_s: f64,
    },
    /// `[cycles] source = "events"` and the file's events mark no cycle.
    #[error(
        "no cycle from event `{start}` to event `{end}` (of at least the minimum duration); the file's events: {have}"
    )]
    NoEventCycle {
        /// The start event named.
        start: String,
        /// The end event named.
        end: String,
        /// The distinct events of the file (`none` without any).
        have: String,
    },
    /// The cycle angle is unusable (its markers have unfillable gaps).
    #[error(
        "the cycle angle `{angle}` cannot be computed: markers with gaps longer than `markers.max_gap_frames`: {markers}"
    )]
    CycleAngleExcluded {
        /// The cycle angle.
        angle: String,
        /// Every marker of the trial with such a gap.
        markers: String,
    },
}

/// A named curve sampled at the marker rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Name (`lumbar`).
    pub name: String,
    /// Values (degrees for angles).
    pub values: Vec<f64>,
}

/// The kinematics of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicsOut {
    /// Filtered planar trajectories (pipeline names, virtual markers included).
    pub planar: Planar,
    /// The sagittal frame used.
    pub frame: SagittalFrame,
    /// Angles in degrees (flexion positive, zeroed on standing), pipeline order.
    pub angles: Vec<Curve>,
    /// Cycles of the cycle angle.
    pub cycles: Vec<Cycle>,
    /// Why there is none, when `cycles` is empty (the trial is kept and
    /// flagged: its whole-trial rows stay, it is in no per-cycle table).
    pub no_cycle: Option<String>,
    /// Point-frames filled per marker.
    pub filled: Vec<(String, usize)>,
    /// Markers with unfillable gaps (flag mode) and why.
    pub flags: Vec<String>,
    /// Angles left out because a marker had an unfillable gap.
    pub excluded_angles: Vec<String>,
    /// Markers left out for that reason.
    pub bad_markers: Vec<String>,
    /// Frames in the standing phase.
    pub standing_frames: usize,
}

impl KinematicsOut {
    /// An angle by name.
    pub fn angle(&self, name: &str) -> Option<&Curve> {
        self.angles.iter().find(|c| c.name == name)
    }
}

/// Every marker name the pipeline uses, with what needs it.
fn needed(p: KinCfg<'_>) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let mut add = |m: &str, by: String| {
        if !out.iter().any(|(n, _)| n == m) {
            out.push((m.to_string(), by));
        }
    };
    for (name, a) in p.angles {
        for m in a.segment.iter().chain(a.relative_to.iter().flatten()) {
            add(m, format!("angle `{name}`"));
        }
    }
    if p.plane.anterior == Anterior::Auto {
        for m in &p.plane.pelvis {
            add(m, "the sagittal plane (plane.pelvis)".into());
        }
    }
    for m in p.chain_points {
        add(m, "the chain (chain.points)".into());
    }
    for m in p.device_points {
        add(m, "the exoskeleton's pivot (exo.pivot.on)".into());
    }
    out
}

/// The trial's markers after name resolution, gap filling, virtual markers and
/// the low-pass, with the gap bookkeeping.
struct Prepared {
    sub: Markers,
    filled: Vec<(String, usize)>,
    flags: Vec<String>,
    bad: BTreeSet<String>,
}

/// Resolve, gap-fill, complete (virtual markers) and low-pass the markers a pipeline needs.
fn prepare(markers: &Markers, p: KinCfg<'_>, lowpass: &Sos) -> Result<Prepared, KinError> {
    let needed = needed(p);
    let base_needed_by = base_markers(&needed, p);
    let mut pr = Prepared {
        sub: resolve_markers(markers, p, &base_needed_by)?,
        filled: Vec::new(),
        flags: Vec::new(),
        bad: BTreeSet::new(),
    };
    pr.fill_gaps(p)?;
    pr.add_virtual_markers(&needed, p);
    pr.lowpass(lowpass)?;
    Ok(pr)
}

/// The base markers needed (virtual ones replaced by their parts), in order of
/// first need, with what needs them.
fn base_markers(needed: &[(String, String)], p: KinCfg<'_>) -> Vec<(String, String)> {
    let mut base: BTreeSet<String> = BTreeSet::new();
    let mut base_needed_by: Vec<(String, String)> = Vec::new();
    for (m, by) in needed {
        match p.markers.virtual_markers.get(m) {
            Some(parts) => {
                for part in parts {
                    if base.insert(part.clone()) {
                        base_needed_by
                            .push((part.clone(), format!("virtual marker `{m}` for {by}")));
                    }
                }
            }
            None => {
                if base.insert(m.clone()) {
                    base_needed_by.push((m.clone(), by.clone()));
                }
            }
        }
    }
    base_needed_by
}

/// The base markers looked up by file label, under their pipeline names; the
/// first missing one is an error.
fn resolve_markers(
    markers: &Markers,
    p: KinCfg<'_>,
    base_needed_by: &[(String, String)],
) -> Result<Markers, KinError> {
    let mut sub = Markers {
        descriptions: Vec::new(),
        events: Vec::new(),
        rate_hz: markers.rate_hz,
        first_frame: markers.first_frame,
        start_s: markers.start_s,
        names: Vec::new(),
        positions: Vec::new(),
    };
    let mut missing: Vec<(String, String, String)> = Vec::new();
    for (m, by) in base_needed_by {
        let label = p.markers.labels.get(m).map_or(m.as_str(), String::as_str);
        let Some(i) = markers.index(label) else {
            missing.push((m.clone(), label.to_string(), by.clone()));
            continue;
        };
        sub.names.push(m.clone());
        sub.positions.push(markers.positions[i].clone());
    }
    if missing.is_empty() {
        return Ok(sub);
    }
    // every missing marker named at once
    let mut avail: Vec<&str> = markers.names.iter().map(String::as_str).take(30).collect();
    if markers.names.len() > 30 {
        avail.push("...");
    }
    let available = avail.join(", ");
    if let [(marker, label, needed_by)] = &missing[..] {
        return Err(KinError::MissingMarker {
            marker: marker.clone(),
            label: label.clone(),
            needed_by: needed_by.clone(),
            available,
        });
    }
    Err(KinError::MissingMarkers {
        missing: missing
            .iter()
            .map(|(m, l, by)| format!("marker `{m}` (file label `{l}`), needed by {by}"))
            .collect(),
        available,
    })
}

/// Midpoints of the markers `idx`, frame by frame.
fn midpoints(sub: &Markers, idx: &[usize]) -> Vec<[f64; 3]> {
    let n = sub.frames();
    let k = idx.len() as f64;
    (0..n)
        .map(|f| {
            let mut s = [0.0; 3];
            for &i in idx {
                for a in 0..3 {
                    s[a] += sub.positions[i][f][a];
                }
            }
            s.map(|v| v / k)
        })
        .collect()
}

impl Prepared {
    /// Fill the gaps of every marker; an unfillable gap fails or flags the marker.
    fn fill_gaps(&mut self, p: KinCfg<'_>) -> Result<(), KinError> {
        let sub = &mut self.sub;
        let mut failing = Vec::new();
        for m in 0..sub.names.len() {
            let r = gaps::fill_marker(sub, m, p.markers.max_gap_frames);
            self.filled.push((sub.names[m].clone(), r.filled));
            if let Some(first) = r.unfilled.first() {
                match p.markers.on_long_gap {
                    // every failing marker is named, not only the first
                    LongGap::Fail => failing.push(first.clone()),
                    LongGap::Flag => {
                        for g in &r.unfilled {
                            self.flags.push(g.to_string());
                        }
                        self.bad.insert(sub.names[m].clone());
                    }
                }
            }
        }
        if !failing.is_empty() {
            return Err(KinError::Gap {
                gaps: failing,
                max: p.markers.max_gap_frames,
            });
        }
        Ok(())
    }

    /// Add the needed virtual markers (midpoints); bad when a part is bad.
    fn add_virtual_markers(&mut self, needed: &[(String, String)], p: KinCfg<'_>) {
        for (name, parts) in &p.markers.virtual_markers {
            if !needed.iter().any(|(n, _)| n == name) {
                continue;
            }
            let idx: Vec<usize> = parts
                .iter()
                .map(|q| self.sub.index(q).expect("parts were resolved"))
                .collect();
            if parts.iter().any(|q| self.bad.contains(q)) {
                self.bad.insert(name.clone());
            }
            let mid = midpoints(&self.sub, &idx);
            self.sub.names.push(name.clone());
            self.sub.positions.push(mid);
        }
    }

    /// Low-pass the usable (not bad) markers in place.
    fn lowpass(&mut self, lowpass: &Sos) -> Result<(), KinError> {
        let sub = &mut self.sub;
        let good: Vec<usize> = (0..sub.names.len())
            .filter(|&m| !self.bad.contains(&sub.names[m]))
            .collect();
        let mut chans: Vec<Vec<f64>> = Vec::with_capacity(3 * good.len());
        for &m in &good {
            for a in 0..3 {
                chans.push(sub.positions[m].iter().map(|p| p[a]).collect());
            }
        }
        sosfiltfilt_many(lowpass, &mut chans, Padding::default()).map_err(|(c, source)| {
            KinError::Filter {
                marker: sub.names[good[c / 3]].clone(),
                source,
            }
        })?;
        for (k, &m) in good.iter().enumerate() {
            for (f, pos) in sub.positions[m].iter_mut().enumerate() {
                for a in 0..3 {
                    pos[a] = chans[3 * k + a][f];
                }
            }
        }
        Ok(())
    }
}

/// The standing reference from a static trial: the sagittal frame and each
/// angle's mean over the whole trial (degrees), used instead of the first
/// `standing_s` of every trial.
#[derive(Debug, Clone, PartialEq)]
pub struct StandingRef {
    /// The sagittal frame of the static trial.
    pub frame: SagittalFrame,
    /// Angle name -> its value standing, degrees.
    pub offsets: Vec<(String, f64)>,
}

/// The standing reference of a static trial.
pub fn static_reference(
    markers: &Markers,
    p: KinCfg<'_>,
    lowpass: &Sos,
) -> Result<StandingRef, KinError> {
    let pr = prepare(markers, p, lowpass)?;
    let all = pr.sub.frames().max(1);
    let frame = sagittal_frame(&pr.sub, &pr.bad, p, all)?;
    let planar = plane::project(&pr.sub, &frame);
    let mut offsets = Vec::new();
    for (name, def) in p.angles {
        if let Some(a) = raw_angle(&planar, def, &pr.bad) {
            offsets.push((name.clone(), a.iter().sum::<f64>() / a.len().max(1) as f64));
        }
    }
    Ok(StandingRef { frame, offsets })
}

/// The sagittal frame: the pipeline's up axis and the anterior direction.
fn sagittal_frame(
    sub: &Markers,
    bad: &BTreeSet<String>,
    p: KinCfg<'_>,
    standing: usize,
) -> Result<SagittalFrame, KinError> {
    let up = p.plane.up.unit();
    let anterior = if let Anterior::Axis(a) = p.plane.anterior {
        a.unit()
    } else {
        let [from, to] = &p.plane.pelvis;
        let (Some(a), Some(b)) = (sub.index(from), sub.index(to)) else {
            return Err(KinError::Plane(format!(
                "pelvis markers `{from}`/`{to}` missing"
            )));
        };
        if bad.contains(from) || bad.contains(to) {
            return Err(KinError::Plane(format!(
                "pelvis markers `{from}`/`{to}` have unfillable gaps"
            )));
        }
        plane::anterior_from(sub, a, b, standing, up).ok_or_else(|| {
            KinError::Plane(format!(
                "the horizontal direction {from} -> {to} over the standing phase ({standing} frames) is shorter than 1 cm or undefined"
            ))
        })?
    };
    Ok(SagittalFrame { up, anterior })
}

/// One angle in degrees (flexion positive), not yet zeroed; `None` when a marker
/// it needs has unfillable gaps.
fn raw_angle(planar: &Planar, def: &AngleDef, bad: &BTreeSet<String>) -> Option<Vec<f64>> {
    let markers_of: Vec<&String> = def
        .segment
        .iter()
        .chain(def.relative_to.iter().flatten())
        .collect();
    if markers_of.iter().any(|m| bad.contains(*m)) {
        return None;
    }
    let idx = |m: &String| planar.index(m).expect("resolved by prepare");
    let mut a = angles::inclination(planar, idx(&def.segment[0]), idx(&def.segment[1]));
    if let Some(rel) = &def.relative_to {
        let r = angles::inclination(planar, idx(&rel[0]), idx(&rel[1]));
        for (v, w) in a.iter_mut().zip(&r) {
            *v -= w;
        }
    }
    for v in a.iter_mut() {
        *v = v.to_degrees() * if def.flip { -1.0 } else { 1.0 };
    }
    Some(a)
}

/// The cause of [`KinError::NoCycle`] in words: the threshold never
/// crossed, or crossed by excursions all shorter than the minimum duration
/// (or never returned from).
fn no_cycle_cause(onset: f64, max: f64, longest: f64, min_duration: f64) -> String {
    if !(max > onset) {
        format!("never rises above {onset} deg (its maximum is {max:.1} deg)")
    } else if longest > 0.0 {
        format!(
            "rises above {onset} deg, but no excursion lasts `cycles.min_duration_s` = {min_duration} s (the longest that returns lasts {longest:.2} s)"
        )
    } else {
        format!(
            "rises above {onset} deg but never falls back below it (the recording ends in flexion)"
        )
    }
}

/// The longest excursion of `values` above `onset` that falls back, s.
fn longest_excursion_s(values: &[f64], rate_hz: f64, onset: f64) -> f64 {
    cycles::find_cycles(values, rate_hz, 0.0, onset, 0.0)
        .iter()
        .map(|c| c.t_end - c.t_onset)
        .fold(0.0, f64::max)
}

/// The cycles of a trial by the `[cycles]` rule: the cycle angle's crossings
/// of `onset_deg`, or the trial's events; none is not an error (the
/// trial is flagged) but comes with the reason.
fn trial_cycles(
    markers: &Markers,
    cy: &config::CyclesCfg,
    angles: &[Curve],
    (rate_hz, start_s): (f64, f64),
    bad: &[&str],
) -> Result<(Vec<Cycle>, Option<String>), KinError> {
    let Some(c) = angles.iter().find(|c| c.name == cy.signal) else {
        return Err(KinError::CycleAngleExcluded {
            angle: cy.signal.clone(),
            markers: if bad.is_empty() {
                "none named".into()
            } else {
                bad.join(", ")
            },
        });
    };
    let found = match cy.source {
        config::CycleSource::Angle => {
            cycles::find_cycles(&c.values, rate_hz, start_s, cy.onset_deg, cy.min_duration_s)
        }
        config::CycleSource::Events => {
            let names = (
                cy.start_event.as_str(),
                cy.end_event.as_str(),
                cy.max_event.as_deref(),
            );
            let found = cycles::from_events(
                &markers.events,
                names,
                &c.values,
                rate_hz,
                start_s,
                cy.min_duration_s,
            );
            if found.is_empty() {
                return Ok((found, Some(no_event_cycle(markers, cy).to_string())));
            }
            found
        }
    };
    if found.is_empty() {
        let e = KinError::NoCycle {
            angle: cy.signal.clone(),
            onset_deg: cy.onset_deg,
            max_deg: c.values.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v)),
            longest_s: longest_excursion_s(&c.values, rate_hz, cy.onset_deg),
            min_duration_s: cy.min_duration_s,
        };
        return Ok((found, Some(e.to_string())));
    }
    Ok((found, None))
}

/// The error of a trial whose events mark no cycle, listing the events it has.
fn no_event_cycle(markers: &Markers, cy: &config::CyclesCfg) -> KinError {
    let mut have: Vec<String> = markers
        .events
        .iter()
        .map(|e| format!("{} {}", e.context, e.label).trim().to_string())
        .collect();
    have.sort();
    have.dedup();
    KinError::NoEventCycle {
        start: cy.start_event.clone(),
        end: cy.end_event.clone(),
        have: if have.is_empty() {
            "none".into()
        } else {
            have.join(", ")
        },
    }
}

/// Run the kinematics of one trial. `lowpass` is the marker low-pass designed at
/// the marker rate. Angles are zeroed on the first `plane.standing_s` seconds.
pub fn process(markers: &Markers, p: KinCfg<'_>, lowpass: &Sos) -> Result<KinematicsOut, KinError> {
    process_with(markers, p, lowpass, None)
}

/// As [`process`], with the frame and the zero of the angles from a static
/// trial when `zero` is given.
pub fn process_with(
    markers: &Markers,
    p: KinCfg<'_>,
    lowpass: &Sos,
    zero: Option<&StandingRef>,
) -> Result<KinematicsOut, KinError> {
    let Prepared {
        sub,
        filled,
        flags,
        bad,
    } = prepare(markers, p, lowpass)?;
    // the sagittal plane
    let standing =
        ((p.plane.standing_s * sub.rate_hz).round() as usize).clamp(1, sub.frames().max(1));
    let frame = match zero {
        Some(z) => z.frame,
        None => sagittal_frame(&sub, &bad, p, standing)?,
    };
    let planar = plane::project(&sub, &frame);

    // angles
    let mut out_angles = Vec::new();
    let mut excluded = Vec::new();
    for (name, def) in p.angles {
        let Some(mut a) = raw_angle(&planar, def, &bad) else {
            excluded.push(name.clone());
            continue;
        };
        match zero.and_then(|z| z.offsets.iter().find(|(n, _)| n == name)) {
            Some((_, offset)) => {
                // the static and the task trial may sit on different
                // branches of atan2 (a thigh near the +-180 deg cut): the
                // difference is only known modulo 360 deg
                for v in a.iter_mut() {
                    *v = angles::wrap_deg(*v - offset);
                }
            }
            None => angles::zero_on(&mut a, standing),
        }
        out_angles.push(Curve {
            name: name.clone(),
            values: a,
        });
    }

    let bad_names: Vec<&str> = bad.iter().map(|b| b.as_str()).collect();
    let (cycles, no_cycle) = trial_cycles(
        markers,
        p.cycles,
        &out_angles,
        (planar.rate_hz, planar.start_s),
        &bad_names,
    )?;
    Ok(KinematicsOut {
        planar,
        frame,
        angles: out_angles,
        cycles,
        no_cycle,
        filled,
        flags,
        excluded_angles: excluded,
        bad_markers: bad.into_iter().collect(),
        standing_frames: standing,
    })
}
