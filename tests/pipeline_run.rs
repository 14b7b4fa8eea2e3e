//! End-to-end tests of `xsect run`'s pipeline in-process, with a simple
//! processor whose record encodes exactly which points each slice received.

mod common;

use common::records;

use std::path::Path;

use glam::{DVec2, DVec3};
use xsect::binning::FinishedSlice;
use xsect::geometry::SliceOutline;
use xsect::progress::Progress;
use xsect::record::SliceRecord;
use xsect::run::Job;
use xsect::run::SliceProcessor;
use xsect::slicing::Axis;
use xsect::source::cache::write_raw_points;
use xsect::{Error, Result};

/// Records, per slice, an order-independent exact checksum of its points.
struct Checksum {
    fail_slice: Option<u64>,
}

fn checksum(points: &[DVec2]) -> (i64, i64) {
    points.iter().fold((0i64, 0i64), |(a, b), p| {
        (
            a + (p.x * 1000.0).round() as i64,
            b + (p.y * 1000.0).round() as i64,
        )
    })
}

impl SliceProcessor for Checksum {
    fn process(&self, s: &FinishedSlice) -> Result<SliceRecord> {
        if Some(s.index) == self.fail_slice {
            if s.index % 2 == 0 {
                panic!("deliberate panic in slice {}", s.index);
            }
            return Err(Error::usage("deliberate failure", "none"));
        }
        let (a, b) = checksum(&s.points);
        let outline = SliceOutline {
            notes: vec![format!("sum {a} {b}")],
            ..SliceOutline::default()
        };
        Ok(SliceRecord::from_outline(
            s.index,
            &s.frame,
            s.range,
            s.points.len() as u64,
            &outline,
        ))
    }
}

/// A box-shell-like cloud on an integer-ish lattice (z multiples of 0.25,
/// so many points sit exactly on slab boundaries), in scan order or shuffled.
fn cloud(n: usize, shuffled: bool) -> Vec<DVec3> {
    let mut pts: Vec<DVec3> = (0..n)
        .map(|i| {
            let k = i as f64;
            DVec3::new(
                (k * 0.618).sin() * 30.0,
                (k * 0.414).cos() * 20.0,
                ((i * 7919) % 400) as f64 * 0.25, // z in [0, 99.75]
            )
        })
        .collect();
    pts.sort_by(|a, b| a.z.total_cmp(&b.z));
    if shuffled {
        // deterministic Fisher-Yates
        let mut s = 0x1234_5678_9abc_def0u64;
        for i in (1..pts.len()).rev() {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            pts.swap(i, (s % (i as u64 + 1)) as usize);
        }
    }
    pts
}

fn job(input: &Path, out: &Path, memory: u64) -> Job {
    let mut j = Job::new(input, out, Axis::Z, Some(1.0));
    j.memory = memory;
    j.threads = 2;
    j
}

#[test]
fn slices_tile_the_cloud_and_spill_does_not_change_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let pts = cloud(200_000, true);
    let shuffled = dir.path().join("shuffled.pts");
    write_raw_points(&shuffled, &pts).unwrap();
    let mut sorted = pts.clone();
    sorted.sort_by(|a, b| a.z.total_cmp(&b.z));
    let ordered = dir.path().join("ordered.pts");
    write_raw_points(&ordered, &sorted).unwrap();

    let p = Progress::hidden();
    let proc_ = Checksum { fail_slice: None };
    let big = job(&shuffled, &dir.path().join("big"), 1 << 30)
        .run(&proc_, &p)
        .unwrap();
    // 200k points × 24 B = 4.8 MB of slice points; budget 2 MiB forces spilling
    let mut small_job = job(&shuffled, &dir.path().join("small"), 2 << 20);
    small_job.worker_bytes_per_point = 16;
    let small = small_job.run(&proc_, &p).unwrap();
    let mut ord_job = job(&ordered, &dir.path().join("ord"), 2 << 20);
    ord_job.worker_bytes_per_point = 16;
    let ord = ord_job.run(&proc_, &p).unwrap();

    assert_eq!(big.bin.spilled_bytes, 0);
    assert!(small.bin.spilled_bytes > 0, "{:?}", small.bin);
    assert!(
        ord.bin.spilled_bytes * 10 < small.bin.spilled_bytes.max(1),
        "ordered {:?} vs shuffled {:?}",
        ord.bin,
        small.bin
    );
    assert!(small.bin.peak_resident <= 2 << 20, "{:?}", small.bin);

    let a = std::fs::read(dir.path().join("big/curves.jsonl")).unwrap();
    let b = std::fs::read(dir.path().join("small/curves.jsonl")).unwrap();
    assert_eq!(a, b, "spilling changed the output");

    // every point is in exactly one slab; z on a boundary goes to the upper slab,
    // the top point (z = 99.75) to the last slab (closed)
    let recs = records(&dir.path().join("big"));
    let zmin = pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let zmax = pts.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(recs.len(), (zmax - zmin).ceil() as usize);
    let mut total = 0;
    for (i, r) in recs.iter().enumerate() {
        assert_eq!(r["slice"].as_u64().unwrap(), i as u64);
        let t0 = r["range"][0].as_f64().unwrap();
        let t1 = r["range"][1].as_f64().unwrap();
        let last = i + 1 == recs.len();
        let mine: Vec<DVec2> = pts
            .iter()
            .filter(|p| p.z >= t0 && (p.z < t1 || (last && p.z <= t1)))
            .map(|p| DVec2::new(p.x, p.y))
            .collect();
        assert_eq!(
            r["points"].as_u64().unwrap(),
            mine.len() as u64,
            "slice {i}"
        );
        let (x, y) = checksum(&mine);
        assert_eq!(r["notes"][0].as_str().unwrap(), format!("sum {x} {y}"));
        if i > 0 {
            assert_eq!(
                recs[i - 1]["range"][1],
                r["range"][0],
                "gap before slice {i}"
            );
        }
        total += mine.len();
    }
    assert_eq!(total, pts.len());
    assert_eq!(big.summary.points, pts.len() as u64);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("big/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["slices"].as_u64().unwrap(), recs.len() as u64);
    assert!(summary["peak_rss_bytes"].as_u64().unwrap() > 0);
}

#[test]
fn failed_slices_are_recorded_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("c.pts");
    write_raw_points(&input, &cloud(20_000, false)).unwrap();
    for bad in [3u64, 4] {
        let out = dir.path().join(format!("o{bad}"));
        let rep = job(&input, &out, 1 << 30)
            .run(
                &Checksum {
                    fail_slice: Some(bad),
                },
                &Progress::hidden(),
            )
            .unwrap();
        assert_eq!(
            xsect::cli::Outcome::of(&rep),
            xsect::cli::Outcome::FailedSlices
        );
        assert_eq!(rep.summary.failed_slices, 1);
        assert_eq!(rep.summary.failed_slice_indices, vec![bad]);
        let recs = records(&out);
        assert_eq!(recs.len(), 100);
        let err = recs[bad as usize]["error"].as_str().unwrap();
        assert!(err.contains("deliberate"), "{err}");
        assert!(recs[bad as usize + 1]["error"].is_null());
    }
}

#[test]
fn existing_runs_need_resume_or_force_and_changes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("c.pts");
    write_raw_points(&input, &cloud(20_000, false)).unwrap();
    let out = dir.path().join("out");
    let p = Progress::hidden();
    let pr = Checksum { fail_slice: None };
    job(&input, &out, 1 << 30).run(&pr, &p).unwrap();
    let first = std::fs::read(out.join("curves.jsonl")).unwrap();

    let e = job(&input, &out, 1 << 30)
        .run(&pr, &p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("already holds a finished run") && e.contains("--force"),
        "{e}"
    );

    let mut j = job(&input, &out, 1 << 30);
    j.resume = true;
    j.run(&pr, &p).unwrap(); // finished: nothing to do
    assert_eq!(std::fs::read(out.join("curves.jsonl")).unwrap(), first);

    let mut j = job(&input, &out, 1 << 30);
    j.resume = true;
    j.slicing.thickness = Some(0.5);
    let e = j.run(&pr, &p).unwrap_err().to_string();
    assert!(e.contains("--thickness changed: 1 → 0.5"), "{e}");

    // a changed input is refused too
    write_raw_points(&input, &cloud(20_001, false)).unwrap();
    let mut j = job(&input, &out, 1 << 30);
    j.resume = true;
    let e = j.run(&pr, &p).unwrap_err().to_string();
    assert!(e.contains("input size changed"), "{e}");

    let mut j = job(&input, &out, 1 << 30);
    j.force = true;
    j.run(&pr, &p).unwrap();
    assert_eq!(
        records(&out)
            .iter()
            .map(|r| r["points"].as_u64().unwrap())
            .sum::<u64>(),
        20_001
    );

    // a foreign curves.jsonl without a journal is not overwritten
    let other = dir.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("curves.jsonl"), b"precious\n").unwrap();
    let e = job(&input, &other, 1 << 30)
        .run(&pr, &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no xsect journal"), "{e}");
}

#[test]
fn unusable_outdir_and_tiny_budget_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("c.pts");
    write_raw_points(&input, &cloud(20_000, false)).unwrap();
    let p = Progress::hidden();
    let pr = Checksum { fail_slice: None };
    // OUTDIR below a regular file cannot be created
    let file = dir.path().join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let e = job(&input, &file.join("out"), 1 << 30)
        .run(&pr, &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("plain-file") && e.contains("-o OUTDIR"), "{e}");
    let e = job(&input, &file, 1 << 30)
        .run(&pr, &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a directory"), "{e}");
    // one slice bigger than the budget: a clear error suggesting thinner slices
    let e = job(&input, &dir.path().join("o"), 10_000)
        .run(&pr, &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--memory") && e.contains("--thickness"), "{e}");
    // a disk-full sink: curves.jsonl is a symlink to /dev/full
    if Path::new("/dev/full").exists() {
        let out = dir.path().join("full");
        std::fs::create_dir_all(&out).unwrap();
        std::os::unix::fs::symlink("/dev/full", out.join("curves.jsonl")).unwrap();
        let mut j = job(&input, &out, 1 << 30);
        j.resume = true; // the (empty) symlinked file is not a foreign result
        let e = j.run(&pr, &p).unwrap_err().to_string();
        assert!(
            e.contains("curves.jsonl") && e.contains("disk is full"),
            "{e}"
        );
    }
}

/// LAZ goes through the decoded-point cache (decoded once, in the first
/// pass): its curves equal those of the same cloud as LAS, and the cache is
/// gone at the end.
#[test]
fn laz_through_the_decode_once_cache_matches_las() {
    let dir = tempfile::tempdir().unwrap();
    let gen = env!("CARGO_BIN_EXE_xsect-gen");
    for ext in ["las", "laz"] {
        let st = std::process::Command::new(gen)
            .args([
                "cloud", "--shape", "tube", "--points", "30000", "--seed", "7", "-o",
            ])
            .arg(dir.path().join(format!("t.{ext}")))
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
    }
    let p = Progress::hidden();
    let pr = Checksum { fail_slice: None };
    for ext in ["las", "laz"] {
        // no --thickness: the default comes from the spacing estimate (pass 0
        // for LAZ, which also writes the cache)
        let mut j = Job::new(
            &dir.path().join(format!("t.{ext}")),
            &dir.path().join(ext),
            Axis::Z,
            None,
        );
        j.threads = 2;
        let r = j.run(&pr, &p).unwrap();
        assert_eq!(r.summary.points, 30_000);
        let stages: Vec<&str> = r
            .summary
            .stage_seconds
            .iter()
            .map(|s| s.0.as_str())
            .collect();
        assert_eq!(stages.contains(&"pass 0 scan"), ext == "laz", "{stages:?}");
        assert!(!dir.path().join(ext).join(".xsect/tmp").exists());
    }
    let a = std::fs::read(dir.path().join("las/curves.jsonl")).unwrap();
    let b = std::fs::read(dir.path().join("laz/curves.jsonl")).unwrap();
    assert!(!a.is_empty());
    assert_eq!(
        a, b,
        "LAZ (decoded once, cached) and LAS give different curves"
    );
}

/// Records, per slice, a checksum that depends on the order of its points
/// and on every bit of their coordinates and heights.
struct Sequence;

impl SliceProcessor for Sequence {
    fn process(&self, s: &FinishedSlice) -> Result<SliceRecord> {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for (p, z) in s.points.iter().zip(&s.heights) {
            for v in [p.x, p.y, *z] {
                h = (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
            }
        }
        let outline = SliceOutline {
            notes: vec![format!("seq {h:016x}")],
            ..SliceOutline::default()
        };
        Ok(SliceRecord::from_outline(
            s.index,
            &s.frame,
            s.range,
            s.points.len() as u64,
            &outline,
        ))
    }
}

/// A 400k-point plate with holes from `xsect-gen`, in `order`.
fn plate_cloud(path: &Path, order: &str) {
    let gen = std::process::Command::new(env!("CARGO_BIN_EXE_xsect-gen"))
        .args(["cloud", "--shape", "plate_holes", "--points", "400000"])
        .args(["--order", order, "--seed", "5", "--quiet", "-o"])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        gen.status.success(),
        "{}",
        String::from_utf8_lossy(&gen.stderr)
    );
}

#[test]
fn parallel_binning_hands_over_the_same_slices_in_file_order() {
    let dir = tempfile::tempdir().unwrap();
    let las = dir.path().join("plate.las");
    plate_cloud(&las, "shuffled");
    let p = Progress::hidden();
    let run = |name: &str, threads: usize, memory: u64| {
        let mut j = Job::new(&las, &dir.path().join(name), Axis::Z, Some(1.0));
        j.memory = memory;
        j.threads = threads;
        j.worker_bytes_per_point = 16;
        let r = j.run(&Sequence, &p).unwrap();
        let out = std::fs::read(dir.path().join(name).join("curves.jsonl")).unwrap();
        (r.bin, out)
    };
    // one thread: the sequential binner; two: one binning thread per half
    // of the file; a small budget: blocks and spills
    let (one, a) = run("one", 1, 1 << 30);
    let (two, b) = run("two", 2, 1 << 30);
    let (small, c) = run("small", 2, 9 << 20);
    assert_eq!(one.parallel_parts, 0);
    assert_eq!(two.parallel_parts, 2, "{two:?}");
    assert_eq!(small.parallel_parts, 0);
    assert!(small.spilled_bytes > 0, "{small:?}");
    assert_eq!(a, b, "parallel binning changed the slices");
    assert_eq!(a, c, "spilling changed the slices");
    assert!(String::from_utf8_lossy(&a).contains("seq "));

    // the same shape in slice order streams through the sequential binner
    let sorted = dir.path().join("sorted.las");
    plate_cloud(&sorted, "sorted-z");
    let mut j = Job::new(&sorted, &dir.path().join("sorted"), Axis::Z, Some(1.0));
    j.threads = 2;
    j.memory = 1 << 30;
    assert_eq!(j.run(&Sequence, &p).unwrap().bin.parallel_parts, 0);
}
