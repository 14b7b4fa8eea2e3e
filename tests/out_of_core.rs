//! Out of core, proven (scaled down for CI): a shuffled cloud 9× the
//! `--memory` budget runs with peak RSS ≤ budget + a fixed overhead, and the
//! same cloud spatially ordered spills far less. The full-size version
//! (100M points, --memory 256MiB) is `tools/bench-run.sh`.
//!
//! The input is the raw point format, read with buffered reads, so VmHWM
//! measures the pipeline alone (a memory-mapped LAS adds its touched file
//! pages to VmHWM; see docs/run.md). The job runs in this test's own process
//! (one test in this file) with a processor that does no geometry: the
//! debug-build geometry would take minutes, and the budget charges workers
//! their working memory separately (`worker_bytes_per_point`).

use std::path::Path;

use glam::DVec3;
use xsect::binning::FinishedSlice;
use xsect::geometry::SliceOutline;
use xsect::progress::Progress;
use xsect::record::SliceRecord;
use xsect::run::Job;
use xsect::run::SliceProcessor;
use xsect::slicing::Axis;
use xsect::source::cache::RawPointWriter;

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

/// The documented fixed overhead above `--memory` (docs/run.md): binary and
/// libraries (~8 MiB resident, more for this test binary), chunk buffers
/// (5.25 MiB), I/O buffers, thread stacks, the per-thread malloc arenas.
const FIXED_OVERHEAD: u64 = 32 << 20;
const BUDGET: u64 = 16 << 20;
const POINTS: usize = 6_000_000;

/// A tube r = 40, z 0..100, with a wavy surface; `ordered` sorts by z.
fn write_cloud(path: &Path, ordered: bool) {
    let mut w = RawPointWriter::create(path).unwrap();
    let mut chunk = Vec::with_capacity(65_536);
    let n = POINTS as u64;
    for i in 0..n {
        // a bijective scramble of i gives a shuffled order in constant memory
        let k = if ordered { i } else { (i * 2_654_435_761) % n };
        let z = k as f64 / n as f64 * 100.0;
        let a = (k as f64 * 0.618_033_988_75).fract() * std::f64::consts::TAU;
        let r = 40.0 + (3.0 * a).sin();
        chunk.push(DVec3::new(r * a.cos(), r * a.sin(), z));
        if chunk.len() == chunk.capacity() {
            w.write(&chunk).unwrap();
            chunk.clear();
        }
    }
    w.write(&chunk).unwrap();
    w.finish().unwrap();
}

fn run(input: &Path, out: &Path) -> serde_json::Value {
    let mut job = Job::new(input, out, Axis::Z, Some(0.5));
    job.memory = BUDGET;
    job.threads = 2;
    // the processor keeps nothing but the slice itself, which the ledger
    // already charges (with its reload buffer) at 48 B/point
    job.worker_bytes_per_point = 0;
    job.run(&NoGeometry, &Progress::hidden()).unwrap();
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn shuffled_cloud_nine_times_the_budget_stays_under_it() {
    let dir = tempfile::tempdir().unwrap();
    let shuffled = dir.path().join("shuffled.pts");
    let ordered = dir.path().join("ordered.pts");
    write_cloud(&shuffled, false);
    write_cloud(&ordered, true);
    let size = std::fs::metadata(&shuffled).unwrap().len();
    assert!(size >= 5 * BUDGET, "input {size} B is not 5× the budget");

    // ordered first: VmHWM is a per-process peak, so its figure is its own
    let o = run(&ordered, &dir.path().join("o"));
    let s = run(&shuffled, &dir.path().join("s"));
    let get = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap();
    println!(
        "input {} MiB, budget {} MiB: shuffled peak RSS {} MiB (anon {} MiB), spilled {} MiB; \
         ordered peak RSS {} MiB (anon {} MiB), spilled {} MiB",
        size >> 20,
        BUDGET >> 20,
        get(&s, "peak_rss_bytes") >> 20,
        get(&s, "peak_anon_rss_bytes") >> 20,
        get(&s, "spilled_bytes") >> 20,
        get(&o, "peak_rss_bytes") >> 20,
        get(&o, "peak_anon_rss_bytes") >> 20,
        get(&o, "spilled_bytes") >> 20,
    );
    assert_eq!(get(&s, "points"), POINTS as u64);
    assert_eq!(get(&s, "slices"), 200);
    assert!(
        get(&s, "peak_rss_bytes") <= BUDGET + FIXED_OVERHEAD,
        "peak RSS {} > budget + overhead",
        get(&s, "peak_rss_bytes")
    );
    // the shuffled run had to spill most of the cloud; the ordered one almost nothing
    assert!(get(&s, "spilled_bytes") > (POINTS as u64 * 24) / 2);
    assert!(get(&o, "spilled_bytes") * 20 < get(&s, "spilled_bytes"));
    // and the outputs do not depend on the order in which points arrived…
    // (the records' point counts per slice are identical)
    let counts = |d: &str| -> Vec<u64> {
        std::fs::read_to_string(dir.path().join(d).join("curves.jsonl"))
            .unwrap()
            .lines()
            .map(|l| {
                serde_json::from_str::<serde_json::Value>(l).unwrap()["points"]
                    .as_u64()
                    .unwrap()
            })
            .collect()
    };
    assert_eq!(counts("s"), counts("o"));
}
