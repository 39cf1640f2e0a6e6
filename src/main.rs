//! The `spinelab` command: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use spinelab::pipeline::emg_tool::{EmgArgs, OutStage};
use spinelab::pipeline::runner::{self, RunError, RunOptions};

/// From lumbar-exoskeleton study recordings to the statistics a paper reports.
///
/// A study folder holds one folder per subject session (session.toml plus the
/// trial files: Vicon Nexus CSV exports or tidy CSV). `spinelab run STUDY`
/// processes every session — EMG band-pass, rectification, RMS, %MVC; marker
/// gap filling, filtering, sagittal angles and cycles; Gordon joint torques —
/// then compares exo vs no exo per muscle and load with normality tests and
/// paired tests, and writes tables, figures, a methods text and provenance.
/// Every parameter is in the pipeline file (default: pipelines/lumbar-exo.toml).
#[derive(Debug, Parser)]
#[command(name = "spinelab", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Process every session of a study, then the statistics.
    Run {
        /// Study folder (one subfolder with a session.toml per subject).
        study: PathBuf,
        /// Pipeline file (default: study.toml's `pipeline`, else lumbar-exo).
        #[arg(long)]
        pipeline: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "spinelab-out")]
        out: PathBuf,
        /// Also write full-rate signals per trial (sessions/<id>/signals/).
        #[arg(long)]
        signals: bool,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Process one session folder (its metrics, MVC audit, QC and curves).
    Process {
        /// Session folder with a session.toml.
        session: PathBuf,
        /// Pipeline file (default: lumbar-exo).
        #[arg(long)]
        pipeline: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "spinelab-out")]
        out: PathBuf,
        /// Also write full-rate signals per trial.
        #[arg(long)]
        signals: bool,
    },
    /// Regenerate OUT/tables/ from OUT/sessions/*/trials.csv alone.
    Stats {
        /// A run's output folder.
        out: PathBuf,
        /// Pipeline file (default: the one recorded in OUT/provenance.json, else lumbar-exo).
        #[arg(long)]
        pipeline: Option<PathBuf>,
    },
    /// The EMG chain on a tidy CSV: band-pass, rectify, moving RMS, %MVC.
    Emg {
        /// Tidy CSV: optional `t` column (s), one column per channel.
        input: PathBuf,
        /// Sample rate in Hz (required without a time column).
        #[arg(long)]
        fs: Option<f64>,
        /// Band-pass edges in Hz.
        #[arg(long, num_args = 2, value_names = ["LO", "HI"], default_values_t = [20.0, 450.0])]
        band: Vec<f64>,
        /// Butterworth order N (the band-pass has 2N poles).
        #[arg(long, default_value_t = 4)]
        order: usize,
        /// Moving RMS window in ms (centred).
        #[arg(long, default_value_t = 50.0)]
        rms_ms: f64,
        /// MVC tidy CSV with the same columns: %MVC = 100 x envelope / its peak.
        #[arg(long)]
        mvc: Option<PathBuf>,
        /// Stage to write (default: pct-mvc with --mvc, else rms).
        #[arg(long, value_enum)]
        stage: Option<OutStage>,
        /// Output CSV.
        #[arg(long)]
        out: PathBuf,
    },
    /// Show what a file holds: format, sections, rates, frames, channels, gaps.
    ///
    /// For MCAP: profile, schemas, channels with their message counts, time
    /// range, rates and time gaps; topics spinelab does not read are listed.
    Inspect {
        /// A Vicon Nexus CSV export, a tidy CSV or an MCAP file.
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
        /// A Vicon Nexus CSV export, a tidy CSV, a C3D or an MCAP file.
        input: PathBuf,
        /// The file to write: C3D when it ends in `.c3d`, else MCAP.
        output: PathBuf,
        /// Keep `Subject:` prefixes of marker names.
        #[arg(long)]
        keep_prefix: bool,
    },
    /// Write a synthetic study with known truth (truth.json).
    Synth {
        /// Folder to write the study into.
        dir: PathBuf,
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
    },
    /// Synthesise an 8-subject study, run it, print the main table.
    Demo {
        /// Where to put the study and the outputs (default: a temporary folder).
        dir: Option<PathBuf>,
        /// Random seed of the synthetic study.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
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
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run {
            study,
            pipeline,
            out,
            signals,
            quiet,
        } => {
            let p = runner::resolve_pipeline(pipeline.as_deref(), Some(&study))?;
            let opts = RunOptions {
                out: out.clone(),
                signals,
                progress: !quiet,
                base: None,
            };
            let r = runner::run_study(&study, &p, &opts)?;
            let trials: usize = r.sessions.iter().map(|s| s.curves.len()).sum();
            eprintln!(
                "spinelab: {} sessions, {trials} trials; outputs in {}",
                r.sessions.len(),
                out.display()
            );
            if let Some(s) = runner::failure_summary(&r.failures) {
                return Err(RunError::Incomplete(s).into());
            }
        }
        Command::Process {
            session,
            pipeline,
            out,
            signals,
        } => {
            let p = runner::resolve_pipeline(pipeline.as_deref(), None)?;
            let opts = RunOptions {
                out: out.clone(),
                signals,
                progress: false,
                base: None,
            };
            let s = runner::run_session(&session, &p, &opts)?;
            eprintln!(
                "spinelab: {}: {} trials; outputs in {}",
                s.subject.id,
                s.curves.len(),
                out.join("sessions").join(&s.subject.id).display()
            );
            if let Some(f) = runner::failure_summary(&s.failures) {
                return Err(RunError::Incomplete(f).into());
            }
        }
        Command::Stats { out, pipeline } => {
            let p = match pipeline {
                Some(path) => spinelab::pipeline::Pipeline::from_file(&path)?,
                None => recorded_pipeline(&out)?,
            };
            let tables = runner::stats_from_out(&out, &p)?;
            eprintln!(
                "spinelab: {} tables in {}",
                tables.len(),
                out.join("tables").display()
            );
        }
        Command::Emg {
            input,
            fs,
            band,
            order,
            rms_ms,
            mvc,
            stage,
            out,
        } => {
            let args = EmgArgs {
                input,
                fs,
                band: [band[0], band[1]],
                order,
                rms_ms,
                mvc,
                stage,
                out,
            };
            let rows = spinelab::pipeline::emg_tool::run(&args)?;
            eprintln!("spinelab: {rows} rows written to {}", args.out.display());
        }
        Command::Inspect {
            file,
            json,
            keep_prefix,
        } => {
            let cfg = spinelab::pipeline::config::IngestCfg {
                keep_subject_prefix: keep_prefix,
                ..Default::default()
            };
            let info = spinelab::ingest::inspect::inspect(&file, &cfg)?;
            if json {
                println!("{}", serde_json::to_string(&info)?);
            } else {
                print!("{}", info.to_text());
            }
        }
        Command::Convert {
            input,
            output,
            keep_prefix,
        } => {
            let cfg = spinelab::pipeline::config::IngestCfg {
                keep_subject_prefix: keep_prefix,
                ..Default::default()
            };
            let c = spinelab::pipeline::convert::convert(&input, &output, &cfg)?;
            let part = |what: &str, p: Option<(usize, usize)>, unit: &str| {
                p.map(|(n, k)| format!("{n} {what} x {k} {unit}"))
            };
            let parts: Vec<String> = [
                part("EMG channels", c.emg, "samples"),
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
        }
        Command::Synth {
            dir,
            format,
            subjects,
            seed,
            reps,
            loads,
            marker_rate,
            phase_s,
            standing_s,
            single_mvc,
        } => {
            let opts = spinelab::synth::SynthOptions {
                subjects,
                seed,
                reps,
                loads,
                marker_rate,
                phase_s,
                standing_s,
                single_mvc,
                ..Default::default()
            };
            let mut s = spinelab::synth::synthesize(&opts);
            match format {
                TrialFormat::Csv => {}
                TrialFormat::Mcap => s.files = spinelab::pipeline::convert::study_to_mcap(s.files)?,
                TrialFormat::C3d => s.files = spinelab::pipeline::convert::study_to_c3d(s.files)?,
            }
            runner::write_files(&dir, &s.files)?;
            eprintln!(
                "spinelab: {} files written to {} (truth in truth.json)",
                s.files.len(),
                dir.display()
            );
        }
        Command::Demo { dir, seed } => {
            let dir = dir.unwrap_or_else(|| {
                std::env::temp_dir().join(format!("spinelab-demo-{}", std::process::id()))
            });
            let opts = spinelab::synth::SynthOptions {
                seed,
                ..Default::default()
            };
            let start = std::time::Instant::now();
            let (r, out) = runner::demo(&dir, &opts, true)?;
            let elapsed = start.elapsed();
            if let Some(t) = r.tables.first() {
                print!(
                    "{}",
                    std::fs::read_to_string(out.join("tables").join(format!("{}.md", t.name)))
                        .context("reading the main table")?
                );
            }
            let trials: usize = r.sessions.iter().map(|s| s.curves.len()).sum();
            println!(
                "\n{} subjects, {trials} trials processed in {:.2} s.\nStudy: {}\nOutputs: {} (tables/, figures/, METHODS.md, provenance.json)",
                r.sessions.len(),
                elapsed.as_secs_f64(),
                dir.join("study").display(),
                out.display()
            );
            if let Some(s) = runner::failure_summary(&r.failures) {
                return Err(RunError::Incomplete(s).into());
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The pipeline recorded in a run's provenance.json, else the default.
fn recorded_pipeline(out: &std::path::Path) -> anyhow::Result<spinelab::pipeline::Pipeline> {
    let path = out.join("provenance.json");
    if !path.is_file() {
        return Ok(spinelab::pipeline::Pipeline::default());
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let p: spinelab::pipeline::Pipeline = serde_json::from_value(doc["pipeline"].clone())
        .with_context(|| format!("{}: the recorded pipeline", path.display()))?;
    p.validate(&path)?;
    Ok(p)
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
            || e.is::<spinelab::pipeline::ConfigError>()
            || e.downcast_ref::<RunError>()
                .is_some_and(RunError::is_bad_input)
    });
    if bad_input { 2 } else { 1 }
}
