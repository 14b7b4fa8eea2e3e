//! `xsect preview`: render one slice without running the whole job.

use std::path::PathBuf;

use crate::cli::Outcome;
use crate::Result;

/// Arguments of `xsect preview`.
#[derive(Debug, clap::Args)]
pub struct PreviewArgs {
    /// The point-cloud file.
    pub input: PathBuf,
}

/// Runs `xsect preview`.
pub fn main(args: &PreviewArgs) -> Result<Outcome> {
    Err(crate::Error::usage(
        format!("preview is not built yet ({})", args.input.display()),
        "development build",
    ))
}
