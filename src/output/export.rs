//! `xsect export`: convert an existing `curves.jsonl`.

use std::path::PathBuf;

use crate::cli::Outcome;
use crate::Result;

/// Arguments of `xsect export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The `curves.jsonl` of a finished run.
    pub curves: PathBuf,
}

/// Runs `xsect export`.
pub fn main(args: &ExportArgs) -> Result<Outcome> {
    Err(crate::Error::usage(
        format!("export is not built yet ({})", args.curves.display()),
        "development build",
    ))
}
