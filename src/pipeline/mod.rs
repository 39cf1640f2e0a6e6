//! The pipeline file: every parameter that changes a result.
//!
//! [`Pipeline`] only composes the sections; each section is a type owned by
//! the stage that uses it ([`EmgCfg`] by `emg`, [`PlaneCfg`] by `kinematics`,
//! [`ChainCfg`] by `dynamics`, [`StatsCfg`] and [`SpmCfg`] by `stats`, [`IngestCfg`] and
//! [`SessionCfg`] by `ingest`) and checks itself. Values with a fixed set of
//! spellings (axes, units, padding, warp, `compare`, the mass and inertia
//! alternatives, the trial pattern) are parsed into enums or compiled when the
//! file is read, so their errors keep the file, line and column. A file with
//! several invalid values reports every one of them.
//!
//! Parsed strictly (unknown keys are errors), validated completely by
//! [`Pipeline::validate`] before any heavy work, and written back fully resolved
//! (defaults filled in) into `provenance.json`. [`Pipeline::default`] is the seed
//! study's pipeline; `pipelines/lumbar-exo.toml` spells the same values out.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

pub use crate::config::ConfigError;
use crate::config::Problems;
pub use crate::dynamics::config::{ChainCfg, Inertia, LoadAt, Mass, Offset, SegmentCfg};
pub use crate::dynamics::{ExoCfg, ExoModel, SpineCfg};
pub use crate::emg::config::{EmgCfg, EnvelopeKind, MvcCfg, MvcMethod};
pub use crate::ingest::config::{IngestCfg, SessionCfg};
use crate::ingest::session::Rules;
use crate::kinematics::config::KinCfg;
pub use crate::kinematics::config::{
    AngleDef, Anterior, Axis, CyclesCfg, LongGap, MarkersCfg, PlaneCfg, QcCfg,
};
pub use crate::stats::config::{Compare, StatsCfg, TableCfg};
pub use crate::stats::spm::SpmCfg;

/// A whole pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Pipeline {
    /// A name for the reports.
    pub name: String,
    /// How trials are found in a session folder.
    pub session: SessionCfg,
    /// Reader options.
    pub ingest: IngestCfg,
    /// EMG processing.
    pub emg: EmgCfg,
    /// Marker processing.
    pub markers: MarkersCfg,
    /// The sagittal plane.
    pub plane: PlaneCfg,
    /// Joint and segment angles by name.
    pub angles: BTreeMap<String, AngleDef>,
    /// Flexion-extension cycles and time normalisation.
    pub cycles: CyclesCfg,
    /// Trial exclusion by posture.
    pub qc: QcCfg,
    /// The Gordon chain.
    pub chain: ChainCfg,
    /// The exoskeleton's forces on the chain. Left out of a pipeline file it
    /// is off (no device forces); the seed pipeline turns it on.
    #[serde(default)]
    pub exo: ExoCfg,
    /// The L5/S1 disc loads.
    pub spine: SpineCfg,
    /// Lumbopelvic rhythm. Left out of a pipeline file it is off (the
    /// seed pipeline asks for it), since it names angles of the file's own.
    #[serde(default)]
    pub rhythm: crate::kinematics::rhythm::RhythmCfg,
    /// Statistics.
    pub stats: StatsCfg,
    /// Curve tests (statistical parametric mapping).
    pub spm: SpmCfg,
}

impl Default for Pipeline {
    fn default() -> Self {
        let angle = |a: &str, b: &str, rel: Option<(&str, &str)>, flip: bool| AngleDef {
            segment: [a.into(), b.into()],
            relative_to: rel.map(|(c, d)| [c.into(), d.into()]),
            flip,
        };
        let mut angles = BTreeMap::new();
        angles.insert("trunk".into(), angle("S1", "T7", None, false));
        angles.insert(
            "lumbar".into(),
            angle("S1", "T12", Some(("PSIS", "ASIS")), false),
        );
        angles.insert(
            "hip".into(),
            angle("PSIS", "ASIS", Some(("HIP", "KNEE")), false),
        );
        angles.insert(
            "knee".into(),
            angle("HIP", "KNEE", Some(("KNEE", "ANKLE")), true),
        );
        angles.insert(
            "ankle".into(),
            angle("ANKLE", "KNEE", Some(("ANKLE", "TOE")), false),
        );
        Pipeline {
            name: "lumbar-exo".into(),
            session: SessionCfg::default(),
            ingest: IngestCfg::default(),
            // seed 000 worries about abdominal co-activation: RA against
            // each erector
            emg: EmgCfg {
                cocontraction: vec![["RA".into(), "TES".into()], ["RA".into(), "LES".into()]],
                // and rests on the erectors' flexion–relaxation
                flexion_relaxation: crate::emg::relaxation::RelaxationCfg {
                    muscles: vec!["TES".into(), "LES".into()],
                    ..Default::default()
                },
                ..EmgCfg::default()
            },
            markers: MarkersCfg::default(),
            plane: PlaneCfg::default(),
            angles,
            cycles: CyclesCfg::default(),
            qc: QcCfg::default(),
            chain: ChainCfg::default(),
            // seed 000's traction lever, in a plausible geometry
            exo: ExoCfg {
                model: ExoModel::TractionLever,
                ..ExoCfg::default()
            },
            spine: SpineCfg::default(),
            // seed 003's rhythm on the seed's trunk and lumbar angles
            rhythm: crate::kinematics::rhythm::RhythmCfg {
                trunk: "trunk".into(),
                lumbar: "lumbar".into(),
                ..Default::default()
            },
            stats: StatsCfg::default(),
            spm: SpmCfg::default(),
        }
    }
}

/// The seed 000 marker names the default pipeline uses.
pub const SEED_MARKERS: [&str; 11] = [
    "T7", "T12", "S1", "PSIS", "ASIS", "HIP", "THIGH", "KNEE", "SHANK", "ANKLE", "TOE",
];

/// The byte range of the line holding `at` (without its line end).
fn line_range(text: &str, at: usize) -> std::ops::Range<usize> {
    let at = at.min(text.len());
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let end = if text[..end].ends_with('\r') {
        end - 1
    } else {
        end
    };
    start..end
}

/// One error, or all of them (a `Many` among them flattened).
fn many(errors: Vec<ConfigError>) -> ConfigError {
    let mut flat = Vec::new();
    for e in errors {
        match e {
            ConfigError::Many(v) => flat.extend(v),
            e => flat.push(e),
        }
    }
    if flat.len() == 1 {
        flat.pop().expect("one error")
    } else {
        ConfigError::Many(flat)
    }
}

impl Pipeline {
    /// Parse strictly and validate pipeline text; `path` is used in messages.
    ///
    /// Every mistake of the file is reported at once: after an unknown key
    /// or a value of the wrong type, that line is blanked (same length, so
    /// later lines and columns stay) and the file is read again, up to 50
    /// times; then the section checks run on what was read. A TOML syntax
    /// error, or a mistake on a table header (whose keys would then read as
    /// another section's), ends the search.
    pub fn from_toml(text: &str, path: &Path) -> Result<Pipeline, ConfigError> {
        let mut errors = Vec::new();
        let mut work = text.to_string();
        let parsed = loop {
            let e = match toml::from_str::<Pipeline>(&work) {
                Ok(p) => break Some(p),
                Err(e) => e,
            };
            errors.push(ConfigError::from_toml(path, text, &e));
            let line = e.span().map(|sp| line_range(&work, sp.start));
            let Some(range) = line.filter(|r| !work[r.clone()].trim_start().starts_with('['))
            else {
                break None;
            };
            if work[range.clone()].trim().is_empty() || errors.len() >= 50 {
                break None;
            }
            work.replace_range(range.clone(), &" ".repeat(range.len()));
            if work.parse::<toml::Table>().is_err() {
                break None; // the line was part of a multi-line value
            }
        };
        let Some(p) = parsed else {
            return Err(many(errors));
        };
        if let Err(e) = p.validate(path) {
            errors.push(e);
        }
        match errors.is_empty() {
            true => Ok(p),
            false => Err(many(errors)),
        }
    }

    /// The resolved pipeline as TOML (every default written out).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a pipeline always serialises")
    }

    /// Check everything that can be checked without data, every section by
    /// the module that owns it; all problems are reported at once. Checks
    /// that need the sample rate (band edges below Nyquist) run when the
    /// filters are planned, before any trial is processed.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let mut problems = Problems::new(path);
        self.emg.validate(&mut problems);
        self.markers.validate(&mut problems);
        self.plane.validate(&mut problems);
        self.cycles.validate(&self.angles, &mut problems);
        self.qc.validate(&self.angles, &mut problems);
        self.chain.validate(&mut problems);
        self.exo.validate(&self.chain, &mut problems);
        self.spine.validate(&mut problems);
        let angles: Vec<&String> = self.angles.keys().collect();
        self.rhythm.validate(&angles, &mut problems);
        self.stats.validate(&mut problems);
        self.spm.validate(&mut problems);
        problems.finish()
    }

    /// What session discovery reads.
    pub fn session_rules(&self) -> Rules<'_> {
        Rules {
            session: &self.session,
            muscles: &self.emg.muscles,
        }
    }

    /// The sections the dynamics read.
    pub fn dynamics(&self) -> crate::dynamics::DynCfg<'_> {
        crate::dynamics::DynCfg {
            chain: &self.chain,
            exo: &self.exo,
            spine: &self.spine,
        }
    }

    /// The sections the kinematics read.
    pub fn kinematics(&self) -> KinCfg<'_> {
        KinCfg {
            markers: &self.markers,
            plane: &self.plane,
            angles: &self.angles,
            cycles: &self.cycles,
            chain_points: &self.chain.points,
            device_points: if self.exo.enabled() {
                &self.exo.pivot.on
            } else {
                &[]
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_pipeline_is_valid_and_round_trips() {
        let p = Pipeline::default();
        p.validate(Path::new("default")).unwrap();
        let back = Pipeline::from_toml(&p.to_toml(), Path::new("x")).unwrap();
        assert_eq!(p, back);
    }

    #[test]
    fn cocontraction_pairs_name_muscles_of_the_pipeline() {
        let ok = "[emg]\nmuscles = [\"ES\", \"RA\"]\ncocontraction = [[\"RA\", \"ES\"]]\n";
        assert!(Pipeline::from_toml(ok, Path::new("p.toml")).is_ok());
        // a pipeline of its own muscles asks for no pair unless it names one
        let own = Pipeline::from_toml("[emg]\nmuscles = [\"ES\"]\n", Path::new("p.toml")).unwrap();
        assert!(own.emg.cocontraction.is_empty());
        let bad =
            "[emg]\nmuscles = [\"ES\"]\ncocontraction = [[\"RA\", \"ES\"], [\"ES\", \"ES\"]]\n";
        let e = Pipeline::from_toml(bad, Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("emg.cocontraction[0]") && e.contains("`RA` is not one of"),
            "{e}"
        );
        assert!(
            e.contains("emg.cocontraction[1]") && e.contains("paired with itself"),
            "{e}"
        );
        assert_eq!(Pipeline::default().emg.cocontraction.len(), 2);
    }

    #[test]
    fn unknown_keys_are_errors_with_position() {
        let e = Pipeline::from_toml("[emg]\nbandpas_hz = [1.0, 2.0]\n", Path::new("p.toml"))
            .unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("p.toml:2:"), "{msg}");
        assert!(msg.contains("bandpas_hz"), "{msg}");
    }

    #[test]
    fn cycles_from_events_need_their_event_names() {
        let text = "[cycles]\nsource = \"events\"\nend_event = \"End\"\n";
        let e = Pipeline::from_toml(text, Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cycles.start_event") && e.contains("must name an event"),
            "{e}"
        );
        assert!(!e.contains("cycles.end_event"), "{e}");
        let ok = "[cycles]\nsource = \"events\"\nstart_event = \"Start\"\nend_event = \"End\"\n";
        assert!(Pipeline::from_toml(ok, Path::new("p.toml")).is_ok());
        let e = Pipeline::from_toml("[cycles]\nsource = \"frames\"\n", Path::new("p.toml"))
            .unwrap_err();
        assert!(e.to_string().contains("p.toml:2"), "{e}");
    }

    #[test]
    fn invalid_values_name_the_key() {
        let e = Pipeline::from_toml("[emg]\nbandpass_hz = [450.0, 20.0]\n", Path::new("p.toml"))
            .unwrap_err();
        assert!(e.to_string().contains("`emg.bandpass_hz`"), "{e}");
        let e = Pipeline::from_toml("[stats]\nalpha = 1.5\n", Path::new("p.toml")).unwrap_err();
        assert!(e.to_string().contains("stats.alpha"), "{e}");
        let e =
            Pipeline::from_toml("[cycles]\nsignal = \"elbow\"\n", Path::new("p.toml")).unwrap_err();
        assert!(e.to_string().contains("cycles.signal"), "{e}");
    }

    #[test]
    fn every_invalid_value_is_reported_once_in_file_order() {
        let text = "[emg]\norder = 0\nrms_window_ms = -1.0\n[stats]\nalpha = 2.0\n";
        let e = Pipeline::from_toml(text, Path::new("p.toml")).unwrap_err();
        let msg = e.to_string();
        let lines: Vec<&str> = msg.lines().collect();
        assert_eq!(lines.len(), 3, "{msg}");
        assert!(lines[0].contains("`emg.order`"), "{msg}");
        assert!(lines[1].contains("`emg.rms_window_ms`"), "{msg}");
        assert!(lines[2].contains("`stats.alpha`"), "{msg}");
    }

    #[test]
    fn enums_keep_the_position_of_a_bad_spelling() {
        for (text, line) in [
            ("[plane]\nup = \"w\"\n", 2),
            ("[emg]\npadtype = \"odd\"\n[stats]\ncompare = \"load\"\n", 4),
            ("[ingest]\ntidy_marker_unit = \"furlong\"\n", 2),
            ("[session]\ntrial_pattern = \"(\"\n", 2),
            (
                "[[chain.segment]]\nname = \"a\"\nmass_kg = 1.0\nmass_fraction = 0.1\nradius_of_gyration = 0.3\ncom_fraction = 0.5\n",
                1,
            ),
        ] {
            let e = Pipeline::from_toml(text, Path::new("p.toml")).unwrap_err();
            let msg = e.to_string();
            assert!(msg.starts_with(&format!("p.toml:{line}:")), "{text}: {msg}");
        }
    }
}
