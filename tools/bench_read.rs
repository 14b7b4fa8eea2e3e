//! Read-throughput benchmark for xsect's point sources (not a test).
//!
//! ```text
//! cargo run --release --bin xsect-bench-read -- [--repeat N] [--threads N] [--chunk POINTS] [--serial-sum] FILE...
//! ```
//!
//! For every file: the memory-read limit (summing the mapped file as u64
//! words, one thread and all threads), then `PointSource::read_parallel` with
//! one thread and with all threads (LAZ: sequential vs parallel chunk
//! decoding). The sink sums the coordinates so the points are really
//! produced: in four independent accumulators, held as twelve f64 lanes so
//! that the adds vectorise (two per SSE2 instruction) and the sum runs at the
//! adders' throughput. `--serial-sum` uses one accumulator (the sink of the
//! first version of this benchmark), whose chain of dependent f64 additions
//! alone costs about one add latency (3–4 cycles) per point and caps every
//! reader at roughly 700–1000 Mpts/s per core.
//! Each figure is the best of `--repeat` runs (default 3) after one
//! warm-up pass that brings the file into the page cache. Rates in bytes/s
//! use the file size, for the readers and the limit alike.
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
use xsect::source::{self, FileBytes};

/// Sum of the points in four independent accumulators (see the module doc),
/// kept as twelve f64 lanes so that the adds vectorise.
fn sum_lanes(c: &[DVec3]) -> DVec3 {
    let groups = c.chunks_exact(4);
    let rest = groups.remainder();
    let mut a = [0f64; 12];
    for g in groups {
        let f = [
            g[0].x, g[0].y, g[0].z, g[1].x, g[1].y, g[1].z, g[2].x, g[2].y, g[2].z, g[3].x, g[3].y,
            g[3].z,
        ];
        for k in 0..12 {
            a[k] += f[k];
        }
    }
    let lane = |k: usize| DVec3::new(a[3 * k], a[3 * k + 1], a[3 * k + 2]);
    (lane(0) + lane(1)) + (lane(2) + lane(3)) + rest.iter().copied().sum::<DVec3>()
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

/// CPU seconds (user + system) this process has used, from /proc/self/stat.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the `(comm)`: state is field 3; utime 14, stime 15.
    let after = s.rsplit_once(')').map_or("", |x| x.1);
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// Best wall time and best CPU time of `repeat` runs.
fn best<F: FnMut() -> u64>(repeat: usize, mut f: F) -> (f64, f64) {
    let mut t_best = f64::INFINITY;
    let mut c_best = f64::INFINITY;
    for _ in 0..repeat.max(1) {
        let c = cpu_seconds();
        let t = Instant::now();
        black_box(f());
        t_best = t_best.min(t.elapsed().as_secs_f64());
        c_best = c_best.min(cpu_seconds() - c);
    }
    (t_best, c_best)
}

fn peak_rss_mib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    l.split_whitespace()
        .nth(1)?
        .parse::<u64>()
        .ok()
        .map(|k| k / 1024)
}

fn main() -> std::process::ExitCode {
    let mut repeat = 3usize;
    let mut chunk = 1usize << 14;
    let mut threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut serial_sum = false;
    let mut files: Vec<PathBuf> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--repeat" => repeat = args.next().and_then(|v| v.parse().ok()).unwrap_or(3),
            "--chunk" => chunk = args.next().and_then(|v| v.parse().ok()).unwrap_or(chunk),
            "--serial-sum" => serial_sum = true,
            "--threads" => threads = args.next().and_then(|v| v.parse().ok()).unwrap_or(threads),
            "-h" | "--help" => {
                println!(
                    "usage: xsect-bench-read [--repeat N] [--threads N] [--chunk POINTS] [--serial-sum] FILE..."
                );
                return std::process::ExitCode::SUCCESS;
            }
            _ => files.push(PathBuf::from(a)),
        }
    }
    if files.is_empty() {
        eprintln!("usage: xsect-bench-read [--repeat N] [--threads N] [--chunk POINTS] [--serial-sum] FILE...");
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
        let mut rec = serde_json::json!({"file": name, "format": fmt, "file_size": bytes.len()});
        let mut pts_rate_1 = 0.0;
        for &t in &thread_counts {
            let (t_mem, c_mem) = best(repeat, || mem_sum(&bytes, t));
            let limit = size / t_mem;
            // Below 3 clock ticks the CPU time is too coarse to use.
            let limit_cpu = if c_mem >= 0.03 {
                size / c_mem
            } else {
                f64::NAN
            };
            let mut n_points = 0u64;
            let (t_read, c_read) = best(repeat, || {
                let acc = Mutex::new(DVec3::ZERO);
                let stats = src.read_parallel(chunk, t, &|c: &[DVec3]| {
                    let s: DVec3 = if serial_sum {
                        c.iter().copied().sum()
                    } else {
                        sum_lanes(c)
                    };
                    *acc.lock().unwrap_or_else(|e| e.into_inner()) += s;
                    Ok(())
                });
                match stats {
                    Ok(s) => n_points = s.points,
                    Err(e) => {
                        eprintln!("xsect-bench-read: {e}");
                        std::process::exit(1);
                    }
                }
                black_box(acc.into_inner().unwrap_or_default());
                n_points
            });
            let pts_rate = n_points as f64 / t_read;
            let byte_rate = size / t_read;
            if t == 1 {
                pts_rate_1 = pts_rate;
            }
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
                n_points as f64 / c_read / 1e6,
                limit_cpu / 1e6,
                100.0 * (size / c_read) / limit_cpu
            );
            rec[format!("threads_{t}")] = serde_json::json!({
                "points": n_points,
                "seconds": t_read,
                "points_per_s": pts_rate,
                "bytes_per_s": byte_rate,
                "memory_limit_bytes_per_s": limit,
                "fraction_of_limit": byte_rate / limit,
                "cpu_seconds": c_read,
                "points_per_cpu_s": n_points as f64 / c_read,
                "memory_limit_bytes_per_cpu_s": limit_cpu,
                "speedup_vs_1_thread": pts_rate / pts_rate_1,
            });
        }
        json_lines.push(rec.to_string());
    }
    for l in json_lines {
        println!("{l}");
    }
    if let Some(m) = peak_rss_mib() {
        println!("peak RSS: {m} MiB");
    }
    std::process::ExitCode::SUCCESS
}
