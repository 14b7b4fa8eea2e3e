//! `xsect info`: describe a point-cloud file.

use std::path::PathBuf;

use crate::cli::Outcome;
use crate::Result;

/// Arguments of `xsect info`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    /// The point-cloud file (LAS, LAZ, PLY, XYZ).
    pub input: PathBuf,
    /// Machine-readable JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Read every point to measure the real bounds.
    #[arg(long)]
    pub scan: bool,
}

/// Runs `xsect info`.
pub fn main(args: &InfoArgs) -> Result<Outcome> {
    let src = super::open(&args.input)?;
    println!("{:?}", src.info());
    Ok(Outcome::Done)
}
