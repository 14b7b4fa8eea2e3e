//! Cost of the hole continuation (`pipeline::carry`) as the writer runs it:
//! per written slice, one forward step and a fresh backward pass over the
//! [`LOOK_AHEAD`] slices after it. Two scenes: a perforated sheet (an outer
//! outline and 2000 holes of 24 feature points per slice, nothing
//! occluded: the steady state) and a plate whose 4 holes of 500 feature
//! points each fade out over the slices (tracks that replace and carry).
//!
//! `cargo bench --bench carry` (slices per second).

use std::f64::consts::TAU;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::{DVec2, DVec3};
use xsect::carry::{CarryParams, HoleCarry, Occupancy, LOOK_AHEAD};
use xsect::geometry::spline::{interpolate_closed, Parametrization};
use xsect::geometry::{Loop2, SliceOutline};
use xsect::record::SliceRecord;
use xsect::slicing::SliceFrame;

const SLICES: usize = 40;

fn ring(c: DVec2, r: f64, n: usize, keep: usize, hole: bool) -> Loop2 {
    let pts: Vec<DVec2> = (0..keep)
        .map(|k| c + r * DVec2::from_angle(k as f64 / n as f64 * TAU))
        .collect();
    Loop2 {
        closed: true,
        hole,
        spline: interpolate_closed(&pts, &[], Parametrization::Centripetal).unwrap(),
        feature_points: pts,
        gaps: Vec::new(),
        points: 1000,
    }
}

/// Records and occupancies; `fade(slice)` is the fraction of each small
/// hole's wall kept in that slice.
fn scene(
    holes: (usize, usize),
    n: usize,
    fade: impl Fn(usize) -> f64,
) -> Vec<(SliceRecord, Occupancy)> {
    (0..SLICES)
        .map(|i| {
            let frame = SliceFrame::new(DVec3::Z, i as f64 + 0.5);
            let w = holes.0 as f64 * 10.0;
            let mut loops = vec![ring(DVec2::splat(w / 2.0), w, 400, 400, false)];
            let keep = ((n as f64 * fade(i)).round() as usize).min(n);
            for y in 0..holes.1 {
                for x in 0..holes.0 {
                    if keep >= 3 {
                        let c = DVec2::new(x as f64 * 10.0 + 5.0, y as f64 * 10.0 + 5.0);
                        loops.push(ring(c, 3.0, n, keep, true));
                    }
                }
            }
            let pts: Vec<DVec2> = loops
                .iter()
                .flat_map(|l| l.feature_points.clone())
                .collect();
            let outline = SliceOutline {
                loops,
                outlier_points: 0,
                epsilon: 0.6,
                notes: Vec::new(),
            };
            let rec = SliceRecord::from_outline(
                i as u64,
                &frame,
                [i as f64, i as f64 + 1.0],
                5000,
                &outline,
            );
            let occ = Occupancy::of(&pts, 0.1).unwrap();
            (rec, occ)
        })
        .collect()
}

/// What the writer does per slice, over the whole scene.
fn run(scene: &[(SliceRecord, Occupancy)]) -> usize {
    let mut fwd = HoleCarry::new(CarryParams::default());
    let mut carried = 0;
    for k in 0..scene.len() {
        let mut r = scene[k].0.clone();
        fwd.apply(&mut r, Some(&scene[k].1));
        let mut back = fwd.fresh();
        let end = (k + 1 + LOOK_AHEAD).min(scene.len());
        for (w, o) in scene[k + 1..end].iter().rev() {
            back.observe(w, Some(o));
        }
        back.apply(&mut r, Some(&scene[k].1));
        carried += r.loops.iter().filter(|l| l.carried.is_some()).count();
    }
    carried
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("carry");
    g.sample_size(10);
    g.throughput(Throughput::Elements(SLICES as u64));
    let sheet = scene((50, 40), 24, |_| 1.0);
    g.bench_function("perforated sheet, 2000 holes per slice", |b| {
        b.iter(|| run(&sheet))
    });
    // the holes fade out from slice 20 to 26, then are missing
    let fading = scene((2, 2), 500, |i| {
        if i < 20 {
            1.0
        } else {
            (1.0 - (i - 20) as f64 / 6.0).max(0.0)
        }
    });
    assert!(run(&fading) > 0, "the fading scene must carry holes");
    g.bench_function("4 holes of 500 points fading out", |b| {
        b.iter(|| run(&fading))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
