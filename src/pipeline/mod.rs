//! The pipeline: its configuration file, validation, the per-trial stage chain
//! and the runner that wires the stages to the file system.

pub mod config;
pub mod convert;
pub mod emg_tool;
pub mod error;
pub mod runner;
pub mod trial;

pub use config::Pipeline;
pub use error::ConfigError;
