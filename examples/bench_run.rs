//! End-to-end throughput of `xsect run` next to a read-only pass over the
//! same file, in the same process, with the time of every stage.
//!
//! ```text
//! cargo run --release --example bench_run -- INPUT [--thickness T] [--threads N] [--memory SIZE] [--axis z]
//! ```
//!
//! Runs, in order: (1) a read-only pass (`PointSource::read`, the same call
//! the pipeline's passes use, single thread), (2) the full job with a
//! processor that does no geometry (reader + binning + writer: the
//! pipeline's own ceiling), (3) the full job with the real geometry. Prints
//! points/s for each and names the stage that limits (3). Used by
//! `tools/bench-run.sh`; the figures go into BENCHMARKS.md.

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;
use xsect::binning::FinishedSlice;
use xsect::geometry::SliceOutline;
use xsect::progress::Progress;
use xsect::record::SliceRecord;
use xsect::run::{GeometryProcessor, SliceProcessor};
use xsect::run::{Job, RunReport};
use xsect::slicing::Axis;
use xsect::source::CHUNK_POINTS;

/// No geometry: the record of an empty outline.
struct NoGeometry;

impl SliceProcessor for NoGeometry {
    fn process(&self, s: &FinishedSlice) -> xsect::Result<SliceRecord> {
        Ok(SliceRecord::from_outline(
            s.index,
            &s.frame,
            s.range,
            s.points.len() as u64,
            &SliceOutline::default(),
        ))
    }
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn report(label: &str, r: &RunReport, secs: f64) {
    let s = &r.summary;
    println!(
        "{label}: {} points, {} slices, {:.2} s, {:.2} Mpts/s, peak RSS {:.0} MiB (anon {:.0} MiB), spilled {:.0} MiB, loops {}",
        s.points,
        s.slices,
        secs,
        s.points as f64 / secs / 1e6,
        s.peak_rss_bytes as f64 / 1048576.0,
        s.peak_anon_rss_bytes as f64 / 1048576.0,
        s.spilled_bytes as f64 / 1048576.0,
        s.loops
    );
    for (name, t) in &s.stage_seconds {
        println!("    {name:<55} {t:8.3} s");
    }
}

/// The pass-2 stage with the most CPU time per thread (busy wall time
/// also counts waiting for a descheduled thread and, for the binner, waiting
/// for room behind the workers, so CPU time is the fairer yardstick on a
/// shared machine).
fn limiting(r: &RunReport, threads: usize) -> String {
    let mut best = (String::new(), 0.0);
    for (name, t) in &r.summary.stage_seconds {
        if !name.starts_with("pass 2") || !name.ends_with("thread CPU") {
            continue;
        }
        let per = if name.contains("extract") {
            t / threads as f64
        } else {
            *t
        };
        if per > best.1 {
            best = (name.clone(), per);
        }
    }
    format!("{} ({:.2} s CPU per thread)", best.0, best.1)
}

fn main() -> xsect::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(input) = args.first().map(PathBuf::from) else {
        eprintln!(
            "usage: bench_run INPUT [--thickness T] [--threads N] [--memory SIZE] [--axis A]"
        );
        std::process::exit(2);
    };
    let thickness: f64 = arg(&args, "--thickness")
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.1);
    let threads: usize = arg(&args, "--threads")
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let memory = arg(&args, "--memory")
        .map(|m| xsect::memory::parse_size(&m).unwrap_or(256 << 20))
        .unwrap_or(256 << 20);
    let axis: Axis = arg(&args, "--axis")
        .and_then(|a| a.parse().ok())
        .unwrap_or(Axis::Z);
    let size = std::fs::metadata(&input)
        .map_err(|e| xsect::Error::io(&input, e))?
        .len();

    // (1) read-only pass
    let src = xsect::source::cache::open_input(&input)?;
    let t = Instant::now();
    let mut sum = DVec3::ZERO;
    let st = src.read(CHUNK_POINTS, &mut |c: &[DVec3]| {
        sum += c.iter().copied().sum::<DVec3>();
        Ok(())
    })?;
    let read_s = t.elapsed().as_secs_f64();
    println!(
        "read-only pass: {} points, {:.2} s, {:.2} Mpts/s, {:.0} MB/s (checksum {:.3e})",
        st.points,
        read_s,
        st.points as f64 / read_s / 1e6,
        size as f64 / read_s / 1e6,
        sum.x + sum.y + sum.z
    );
    drop(src);

    let dir = std::env::temp_dir().join(format!("xsect-bench-run-{}", std::process::id()));
    let mk = |sub: &str| {
        let mut j = Job::new(&input, &dir.join(sub), axis, Some(thickness));
        j.threads = threads;
        j.memory = memory;
        j.force = true;
        j
    };
    // the allocator policy `xsect run` sets (before any thread starts)
    xsect::memory::configure_allocator(mk("policy").cloud_fits_hint());
    let quiet = Progress::hidden();
    // (2) pipeline without geometry
    let t = Instant::now();
    let r = mk("nogeom").run(&NoGeometry, &quiet)?;
    let s2 = t.elapsed().as_secs_f64();
    report("run, no geometry", &r, s2);
    // (3) the real thing
    let t = Instant::now();
    let r = mk("full").run(&GeometryProcessor::default(), &quiet)?;
    let s3 = t.elapsed().as_secs_f64();
    report("run, with geometry", &r, s3);
    println!(
        "ratio end-to-end / read-only: {:.2}; limiting stage: {}",
        (r.summary.points as f64 / s3) / (st.points as f64 / read_s),
        limiting(&r, threads)
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
