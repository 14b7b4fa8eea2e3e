//! Progress reporting: `indicatif` bars on a terminal, plain periodic log
//! lines otherwise, nothing with `--progress never` or `--quiet`.
//!
//! Per pass: points (of the total, when known) and bytes, rate and ETA;
//! across the run: slices done / total and loops found.
//!
//! Nothing written to stderr can stop a command: a closed or full stderr
//! (`2>&1 | head -1`, `2>/dev/full`) loses the messages, never the run
//! ([`stderr_line`]; the bars ignore their write errors too).

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};

/// `--progress`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressMode {
    /// Bars when stderr is a terminal, periodic log lines otherwise.
    Auto,
    /// Bars even when stderr is not a terminal (ANSI escapes; e.g. for CI logs that render them).
    Always,
    /// No progress output (the final summary is still printed unless `--quiet`).
    Never,
}

/// Seconds between log lines when stderr is not a terminal.
pub const LOG_EVERY: Duration = Duration::from_secs(10);

enum Kind {
    Off,
    Log,
    Bars {
        multi: MultiProgress,
        pass: ProgressBar,
        slices: ProgressBar,
    },
}

struct PassState {
    name: String,
    total: Option<u64>,
    bytes_per_point: f64,
    start: Instant,
    last_log: Instant,
}

/// The progress reporter, shared by all stages.
pub struct Progress {
    kind: Kind,
    quiet: bool,
    pass: Mutex<PassState>,
    points: AtomicU64,
    slices_done: AtomicU64,
    slices_total: AtomicU64,
    loops: AtomicU64,
    failed: AtomicU64,
}

/// ANSI stderr for `--progress always` when stderr is not a terminal.
#[derive(Debug)]
struct AnsiStderr;

impl TermLike for AnsiStderr {
    fn width(&self) -> u16 {
        std::env::var("COLUMNS")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(100)
    }
    fn move_cursor_up(&self, n: usize) -> std::io::Result<()> {
        if n > 0 {
            write!(std::io::stderr(), "\x1b[{n}A")?;
        }
        Ok(())
    }
    fn move_cursor_down(&self, n: usize) -> std::io::Result<()> {
        if n > 0 {
            write!(std::io::stderr(), "\x1b[{n}B")?;
        }
        Ok(())
    }
    fn move_cursor_right(&self, n: usize) -> std::io::Result<()> {
        if n > 0 {
            write!(std::io::stderr(), "\x1b[{n}C")?;
        }
        Ok(())
    }
    fn move_cursor_left(&self, n: usize) -> std::io::Result<()> {
        if n > 0 {
            write!(std::io::stderr(), "\x1b[{n}D")?;
        }
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        writeln!(std::io::stderr(), "{s}")
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        write!(std::io::stderr(), "{s}")
    }
    fn clear_line(&self) -> std::io::Result<()> {
        write!(std::io::stderr(), "\r\x1b[2K")
    }
    fn flush(&self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

/// Writes `line` and a newline to stderr, ignoring errors: a message or a
/// progress line must never stop a command (`eprintln!` panics when stderr
/// is closed or full). One write of the whole line, so lines of several
/// threads do not interleave.
pub fn stderr_line(line: &str) {
    let mut text = String::with_capacity(line.len() + 1);
    text.push_str(line);
    text.push('\n');
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

fn rate(n: f64) -> String {
    if n >= 1e6 {
        format!("{:.1} Mpts/s", n / 1e6)
    } else if n >= 1e3 {
        format!("{:.1} kpts/s", n / 1e3)
    } else {
        format!("{n:.0} pts/s")
    }
}

impl Progress {
    /// A reporter for `mode`; `quiet` silences everything but errors.
    pub fn new(mode: ProgressMode, quiet: bool) -> Self {
        let tty = std::io::stderr().is_terminal();
        let kind = match (mode, quiet) {
            (_, true) | (ProgressMode::Never, _) => Kind::Off,
            (ProgressMode::Auto, false) if !tty => Kind::Log,
            (m, false) => {
                let target = if tty {
                    ProgressDrawTarget::stderr()
                } else {
                    let _ = m;
                    ProgressDrawTarget::term_like(Box::new(AnsiStderr))
                };
                let multi = MultiProgress::with_draw_target(target);
                let pass = multi.add(ProgressBar::new(0));
                pass.set_style(
                    ProgressStyle::with_template(
                        "{prefix:>12} [{bar:30}] {human_pos}/{human_len} pts {msg} ({per_sec}, ETA {eta})",
                    )
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
                );
                let slices = multi.add(ProgressBar::new(0));
                slices.set_style(
                    ProgressStyle::with_template(
                        "{prefix:>12} [{bar:30}] {pos}/{len} slices, {msg}",
                    )
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
                );
                slices.set_prefix("slices");
                Kind::Bars {
                    multi,
                    pass,
                    slices,
                }
            }
        };
        let now = Instant::now();
        Progress {
            kind,
            quiet,
            pass: Mutex::new(PassState {
                name: String::new(),
                total: None,
                bytes_per_point: 0.0,
                start: now,
                last_log: now,
            }),
            points: AtomicU64::new(0),
            slices_done: AtomicU64::new(0),
            slices_total: AtomicU64::new(0),
            loops: AtomicU64::new(0),
            failed: AtomicU64::new(0),
        }
    }

    /// A silent reporter (tests, library use).
    pub fn hidden() -> Self {
        Progress::new(ProgressMode::Never, true)
    }

    /// Prints a line (above the bars), unless quiet.
    pub fn message(&self, line: &str) {
        if self.quiet {
            return;
        }
        match &self.kind {
            Kind::Bars { multi, .. } => {
                let _ = multi.println(line);
            }
            _ => stderr_line(line),
        }
    }

    /// Starts a pass over `total` points (if known) of about `bytes_per_point` file bytes each.
    pub fn begin_pass(&self, name: &str, total: Option<u64>, bytes_per_point: f64) {
        self.points.store(0, Ordering::Relaxed);
        let now = Instant::now();
        if let Ok(mut p) = self.pass.lock() {
            *p = PassState {
                name: name.to_string(),
                total,
                bytes_per_point,
                start: now,
                last_log: now,
            };
        }
        match &self.kind {
            Kind::Bars { pass, .. } => {
                pass.reset();
                pass.set_prefix(name.to_string());
                pass.set_length(total.unwrap_or(0));
                pass.set_position(0);
            }
            Kind::Log => stderr_line(&format!(
                "xsect: {name}: started{}",
                total.map(|t| format!(" ({t} points)")).unwrap_or_default()
            )),
            Kind::Off => {}
        }
    }

    /// Counts `n` more points read in the current pass.
    pub fn advance(&self, n: u64) {
        let done = self.points.fetch_add(n, Ordering::Relaxed) + n;
        match &self.kind {
            Kind::Bars { pass, .. } => {
                pass.set_position(done);
                let bpp = self.pass.lock().map(|p| p.bytes_per_point).unwrap_or(0.0);
                if bpp > 0.0 {
                    pass.set_message(format!(
                        "{}",
                        indicatif::HumanBytes((done as f64 * bpp) as u64)
                    ));
                }
            }
            Kind::Log => self.maybe_log(done),
            Kind::Off => {}
        }
    }

    fn maybe_log(&self, done: u64) {
        let Ok(mut p) = self.pass.lock() else { return };
        if p.last_log.elapsed() < LOG_EVERY {
            return;
        }
        p.last_log = Instant::now();
        let secs = p.start.elapsed().as_secs_f64().max(1e-9);
        let r = done as f64 / secs;
        let (pct, eta) = match p.total {
            Some(t) if t > 0 => {
                let left = t.saturating_sub(done) as f64 / r.max(1e-9);
                (
                    format!("/{t} ({:.0}%)", 100.0 * done as f64 / t as f64),
                    format!(", ETA {:.0}s", left),
                )
            }
            _ => (String::new(), String::new()),
        };
        let mb = done as f64 * p.bytes_per_point / (1 << 20) as f64;
        stderr_line(&format!(
            "xsect: {}: {done}{pct} points, {mb:.0} MiB, {}{eta}; slices {}/{}, loops {}",
            p.name,
            rate(r),
            self.slices_done.load(Ordering::Relaxed),
            self.slices_total.load(Ordering::Relaxed),
            self.loops.load(Ordering::Relaxed),
        ));
    }

    /// Ends the current pass.
    pub fn end_pass(&self) {
        let done = self.points.load(Ordering::Relaxed);
        let (name, secs) = self
            .pass
            .lock()
            .map(|p| (p.name.clone(), p.start.elapsed().as_secs_f64()))
            .unwrap_or_default();
        match &self.kind {
            Kind::Bars { pass, .. } => {
                pass.set_length(done);
                pass.set_position(done);
            }
            Kind::Log => stderr_line(&format!(
                "xsect: {name}: done, {done} points in {secs:.1}s ({})",
                rate(done as f64 / secs.max(1e-9))
            )),
            Kind::Off => {}
        }
    }

    /// Sets the slice totals (`done` already written, e.g. on resume).
    pub fn set_slices(&self, total: u64, done: u64) {
        self.slices_total.store(total, Ordering::Relaxed);
        self.slices_done.store(done, Ordering::Relaxed);
        if let Kind::Bars { slices, .. } = &self.kind {
            slices.set_length(total);
            slices.set_position(done);
        }
    }

    /// One more slice written, with `loops` loops.
    pub fn slice_done(&self, loops: u64, failed: bool) {
        let d = self.slices_done.fetch_add(1, Ordering::Relaxed) + 1;
        let l = self.loops.fetch_add(loops, Ordering::Relaxed) + loops;
        let f = self.failed.fetch_add(failed as u64, Ordering::Relaxed) + failed as u64;
        match &self.kind {
            Kind::Bars { slices, .. } => {
                slices.set_position(d);
                slices.set_message(if f > 0 {
                    format!("{l} loops, {f} failed")
                } else {
                    format!("{l} loops")
                });
            }
            Kind::Log => self.maybe_log(self.points.load(Ordering::Relaxed)),
            Kind::Off => {}
        }
    }

    /// Removes the bars (before the summary is printed).
    pub fn clear(&self) {
        if let Kind::Bars { multi, .. } = &self.kind {
            let _ = multi.clear();
        }
    }

    /// True when `--quiet`.
    pub fn is_quiet(&self) -> bool {
        self.quiet
    }
}
