//! The command line: `xsect info|run|export|preview`, one module per
//! command ([`info`], [`run`], [`export`], [`preview`]). This layer parses
//! the arguments (clap), calls the library and maps the outcome to an exit
//! code; nothing in the library imports it.
//!
//! Exit codes (documented in README.md):
//! * 0 — done;
//! * 1 — error (bad input, I/O, refused resume, a foreign or locked OUTDIR,
//!   …; also an internal error, a bug: [`crate::Error::Internal`]);
//! * 2 — usage error (bad flags; clap's own code);
//! * 3 — the run finished but some slices failed (see `summary.json`);
//! * 130 / 143 — `xsect run` stopped by SIGINT / SIGTERM at a checkpoint
//!   (128 + the signal; the message gives the command that resumes;
//!   `signals`).

pub mod export;
pub mod info;
pub mod preview;
pub mod run;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::run::RunReport;

/// Exit code: the run finished, but some slices failed.
pub const EXIT_FAILED_SLICES: u8 = 3;

/// What a subcommand reports back to `main`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Everything done.
    Done,
    /// Finished, but some slices failed.
    FailedSlices,
}

impl Outcome {
    /// Done, or finished with failed slices.
    pub fn of(report: &RunReport) -> Outcome {
        if report.summary.failed_slices > 0 {
            Outcome::FailedSlices
        } else {
            Outcome::Done
        }
    }
}

/// xsect: point clouds to CAD cross-section curves.
#[derive(Debug, Parser)]
#[command(name = "xsect", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Describe a point-cloud file: format, counts, bounds, spacing.
    Info(info::InfoArgs),
    /// Slice a cloud and write cross-section curves.
    Run(run::RunArgs),
    /// Convert an existing curves.jsonl to CAD / visual formats.
    Export(export::ExportArgs),
    /// Render one slice to SVG without running the whole job.
    Preview(preview::PreviewArgs),
}

/// Parses the command line, runs the subcommand and maps the outcome to an exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info(a) => info::main(&a),
        Command::Run(a) => run::main(&a),
        Command::Export(a) => export::main(&a),
        Command::Preview(a) => preview::main(&a),
    };
    match result {
        Ok(Outcome::Done) => ExitCode::SUCCESS,
        Ok(Outcome::FailedSlices) => ExitCode::from(EXIT_FAILED_SLICES),
        Err(e) => {
            if matches!(e, crate::Error::Interrupted { .. }) {
                crate::progress::stderr_line(&format!("xsect: {e}"));
            } else {
                crate::progress::stderr_line(&format!("xsect: error: {e}"));
            }
            match e {
                crate::Error::Usage { .. } => ExitCode::from(2),
                crate::Error::Interrupted { signal, .. } => {
                    ExitCode::from(crate::signals::exit_code(signal))
                }
                _ => ExitCode::from(1),
            }
        }
    }
}
