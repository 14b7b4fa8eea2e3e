//! The memory budget: `--memory SIZE` parsing, the default from
//! `/proc/meminfo`, the ledger of bytes held by slices in flight, and the
//! process's peak resident set (`VmHWM`).

use std::sync::atomic::AtomicU64;
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// The default budget is this fraction of the machine's RAM (`MemTotal`).
pub const DEFAULT_RAM_FRACTION: f64 = 0.25;
/// The default budget is never below this.
pub const MIN_DEFAULT_BUDGET: u64 = 64 << 20;
/// Used when `/proc/meminfo` cannot be read.
pub const FALLBACK_BUDGET: u64 = 1 << 30;

/// Sets glibc's allocator policy for a run; `cloud_fits`: the input's
/// points (24 bytes each) fit in half the budget, so the binner keeps every
/// slice in memory ([`crate::binning`]'s direct mode) and nothing spills.
///
/// Out of core (`cloud_fits == false`): slice buffers (megabytes each) are
/// allocated in the binner thread and freed in the workers. By default glibc
/// raises its mmap threshold after the first such free and then serves them
/// from per-thread heaps that fragment, so resident memory drifts above
/// `--memory` (measured: 321 MiB anonymous peak on a 100M-point shuffled
/// cloud with a 256 MiB budget). A fixed 128 KiB mmap/trim threshold and two
/// arenas keep it under budget + the documented overhead (281.7 MiB).
///
/// In memory (`cloud_fits == true`): the same 128 KiB threshold would map
/// and unmap every buffer above 128 KiB afresh, and the kernel would clear
/// every page of it again on first touch: a quarter of the run's CPU time on
/// the 5M-point flange (`BENCHMARKS.md`). There a 32 MiB mmap threshold and a
/// 64 MiB trim threshold let the workers reuse their heaps from slice to
/// slice (measured: anonymous peak 138 → 142 MiB, wall 1.03 → 0.88 s).
///
/// Called once, before any thread starts; a no-op on other C libraries.
pub fn configure_allocator(cloud_fits: bool) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        let (mmap, trim) = if cloud_fits {
            (32 << 20, 64 << 20)
        } else {
            (128 << 10, 128 << 10)
        };
        // SAFETY: mallopt only adjusts allocator parameters; it is called
        // before the pipeline's threads start.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, mmap);
            libc::mallopt(libc::M_TRIM_THRESHOLD, trim);
            libc::mallopt(libc::M_ARENA_MAX, 2);
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    let _ = cloud_fits;
}

/// Parses a size: a number with an optional unit. `K`, `M`, `G`, `T` with or
/// without `iB` are binary (`2G` = 2 GiB); `KB`, `MB`, `GB`, `TB` are decimal;
/// no unit or `B` means bytes. Fractions are allowed (`1.5G`).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let bad = || format!("'{s}' is not a size: use e.g. 256MiB, 2G, 500MB or a byte count");
    let value: f64 = num.parse().map_err(|_| bad())?;
    let mult: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kib" => 1024.0,
        "m" | "mib" => 1024f64.powi(2),
        "g" | "gib" => 1024f64.powi(3),
        "t" | "tib" => 1024f64.powi(4),
        "kb" => 1e3,
        "mb" => 1e6,
        "gb" => 1e9,
        "tb" => 1e12,
        _ => return Err(bad()),
    };
    let bytes = value * mult;
    if !bytes.is_finite() || !(1.0..=1e18).contains(&bytes) {
        return Err(bad());
    }
    Ok(bytes as u64)
}

/// Formats a byte count as `12.3 MiB`.
pub fn human_bytes(b: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < units.len() {
        v /= 1024.0;
        k += 1;
    }
    if k == 0 {
        format!("{b} B")
    } else {
        format!("{v:.1} {}", units[k])
    }
}

/// Reads a `kB` field (e.g. `MemTotal:`, `VmHWM:`) from a `/proc` file, in bytes.
fn proc_kb(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line[key.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// The default budget: [`DEFAULT_RAM_FRACTION`] of `MemTotal`, at least
/// [`MIN_DEFAULT_BUDGET`]; [`FALLBACK_BUDGET`] when RAM cannot be read.
pub fn default_budget() -> u64 {
    match proc_kb("/proc/meminfo", "MemTotal:") {
        Some(total) => ((total as f64 * DEFAULT_RAM_FRACTION) as u64).max(MIN_DEFAULT_BUDGET),
        None => FALLBACK_BUDGET,
    }
}

/// Peak resident set size of this process (`VmHWM`), if known.
pub fn peak_rss() -> Option<u64> {
    proc_kb("/proc/self/status", "VmHWM:")
}

/// Current resident set size of this process (`VmRSS`), if known.
pub fn current_rss() -> Option<u64> {
    proc_kb("/proc/self/status", "VmRSS:")
}

/// CPU seconds (user + system) the calling thread has used, from
/// `/proc/thread-self/stat` (clock ticks, assumed 100 per second); 0 when unknown.
pub fn thread_cpu_seconds() -> f64 {
    stat_cpu_seconds("/proc/thread-self/stat")
}

/// CPU seconds (user + system) the whole process (every thread) has used,
/// from `/proc/self/stat`, like [`thread_cpu_seconds`]; 0 when unknown.
pub fn process_cpu_seconds() -> f64 {
    stat_cpu_seconds("/proc/self/stat")
}

/// utime + stime of a `/proc/.../stat` file, in seconds (0 when unreadable).
fn stat_cpu_seconds(path: &str) -> f64 {
    let Ok(text) = std::fs::read_to_string(path) else {
        return 0.0;
    };
    // fields after the command name "(...)": state is field 3, utime 14, stime 15
    let Some(rest) = text.rfind(')').map(|k| &text[k + 1..]) else {
        return 0.0;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Current anonymous resident memory (`RssAnon`: heap and stacks, not
/// mapped file pages), if known.
pub fn current_anon_rss() -> Option<u64> {
    proc_kb("/proc/self/status", "RssAnon:")
}

/// Samples [`current_anon_rss`] on a background thread and keeps the peak.
///
/// `VmHWM` counts the pages of memory-mapped inputs the readers touched
/// (clean page cache the kernel reclaims under pressure), so for a mapped
/// 10 GB LAS it approaches the file size however small the budget. The
/// anonymous peak is what the budget governs; the summary reports both.
pub struct AnonPeakSampler {
    /// Dropped to stop the sampler (it wakes at once, not after its sleep).
    stop: Option<crossbeam_channel::Sender<()>>,
    handle: Option<std::thread::JoinHandle<u64>>,
}

impl AnonPeakSampler {
    /// Starts sampling every `every`.
    pub fn start(every: Duration) -> Self {
        let (stop, stopped) = crossbeam_channel::bounded::<()>(0);
        let handle = std::thread::Builder::new()
            .name("xsect-rss".into())
            .spawn(move || {
                let mut peak = 0;
                loop {
                    peak = peak.max(current_anon_rss().unwrap_or(0));
                    if stopped.recv_timeout(every)
                        != Err(crossbeam_channel::RecvTimeoutError::Timeout)
                    {
                        return peak.max(current_anon_rss().unwrap_or(0));
                    }
                }
            })
            .ok();
        AnonPeakSampler {
            stop: Some(stop),
            handle,
        }
    }

    /// Stops and returns the peak seen (0 when unknown).
    pub fn stop(mut self) -> u64 {
        drop(self.stop.take());
        self.handle.take().and_then(|h| h.join().ok()).unwrap_or(0)
    }
}

/// Bytes held by slices handed to the workers and not yet finished. The
/// binner adds before sending; a worker subtracts when it is done and wakes
/// the binner, which may be waiting for room.
///
/// Part of it may be *retained*: memory a worker's allocator arena keeps
/// after the slice is done (see `workers::run_worker`). Retained bytes count
/// against the budget but do not make the binner wait: a slice is always
/// dispatched when no slice is actively in flight.
///
/// It also carries the writer's position ([`Ledger::writer_next`]): the
/// binner hands a slice over only within a window above it
/// (`BinPlan::window`), so the writer's reorder buffer stays short.
#[derive(Debug, Default)]
pub struct Ledger {
    inflight: Mutex<u64>,
    retained: AtomicU64,
    freed: Condvar,
    writer_next: AtomicU64,
}

impl Ledger {
    /// Bytes in flight now (active plus retained).
    pub fn inflight(&self) -> u64 {
        *self.inflight.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Bytes held by slices actively in flight (not merely retained).
    pub fn active(&self) -> u64 {
        self.inflight()
            .saturating_sub(self.retained.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// Marks `bytes` of what is in flight as retained (still counted).
    pub fn retain(&self, bytes: u64) {
        self.retained
            .fetch_add(bytes, std::sync::atomic::Ordering::Relaxed);
        self.freed.notify_all();
    }

    /// Gives back `bytes` of retained memory.
    pub fn unretain(&self, bytes: u64) {
        self.retained
            .fetch_sub(bytes, std::sync::atomic::Ordering::Relaxed);
        self.release(bytes);
    }

    /// Records `bytes` more in flight.
    pub fn add(&self, bytes: u64) {
        *self.inflight.lock().unwrap_or_else(|e| e.into_inner()) += bytes;
    }

    /// Records `bytes` released and wakes a waiting binner.
    pub fn release(&self, bytes: u64) {
        let mut g = self.inflight.lock().unwrap_or_else(|e| e.into_inner());
        *g = g.saturating_sub(bytes);
        self.freed.notify_all();
    }

    /// The next slice index the writer waits for (all below it reached it).
    pub fn writer_next(&self) -> u64 {
        self.writer_next.load(std::sync::atomic::Ordering::Acquire)
    }

    /// Moves [`Ledger::writer_next`] up to `next` (never down) and wakes a
    /// waiting binner.
    pub fn advance_writer(&self, next: u64) {
        let was = self
            .writer_next
            .fetch_max(next, std::sync::atomic::Ordering::AcqRel);
        if next > was {
            let _g = self.inflight.lock().unwrap_or_else(|e| e.into_inner());
            self.freed.notify_all();
        }
    }

    /// Waits (at most `timeout`) until [`Ledger::writer_next`] is at least `next`.
    pub fn wait_writer(&self, next: u64, timeout: Duration) {
        let g = self.inflight.lock().unwrap_or_else(|e| e.into_inner());
        let _ = self
            .freed
            .wait_timeout_while(g, timeout, |_| self.writer_next() < next);
    }

    /// Waits (at most `timeout`) until less than `limit` bytes are in flight;
    /// returns the amount in flight when it stopped waiting.
    pub fn wait_below(&self, limit: u64, timeout: Duration) -> u64 {
        let g = self.inflight.lock().unwrap_or_else(|e| e.into_inner());
        let (g, _) = self
            .freed
            .wait_timeout_while(g, timeout, |v| *v >= limit)
            .unwrap_or_else(|e| e.into_inner());
        *g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(parse_size("256MiB"), Ok(256 << 20));
        assert_eq!(parse_size("2G"), Ok(2 << 30));
        assert_eq!(parse_size("2g"), Ok(2 << 30));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("500MB"), Ok(500_000_000));
        assert_eq!(parse_size("4096"), Ok(4096));
        assert_eq!(parse_size(" 16 MiB "), Ok(16 << 20));
        for bad in ["", "MiB", "12XB", "-1G", "0", "1e400", "nanG"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
        assert_eq!(human_bytes(3 << 20), "3.0 MiB");
    }

    #[test]
    fn proc_values_are_read_on_linux() {
        if std::path::Path::new("/proc/self/status").exists() {
            assert!(peak_rss().unwrap() > 0);
            assert!(current_rss().unwrap() <= peak_rss().unwrap());
            assert!(default_budget() >= MIN_DEFAULT_BUDGET);
        }
    }

    #[test]
    fn thread_cpu_time_grows_with_work() {
        if !std::path::Path::new("/proc/thread-self/stat").exists() {
            return;
        }
        let t0 = thread_cpu_seconds();
        let mut x = 0u64;
        let start = std::time::Instant::now();
        while start.elapsed() < Duration::from_millis(300) {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
        }
        std::hint::black_box(x);
        let dt = thread_cpu_seconds() - t0;
        assert!(dt > 0.0 && dt < 1.0, "{dt}");
    }

    #[test]
    fn ledger_wakes_waiter() {
        let l = std::sync::Arc::new(Ledger::default());
        l.add(100);
        let l2 = l.clone();
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            l2.release(60);
        });
        let v = l.wait_below(50, Duration::from_secs(5));
        assert_eq!(v, 40);
        h.join().unwrap();
    }
}
