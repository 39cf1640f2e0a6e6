//! spinelab's integration tests: one binary, one module per concern.
//!
//! - `reference_*`: numbers against vectors from scipy/statsmodels
//!   (`tools/refgen.py`, checked in under `fixtures/ref/`), with stated tolerances.
//! - `real_files`: the readers on the public files in `../shared/data/real`.
//! - `bad_input`: malformed files fail with a message that names the place.
//! - `c3d`: the C3D reader against py-c3d, across encodings and against the
//!   Nexus CSV export of the same trial.
//! - `no_silent`: skipped inputs, stale outputs and overwrites are never silent.
//! - `layers`: the one-way imports of ARCHITECTURE.md, read off the source.
//! - `emg_stream`: `spinelab emg --stream` against the in-memory command.
//! - `convert_stream`: `spinelab convert --stream` against `convert`.

mod bad_input;
mod c3d;
mod common;
mod convert_stream;
mod dynamics;
mod emg_stream;
mod handmade_stats;
mod kinematics;
mod layers;
mod mcap;
mod no_silent;
mod pipeline_e2e;
mod properties;
mod real_files;
mod reference_models;
mod reference_signal;
mod reference_spm;
mod reference_stats;
