//! The binner's tests: completion, windows, resume, parallel parts, changed inputs.

use super::*;
use crossbeam_channel::bounded;

fn plan(counts: Vec<u64>, budget: u64) -> BinPlan {
    let n = counts.len();
    BinPlan {
        normal: DVec3::Z,
        tiling: Arc::new(Tiling::uniform(0.0, n as f64, 1.0).unwrap()),
        counts: SliceArray::from_vec(counts),
        clamp: true,
        skip_below: 0,
        budget,
        worker_bytes_per_point: 0,
        window: 0,
    }
}

/// A shuffled cloud: 20 slices × 500 points, interleaved.
fn shuffled() -> Vec<DVec3> {
    let mut v = Vec::new();
    for k in 0..500 {
        for s in 0..20 {
            v.push(DVec3::new(k as f64, s as f64, s as f64 + 0.5));
        }
    }
    v
}

fn run(points: &[DVec3], budget: u64, skip: u64) -> (Vec<FinishedSlice>, BinStats) {
    let dir = tempfile::tempdir().unwrap();
    let mut p = plan(vec![500; 20], budget);
    p.skip_below = skip;
    let spill = Spill::new(&dir.path().join("spill")).unwrap();
    let ledger = Ledger::default();
    let cancel = AtomicBool::new(false);
    let (tx, rx) = bounded(1);
    let mut got = Vec::new();
    let stats = std::thread::scope(|s| {
        let h = s.spawn(|| {
            let mut b = Binner::new(p, spill, &ledger, tx, &cancel).unwrap();
            for c in points.chunks(333) {
                b.push(c).unwrap().unwrap();
            }
            b.finish().unwrap().0
        });
        for sl in rx.iter() {
            ledger.release(sl.points.len() as u64 * 2 * POINT_BYTES);
            got.push(sl);
        }
        h.join().unwrap()
    });
    (got, stats)
}

#[test]
fn every_slice_completes_once_in_file_order() {
    let pts = shuffled();
    let (big, s_big) = run(&pts, 1 << 30, 0);
    assert_eq!(s_big.spilled_bytes, 0);
    assert_eq!(big.len(), 20);
    // a tight budget spills but hands over identical slices
    let (small, s_small) = run(&pts, 60_000, 0);
    assert!(s_small.spilled_bytes > 0);
    assert!(s_small.peak_resident <= 60_000, "{s_small:?}");
    let mut a = big.clone();
    let mut b = small.clone();
    a.sort_by_key(|s| s.index);
    b.sort_by_key(|s| s.index);
    assert_eq!(a, b);
    for s in &a {
        assert_eq!(s.points.len(), 500);
        // file order preserved: x runs 0..500
        assert!(s.points.windows(2).all(|w| w[0].x < w[1].x));
        assert_eq!(s.range, [s.index as f64, s.index as f64 + 1.0]);
        // heights above the mid-plane: every point sits at z = index + 0.5
        assert_eq!(s.heights, vec![0.0; 500]);
    }
}

#[test]
fn ordered_input_completes_slices_early() {
    let mut pts = shuffled();
    pts.sort_by(|a, b| a.z.total_cmp(&b.z));
    // 200 kB is less than the cloud (240 kB) but holds a few slices in flight
    let (got, st) = run(&pts, 200_000, 0);
    assert_eq!(st.spilled_bytes, 0, "ordered input needs no spill");
    let (_, shuffled) = run(&shuffled(), 200_000, 0);
    assert!(shuffled.spilled_bytes > 0);
    let idx: Vec<u64> = got.iter().map(|s| s.index).collect();
    assert_eq!(idx, (0..20).collect::<Vec<_>>());
}

#[test]
fn window_holds_slices_until_the_writer_moves_on() {
    // many empty slices ahead of one that fills last: with a window,
    // the binner hands over at most `window` slices past the writer
    let dir = tempfile::tempdir().unwrap();
    let mut counts = vec![0u64; 1000];
    counts[0] = 2;
    let mut p = plan(counts, 1 << 30);
    p.window = 10;
    let spill = Spill::new(&dir.path().join("spill")).unwrap();
    let ledger = Ledger::default();
    let cancel = AtomicBool::new(false);
    let (tx, rx) = bounded(2000);
    let mut b = Binner::new(p, spill, &ledger, tx, &cancel).unwrap();
    b.push(&[DVec3::new(0.0, 0.0, 0.5)]).unwrap().unwrap();
    let early: Vec<u64> = rx.try_iter().map(|s| s.index).collect();
    assert_eq!(early, (1..10).collect::<Vec<_>>());
    b.push(&[DVec3::new(1.0, 0.0, 0.5)]).unwrap().unwrap();
    assert_eq!(rx.try_iter().map(|s| s.index).collect::<Vec<_>>(), vec![0]);
    ledger.advance_writer(10);
    // the writer moves on: finish waits for it and sends the rest in order
    let got = std::thread::scope(|s| {
        let h = s.spawn(|| b.finish().unwrap());
        let mut got = Vec::new();
        while got.len() < 990 {
            if let Ok(sl) = rx.recv_timeout(Duration::from_secs(10)) {
                ledger.advance_writer(sl.index + 1);
                got.push(sl.index);
            } else {
                break;
            }
        }
        h.join().unwrap();
        got
    });
    assert_eq!(got, (10..1000).collect::<Vec<_>>());
}

#[test]
fn resume_skips_written_slices() {
    let (got, st) = run(&shuffled(), 1 << 30, 15);
    assert_eq!(
        got.iter().map(|s| s.index).collect::<Vec<_>>(),
        vec![15, 16, 17, 18, 19]
    );
    assert_eq!(st.points, 2500);
}

#[test]
fn parallel_binning_only_for_slices_spread_over_parts() {
    // shuffled: every slice in both halves
    let a = |v: Vec<u64>| SliceArray::from_vec(v);
    assert!(spread_over_parts(&[a(vec![5, 5, 5]), a(vec![5, 5, 5])]));
    // in slice order: each slice in one half (the boundary slice in both)
    assert!(!spread_over_parts(&[
        a(vec![9, 9, 2, 0, 0]),
        a(vec![0, 0, 7, 9, 9])
    ]));
    // one part, or nothing
    assert!(!spread_over_parts(&[a(vec![5, 5])]));
    assert!(!spread_over_parts(&[]));
}

#[test]
fn bin_parts_matches_push_and_refuses_wrong_part_counts() {
    use crate::source::cache::{write_raw_points, RawPointFile};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("pts.pts");
    let pts = shuffled();
    write_raw_points(&file, &pts).unwrap();
    let src = RawPointFile::open(&file).unwrap();
    let ledger = Ledger::default();
    let cancel = AtomicBool::new(false);
    let bin = |parts: &[Vec<u64>]| {
        let parts: Vec<SliceArray<u64>> = parts
            .iter()
            .map(|p| SliceArray::from_vec(p.clone()))
            .collect();
        let spill = Spill::new(&dir.path().join("spill")).unwrap();
        let (tx, rx) = bounded(64);
        let mut b = Binner::new(plan(vec![500; 20], 1 << 30), spill, &ledger, tx, &cancel).unwrap();
        assert!(b.is_direct());
        let r = b.bin_parts(&src, &parts, 333, &|_| {});
        drop(b);
        let got: Vec<FinishedSlice> = rx.try_iter().collect();
        for s in &got {
            ledger.release(s.points.len() as u64 * 2 * POINT_BYTES);
        }
        (r, got)
    };
    // this source reads everything as part 0: the counts say so
    let (r, mut got) = bin(&[vec![500; 20], vec![0; 20]]);
    assert!(matches!(r, Ok(Ok(_))), "{r:?}");
    let (mut want, _) = run(&pts, 1 << 30, 0);
    got.sort_by_key(|s| s.index);
    want.sort_by_key(|s| s.index);
    assert_eq!(got, want);
    // the same totals split differently: part 0 gets more than counted
    let (r, got) = bin(&[vec![499; 20], vec![1; 20]]);
    let e = r.expect_err("an error, not a panic");
    assert!(e.to_string().contains("input changed"), "{e}");
    assert!(got.is_empty());
    // totals that do not add up are refused before any read
    let (r, _) = bin(&[vec![500; 20], vec![1; 20]]);
    assert!(r.is_err());
}

#[test]
fn more_points_than_counted_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let spill = Spill::new(&dir.path().join("s")).unwrap();
    let ledger = Ledger::default();
    let cancel = AtomicBool::new(false);
    let (tx, _rx) = bounded(10);
    let mut b = Binner::new(plan(vec![1, 1], 1 << 20), spill, &ledger, tx, &cancel).unwrap();
    let e = b
        .push(&[DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.0, 0.0, 0.6)])
        .err()
        .unwrap();
    assert!(e.to_string().contains("input changed"), "{e}");
}
