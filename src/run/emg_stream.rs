//! `spinelab emg --stream`: the EMG chain on an input of any length, in
//! memory bounded by the block, the filter's settling length and the RMS
//! window (not by the recording). Inputs: a tidy CSV, a Vicon Nexus CSV (the
//! device section, [`crate::ingest::vicon_csv::DeviceStream`]), a C3D file
//! (its analog channels, [`crate::ingest::c3d::AnalogStream`]) or an MCAP
//! file (its EMG stream, [`crate::ingest::mcap::EmgStream`]); the Delsys
//! exports are refused in one line (read them without `--stream`).
//!
//! A tidy CSV is read twice. The first pass reads only the time column's
//! cells, for the rate the in-memory reader estimates (`(rows − 1) / (last −
//! first)`), which `--fs` must agree with unless `--force-rate`; `--fs` is
//! then the rate, as in memory. The second reads blocks of [`BLOCK`] rows and
//! checks every time against the uniform grid of the file's rate (half a
//! sample, as the in-memory reader; not with `--fs`, as in memory). A Vicon
//! export is also read twice (the section headers and the camera rate, then
//! the device rows), an MCAP file twice (the time origin, a pass that ends
//! at the first EMG block of a file spinelab wrote, then the EMG blocks), a
//! C3D file once; their rows' times are `start + i / rate`, as in memory,
//! and they are read on a thread of their own beside the filter
//! ([`super::sources`]). Every block goes through [`ZeroPhaseStream`]: the
//! outputs equal the in-memory command's to ~1e-14 of the signal's RMS (its
//! module docs say how; they are not always the same last digit, so the
//! in-memory path stays the default). The MVC file of `--mvc` is read whole
//! (it is short). Rows are written as they become final into a temporary
//! file beside the output, renamed over it at the end; an error removes it
//! and leaves any earlier output as it was.

use std::collections::VecDeque;

use super::emg_tool::{EmgArgs, OutStage, check_rate, emg_error, picked, references};
use super::files::Staged;
use super::{RunError, sources};
use crate::emg::{EmgCfg, EmgDesign, EmgError, EnvelopeDesign};
use crate::format::push_num;
use crate::ingest::tidy_csv::{TidyOptions, TidyStream};
use crate::ingest::{ErrorKind, IngestError};
use crate::model::{Channel, Signal};
use crate::signal::stream::{StreamOutput, ZeroPhaseStream};

/// Rows read per block.
pub const BLOCK: usize = 1 << 16;

/// The header's channels as a signal without samples (for `--channels`).
pub(super) fn header_signal(names: &[String], units: &[crate::units::Unit]) -> Signal {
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
    match (sources::time_column_rate(&a.input, opts)?, a.fs) {
        (Some(file), fs) => {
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
    /// The unit of each output column (the input's, or `%MVC`).
    units: Vec<String>,
}

fn plan(
    a: &EmgArgs,
    cfg: &EmgCfg,
    stage: OutStage,
    header: &Signal,
    d: &EmgDesign,
) -> Result<Plan, RunError> {
    let columns = match &a.channels {
        Some(want) => picked(&a.input, header, want)?,
        None => (0..header.channels.len()).collect(),
    };
    if columns.is_empty() {
        let kind = ErrorKind::Other("no channel columns".into());
        return Err(IngestError::file(&a.input, kind).into());
    }
    let names: Vec<String> = columns
        .iter()
        .map(|&c| header.channels[c].name.clone())
        .collect();
    let units: Vec<String> = columns
        .iter()
        .map(|&c| match stage {
            OutStage::PctMvc => super::emg_tool::PCT_MVC.to_string(),
            _ => header.channels[c].unit.declared.clone(),
        })
        .collect();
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
        columns
            .iter()
            .map(|&c| 1.0 / header.channels[c].unit.to_si)
            .collect()
    };
    Ok(Plan {
        output,
        columns,
        factors,
        names,
        units,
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

/// The filter stream and the staged output: blocks in, final rows out.
struct Sink<'a> {
    a: &'a EmgArgs,
    p: &'a Plan,
    /// The rate of the filter design, Hz.
    rate: f64,
    /// The time of the first sample, s (NaN until known), for the errors.
    t0: f64,
    zs: Option<ZeroPhaseStream>,
    out: Staged,
    /// The times of the rows not yet written (with a time column or a
    /// format's own time base).
    times: VecDeque<f64>,
    text: String,
    written: usize,
}

impl<'a> Sink<'a> {
    /// Stage the output and write its header (`t` first when `timed`).
    fn create(
        a: &'a EmgArgs,
        p: &'a Plan,
        d: &EmgDesign,
        rate: f64,
        timed: bool,
    ) -> Result<Self, RunError> {
        let mut out = Staged::create(&a.out)?;
        let mut header: Vec<String> = timed.then(|| "t".to_string()).into_iter().collect();
        header.extend(
            p.names
                .iter()
                .zip(&p.units)
                .map(|(n, u)| super::emg_tool::column_name(n, u)),
        );
        out.write(&(header.join(",") + "\n"))?;
        Ok(Sink {
            a,
            p,
            rate,
            t0: f64::NAN,
            zs: Some(ZeroPhaseStream::new(
                &d.bandpass,
                d.pad,
                p.output,
                p.columns.len(),
            )),
            out,
            times: VecDeque::new(),
            text: String::new(),
            written: 0,
        })
    }

    /// Filter a block of every channel of the file (`times`: those of its
    /// samples) and write the rows that became final.
    fn push(
        &mut self,
        block: &[Vec<f64>],
        times: impl IntoIterator<Item = f64>,
    ) -> Result<(), RunError> {
        self.times.extend(times);
        let chans: Vec<&[f64]> = self
            .p
            .columns
            .iter()
            .map(|&c| block[c].as_slice())
            .collect();
        let zs = self.zs.as_mut().expect("open until finished");
        let ready = zs
            .push(&chans)
            .map_err(|(c, e)| stream_error(self.a, self.p, c, e, self.rate, self.t0))?;
        self.write(&ready)
    }

    fn write(&mut self, rows: &[Vec<f64>]) -> Result<(), RunError> {
        self.text.clear();
        push_rows(&mut self.text, &mut self.times, rows, &self.p.factors);
        self.out.write(&self.text)?;
        self.written += rows.first().map_or(0, Vec::len);
        Ok(())
    }

    /// The end of the signal: its last rows, then the output in place; the
    /// rows written.
    fn finish(mut self) -> Result<usize, RunError> {
        let zs = self.zs.take().expect("open until finished");
        let rest = zs
            .finish()
            .map_err(|(c, e)| stream_error(self.a, self.p, c, e, self.rate, self.t0))?;
        self.write(&rest)?;
        let written = self.written;
        self.out.commit()?;
        Ok(written)
    }
}

/// Runs the command as a stream on a tidy CSV, a Vicon Nexus CSV, a C3D or
/// an MCAP file; returns the rows written.
pub fn run(a: &EmgArgs, cfg: &EmgCfg, stage: OutStage) -> Result<usize, RunError> {
    let format = crate::ingest::detect(&a.input)?;
    if format == crate::ingest::Format::TidyCsv {
        return run_tidy(a, cfg, stage);
    }
    let tidy = TidyOptions::default();
    let source = sources::open(&a.input, format, &tidy, sources::Others::Skip)?;
    run_timed(a, cfg, stage, source)
}

/// A format with its own time base: the rows' times are `start + i /
/// rate`, with `--fs` as the rate once it agrees.
///
/// The reading runs on a thread of its own ([`sources::pipe`]) while this
/// one filters, formats and writes; the blocks are gathered to at least
/// [`BLOCK`] samples before they are filtered, so that the rows are
/// formatted in parallel chunks however short the file's blocks (an MCAP
/// block is ~1000 samples).
fn run_timed(
    a: &EmgArgs,
    cfg: &EmgCfg,
    stage: OutStage,
    source: sources::Source,
) -> Result<usize, RunError> {
    let header = source.header;
    let mut rate = header.rate_hz;
    if let Some(fs) = a.fs {
        check_rate(&a.input, fs, rate, "analog rate", a.force_rate)?;
        rate = fs;
    }
    let d = EmgDesign::new(cfg, rate).map_err(|e| emg_error(&a.input, e))?;
    let p = plan(a, cfg, stage, &header, &d)?;
    let mut sink = Sink::create(a, &p, &d, rate, true)?;
    let channels = header.channels.len();
    sources::pipe(&a.input, source.feed, |blocks| {
        consume(&mut sink, blocks, rate, channels)
    })?;
    sink.finish()
}

/// Gather the blocks to at least [`BLOCK`] samples and push them, with
/// their times, through the sink.
fn consume(
    sink: &mut Sink<'_>,
    blocks: &mut dyn Iterator<Item = (Vec<Vec<f64>>, f64)>,
    rate: f64,
    channels: usize,
) -> Result<(), RunError> {
    let mut gathered: Vec<Vec<f64>> = vec![Vec::new(); channels];
    let (mut taken, mut start) = (0usize, f64::NAN);
    let mut flush = |gathered: &mut Vec<Vec<f64>>, start: f64| -> Result<(), RunError> {
        let n = gathered.first().map_or(0, Vec::len);
        let clock = Signal {
            rate_hz: rate,
            start_s: start,
            channels: Vec::new(),
        };
        sink.t0 = start;
        sink.push(gathered, (taken..taken + n).map(|i| clock.time_of(i)))?;
        taken += n;
        gathered.iter_mut().for_each(Vec::clear);
        Ok(())
    };
    for (block, start_s) in blocks {
        start = start_s;
        for (g, b) in gathered.iter_mut().zip(block) {
            g.extend_from_slice(&b);
        }
        if gathered.first().map_or(0, Vec::len) >= BLOCK {
            flush(&mut gathered, start)?;
        }
    }
    if gathered.first().is_some_and(|g| !g.is_empty()) {
        flush(&mut gathered, start)?;
    }
    Ok(())
}

/// A tidy CSV: its time column (when it has one) checked against the grid
/// and written as the rows' times.
fn run_tidy(a: &EmgArgs, cfg: &EmgCfg, stage: OutStage) -> Result<usize, RunError> {
    let opts = TidyOptions {
        rate_hz: a.fs,
        ..TidyOptions::default()
    };
    let rate = rate_of(a, &opts)?;
    let d = EmgDesign::new(cfg, rate).map_err(|e| emg_error(&a.input, e))?;
    let mut s = TidyStream::open(&a.input, &opts)?;
    let (names, units) = s.channels();
    let p = plan(a, cfg, stage, &header_signal(names, units), &d)?;
    let mut sink = Sink::create(a, &p, &d, rate, s.time_column().is_some())?;
    // the grid is the file's own rate's; with --fs the in-memory reader
    // takes the rate as given and checks no grid
    let mut clock = sources::TidyClock::new(&s, a.fs.is_none().then_some(rate));
    while let Some(b) = s.next_block(BLOCK)? {
        clock.check(&a.input, &b)?;
        if s.time_column().is_some() {
            sink.t0 = clock.t0;
        }
        sink.push(&b.channels, b.time.iter().copied())?;
    }
    sink.finish()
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
