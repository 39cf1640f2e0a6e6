//! # spinelab
//!
//! From the raw recordings of a lumbar-exoskeleton study to the statistics a paper
//! reports. Each stage is a pure function from one typed value to the next; only
//! [`run`] reads and writes files (through `ingest`'s path helpers and its own
//! writer). `ARCHITECTURE.md` at the repository root describes the layers.
//!
//! ```text
//! layers (each imports only the ones below it):
//!   main (the binary)   arguments -> one call per subcommand
//!   run                 plan, file access (read once + sha256), progress, write
//!   report | analysis   results -> bytes | trials -> results (outcome types)
//!   pipeline            the pipeline file: composes the stages' config sections
//!   stats emg kinematics dynamics ingest     the stages, each owning its config
//!   signal model units config format         kernels, the trial model, units
//!
//! data flow of `spinelab run`:
//! files --ingest--> Trial { emg: Signal, markers: Markers, meta }
//!   emg:        band-pass -> rectify -> moving RMS -> / MVC -> %MVC curve -> peaks
//!   markers:    gap fill -> low-pass -> sagittal angles -> cycles -> 101-point curves
//!   dynamics:   segment angles -> q, q', q'' -> Gordon -> joint torques -> peaks, CLBL
//! per session:  TrialResult (metrics, QC, curves) -> SessionResult
//! study:        subject means per condition -> paired tests -> StudyResult
//! report:       StudyResult -> OutputFile (CSV, Markdown, SVG, JSON) -> run writes
//! ```
//!
//! Conventions (each module states its own in detail):
//! - SI inside the library: metres, volts, radians, newtons, seconds. Units are
//!   converted once, at ingest ([`units`]).
//! - A [`model::Signal`] carries its sample rate and start time.
//! - Filters follow `scipy.signal` semantics exactly ([`signal`]).
//! - Names of variables and QC items are types ([`model::Variable`],
//!   [`outcome::QcItem`]); errors are typed up to the command line.

pub mod analysis;
pub mod config;
pub mod dynamics;
pub mod emg;
pub mod format;
pub mod ingest;
pub mod kinematics;
pub mod model;
pub mod outcome;
pub mod pipeline;
pub mod report;
pub mod run;
pub mod signal;
pub mod stats;
pub mod synth;
pub mod units;
