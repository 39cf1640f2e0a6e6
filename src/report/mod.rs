//! Reports: the statistics tables, figures, the methods text and provenance.
//! Everything here renders to strings; the runner writes the files.

pub mod format;
pub mod tables;
