//! `xsect export`: the command. It refuses the `curves.jsonl` of an
//! unfinished run (its journal in `DIR/.xsect` says so: killed, or still
//! running) unless `--partial` is given, which exports the slices its last
//! checkpoint holds; it takes the output directory's lock and claims the
//! names it writes, then converts through [`crate::output::export`].

use std::io::Read;
use std::path::{Path, PathBuf};

use super::Outcome;
use crate::output::export::export_prefix;
use crate::output::{OutputFormat, OutputOptions};
use crate::progress::stderr_line;
use crate::run::journal::{journal_path, Journal};
use crate::run::outdir::{self, OutdirLock, Ownership};
use crate::{Error, Result};

/// Arguments of `xsect export`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "The curves.jsonl of an unfinished run (killed, or still running: the journal in DIR/.xsect says it is not finished) is refused: finish the run first with `xsect run INPUT -o DIR --resume` (same options), or give --partial to export the slices it has written so far."
)]
pub struct ExportArgs {
    /// The `curves.jsonl` of a finished run (an unfinished one needs --partial).
    pub curves: PathBuf,
    /// Formats to write (comma-separated): dxf, step, iges, svg, html.
    #[arg(long = "format", short = 'f', value_delimiter = ',', required = true)]
    pub formats: Vec<OutputFormat>,
    /// Output directory (default: the directory of the curves file).
    #[arg(long = "out", short = 'o')]
    pub out: Option<PathBuf>,
    /// Length unit of the coordinates: um, mm, cm, m, km, in, ft.
    #[arg(long, default_value = "mm")]
    pub units: String,
    /// DXF: also write each loop's feature points as a 3D polyline (layer FEATURES).
    #[arg(long)]
    pub feature_polylines: bool,
    /// Export the curves.jsonl of an unfinished run (killed, or still
    /// running) anyway: only the slices of its last checkpoint, with a
    /// warning. Without it such an export is refused.
    #[arg(long)]
    pub partial: bool,
}

/// Runs `xsect export`.
pub fn main(args: &ExportArgs) -> Result<Outcome> {
    let dir = match &args.out {
        Some(d) => d.clone(),
        None => args
            .curves
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
    };
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    let options = OutputOptions {
        units: args.units.clone(),
        feature_polylines: args.feature_polylines,
    };
    // options first: nothing is created for a command that cannot run
    crate::output::units::LengthUnit::parse(&options.units)?;
    let limit = match Unfinished::of(&args.curves) {
        None => None,
        Some(run) if args.partial => {
            stderr_line(&format!("xsect export: warning: {}", run.describe()));
            stderr_line(&format!(
                "xsect export: warning: exporting only those {} slices (--partial); {}",
                run.written,
                run.how_to_finish()
            ));
            Some(run.jsonl_bytes)
        }
        Some(run) => {
            return Err(Error::bad_input(
                &args.curves,
                None,
                run.describe(),
                format!(
                    "{}, then export; or give --partial to export the {} slices written so far",
                    run.how_to_finish(),
                    run.written
                ),
            ))
        }
    };
    // held until the files are written: no run or export writes here
    // meanwhile (it creates the directory, and removes it again when the
    // export is refused before it writes anything)
    let _lock = OutdirLock::acquire(&dir, "export")?;
    claim(&dir, &args.formats)?;
    let written = export_prefix(&args.curves, limit, &dir, &args.formats, &options)?;
    for (path, slices) in written {
        stderr_line(&format!(
            "xsect export: {} ({slices} slices)",
            path.display()
        ));
    }
    Ok(Outcome::Done)
}

/// The run a curves.jsonl belongs to when that run is not finished: the
/// file is `DIR/curves.jsonl` and the journal `DIR/.xsect/journal.bin`
/// (whose formats include jsonl) says the run has not finished.
#[derive(Debug)]
struct Unfinished {
    /// The run's output directory.
    dir: PathBuf,
    /// The input, as the run was given it.
    input: String,
    /// Slices written at the last checkpoint.
    written: u64,
    /// Slices planned (None before the plan is made).
    planned: Option<u64>,
    /// Bytes of the curves.jsonl at the last checkpoint.
    jsonl_bytes: u64,
    /// Who holds the run's lock, when it is still running.
    running: Option<String>,
}

impl Unfinished {
    /// The unfinished run `curves` belongs to, if any (an unreadable
    /// journal is reported as a warning and otherwise ignored).
    fn of(curves: &Path) -> Option<Unfinished> {
        if curves.file_name()? != OutputFormat::Jsonl.file_name() {
            return None;
        }
        let dir = match curves.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let jpath = journal_path(&dir);
        let journal = match Journal::load(&jpath) {
            Ok(Some(j)) => j,
            Ok(None) => return None,
            Err(e) => {
                stderr_line(&format!(
                    "xsect export: warning: cannot tell whether the run in {} is finished: {e}",
                    dir.display()
                ));
                return None;
            }
        };
        let k = journal
            .params
            .formats
            .iter()
            .position(|f| *f == OutputFormat::Jsonl)?;
        if journal.finished {
            return None;
        }
        let jsonl_bytes = if journal.sinks.len() == journal.params.formats.len() {
            journal.sinks.get(k).map_or(0, |s| s.bytes)
        } else {
            0
        };
        Some(Unfinished {
            running: lock_holder(&dir),
            input: journal.params.input.clone(),
            written: journal.written,
            planned: journal.plan.as_ref().map(|p| p.counts.len() as u64),
            jsonl_bytes,
            dir,
        })
    }

    /// What is unfinished, for the message.
    fn describe(&self) -> String {
        let planned = match self.planned {
            Some(n) => format!("{} of its {n} planned slices", self.written),
            None => "no slices yet (its slices are not planned yet)".to_string(),
        };
        let state = match &self.running {
            Some(who) => format!("is still running ({who})"),
            None => "did not finish (it was stopped or killed)".to_string(),
        };
        format!(
            "the run in {} {state}: its journal {} holds {planned}, so its curves.jsonl is incomplete",
            self.dir.display(),
            journal_path(&self.dir).display()
        )
    }

    /// How the user gets the whole set.
    fn how_to_finish(&self) -> String {
        match &self.running {
            Some(_) => "wait until the run finishes".to_string(),
            None => format!(
                "finish it with `xsect run {} -o {} --resume` (with the options it was started with)",
                self.input,
                self.dir.display()
            ),
        }
    }
}

/// Who holds the lock of the run in `dir` (`DIR/.xsect/lock`), when a
/// process does; None when it is free, absent, or locking is unsupported.
/// Takes the lock shared for a moment to find out, and never creates it.
fn lock_holder(dir: &Path) -> Option<String> {
    use std::os::fd::AsRawFd;
    let path = outdir::lock_path(dir);
    let mut file = std::fs::File::open(&path).ok()?;
    // SAFETY: flock takes a file descriptor that `file` keeps open for the
    // duration of the calls; it touches no memory.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_SH | libc::LOCK_NB) };
    if r == 0 {
        // SAFETY: as above.
        unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_UN) };
        return None;
    }
    if std::io::Error::last_os_error().raw_os_error() != Some(libc::EWOULDBLOCK) {
        return None;
    }
    let mut text = String::new();
    let _ = (&mut file).take(256).read_to_string(&mut text);
    let holder = text.split_whitespace().collect::<Vec<_>>();
    Some(match holder.as_slice() {
        [pid, cmd, ..] => format!("xsect {cmd}, PID {pid}, holds {}", path.display()),
        _ => format!("a process holds {}", path.display()),
    })
}

/// Makes sure the files `formats` write into `dir` are xsect's to
/// overwrite (absent, empty, or listed by the manifest or a run journal
/// there; `run::outdir`), then records them in the manifest.
pub fn claim(dir: &Path, formats: &[OutputFormat]) -> Result<()> {
    let names = outdir::export_names(formats);
    let journal = Journal::load(&journal_path(dir)).ok().flatten();
    let ownership = Ownership::load(dir, journal.as_ref())?;
    let found = outdir::scan(dir, &names)?;
    // every name it writes: export claims no more of the directory
    ownership.owned_found(dir, found, None, &|_| true)?;
    let mut all = ownership.names().clone();
    all.extend(names);
    Ownership::record(dir, &all)
}
