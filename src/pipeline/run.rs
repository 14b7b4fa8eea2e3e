//! `xsect run`: slice a cloud and write curves.

use std::path::PathBuf;

use crate::cli::Outcome;
use crate::Result;

/// Arguments of `xsect run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The point-cloud file.
    pub input: PathBuf,
    /// Output directory.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
}

/// Runs `xsect run`.
pub fn main(args: &RunArgs) -> Result<Outcome> {
    Err(crate::Error::usage(
        format!("run is not built yet ({})", args.input.display()),
        "development build",
    ))
}
