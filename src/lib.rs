//! # spinelab
//!
//! From the raw recordings of a lumbar-exoskeleton study to the statistics a paper
//! reports. Each stage is a pure function from one typed value to the next; only
//! the runner ([`pipeline::runner`]) reads and writes files.
//!
//! ```text
//! files --ingest--> Trial { emg: Signal, markers: Markers, meta }
//!   emg:        band-pass -> rectify -> moving RMS -> / MVC -> %MVC curve -> peaks
//!   markers:    gap fill -> low-pass -> sagittal angles -> cycles -> 101-point curves
//!   dynamics:   segment angles -> q, q', q'' -> Gordon -> joint torques -> peaks, CLBL
//! per session:  trial metrics (one row per trial x variable) -> sessions/<id>/*.csv
//! study:        subject means per condition -> paired tests -> tables, figures
//! ```
//!
//! Conventions (each module states its own in detail):
//! - SI inside the library: metres, volts, radians, newtons, seconds. Units are
//!   converted once, at ingest ([`units`]).
//! - A [`model::Signal`] carries its sample rate and start time.
//! - Filters follow `scipy.signal` semantics exactly ([`signal`]).

pub mod dynamics;
pub mod emg;
pub mod ingest;
pub mod kinematics;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod signal;
pub mod stats;
pub mod synth;
pub mod units;
