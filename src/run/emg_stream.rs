//! `spinelab emg --stream`: the EMG chain on a tidy CSV of any length, in
//! memory bounded by the block, the filter's settling length and the RMS
//! window (not by the recording).
//!
//! Two passes over the file. The first reads only the time column's cells,
//! for the rate the in-memory reader estimates (`(rows − 1) / (last −
//! first)`), which `--fs` must agree with unless `--force-rate`; `--fs` is
//! then the rate, as in memory. The second reads blocks of [`BLOCK`] rows,
//! checks every time against the uniform grid of the file's rate (half a
//! sample, as the in-memory reader; not with `--fs`, as in memory), and
//! runs [`ZeroPhaseStream`]: the
//! outputs equal the in-memory command's to ~1e-14 of the signal's RMS (its
//! module docs say how; they are not always the same last digit, so the
//! in-memory path stays the default). The MVC file of `--mvc` is read whole
//! (it is short). Rows are written as they become final into a temporary
//! file beside the output, renamed over it at the end; an error removes it
//! and leaves any earlier output as it was.

use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::RunError;
use super::emg_tool::{EmgArgs, OutStage, check_rate, emg_error, picked, references};
use crate::emg::{EmgCfg, EmgDesign, EmgError, EnvelopeDesign};
use crate::format::{field, push_num};
use crate::ingest::tidy_csv::{self, TidyOptions, TidyStream};
use crate::ingest::{ErrorKind, IngestError};
use crate::model::{Channel, Signal};
use crate::signal::stream::{StreamOutput, ZeroPhaseStream};

/// Rows read per block.
pub const BLOCK: usize = 1 << 16;

/// A temporary output beside `path`, renamed over it by [`Staged::commit`],
/// removed when dropped uncommitted.
struct Staged {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl Staged {
    fn create(path: &Path) -> Result<Staged, RunError> {
        let io = |source| RunError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(io)?;
        }
        let tmp = super::files::staging_path(path);
        let file = std::fs::File::create(&tmp).map_err(io)?;
        Ok(Staged {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 20, file)),
        })
    }

    fn write(&mut self, text: &str) -> Result<(), RunError> {
        let f = self.file.as_mut().expect("open until committed");
        f.write_all(text.as_bytes()).map_err(|source| RunError::Io {
            path: self.path.clone(),
            source,
        })
    }

    fn commit(mut self) -> Result<(), RunError> {
        let io = |source| RunError::Io {
            path: self.path.clone(),
            source,
        };
        let f = self.file.take().expect("open until committed");
        f.into_inner()
            .map_err(|e| io(e.into_error()))?
            .sync_all()
            .map_err(io)?;
        std::fs::rename(&self.tmp, &self.path).map_err(io)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The header's channels as a signal without samples (for `--channels`).
fn header_signal(names: &[String], units: &[crate::units::Unit]) -> Signal {
    let channels = names
        .iter()
        .zip(units)
        .map(|(n, u)| Channel {
            description: String::new(),
            name: n.clone(),
            component: n.clone(),
            unit: u.clone(),
            data: Vec::new(),
        })
        .collect();
    Signal {
        rate_hz: 1.0,
        start_s: 0.0,
        channels,
    }
}

/// The rate: the time column's (checked against `--fs`), else `--fs`.
fn rate_of(a: &EmgArgs, opts: &TidyOptions) -> Result<f64, RunError> {
    let span = TidyStream::open(&a.input, opts)?.time_span()?;
    match (span, a.fs) {
        (Some(span), fs) => {
            let file = span.rate(&a.input)?;
            if let Some(fs) = fs {
                check_rate(&a.input, fs, file, "time column", a.force_rate)?;
            }
            // as the in-memory reader: `--fs` is the rate once it agrees
            // with the file's (or is forced)
            Ok(fs.unwrap_or(file))
        }
        (None, Some(fs)) => Ok(fs),
        (None, None) => Err(IngestError::file(&a.input, ErrorKind::NoTime).into()),
    }
}

/// What to write and how: the stream's output, each written channel's
/// column and factor (to %MVC, or back to the file's unit).
struct Plan {
    output: StreamOutput,
    columns: Vec<usize>,
    factors: Vec<f64>,
    names: Vec<String>,
}

fn plan(
    a: &EmgArgs,
    cfg: &EmgCfg,
    stage: OutStage,
    s: &TidyStream<impl std::io::BufRead>,
    d: &EmgDesign,
) -> Result<Plan, RunError> {
    let (names, units) = s.channels();
    let header = header_signal(names, units);
    let columns = match &a.channels {
        Some(want) => picked(&a.input, &header, want)?,
        None => (0..names.len()).collect(),
    };
    if columns.is_empty() {
        let kind = ErrorKind::Other("no channel columns".into());
        return Err(IngestError::file(&a.input, kind).into());
    }
    let names: Vec<String> = columns.iter().map(|&c| names[c].clone()).collect();
    let EnvelopeDesign::Rms { h } = d.envelope else {
        unreachable!("spinelab emg's envelope is the moving RMS")
    };
    let output = match stage {
        OutStage::Bandpass => StreamOutput::Bandpass,
        OutStage::Rectified => StreamOutput::Rectified,
        OutStage::Rms | OutStage::PctMvc => StreamOutput::Rms(h),
    };
    let factors = if stage == OutStage::PctMvc {
        let mvc = a.mvc.as_ref().expect("checked by stage_of");
        let refs = references(&names, mvc, a.fs, cfg)?;
        refs.iter().map(|r| 100.0 / r).collect()
    } else {
        columns.iter().map(|&c| 1.0 / units[c].to_si).collect()
    };
    Ok(Plan {
        output,
        columns,
        factors,
        names,
    })
}

/// Appends `rows` output rows: the time (when the file has one) and each
/// channel times its factor.
fn push_rows(text: &mut String, times: &mut VecDeque<f64>, out: &[Vec<f64>], factors: &[f64]) {
    use rayon::prelude::*;
    const ROWS: usize = 8 * 1024;
    let rows = out.first().map_or(0, Vec::len);
    let t: Vec<f64> = times.drain(..rows.min(times.len())).collect();
    // formatted in parallel chunks of rows, joined in order
    let chunks: Vec<String> = (0..rows.div_ceil(ROWS))
        .into_par_iter()
        .map(|k| {
            let mut s = String::with_capacity(ROWS * (out.len() + 1) * 20);
            for i in k * ROWS..((k + 1) * ROWS).min(rows) {
                if let Some(&t) = t.get(i) {
                    push_num(&mut s, t);
                    s.push(',');
                }
                for (c, (col, f)) in out.iter().zip(factors).enumerate() {
                    if c > 0 {
                        s.push(',');
                    }
                    push_num(&mut s, col[i] * f);
                }
                s.push('\n');
            }
            s
        })
        .collect();
    for c in chunks {
        text.push_str(&c);
    }
}

/// Runs the command on a tidy CSV as a stream; returns the rows written.
pub fn run(a: &EmgArgs, cfg: &EmgCfg, stage: OutStage) -> Result<usize, RunError> {
    let opts = TidyOptions {
        rate_hz: a.fs,
        ..TidyOptions::default()
    };
    let rate = rate_of(a, &opts)?;
    let d = EmgDesign::new(cfg, rate).map_err(|e| emg_error(&a.input, e))?;
    let mut s = TidyStream::open(&a.input, &opts)?;
    let p = plan(a, cfg, stage, &s, &d)?;
    let time_col = s.time_column();
    let mut zs = ZeroPhaseStream::new(&d.bandpass, d.pad, p.output, p.columns.len());
    let mut out = Staged::create(&a.out)?;
    let mut header: Vec<String> = time_col.map(|_| "t".to_string()).into_iter().collect();
    header.extend(p.names.iter().map(|n| field(n)));
    out.write(&(header.join(",") + "\n"))?;
    let (mut times, mut t0, mut taken, mut written) = (VecDeque::new(), f64::NAN, 0usize, 0usize);
    let mut text = String::new();
    while let Some(b) = s.next_block(BLOCK)? {
        if let Some(col) = time_col {
            if taken == 0 {
                t0 = b.time[0];
            }
            // the grid is the file's own rate's; with --fs the in-memory
            // reader takes the rate as given and checks no grid
            if a.fs.is_none() {
                tidy_csv::on_grid_from(&a.input, (t0, taken), &b.time, &b.lines, col, rate)?;
            }
            times.extend(&b.time);
        }
        let chans: Vec<&[f64]> = p
            .columns
            .iter()
            .map(|&c| b.channels[c].as_slice())
            .collect();
        let ready = zs
            .push(&chans)
            .map_err(|(c, e)| stream_error(a, &p, c, e, rate, t0))?;
        taken += chans[0].len();
        text.clear();
        push_rows(&mut text, &mut times, &ready, &p.factors);
        out.write(&text)?;
        written += ready[0].len();
    }
    let rest = zs
        .finish()
        .map_err(|(c, e)| stream_error(a, &p, c, e, rate, t0))?;
    text.clear();
    push_rows(&mut text, &mut times, &rest, &p.factors);
    out.write(&text)?;
    written += rest[0].len();
    out.commit()?;
    Ok(written)
}

/// A filter error of channel `c`, named and timed as the in-memory path.
fn stream_error(
    a: &EmgArgs,
    p: &Plan,
    c: usize,
    source: crate::signal::filtfilt::FilterError,
    rate: f64,
    t0: f64,
) -> RunError {
    use crate::signal::filtfilt::FilterError;
    let start = if t0.is_finite() { t0 } else { 0.0 };
    let time_s = match source {
        FilterError::NotFinite { index } => Some(start + index as f64 / rate),
        FilterError::TooShort { .. } => None,
    };
    let e = EmgError::Filter {
        channel: p.names[c].clone(),
        time_s,
        source,
    };
    emg_error(&a.input, e)
}
