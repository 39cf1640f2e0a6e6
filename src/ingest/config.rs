//! `[session]` and `[ingest]`: how trials are found and read, owned here.
//! The trial pattern is compiled and the units are parsed when the pipeline
//! file is read, so a bad one is an error with its line and column.

use serde::{Deserialize, Serialize};

use crate::config::Pattern;
use crate::units::{Unit, parse_unit};

/// `[session]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SessionCfg {
    /// Regex on file names, used where `session.toml` lists no trials. Named groups:
    /// `exo` (`exo`/`noexo`, `yes`/`no`, `true`/`false`, `1`/`0`), `load` (kg),
    /// `rep` (repetition), `mvc` (muscles joined by `+`, or `all`).
    pub trial_pattern: Pattern,
}

impl Default for SessionCfg {
    fn default() -> Self {
        SessionCfg {
            trial_pattern: Pattern::new(r"^(?:mvc_(?P<mvc>[A-Za-z0-9+]+)|(?P<exo>exo|noexo)_(?P<load>[0-9]+(?:\.[0-9]+)?)kg_(?P<rep>[0-9]+))\.(?:csv|CSV|mcap|MCAP|c3d|C3D)$")
                .expect("the default pattern compiles"),
        }
    }
}

/// `[ingest]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IngestCfg {
    /// Keep `Subject:` prefixes of Vicon marker names (default false: strip).
    pub keep_subject_prefix: bool,
    /// Unit of tidy-CSV marker columns without a `[unit]` suffix.
    pub tidy_marker_unit: Unit,
    /// Unit of tidy-CSV channel columns without a `[unit]` suffix.
    pub tidy_channel_unit: Unit,
}

impl Default for IngestCfg {
    fn default() -> Self {
        IngestCfg {
            keep_subject_prefix: false,
            tidy_marker_unit: parse_unit("mm").expect("a known unit"),
            tidy_channel_unit: Unit::volt(),
        }
    }
}
