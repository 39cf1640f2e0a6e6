//! `[markers]`, `[plane]`, `[angles]` and `[cycles]`: the kinematics sections of
//! a pipeline, owned and validated here.
//!
//! Axes are parsed once, when the file is read: `up` is a signed lab axis
//! (`z`, `-y`, `+x`), `anterior` is `auto` (from the pelvis markers over the
//! standing phase) or a lab axis perpendicular to `up`.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::cycles::Warp;
use crate::config::Problems;

/// What to do with a gap longer than `max_gap_frames`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LongGap {
    /// Fail the trial (default).
    Fail,
    /// Flag the trial and leave out the metrics that need the marker.
    Flag,
}

/// `[markers]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MarkersCfg {
    /// Pipeline marker name -> label in the files, where they differ.
    pub labels: BTreeMap<String, String>,
    /// Virtual markers: name -> the markers whose midpoint it is.
    #[serde(rename = "virtual")]
    pub virtual_markers: BTreeMap<String, Vec<String>>,
    /// Low-pass cut-off of the trajectories, Hz.
    pub lowpass_hz: f64,
    /// Order per pass of the zero-phase low-pass.
    pub lowpass_order: usize,
    /// Longest gap filled by cubic spline, frames.
    pub max_gap_frames: usize,
    /// `fail` or `flag`.
    pub on_long_gap: LongGap,
}

impl Default for MarkersCfg {
    fn default() -> Self {
        MarkersCfg {
            labels: BTreeMap::new(),
            virtual_markers: BTreeMap::new(),
            lowpass_hz: 6.0,
            lowpass_order: 2,
            max_gap_frames: 20,
            on_long_gap: LongGap::Fail,
        }
    }
}

/// `[plane]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlaneCfg {
    /// Lab up axis: `x`, `y`, `z`, optionally signed (`-y`).
    pub up: Axis,
    /// Anterior axis: `auto` (from the pelvis markers) or a lab axis such as `x`.
    pub anterior: Anterior,
    /// The two markers whose horizontal direction (first -> second) is anterior.
    pub pelvis: [String; 2],
    /// Standing phase at the start of each trial, s: zero of the angles, segment
    /// lengths, anterior direction.
    pub standing_s: f64,
}

impl Default for PlaneCfg {
    fn default() -> Self {
        PlaneCfg {
            up: Axis {
                index: 2,
                sign: 1.0,
            },
            anterior: Anterior::Auto,
            pelvis: ["PSIS".into(), "ASIS".into()],
            standing_s: 0.5,
        }
    }
}

/// One angle: the inclination of `segment` (proximal -> distal marker) from the
/// vertical in the sagittal plane, minus that of `relative_to` when given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleDef {
    /// Two markers.
    pub segment: [String; 2],
    /// Two markers, optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_to: Option<[String; 2]>,
    /// Flip the sign so that flexion is positive.
    #[serde(default)]
    pub flip: bool,
}

/// What marks the cycles of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CycleSource {
    /// The `signal` angle rising above `onset_deg` and falling back.
    Angle,
    /// The file's own events (C3D): `start_event` to the next `end_event`.
    Events,
}

/// `[cycles]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CyclesCfg {
    /// `angle` (the default) or `events`.
    pub source: CycleSource,
    /// With `source = "events"`: the event that starts a cycle, by label
    /// (`Start`) or context and label (`General Start`).
    pub start_event: String,
    /// With `source = "events"`: the event that ends it (the first after
    /// its start).
    pub end_event: String,
    /// With `source = "events"`: the event of maximum flexion, if the lab
    /// marks one; else the maximum of the `signal` angle between start and
    /// end.
    pub max_event: Option<String>,
    /// The angle that defines the cycles (and their maximum).
    pub signal: String,
    /// Onset when the angle rises above this, degrees; the end when it falls back.
    pub onset_deg: f64,
    /// Shorter excursions are not cycles, s.
    pub min_duration_s: f64,
    /// `piecewise` or `linear`.
    pub warp: Warp,
    /// Points of a normalised curve (101 = every 1 %).
    pub points: usize,
}

impl Default for CyclesCfg {
    fn default() -> Self {
        CyclesCfg {
            source: CycleSource::Angle,
            start_event: String::new(),
            end_event: String::new(),
            max_event: None,
            signal: "trunk".into(),
            onset_deg: 5.0,
            min_duration_s: 1.0,
            warp: Warp::Piecewise,
            points: 101,
        }
    }
}

/// A signed lab axis (`z`, `-y`, `+x`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Axis {
    /// 0, 1, 2 for x, y, z.
    pub index: usize,
    /// +1 or -1.
    pub sign: f64,
}

impl Axis {
    /// The unit vector.
    pub fn unit(self) -> [f64; 3] {
        let mut a = [0.0; 3];
        a[self.index] = self.sign;
        a
    }
}

impl FromStr for Axis {
    type Err = String;
    fn from_str(s: &str) -> Result<Axis, String> {
        let (sign, name) = match s.strip_prefix('-') {
            Some(rest) => (-1.0, rest),
            None => (1.0, s.strip_prefix('+').unwrap_or(s)),
        };
        let index = match name {
            "x" | "X" => 0,
            "y" | "Y" => 1,
            "z" | "Z" => 2,
            _ => return Err(format!("expected an axis such as `z` or `-y`, got `{s}`")),
        };
        Ok(Axis { index, sign })
    }
}

impl TryFrom<String> for Axis {
    type Error = String;
    fn try_from(s: String) -> Result<Axis, String> {
        s.parse()
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.sign < 0.0 { "-" } else { "" };
        write!(f, "{sign}{}", ["x", "y", "z"][self.index])
    }
}

impl From<Axis> for String {
    fn from(a: Axis) -> String {
        a.to_string()
    }
}

/// `plane.anterior`: from the pelvis markers, or a fixed lab axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Anterior {
    /// The horizontal direction of `plane.pelvis` over the standing phase.
    Auto,
    /// A lab axis.
    Axis(Axis),
}

impl TryFrom<String> for Anterior {
    type Error = String;
    fn try_from(s: String) -> Result<Anterior, String> {
        if s == "auto" {
            return Ok(Anterior::Auto);
        }
        s.parse()
            .map(Anterior::Axis)
            .map_err(|e| format!("{e} or `auto`"))
    }
}

impl From<Anterior> for String {
    fn from(a: Anterior) -> String {
        match a {
            Anterior::Auto => "auto".into(),
            Anterior::Axis(x) => x.to_string(),
        }
    }
}

impl MarkersCfg {
    /// Check the section.
    pub fn validate(&self, p: &mut Problems<'_>) {
        p.require(self.lowpass_hz > 0.0, "markers.lowpass_hz", || {
            format!("must be > 0 Hz, got {}", self.lowpass_hz)
        });
        p.require(
            (1..=12).contains(&self.lowpass_order),
            "markers.lowpass_order",
            || format!("must be 1..=12, got {}", self.lowpass_order),
        );
        for (name, parts) in &self.virtual_markers {
            if parts.len() < 2 {
                p.bad(
                    format!("markers.virtual.{name}"),
                    format!("needs at least two markers, got {parts:?}"),
                );
            }
        }
    }
}

impl PlaneCfg {
    /// Check the section.
    pub fn validate(&self, p: &mut Problems<'_>) {
        if let Anterior::Axis(a) = self.anterior {
            p.require(a.index != self.up.index, "plane.anterior", || {
                "must be perpendicular to plane.up".into()
            });
        }
        p.require(self.standing_s > 0.0, "plane.standing_s", || {
            format!("must be > 0 s, got {}", self.standing_s)
        });
    }
}

impl CyclesCfg {
    /// Check the section against the angles it may use.
    pub fn validate(&self, angles: &BTreeMap<String, AngleDef>, p: &mut Problems<'_>) {
        p.require(angles.contains_key(&self.signal), "cycles.signal", || {
            format!(
                "`{}` is not one of the angles {:?}",
                self.signal,
                angles.keys().collect::<Vec<_>>()
            )
        });
        p.require(self.onset_deg > 0.0, "cycles.onset_deg", || {
            format!("must be > 0, got {}", self.onset_deg)
        });
        p.require(self.points >= 3, "cycles.points", || {
            format!("must be >= 3, got {}", self.points)
        });
        let events = self.source == CycleSource::Events;
        for (key, name) in [
            ("cycles.start_event", &self.start_event),
            ("cycles.end_event", &self.end_event),
        ] {
            p.require(!events || !name.trim().is_empty(), key, || {
                "must name an event when source = \"events\"".to_string()
            });
        }
    }
}

/// The sections the kinematics of a trial reads, borrowed from the pipeline.
#[derive(Debug, Clone, Copy)]
pub struct KinCfg<'a> {
    /// `[markers]`.
    pub markers: &'a MarkersCfg,
    /// `[plane]`.
    pub plane: &'a PlaneCfg,
    /// `[angles]`.
    pub angles: &'a BTreeMap<String, AngleDef>,
    /// `[cycles]`.
    pub cycles: &'a CyclesCfg,
    /// The chain's points (markers the dynamics need).
    pub chain_points: &'a [String],
    /// The exoskeleton's pivot markers (when `[exo]` is on).
    pub device_points: &'a [String],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_print_back() {
        for (s, back) in [("z", "z"), ("-y", "-y"), ("+x", "x"), ("Z", "z")] {
            let a: Axis = s.parse().unwrap();
            assert_eq!(a.to_string(), back);
        }
        assert!("w".parse::<Axis>().is_err());
        assert_eq!(Anterior::try_from("auto".to_string()), Ok(Anterior::Auto));
        assert!(Anterior::try_from("north".to_string()).is_err());
    }
}

/// `[qc]`: trials excluded by posture. Seed 000 nullified trials whose knee or
/// ankle flexion exceeded "a certain threshold" (a stoop must keep the legs
/// nearly straight, or flexion-relaxation changes); it gives no value, so no
/// limit is set by default. A limit applies to the trial's peak of that angle
/// over the whole recording (zeroed on standing); an excluded trial keeps its
/// rows in `trials.csv` and a flagged `excluded` row in `qc.csv`, and enters
/// no table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QcCfg {
    /// Largest peak knee flexion, deg (angle `knee`).
    pub max_knee_deg: Option<f64>,
    /// Largest peak ankle dorsiflexion, deg (angle `ankle`).
    pub max_ankle_deg: Option<f64>,
}

impl QcCfg {
    /// The limits set, as (angle name, pipeline key, deg).
    pub fn limits(&self) -> Vec<(&'static str, &'static str, f64)> {
        [
            ("knee", "qc.max_knee_deg", self.max_knee_deg),
            ("ankle", "qc.max_ankle_deg", self.max_ankle_deg),
        ]
        .into_iter()
        .filter_map(|(a, k, v)| v.map(|v| (a, k, v)))
        .collect()
    }

    /// Each limit positive and its angle defined in `[angles]`.
    pub fn validate(&self, angles: &BTreeMap<String, AngleDef>, p: &mut Problems<'_>) {
        for (angle, key, v) in self.limits() {
            p.require(v > 0.0 && v.is_finite(), key, || {
                format!("must be > 0 deg, got {v}")
            });
            p.require(angles.contains_key(angle), key, || {
                format!("needs an angle `{angle}` in [angles]")
            });
        }
    }
}
