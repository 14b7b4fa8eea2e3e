//! The hole continuation's tests.

use super::*;
use crate::geometry::{GapFill, GapSpan};
use crate::record::PlaneRecord;

fn circle(c: DVec2, r: f64, n: usize, z: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            [c.x + r * a.cos(), c.y + r * a.sin(), z]
        })
        .collect()
}

fn ring(c: DVec2, r: f64, z: f64, hole: bool) -> LoopRecord {
    let fp = circle(c, r, 48, z);
    LoopRecord {
        closed: true,
        hole,
        degree: 3,
        knots: (0..52).map(|k| k as f64).collect(),
        control_points: fp.clone(),
        feature_points: fp,
        gaps: Vec::new(),
        points: 100,
        carried: None,
    }
}

/// The hole of [`ring`] with only `keep` of its 48 feature points measured:
/// a straight span (one gap) closes the arc.
fn arc(c: DVec2, r: f64, z: f64, keep: usize) -> LoopRecord {
    let mut l = ring(c, r, z, true);
    l.feature_points.truncate(keep);
    l.control_points.truncate(keep);
    l.gaps = vec![GapSpan {
        after_feature: keep - 1,
        length: 1.0,
        fill: GapFill::Straight,
        inserted: 0,
    }];
    l
}

fn record(k: u64, loops: Vec<LoopRecord>) -> SliceRecord {
    let z = k as f64 + 0.5;
    SliceRecord {
        slice: k,
        plane: PlaneRecord {
            origin: [0.0, 0.0, z],
            normal: [0.0, 0.0, 1.0],
            u: [1.0, 0.0, 0.0],
            v: [0.0, 1.0, 0.0],
        },
        range: [k as f64, k as f64 + 1.0],
        points: 1000,
        loops,
        outliers: 0,
        epsilon: 0.3,
        notes: Vec::new(),
        error: None,
    }
}

/// Points on every loop's outline, plus (optionally) a filled disc.
fn occupancy(rec: &SliceRecord, disc: Option<(DVec2, f64)>) -> Occupancy {
    let mut pts: Vec<DVec2> = rec
        .loops
        .iter()
        .flat_map(|l| l.feature_points.iter().map(|p| DVec2::new(p[0], p[1])))
        .collect();
    if let Some((c, r)) = disc {
        let mut y = -r;
        while y <= r {
            let mut x = -r;
            while x <= r {
                if x * x + y * y <= r * r {
                    pts.push(c + DVec2::new(x, y));
                }
                x += 0.1;
            }
            y += 0.1;
        }
    }
    Occupancy::of(&pts, rec.epsilon / 6.0).unwrap()
}

const HOLE: DVec2 = DVec2::new(30.0, -18.0);
const OTHER: DVec2 = DVec2::new(-30.0, 18.0);

/// A plate (outer r = 50) with two holes; `HOLE` is measured in full in
/// slices 0–2, in part in slice 3 and not at all in 4–6; slice 7 is a
/// hub (r = 12) only.
fn occluded_plate(k: u64) -> SliceRecord {
    let z = k as f64 + 0.5;
    let outer = ring(DVec2::ZERO, 50.0, z, false);
    let other = ring(OTHER, 3.0, z, true);
    match k {
        0..=2 => record(k, vec![outer, other, ring(HOLE, 3.0, z, true)]),
        3 => record(k, vec![outer, other, arc(HOLE, 3.0, z, 10)]),
        4..=6 => record(k, vec![outer, other]),
        _ => record(k, vec![ring(DVec2::ZERO, 12.0, z, false)]),
    }
}

fn run(carry: &mut HoleCarry, k: u64, disc: Option<(DVec2, f64)>) -> SliceRecord {
    let mut r = occluded_plate(k);
    let o = occupancy(&r, disc);
    carry.apply(&mut r, Some(&o));
    r
}

/// A continuation that has passed slices `0..n` of [`occluded_plate`].
fn through(n: u64) -> HoleCarry {
    let mut c = HoleCarry::new(CarryParams::default());
    for k in 0..n {
        run(&mut c, k, None);
    }
    c
}

fn carried(r: &SliceRecord) -> Vec<&LoopRecord> {
    r.loops.iter().filter(|l| l.carried.is_some()).collect()
}

#[test]
fn an_occluded_hole_is_carried_until_the_material_ends() {
    let mut c = HoleCarry::new(CarryParams::default());
    for k in 0..3 {
        assert!(carried(&run(&mut c, k, None)).is_empty(), "slice {k}");
    }
    // slice 3: the partial arc is replaced by slice 2's loop
    let r = run(&mut c, 3, None);
    assert_eq!(r.loops.len(), 3);
    let l = carried(&r);
    assert_eq!(l.len(), 1);
    let from = l[0].carried.unwrap();
    assert_eq!(from.slice, 2);
    assert!(from.measured > 0.1 && from.measured < 0.3, "{from:?}");
    assert_eq!(l[0].feature_points.len(), 48);
    // slices 4–6: added, on the slice's own plane
    for k in 4..7 {
        let r = run(&mut c, k, None);
        let l = carried(&r);
        assert_eq!(l.len(), 1, "slice {k}");
        assert!(l[0].hole && l[0].closed);
        assert_eq!(l[0].carried.unwrap().measured, 0.0);
        for p in &l[0].feature_points {
            assert!((p[2] - (k as f64 + 0.5)).abs() < 1e-12);
            let d = DVec2::new(p[0], p[1]).distance(HOLE);
            assert!((d - 3.0).abs() < 1e-9);
        }
    }
    // slice 7: the hole would lie outside the hub: not carried, track ends
    assert!(carried(&run(&mut c, 7, None)).is_empty());
    assert_eq!(c.tracks(), 0);
}

#[test]
fn a_hole_that_ends_fully_measured_is_not_carried() {
    let mut c = through(3);
    // slice 3 without the partial arc: the hole stopped after slice 2
    let mut r = record(
        3,
        vec![
            ring(DVec2::ZERO, 50.0, 3.5, false),
            ring(OTHER, 3.0, 3.5, true),
        ],
    );
    let o = occupancy(&r, None);
    c.apply(&mut r, Some(&o));
    assert_eq!(r.loops.len(), 2);
    assert!(carried(&r).is_empty());
}

#[test]
fn points_inside_the_hole_end_the_track() {
    let mut c = through(4);
    // a scanned bottom face fills the hole in slice 4
    let r = run(&mut c, 4, Some((HOLE, 3.0)));
    assert!(carried(&r).is_empty());
    assert!(carried(&run(&mut c, 5, None)).is_empty());
    // and without an occupancy grid nothing is carried either
    let mut c = through(4);
    let mut r = occluded_plate(4);
    c.apply(&mut r, None);
    assert!(carried(&r).is_empty());
}

#[test]
fn a_loop_near_the_hole_stops_the_carry() {
    let mut c = through(4);
    // a bigger, well-measured hole around the old one (a counterbore)
    let mut r = occluded_plate(4);
    r.loops.push(ring(HOLE, 5.0, 4.5, true));
    let o = occupancy(&r, None);
    c.apply(&mut r, Some(&o));
    assert!(carried(&r).is_empty());
}

#[test]
fn disabled_changes_nothing() {
    let mut c = HoleCarry::new(CarryParams {
        enabled: false,
        ..CarryParams::default()
    });
    for k in 0..8 {
        let r = run(&mut c, k, None);
        assert_eq!(r, occluded_plate(k));
    }
}

#[test]
fn saved_state_continues_exactly() {
    let mut whole = HoleCarry::new(CarryParams::default());
    let straight: Vec<SliceRecord> = (0..8).map(|k| run(&mut whole, k, None)).collect();
    for cut in 0..8 {
        let mut c = HoleCarry::new(CarryParams::default());
        let mut out: Vec<SliceRecord> = (0..cut).map(|k| run(&mut c, k, None)).collect();
        let mut c = HoleCarry::restore(CarryParams::default(), &c.state()).unwrap();
        out.extend((cut..8).map(|k| run(&mut c, k, None)));
        assert_eq!(out, straight, "cut at {cut}");
    }
    assert!(HoleCarry::restore(CarryParams::default(), b"not json").is_err());
}

#[test]
fn a_failed_slice_ends_every_track() {
    let mut c = through(4);
    let mut f = occluded_plate(4);
    f.loops.clear();
    f.error = Some("failed".into());
    c.apply(&mut f, None);
    assert!(f.loops.is_empty());
    assert!(carried(&run(&mut c, 5, None)).is_empty());
}

#[test]
fn a_hole_seen_well_once_is_not_carried() {
    let mut c = HoleCarry::new(CarryParams::default());
    let z = |k: u64| k as f64 + 0.5;
    let plate = |k: u64| vec![ring(DVec2::ZERO, 50.0, z(k), false)];
    let mut seq: Vec<SliceRecord> = Vec::new();
    let mut r0 = record(0, plate(0));
    r0.loops.push(ring(HOLE, 3.0, z(0), true));
    seq.push(r0);
    let mut r1 = record(1, plate(1));
    r1.loops.push(arc(HOLE, 3.0, z(1), 10));
    seq.push(r1);
    seq.extend((2..5).map(|k| record(k, plate(k))));
    for mut r in seq {
        let o = occupancy(&r, None);
        c.apply(&mut r, Some(&o));
        assert!(carried(&r).is_empty(), "slice {}", r.slice);
    }
}

#[test]
fn a_partial_arc_closed_by_a_chord_is_replaced() {
    let mut c = through(3);
    // two thirds of the wall, closed by a chord that is not flagged as a gap
    let mut r = occluded_plate(3);
    let mut l = arc(HOLE, 3.0, 3.5, 32);
    l.gaps.clear();
    r.loops[2] = l;
    let o = occupancy(&r, None);
    c.apply(&mut r, Some(&o));
    let l = carried(&r);
    assert_eq!(l.len(), 1);
    assert_eq!(l[0].feature_points.len(), 48);
    let m = l[0].carried.unwrap().measured;
    assert!(m > 0.5 && m < 0.8, "{m}");
}

#[test]
fn occupancy_counts_cells_inside_only() {
    let pts: Vec<DVec2> = (0..100).map(|i| DVec2::new(i as f64 * 0.1, 0.0)).collect();
    let o = Occupancy::of(&pts, 0.1).unwrap();
    let square = [
        DVec2::new(2.0, -1.0),
        DVec2::new(4.0, -1.0),
        DVec2::new(4.0, 1.0),
        DVec2::new(2.0, 1.0),
    ];
    let f = o.fill_inside(&square, 0.2).unwrap();
    assert!(f > 0.0 && f < 0.2, "{f}");
    assert!(o.fill_inside(&square, 1.5).is_none());
    assert!(Occupancy::of(&[], 0.1).is_none());
    assert!(Occupancy::of(&pts, f64::NAN).is_none());
}
