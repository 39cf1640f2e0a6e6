//! The `spinelab` command: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// From lumbar-exoskeleton study recordings to the statistics a paper reports.
#[derive(Debug, Parser)]
#[command(name = "spinelab", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Show what a file holds: format, sections, rates, frames, channels, gaps.
    Inspect {
        /// A Vicon Nexus CSV export or a tidy CSV.
        file: PathBuf,
        /// Print one JSON object (see the README for its shape).
        #[arg(long)]
        json: bool,
        /// Keep `Subject:` prefixes of marker names.
        #[arg(long)]
        keep_prefix: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit_code(&e))
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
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
    }
    Ok(ExitCode::SUCCESS)
}

/// 2 for bad input (a file or configuration that cannot be used), 1 otherwise.
fn exit_code(err: &anyhow::Error) -> u8 {
    let bad_input = err.chain().any(|e| {
        e.is::<spinelab::ingest::IngestError>() || e.is::<spinelab::pipeline::ConfigError>()
    });
    if bad_input { 2 } else { 1 }
}
