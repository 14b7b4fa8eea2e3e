//! What the whole-input hash costs pass 1 (issue 15; not a test).
//!
//! ```text
//! cargo run --release --bin xsect-bench-hash -- FILE [ROUNDS] [THICKNESS]
//! ```
//!
//! Runs pass 1 the way `xsect run` does on a random-access input with two or
//! more threads (`Job::count_parts`): one thread per part of the file, each
//! reading its part (`PointSource::read_part`, 32 Ki-point chunks) into a
//! histogram of z-slabs of THICKNESS (default 0.1), in three modes that
//! alternate within every round (default 10 rounds):
//! * `pass 1 + hash`: each thread also hashes its share of the mapped file a
//!   little behind its reader (`ShareHasher`), as the run does;
//! * `pass 1`: without the hash;
//! * `hash alone`: only the hashing of the shares.
//!
//! Each figure is the median over the rounds of the wall time and of the
//! threads' CPU time (`CLOCK_THREAD_CPUTIME_ID`, summed over the threads):
//! CPU time is what the hash takes from the pass, and it barely moves when
//! other processes share the machine, while wall time does. The first round
//! maps the file's pages into this process; later rounds take no page faults
//! (the run's pass 1 does), so `pass 1` here is a little cheaper than in a
//! run and the hash's share a little larger.

use std::path::Path;
use std::time::Instant;

use glam::DVec3;
use xsect::plan::histogram::Histogram;
use xsect::slicing::tiling::Tiling;
use xsect::source::hash::{combine_digests, ShareHasher};

/// The calling thread's CPU time in seconds.
fn thread_cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn main() -> xsect::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(file) = args.first() else {
        eprintln!("usage: xsect-bench-hash FILE [ROUNDS] [THICKNESS]");
        std::process::exit(2);
    };
    let rounds: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let thickness: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0.1);
    let src = xsect::source::open(Path::new(file))?;
    let Some(bytes) = src.mapped_bytes() else {
        eprintln!("{file}: not a mapped input (uncompressed LAS or binary PLY)");
        std::process::exit(2);
    };
    let Some(b) = src.info().bounds else {
        eprintln!("{file}: no bounds in the header");
        std::process::exit(2);
    };
    let tiling = Tiling::uniform(b.min[2], b.max[2], thickness)?;
    let parts = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .max(2);
    let per_part = (src.info().point_count.unwrap_or(0) / parts as u64).max(1) as f64;
    let modes = ["pass 1 + hash", "pass 1", "hash alone"];
    let mut walls = vec![Vec::new(); modes.len()];
    let mut cpus = vec![Vec::new(); modes.len()];
    for _ in 0..rounds {
        for m in 0..modes.len() {
            let (read, hash) = (m != 2, m != 1);
            let t = Instant::now();
            let out: Vec<xsect::Result<(f64, u64)>> = std::thread::scope(|s| {
                let hs: Vec<_> = (0..parts)
                    .map(|p| {
                        let (src, tiling) = (&src, &tiling);
                        s.spawn(move || {
                            let c0 = thread_cpu();
                            let mut h = Histogram::new(tiling, false)?;
                            let mut hasher = hash.then(|| ShareHasher::new(bytes, p, parts));
                            let mut seen = 0u64;
                            if read {
                                src.read_part(p, parts, 32 * 1024, &mut |c: &[DVec3]| {
                                    h.add(tiling, DVec3::Z, c);
                                    seen += c.len() as u64;
                                    if let Some(hs) = hasher.as_mut() {
                                        hs.advance(seen as f64 / per_part);
                                    }
                                    Ok(())
                                })?;
                            }
                            let d = hasher.map(ShareHasher::finish).unwrap_or_default();
                            let counted: u64 = h.counts.iter().sum();
                            Ok((thread_cpu() - c0, combine_digests(counted, d)))
                        })
                    })
                    .collect();
                hs.into_iter()
                    .map(|h| h.join().unwrap_or_else(|_| std::process::exit(101)))
                    .collect()
            });
            walls[m].push(t.elapsed().as_secs_f64());
            let mut cpu = 0.0;
            for r in out {
                let (c, digest) = r?;
                cpu += c;
                std::hint::black_box(digest);
            }
            cpus[m].push(cpu);
        }
    }
    let gb = bytes.len() as f64 / 1e9;
    println!(
        "{file}: {gb:.2} GB, {parts} threads, {rounds} rounds (medians; thread CPU summed over the threads)"
    );
    for (m, mode) in modes.iter().enumerate() {
        println!(
            "  {mode:<14} wall {:.4} s  thread CPU {:.4} s",
            median(walls[m].clone()),
            median(cpus[m].clone())
        );
    }
    let (a, b) = (median(cpus[0].clone()), median(cpus[1].clone()));
    let (wa, wb) = (median(walls[0].clone()), median(walls[1].clone()));
    println!(
        "  the hash's share of pass 1: {:.1} % of its thread CPU, {:.1} % of its wall time",
        100.0 * (a - b) / a,
        100.0 * (wa - wb) / wa
    );
    Ok(())
}
