//! `xsect info FILE [--json] [--scan]`: the command. The report and its
//! JSON schema are [`crate::source::info`].

use std::path::PathBuf;

use super::Outcome;
use crate::source::info::{human, report};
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
    let src = crate::source::open(&args.input)?;
    let r = report(src.as_ref(), args.scan)?;
    let text = if args.json {
        let mut t = serde_json::to_string_pretty(&r.json).unwrap_or_default();
        t.push('\n');
        t
    } else {
        human(&r.json)
    };
    write_stdout(&text)?;
    Ok(Outcome::Done)
}

/// Writes the report to stdout. A reader that went away (`| head -1`,
/// EPIPE) ends the process quietly, as other Unix tools do: by SIGPIPE (no
/// message; the shell sees 128 + 13). Any other failure (`>/dev/full`) is an
/// error naming stdout.
fn write_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            // SAFETY: resetting SIGPIPE to its default action and raising it
            // terminates the process as a write to a closed pipe does in C;
            // no memory is touched.
            unsafe {
                libc::signal(libc::SIGPIPE, libc::SIG_DFL);
                libc::raise(libc::SIGPIPE);
            }
            // not reached; should the signal be blocked, a quiet success
            Ok(())
        }
        Err(e) => Err(crate::Error::Io {
            path: PathBuf::from("<stdout>"),
            source: e,
            hint: "the standard output cannot be written (a full disk or device?): send the report somewhere else".into(),
        }),
    }
}
