//! `[chain]`: the Gordon chain of a pipeline, owned and validated here.

use serde::{Deserialize, Serialize};

use crate::config::Problems;

/// A point fixed on a chain segment: `along_m` along the segment's unit
/// vector u (from its proximal chain point towards the distal one) and
/// `normal_m` along w = u rotated +90° (w = (−u_y, u_x): posterior for an
/// upright segment of a subject facing +x).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentPoint {
    /// The segment, by its `[[chain.segment]]` name.
    pub on: String,
    /// Distance along u from the segment's proximal chain point, m.
    pub along_m: f64,
    /// Distance along w, m.
    pub normal_m: f64,
}

/// An offset in a segment's (u, w) frame, m (see [`SegmentPoint`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Offset {
    /// Along u, m.
    pub along_m: f64,
    /// Along w (posterior for an upright segment), m.
    pub normal_m: f64,
}

/// Where the trial's hand load acts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "LoadAtFile", into = "LoadAtFile")]
pub enum LoadAt {
    /// At the distal end of the chain (`"tip"`).
    Tip,
    /// Not applied (`"none"`).
    None,
    /// At a point of a chain segment (`{ on, along_m, normal_m }`): its weight
    /// and its inertial force from that point's acceleration.
    Point(SegmentPoint),
}

impl Default for LoadAt {
    /// A `[chain]` without `load_at` keeps the load at the tip.
    fn default() -> Self {
        LoadAt::Tip
    }
}

/// `load_at` as written: a word or a point table.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum LoadAtFile {
    Word(String),
    Point(SegmentPoint),
}

impl TryFrom<LoadAtFile> for LoadAt {
    type Error = String;
    fn try_from(f: LoadAtFile) -> Result<LoadAt, String> {
        match f {
            LoadAtFile::Word(w) if w == "tip" => Ok(LoadAt::Tip),
            LoadAtFile::Word(w) if w == "none" => Ok(LoadAt::None),
            LoadAtFile::Word(w) => Err(format!(
                "load_at `{w}`: expected \"tip\", \"none\" or {{ on = \"<segment>\", along_m = ..., normal_m = ... }}"
            )),
            LoadAtFile::Point(p) => Ok(LoadAt::Point(p)),
        }
    }
}

impl From<LoadAt> for LoadAtFile {
    fn from(l: LoadAt) -> LoadAtFile {
        match l {
            LoadAt::Tip => LoadAtFile::Word("tip".into()),
            LoadAt::None => LoadAtFile::Word("none".into()),
            LoadAt::Point(p) => LoadAtFile::Point(p),
        }
    }
}

/// A segment's mass: absolute (scaled by subject mass / `reference_mass_kg`
/// when that is given) or a fraction of body mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mass {
    /// `mass_kg`.
    Kg(f64),
    /// `mass_fraction` of the subject's mass.
    Fraction(f64),
}

/// A segment's central moment of inertia about the sagittal axis: absolute
/// (scaled as the mass) or from a radius of gyration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inertia {
    /// `inertia_kgm2`.
    Kgm2(f64),
    /// `radius_of_gyration` as a fraction of the segment length.
    RadiusOfGyration(f64),
}

/// `[[chain.segment]]`: exactly one of `mass_kg` / `mass_fraction` and one of
/// `inertia_kgm2` / `radius_of_gyration` (checked when the file is read).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SegmentFile", into = "SegmentFile")]
pub struct SegmentCfg {
    /// Name (for messages and outputs).
    pub name: String,
    /// The mass.
    pub mass: Mass,
    /// The moment of inertia.
    pub inertia: Inertia,
    /// Proximal-to-COM distance / segment length (may exceed 1 for lumped masses).
    pub com_fraction: f64,
}

/// `[[chain.segment]]` as written in the file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentFile {
    name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mass_kg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mass_fraction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    inertia_kgm2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    radius_of_gyration: Option<f64>,
    com_fraction: f64,
}

impl TryFrom<SegmentFile> for SegmentCfg {
    type Error = String;
    fn try_from(f: SegmentFile) -> Result<SegmentCfg, String> {
        let name = f.name;
        let mass = match (f.mass_kg, f.mass_fraction) {
            (Some(m), None) if m >= 0.0 => Mass::Kg(m),
            (None, Some(x)) if (0.0..=1.0).contains(&x) => Mass::Fraction(x),
            _ => {
                return Err(format!(
                    "`{name}` needs exactly one of mass_kg (>= 0) or mass_fraction (0..1)"
                ));
            }
        };
        let inertia = match (f.inertia_kgm2, f.radius_of_gyration) {
            (Some(i), None) if i >= 0.0 => Inertia::Kgm2(i),
            (None, Some(r)) if r >= 0.0 => Inertia::RadiusOfGyration(r),
            _ => {
                return Err(format!(
                    "`{name}` needs exactly one of inertia_kgm2 or radius_of_gyration (>= 0)"
                ));
            }
        };
        if !f.com_fraction.is_finite() {
            return Err(format!("`{name}`: com_fraction must be finite"));
        }
        Ok(SegmentCfg {
            name,
            mass,
            inertia,
            com_fraction: f.com_fraction,
        })
    }
}

impl From<SegmentCfg> for SegmentFile {
    fn from(s: SegmentCfg) -> SegmentFile {
        let (mass_kg, mass_fraction) = match s.mass {
            Mass::Kg(m) => (Some(m), None),
            Mass::Fraction(f) => (None, Some(f)),
        };
        let (inertia_kgm2, radius_of_gyration) = match s.inertia {
            Inertia::Kgm2(i) => (Some(i), None),
            Inertia::RadiusOfGyration(r) => (None, Some(r)),
        };
        SegmentFile {
            name: s.name,
            mass_kg,
            mass_fraction,
            inertia_kgm2,
            radius_of_gyration,
            com_fraction: s.com_fraction,
        }
    }
}

/// `[chain]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChainCfg {
    /// Markers proximal -> distal: n + 1 points for n segments.
    pub points: Vec<String>,
    /// Names of the n joints in outputs (`tau_<joint>_nm`); empty = the first n
    /// points. Joint i is at point i, between segment i-1 (the base for i = 0) and
    /// segment i.
    pub joints: Vec<String>,
    /// The L5/S1 joint centre, offset from the base marker in the frame of
    /// the marker segment from the base marker to the next chain point; the
    /// chain starts there. Left out it is zero (the marker itself).
    #[serde(default)]
    pub base_offset: Offset,
    /// Where the hand load acts: `tip`, `none` or a point of a segment. Left
    /// out it is the tip.
    #[serde(default)]
    pub load_at: LoadAt,
    /// Include the inertial force m a of the load.
    pub load_inertia: bool,
    /// Reference body mass of the `mass_kg` values, kg.
    pub reference_mass_kg: Option<f64>,
    /// Gravitational acceleration, m/s^2.
    pub gravity: f64,
    /// Include the measured acceleration of the base point (effective gravity).
    pub base_acceleration: bool,
    /// The segments.
    pub segment: Vec<SegmentCfg>,
}

/// The seed pipeline's L5/S1 joint centre: 6 cm ventral of the S1 skin
/// marker, perpendicular to the S1–T12 line (w is posterior, so `normal_m`
/// is negative).
pub const SEED_BASE_OFFSET: Offset = Offset {
    along_m: 0.0,
    normal_m: -0.06,
};

/// The seed pipeline's shoulder point on the T12–T7 segment: 27 cm along it
/// from T12 (T7 is about 13 cm along; the glenohumeral joints about 14 cm
/// above T7) and 7 cm ventral of the spinous line. A plausible adult
/// geometry, not a measurement: a lab with shoulder markers should use them.
pub const SEED_SHOULDER: Offset = Offset {
    along_m: 0.27,
    normal_m: -0.07,
};

impl Default for ChainCfg {
    fn default() -> Self {
        // Seed 000 markers S1-T12-T7. Mass fractions of body mass from Dempster as
        // tabulated by Winter (2009, Table 4.1): abdomen 0.139 for S1-T12; above
        // T12 the thorax 0.216 + head and neck 0.081 + both arms 2 x 0.050 = 0.397,
        // lumped on the T12-T7 segment with its COM 1.6 segment lengths above T12
        // (about 20 cm, the HAT COM in the same table); radii of gyration are the
        // same table's trunk value 0.5 of the segment length, scaled to the lumped
        // segment (a documented approximation).
        ChainCfg {
            points: vec!["S1".into(), "T12".into(), "T7".into()],
            joints: vec!["L5".into(), "T12".into()],
            // The L5/S1 joint centre lies ventral to the S1 skin marker:
            // 6 cm, perpendicular to the S1–T12 line (the middle of the
            // 5–7 cm skin-to-joint-centre distance the review of the chain
            // used); `SEED_BASE_OFFSET`.
            base_offset: SEED_BASE_OFFSET,
            // The seed's arms hang vertically: the load acts below the
            // shoulders, not at T7 (`SEED_SHOULDER`).
            load_at: LoadAt::Point(SegmentPoint {
                on: "thorax_hat".into(),
                along_m: SEED_SHOULDER.along_m,
                normal_m: SEED_SHOULDER.normal_m,
            }),
            load_inertia: true,
            reference_mass_kg: None,
            gravity: 9.81,
            base_acceleration: true,
            segment: vec![
                SegmentCfg {
                    name: "lumbar".into(),
                    mass: Mass::Fraction(0.139),
                    inertia: Inertia::RadiusOfGyration(0.5),
                    com_fraction: 0.5,
                },
                SegmentCfg {
                    name: "thorax_hat".into(),
                    mass: Mass::Fraction(0.397),
                    inertia: Inertia::RadiusOfGyration(1.2),
                    com_fraction: 1.6,
                },
            ],
        }
    }
}

impl ChainCfg {
    /// Joint names in outputs.
    pub fn joint_names(&self) -> Vec<String> {
        if self.joints.is_empty() {
            self.points
                .iter()
                .take(self.segment.len())
                .cloned()
                .collect()
        } else {
            self.joints.clone()
        }
    }
}

impl ChainCfg {
    /// Check the section (an empty chain means no dynamics).
    pub fn validate(&self, p: &mut Problems<'_>) {
        if self.points.is_empty() && self.segment.is_empty() {
            return;
        }
        let n = self.segment.len();
        p.require(self.points.len() == n + 1, "chain.points", || {
            format!(
                "{} points for {n} segments (need segments + 1)",
                self.points.len()
            )
        });
        p.require(
            self.joints.is_empty() || self.joints.len() == n,
            "chain.joints",
            || format!("{} joint names for {n} segments", self.joints.len()),
        );
        p.require(n <= 12, "chain.segment", || {
            format!("at most 12 segments, got {n}")
        });
        if let Some(r) = self.reference_mass_kg {
            p.require(r > 0.0, "chain.reference_mass_kg", || {
                format!("must be > 0 kg, got {r}")
            });
        }
        p.require(self.gravity > 0.0, "chain.gravity", || {
            format!("must be > 0, got {}", self.gravity)
        });
        let o = self.base_offset;
        p.require(
            o.along_m.is_finite() && o.normal_m.is_finite(),
            "chain.base_offset",
            || format!("must be finite, got {o:?}"),
        );
        if let LoadAt::Point(pt) = &self.load_at {
            self.check_point(pt, "chain.load_at", p);
        }
    }

    /// The index of the segment named `name`.
    pub fn segment_index(&self, name: &str) -> Option<usize> {
        self.segment.iter().position(|s| s.name == name)
    }

    /// Check a point on a chain segment (its segment exists, its offsets are
    /// finite); `key` names it in messages.
    pub fn check_point(&self, pt: &SegmentPoint, key: &str, p: &mut Problems<'_>) {
        let names: Vec<&str> = self.segment.iter().map(|s| s.name.as_str()).collect();
        p.require(self.segment_index(&pt.on).is_some(), key, || {
            format!(
                "`on = \"{}\"` is not a chain segment (the segments are {})",
                pt.on,
                names.join(", ")
            )
        });
        p.require(
            pt.along_m.is_finite() && pt.normal_m.is_finite(),
            key,
            || "along_m and normal_m must be finite".to_string(),
        );
    }
}
