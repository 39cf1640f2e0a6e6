//! Signal processing with `scipy.signal` semantics.
//!
//! - [`butterworth`]: filter design as second-order sections (`butter(..., output='sos')`);
//! - [`filtfilt`]: `sosfilt` and zero-phase `sosfiltfilt` (odd padding, `sosfilt_zi`);
//! - [`envelope`]: rectification, centred moving RMS;
//! - [`chain`]: zero-phase band-pass and moving RMS in one go (fewer passes
//!   over memory, the same bits);
//! - [`stream`]: the zero-phase band-pass and the RMS over a stream of
//!   blocks, in bounded memory, equal to the whole-signal chain;
//! - [`spectrum`]: Welch PSD, median and mean power frequency.

pub mod butterworth;
pub mod chain;
pub mod envelope;
pub mod filtfilt;
pub mod spectrum;
pub mod spline;
pub mod stream;

pub use filtfilt::PadType;
