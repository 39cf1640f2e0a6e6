//! The pipeline: its configuration file, validation, and the runner that wires
//! the stages to the file system.

pub mod config;
pub mod error;

pub use config::Pipeline;
pub use error::ConfigError;
