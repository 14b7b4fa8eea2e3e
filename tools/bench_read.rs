//! Read-throughput benchmark for xsect's point sources (not a test).
//!
//! ```text
//! cargo run --release --bin xsect-bench-read -- [--repeat N] [--threads N] [--chunk POINTS] [--sink sum|none|serial] FILE...
//! ```
//!
//! For every file: the memory-read limit (summing the mapped file as u64
//! words) and `PointSource::read_parallel`, each with one thread and with all
//! threads (LAZ: sequential vs parallel chunk decoding). The four
//! measurements alternate within every repeat (limit and reader at one
//! thread, then at all threads, then again), so that a ratio between them
//! compares runs a few seconds apart rather than the machine's state at the
//! start and at the end of the benchmark. Each figure is the best of
//! `--repeat` runs (default 3) after one warm-up pass that brings the file
//! into the page cache. Rates in bytes/s use the file size, for the readers
//! and the limit alike.
//!
//! What the sink does with each chunk of points (`--sink`):
//! * `sum` (the default): sums the coordinates, read as one stream of f64
//!   into twelve independent lanes, so the adds vectorise. Every point is
//!   read once more after the reader wrote it: reader plus a light consumer.
//! * `none`: hands the chunk to [`std::hint::black_box`] and nothing else,
//!   so the compiler must still produce every point in memory but no time
//!   goes to a consumer: the reader's own rate, comparable to the limit,
//!   which has no consumer either.
//! * `serial`: one running sum (the sink of the first version of this
//!   benchmark), whose chain of dependent f64 additions alone costs about one
//!   add latency (3–4 cycles) per point and caps every reader at roughly
//!   700–1000 Mpts/s per core.
//!
//! The machine may be shared: besides wall-clock rates the table gives rates
//! per CPU-second (user + system time of the process, from /proc/self/stat,
//! 10 ms resolution), which are what one core delivers when it is not
//! preempted; for the multi-threaded rows they are per core.
//!
//! Prints a table, then one JSON line per file (for BENCHMARKS.md), then the
//! process's peak RSS (which counts the mapped file pages it touched; the
//! readers' own allocations are a few chunk buffers).

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use glam::DVec3;
use xsect::memory::{peak_rss, process_cpu_seconds};
use xsect::source::{self, FileBytes};

/// Sum of the points in four independent accumulators (see the module doc):
/// the chunk read as one stream of f64 (x0 y0 z0 x1 ...), twelve lanes at a
/// time, so lane `k` always holds axis `k % 3` and the adds vectorise into
/// full-width registers.
fn sum_lanes(c: &[DVec3]) -> DVec3 {
    const _: () = assert!(std::mem::size_of::<DVec3>() == 24);
    // SAFETY: glam's `DVec3` is `repr(C)` { x, y, z: f64 } with no padding
    // (size 24, checked above), so `c` is `3 * c.len()` contiguous,
    // initialised f64 with f64's alignment.
    let flat: &[f64] = unsafe { std::slice::from_raw_parts(c.as_ptr().cast::<f64>(), 3 * c.len()) };
    let groups = flat.chunks_exact(12);
    let rest = groups.remainder();
    let mut a = [0f64; 12];
    for g in groups {
        for k in 0..12 {
            a[k] += g[k];
        }
    }
    let mut s = [0f64; 3];
    for (k, v) in a.iter().chain(rest).enumerate() {
        s[k % 3] += v;
    }
    DVec3::from_array(s)
}

fn mem_sum(bytes: &[u8], threads: usize) -> u64 {
    let per = bytes.len().div_ceil(threads.max(1)).next_multiple_of(8);
    std::thread::scope(|s| {
        let hs: Vec<_> = bytes
            .chunks(per.max(8))
            .map(|part| {
                s.spawn(move || {
                    part.chunks_exact(8)
                        .map(|w| {
                            u64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]])
                        })
                        .fold(0u64, u64::wrapping_add)
                })
            })
            .collect();
        hs.into_iter()
            .map(|h| h.join().unwrap_or(0))
            .fold(0, u64::wrapping_add)
    })
}

/// Wall time and CPU time of one run of `f`.
fn timed<F: FnMut() -> u64>(mut f: F) -> (f64, f64) {
    let c = process_cpu_seconds();
    let t = Instant::now();
    black_box(f());
    (t.elapsed().as_secs_f64(), process_cpu_seconds() - c)
}

/// What the benchmark's sink does with a chunk (see the module doc).
#[derive(Clone, Copy)]
enum Sink {
    Sum,
    None,
    Serial,
}

impl Sink {
    const ALL: [Sink; 3] = [Sink::Sum, Sink::None, Sink::Serial];

    /// The name `--sink` takes and the JSON records.
    fn name(self) -> &'static str {
        match self {
            Sink::Sum => "sum",
            Sink::None => "none",
            Sink::Serial => "serial",
        }
    }
}

/// The best (smallest) wall and CPU times seen of one measurement.
#[derive(Clone, Copy)]
struct Best {
    wall: f64,
    cpu: f64,
}

impl Best {
    fn new() -> Best {
        Best {
            wall: f64::INFINITY,
            cpu: f64::INFINITY,
        }
    }
    fn add(&mut self, (wall, cpu): (f64, f64)) {
        self.wall = self.wall.min(wall);
        self.cpu = self.cpu.min(cpu);
    }
}

const USAGE: &str =
    "usage: xsect-bench-read [--repeat N] [--threads N] [--chunk POINTS] [--sink sum|none|serial] FILE...";

fn main() -> std::process::ExitCode {
    let mut repeat = 3usize;
    let mut chunk = 1usize << 14;
    let mut threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut sink = Sink::Sum;
    let mut files: Vec<PathBuf> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--repeat" => repeat = args.next().and_then(|v| v.parse().ok()).unwrap_or(3),
            "--chunk" => chunk = args.next().and_then(|v| v.parse().ok()).unwrap_or(chunk),
            "--serial-sum" => sink = Sink::Serial,
            "--sink" => {
                let v = args.next();
                match Sink::ALL
                    .into_iter()
                    .find(|s| Some(s.name()) == v.as_deref())
                {
                    Some(s) => sink = s,
                    None => {
                        eprintln!("{USAGE}");
                        return std::process::ExitCode::from(2);
                    }
                }
            }
            "--threads" => threads = args.next().and_then(|v| v.parse().ok()).unwrap_or(threads),
            "-h" | "--help" => {
                println!("{USAGE}");
                return std::process::ExitCode::SUCCESS;
            }
            _ => files.push(PathBuf::from(a)),
        }
    }
    if files.is_empty() {
        eprintln!("{USAGE}");
        return std::process::ExitCode::from(2);
    }
    println!(
        "{:<14} {:>4} {:>9} {:>3} {:>8} {:>8} {:>10} {:>7} {:>12} {:>10} {:>8}",
        "file",
        "fmt",
        "points",
        "thr",
        "Mpts/s",
        "MB/s",
        "limit MB/s",
        "% limit",
        "Mpts/cpu-s",
        "limit/cpu",
        "% (cpu)"
    );
    let mut json_lines = Vec::new();
    for path in &files {
        let src = match source::open(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("xsect-bench-read: {e}");
                return std::process::ExitCode::FAILURE;
            }
        };
        let bytes = match FileBytes::map(path) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("xsect-bench-read: {e}");
                return std::process::ExitCode::FAILURE;
            }
        };
        let size = bytes.len() as f64;
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().to_string());
        let fmt = format!("{:?}", src.info().format).to_lowercase();
        mem_sum(&bytes, threads); // warm the page cache
        let mut thread_counts = vec![1];
        if threads > 1 {
            thread_counts.push(threads);
        }
        // reads every point on `t` threads; returns how many
        let read_once = |t: usize| -> u64 {
            let acc = Mutex::new(DVec3::ZERO);
            let stats = src.read_parallel(chunk, t, &|c: &[DVec3]| {
                let s: DVec3 = match sink {
                    Sink::Sum => sum_lanes(c),
                    Sink::Serial => c.iter().copied().sum(),
                    Sink::None => {
                        black_box(c);
                        return Ok(());
                    }
                };
                *acc.lock().unwrap_or_else(|e| e.into_inner()) += s;
                Ok(())
            });
            black_box(acc.into_inner().unwrap_or_default());
            match stats {
                Ok(s) => s.points,
                Err(e) => {
                    eprintln!("xsect-bench-read: {e}");
                    std::process::exit(1);
                }
            }
        };
        // warms the reader (its buffers, the mapping's page tables)
        let n_points = read_once(1);
        let mut limits = vec![Best::new(); thread_counts.len()];
        let mut reads = vec![Best::new(); thread_counts.len()];
        for _ in 0..repeat.max(1) {
            for (i, &t) in thread_counts.iter().enumerate() {
                limits[i].add(timed(|| mem_sum(&bytes, t)));
                reads[i].add(timed(|| read_once(t)));
            }
        }
        let mut rec = serde_json::json!({
            "file": name, "format": fmt, "file_size": bytes.len(),
            "sink": sink.name(), "repeat": repeat, "chunk_points": chunk,
        });
        let pts_rate_1 = n_points as f64 / reads[0].wall;
        for (i, &t) in thread_counts.iter().enumerate() {
            let (lim, rd) = (limits[i], reads[i]);
            let limit = size / lim.wall;
            // Below 3 clock ticks the CPU time is too coarse to use.
            let limit_cpu = if lim.cpu >= 0.03 {
                size / lim.cpu
            } else {
                f64::NAN
            };
            let pts_rate = n_points as f64 / rd.wall;
            let byte_rate = size / rd.wall;
            println!(
                "{:<14} {:>4} {:>9} {:>3} {:>8.1} {:>8.0} {:>10.0} {:>6.0}% {:>12.1} {:>10.0} {:>7.0}%",
                name,
                fmt,
                n_points,
                t,
                pts_rate / 1e6,
                byte_rate / 1e6,
                limit / 1e6,
                100.0 * byte_rate / limit,
                n_points as f64 / rd.cpu / 1e6,
                limit_cpu / 1e6,
                100.0 * (size / rd.cpu) / limit_cpu
            );
            rec[format!("threads_{t}")] = serde_json::json!({
                "points": n_points,
                "seconds": rd.wall,
                "points_per_s": pts_rate,
                "bytes_per_s": byte_rate,
                "memory_limit_bytes_per_s": limit,
                "fraction_of_limit": byte_rate / limit,
                "cpu_seconds": rd.cpu,
                "points_per_cpu_s": n_points as f64 / rd.cpu,
                "memory_limit_bytes_per_cpu_s": limit_cpu,
                "speedup_vs_1_thread": pts_rate / pts_rate_1,
            });
        }
        json_lines.push(rec.to_string());
    }
    for l in json_lines {
        println!("{l}");
    }
    if let Some(b) = peak_rss() {
        println!("peak RSS: {} MiB", b >> 20);
    }
    std::process::ExitCode::SUCCESS
}
