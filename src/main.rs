//! The `spinelab` command: parses arguments and calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod progress;

use anyhow::Context;
use clap::{Parser, Subcommand};
use spinelab::format::count;
use spinelab::ingest::IngestCfg;
use spinelab::run::emg_tool::{EmgArgs, OutStage};
use spinelab::run::{self, Progress, Quiet, RunError, RunOptions};

/// From lumbar-exoskeleton study recordings to the statistics a paper reports.
///
/// A study folder holds one folder per subject session (session.toml plus the
/// trial files: Vicon Nexus CSV exports, C3D files, MCAP files or tidy CSV).
/// `spinelab run STUDY` processes every session — EMG band-pass,
/// rectification, RMS, %MVC; marker gap filling, filtering, sagittal angles
/// and cycles; Gordon joint torques — then compares exo vs no exo per muscle
/// and load with normality tests and paired tests, and writes tables,
/// figures, a methods text and provenance. Every parameter is in the pipeline
/// file (default: the built-in lumbar-exo, as pipelines/lumbar-exo.toml).
/// Files or folders a run does not use are named in warnings.
#[derive(Debug, Parser)]
#[command(name = "spinelab", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Process every session of a study, then the statistics.
    Run(RunArgs),
    /// Process one session folder (its metrics, MVC audit, QC and curves).
    ///
    /// Sessions are independent jobs: several process commands (one per
    /// session, in any order, at the same time) may write into one --out,
    /// then `spinelab stats OUT` gives the outputs `run` would have written
    /// (tools/slurm-array.sh does this as a Slurm array).
    Process(ProcessArgs),
    /// Rebuild the statistics of a run's output folder from OUT/sessions/*/.
    ///
    /// With the sessions' provenance.json (written by run and process), the
    /// tables, figures, METHODS.md and provenance.json are rewritten, the same
    /// bytes run writes for those sessions; otherwise only tables/. Trials
    /// that failed when their session was processed are listed and make the
    /// exit status non-zero after the outputs are written, as with run.
    Stats {
        /// A run's output folder (or one that `process` wrote sessions into).
        out: PathBuf,
        /// Use a pipeline whose processing settings differ from those the
        /// sessions were processed with, and replace files in OUT's
        /// tables/, figures/ and summary files that spinelab has no record
        /// of writing.
        #[arg(long)]
        force: bool,
        /// Pipeline file or built-in name (default: the one recorded in
        /// OUT/provenance.json, else lumbar-exo).
        #[arg(long)]
        pipeline: Option<PathBuf>,
        /// No summary line (warnings and errors are still printed).
        #[arg(long, short)]
        quiet: bool,
    },
    /// The EMG chain on one file (tidy CSV, Vicon CSV, C3D, MCAP, Delsys CSV): band-pass, rectify, moving RMS, %MVC.
    Emg(EmgCli),
    /// Show what a file holds: format, sections, rates, frames, channels, gaps.
    ///
    /// Vicon Nexus CSV, tidy CSV, C3D (points and analogs, any encoding),
    /// Delsys Trigno Discover and EMGworks CSV (one section per rate; units
    /// assumed where the file gives none and channels not read are listed)
    /// and MCAP. For MCAP: profile, schemas, channels with their message
    /// counts, time range, rates and time gaps; topics spinelab does not read
    /// are listed.
    Inspect {
        /// A Vicon Nexus CSV export, a tidy CSV, a Delsys CSV export, a C3D or
        /// an MCAP file.
        file: PathBuf,
        /// Print one JSON object (see the README for its shape).
        #[arg(long)]
        json: bool,
        /// Keep `Subject:` prefixes of marker names.
        #[arg(long)]
        keep_prefix: bool,
    },
    /// Write a trial as MCAP (the spinelab JSON profile: chunked, zstd, with
    /// summary and message indexes) or as C3D (Intel, float samples, points in
    /// mm), from any file spinelab reads.
    Convert {
        /// A Vicon Nexus CSV export, a tidy CSV, a Delsys CSV export, a C3D or
        /// an MCAP file.
        input: PathBuf,
        /// The file to write: `.mcap` (the spinelab JSON profile) or `.c3d`;
        /// any other extension is refused, and so is the input itself.
        output: PathBuf,
        /// Keep `Subject:` prefixes of marker names.
        #[arg(long)]
        keep_prefix: bool,
        /// Replace OUTPUT if it exists.
        #[arg(long)]
        force: bool,
        /// Read and write a block at a time, in memory bounded whatever the
        /// recording's length: the analog channels only (a file that also
        /// holds markers is refused); the same bytes as without --stream.
        /// Tidy CSV, Vicon Nexus CSV, C3D and MCAP inputs (not Delsys).
        #[arg(long)]
        stream: bool,
    },
    /// Write a synthetic study with known truth (truth.json).
    Synth(SynthArgs),
    /// Synthesise an 8-subject study, run it, print the main table.
    Demo {
        /// Where to put the study and the outputs (default: a new temporary
        /// folder; a given one must be new or empty, unless --force).
        dir: Option<PathBuf>,
        /// Write into DIR even if it is not empty.
        #[arg(long)]
        force: bool,
        /// Random seed of the synthetic study.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// No progress or QC lines (the table and the summary are printed).
        #[arg(long, short)]
        quiet: bool,
    },
}

/// `spinelab run`.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Study folder (one subfolder with a session.toml per subject).
    study: PathBuf,
    /// Pipeline file or built-in name (lumbar-exo, gordon-spine); default:
    /// study.toml's `pipeline`, else lumbar-exo.
    #[arg(long)]
    pipeline: Option<PathBuf>,
    /// Output folder. It records what spinelab wrote there (.spinelab-out):
    /// a rerun replaces those files and removes the ones it no longer
    /// writes, and leaves every other file alone; a folder holding other
    /// files and no record is refused, and so is one another spinelab
    /// command is writing into. Nothing is written unless the run has at
    /// least one trial's results.
    #[arg(long, default_value = "spinelab-out")]
    out: PathBuf,
    /// Write into --out even where it holds files spinelab has no record of
    /// writing (replacing those of an output's name).
    #[arg(long)]
    force: bool,
    /// Also write per-trial signals (sessions/<id>/signals/): angles,
    /// segment angles, torques and loads at the marker rate, with the EMG
    /// envelopes sampled at the camera frames.
    #[arg(long)]
    signals: bool,
    /// Treat every warning (an unused file, a folder without session.toml,
    /// a table pattern that matches nothing) as an error.
    #[arg(long)]
    strict: bool,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

/// `spinelab process`.
#[derive(Debug, clap::Args)]
struct ProcessArgs {
    /// Session folder with a session.toml.
    session: PathBuf,
    /// Pipeline file or built-in name (default: the study.toml `pipeline` of
    /// the folder above the session, as `run` would use, else lumbar-exo).
    #[arg(long)]
    pipeline: Option<PathBuf>,
    /// Output folder: this command owns OUT/sessions/<subject>/, whose files
    /// of an earlier process or run it replaces or removes (those recorded
    /// in OUT/.spinelab-out; any other file is left alone).
    #[arg(long, default_value = "spinelab-out")]
    out: PathBuf,
    /// Write into --out even where it holds files spinelab has no record of
    /// writing (replacing those of an output's name).
    #[arg(long)]
    force: bool,
    /// Also write per-trial signals at the marker rate (the EMG envelopes
    /// sampled at the camera frames).
    #[arg(long)]
    signals: bool,
    /// Treat every warning (an unused file) as an error.
    #[arg(long)]
    strict: bool,
    /// No summary line.
    #[arg(long, short)]
    quiet: bool,
}

/// `spinelab emg`.
#[derive(Debug, clap::Args)]
struct EmgCli {
    /// Input: a tidy CSV (optional `t` column in s, one column per channel),
    /// or the analog channels of a Vicon Nexus CSV, C3D or MCAP file, or a
    /// Delsys Trigno Discover / EMGworks CSV export.
    input: PathBuf,
    /// The channels to process, by full name or component (e.g. TES,LES);
    /// all of the file's analog channels when left out (for a Delsys export:
    /// the channels of the rate with the most EMG channels; named channels
    /// must share one rate).
    #[arg(long, value_delimiter = ',')]
    channels: Option<Vec<String>>,
    /// Sample rate in Hz (required for a tidy CSV without a time column;
    /// otherwise it must agree with the file's own rate unless --force-rate).
    #[arg(long)]
    fs: Option<f64>,
    /// Use --fs even where the file's time column or rate says otherwise.
    #[arg(long)]
    force_rate: bool,
    /// Read the input block by block, in memory bounded whatever the
    /// recording's length: a tidy CSV, a Vicon Nexus CSV (its Devices
    /// section), a C3D file or an MCAP file (its EMG stream, whose blocks
    /// must be in time order); Delsys exports are read whole, with a note. The CSVs and
    /// MCAP are read twice (the rate or the time origin first); the outputs
    /// equal the in-memory ones to ~1e-14 of the signal's RMS, not always to
    /// the last digit.
    #[arg(long)]
    stream: bool,
    /// Band-pass edges in Hz.
    #[arg(long, num_args = 2, value_names = ["LO", "HI"], default_values_t = [20.0, 450.0])]
    band: Vec<f64>,
    /// Butterworth order N (the band-pass has 2N poles).
    #[arg(long, default_value_t = 4)]
    order: usize,
    /// Moving RMS window in ms (centred).
    #[arg(long, default_value_t = 50.0)]
    rms_ms: f64,
    /// MVC file (any format) with channels of the same names: %MVC = 100 x
    /// envelope / the MVC reference of each channel.
    #[arg(long)]
    mvc: Option<PathBuf>,
    /// How the MVC reference is read off the MVC envelope: the largest mean
    /// over --mvc-window-ms (as the pipelines), or its maximum.
    #[arg(long, value_enum, default_value_t = run::emg_tool::MvcRule::BestWindow)]
    mvc_rule: run::emg_tool::MvcRule,
    /// Window of the best-window MVC rule, ms.
    #[arg(long, default_value_t = 500.0)]
    mvc_window_ms: f64,
    /// Stage to write (default: pct-mvc with --mvc, else rms).
    #[arg(long, value_enum)]
    stage: Option<OutStage>,
    /// Output CSV (`.csv`; never the input; an existing file only with --force).
    #[arg(long)]
    out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    force: bool,
}

/// `spinelab synth`.
#[derive(Debug, clap::Args)]
struct SynthArgs {
    /// Folder to write the study into (new or empty, unless --force).
    dir: PathBuf,
    /// Write into DIR even if it is not empty (files of the same names are replaced).
    #[arg(long)]
    force: bool,
    /// File format of the trials: Vicon Nexus CSV, MCAP (JSON profile) or C3D.
    #[arg(long, value_enum, default_value_t = TrialFormat::Csv)]
    format: TrialFormat,
    /// Number of subjects.
    #[arg(long, default_value_t = 8)]
    subjects: usize,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Repetitions per condition.
    #[arg(long, default_value_t = 6)]
    reps: u32,
    /// Hand loads in kg.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 8.0])]
    loads: Vec<f64>,
    /// Camera rate in Hz.
    #[arg(long, default_value_t = 200.0)]
    marker_rate: f64,
    /// Duration of the flexion and of the extension phase in s.
    #[arg(long, default_value_t = 2.0)]
    phase_s: f64,
    /// Standing before and after the stoop in s.
    #[arg(long, default_value_t = 0.75)]
    standing_s: f64,
    /// One MVC trial per subject for all muscles instead of one per muscle.
    #[arg(long)]
    single_mvc: bool,
    /// No summary line.
    #[arg(long, short)]
    quiet: bool,
}

/// Trial file format of `synth`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum TrialFormat {
    /// Vicon Nexus CSV exports.
    Csv,
    /// MCAP, the spinelab JSON profile.
    Mcap,
    /// C3D (Intel, float samples).
    C3d,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            for line in one_line(&e).lines() {
                eprintln!("error: {line}");
            }
            ExitCode::from(exit_code(&e))
        }
    }
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Process(a) => cmd_process(a),
        Command::Stats {
            out,
            pipeline,
            force,
            quiet,
        } => cmd_stats(&out, pipeline.as_deref(), force, quiet),
        Command::Emg(a) => cmd_emg(a),
        Command::Inspect {
            file,
            json,
            keep_prefix,
        } => cmd_inspect(&file, json, keep_prefix),
        Command::Convert {
            input,
            output,
            keep_prefix,
            force,
            stream,
        } => cmd_convert(&input, &output, keep_prefix, force, stream),
        Command::Synth(a) => cmd_synth(a),
        Command::Demo {
            dir,
            seed,
            force,
            quiet,
        } => cmd_demo(dir, seed, force, quiet),
    }
}

/// An error when some sessions or trials failed.
fn incomplete(failures: &[spinelab::outcome::Failure]) -> anyhow::Result<()> {
    match run::failure_summary(failures) {
        Some(s) => Err(RunError::Incomplete(s).into()),
        None => Ok(()),
    }
}

fn warn(warnings: &[spinelab::outcome::Warning]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

/// One line per flagged QC item and load: the flagged trials per condition.
fn qc_summary(qc: &[spinelab::outcome::QcCount]) {
    for pair in qc.chunks(2) {
        let [no, yes] = pair else { continue };
        eprintln!(
            "spinelab: QC {} {} at {} kg: {}/{} trials flagged with exo, {}/{} without",
            no.name,
            no.item,
            spinelab::format::fixed(no.load_kg, 1),
            yes.flagged,
            yes.trials,
            no.flagged,
            no.trials
        );
    }
}

fn cmd_run(a: RunArgs) -> anyhow::Result<()> {
    let p = run::resolve_pipeline(a.pipeline.as_deref(), Some(&a.study))?;
    let opts = RunOptions {
        out: a.out,
        signals: a.signals,
        base: None,
        strict: a.strict,
        force: a.force,
    };
    let terminal = progress::Terminal::default();
    let shown: &dyn Progress = if a.quiet { &Quiet } else { &terminal };
    let r = run::run_study(&a.study, &p, &opts, shown)?;
    warn(&r.warnings);
    if !a.quiet {
        qc_summary(&r.qc);
        eprintln!(
            "spinelab: {}, {}; outputs in {}",
            count(r.sessions.len(), "session", "sessions"),
            count(r.trials(), "trial", "trials"),
            opts.out.display()
        );
    }
    incomplete(&r.failures)
}

fn cmd_process(a: ProcessArgs) -> anyhow::Result<()> {
    let p = run::resolve_pipeline(a.pipeline.as_deref(), a.session.parent())?;
    let opts = RunOptions {
        out: a.out,
        signals: a.signals,
        base: None,
        strict: a.strict,
        force: a.force,
    };
    let s = run::run_session(&a.session, &p, &opts)?;
    warn(&s.warnings);
    if !a.quiet {
        eprintln!(
            "spinelab: {}: {}; outputs in {}",
            s.subject.id,
            count(s.trials.len(), "trial", "trials"),
            opts.out.join("sessions").join(&s.subject.id).display()
        );
    }
    incomplete(&s.failures)
}

fn cmd_stats(out: &Path, pipeline: Option<&Path>, force: bool, quiet: bool) -> anyhow::Result<()> {
    let p = match pipeline {
        Some(path) => run::read_pipeline(path)?,
        None => run::readback::recorded_pipeline(out)?,
    };
    let r = run::stats_from_out(out, &p, force)?;
    let what = if r.tables_only && p.spm.enabled {
        "tables only: the session folders have no provenance.json (nor the curves the curve tests read: tables/spm* left out, figures/ left as they were)"
    } else if r.tables_only {
        "tables only: the session folders have no provenance.json"
    } else {
        "tables, figures, METHODS.md and provenance.json"
    };
    if !quiet {
        eprintln!(
            "spinelab: {} from {}: {what}, in {}",
            count(r.tables.len(), "table", "tables"),
            count(r.sessions, "session", "sessions"),
            out.display()
        );
    }
    // trials that failed when the sessions were processed: as `run` ends
    incomplete(&r.failures)
}

fn cmd_emg(a: EmgCli) -> anyhow::Result<()> {
    let args = EmgArgs {
        input: a.input,
        channels: a.channels,
        fs: a.fs,
        force_rate: a.force_rate,
        stream: a.stream,
        band: [a.band[0], a.band[1]],
        order: a.order,
        rms_ms: a.rms_ms,
        mvc: a.mvc,
        mvc_rule: a.mvc_rule,
        mvc_window_ms: a.mvc_window_ms,
        stage: a.stage,
        out: a.out,
        force: a.force,
    };
    let done = run::emg_tool::run(&args)?;
    if let Some(note) = &done.read_whole {
        eprintln!("note: {note}");
    }
    eprintln!(
        "spinelab: {} rows written to {}",
        done.rows,
        args.out.display()
    );
    Ok(())
}

fn ingest_cfg(keep_prefix: bool) -> IngestCfg {
    IngestCfg {
        keep_subject_prefix: keep_prefix,
        ..Default::default()
    }
}

fn cmd_inspect(file: &Path, json: bool, keep_prefix: bool) -> anyhow::Result<()> {
    let info = spinelab::ingest::inspect::inspect(file, &ingest_cfg(keep_prefix))?;
    if json {
        println!("{}", serde_json::to_string(&info)?);
    } else {
        print!("{}", info.to_text());
    }
    Ok(())
}

fn cmd_convert(
    input: &Path,
    output: &Path,
    keep_prefix: bool,
    force: bool,
    stream: bool,
) -> anyhow::Result<()> {
    let cfg = ingest_cfg(keep_prefix);
    let c = if stream {
        run::convert::convert_stream(input, output, &cfg, force)?
    } else {
        run::convert::convert(input, output, &cfg, force)?
    };
    let part = |what: &str, p: Option<(usize, usize)>, unit: &str| {
        p.map(|(n, k)| format!("{n} {what} x {k} {unit}"))
    };
    let parts: Vec<String> = [
        part("analog channels", c.emg, "samples"),
        part("markers", c.markers, "frames"),
    ]
    .into_iter()
    .flatten()
    .collect();
    eprintln!(
        "spinelab: {} written ({})",
        output.display(),
        parts.join(", ")
    );
    Ok(())
}

fn cmd_synth(a: SynthArgs) -> anyhow::Result<()> {
    let opts = spinelab::synth::SynthOptions {
        subjects: a.subjects,
        seed: a.seed,
        reps: a.reps,
        loads: a.loads,
        marker_rate: a.marker_rate,
        phase_s: a.phase_s,
        standing_s: a.standing_s,
        single_mvc: a.single_mvc,
        ..Default::default()
    };
    let (dir, force) = (a.dir.as_path(), a.force);
    let mut s = spinelab::synth::synthesize(&opts);
    match a.format {
        TrialFormat::Csv => {}
        TrialFormat::Mcap => s.files = run::convert::study_to_mcap(s.files)?,
        TrialFormat::C3d => s.files = run::convert::study_to_c3d(s.files)?,
    }
    run::synth(dir, &s.files, force)?;
    if !a.quiet {
        eprintln!(
            "spinelab: {} files written to {} (truth in truth.json)",
            s.files.len(),
            dir.display()
        );
    }
    Ok(())
}

fn cmd_demo(dir: Option<PathBuf>, seed: u64, force: bool, quiet: bool) -> anyhow::Result<()> {
    let dir = dir.unwrap_or_else(|| {
        std::env::temp_dir().join(format!("spinelab-demo-{}", std::process::id()))
    });
    let opts = spinelab::synth::SynthOptions {
        seed,
        ..Default::default()
    };
    let start = std::time::Instant::now();
    let terminal = progress::Terminal::default();
    let shown: &dyn Progress = if quiet { &Quiet } else { &terminal };
    let (r, out) = run::demo(&dir, &opts, shown, force)?;
    let elapsed = start.elapsed();
    warn(&r.warnings);
    if !quiet {
        qc_summary(&r.qc);
    }
    if let Some(t) = r.tables.first() {
        let main_table = out.join("tables").join(format!("{}.md", t.name));
        print!(
            "{}",
            std::fs::read_to_string(main_table).context("reading the main table")?
        );
    }
    println!(
        "\n{} subjects, {} trials processed in {:.2} s.\nStudy: {}\nOutputs: {} (tables/, figures/, METHODS.md, provenance.json)",
        r.sessions.len(),
        r.trials(),
        elapsed.as_secs_f64(),
        dir.join("study").display(),
        out.display()
    );
    incomplete(&r.failures)
}

/// The error and its causes, each cause once (the typed errors
/// already quote their source in their own message).
fn one_line(err: &anyhow::Error) -> String {
    let mut msg = err.to_string();
    for cause in err.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}

/// 2 for bad input (a file or configuration that cannot be used), 1 otherwise.
fn exit_code(err: &anyhow::Error) -> u8 {
    let bad_input = err.chain().any(|e| {
        e.is::<spinelab::ingest::IngestError>()
            || e.is::<spinelab::config::ConfigError>()
            || e.is::<spinelab::outcome::Cause>()
            || e.downcast_ref::<RunError>()
                .is_some_and(RunError::is_bad_input)
    });
    if bad_input { 2 } else { 1 }
}
