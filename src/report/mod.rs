//! Reports: the statistics tables, figures, the methods text and provenance.
//! Everything here renders to strings; the runner writes the files.

pub mod figures;
pub mod format;
pub mod methods;
pub mod provenance;
pub mod tables;
