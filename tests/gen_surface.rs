//! Generated clouds are surface samples of the named shape: on the surface
//! within the noise, area-uniform, with the asked outliers, in the asked order.

mod gen_common;
#[allow(dead_code)]
#[path = "../tools/xsect-gen/sdf.rs"]
mod sdf;

use std::f64::consts::PI;

use gen_common::*;
use sdf::{ShapeKind, ALL_SHAPES};

#[test]
fn noise_free_points_lie_on_the_surface_of_every_shape() {
    let dir = tempfile::tempdir().unwrap();
    for kind in ALL_SHAPES {
        for order in ["shuffled", "sorted-z"] {
            let p = dir.path().join("s.las");
            cloud(&p, kind.name(), 20_000, &["--order", order, "--seed", "5"]);
            let (_, pts) = read_las(&p);
            assert_eq!(pts.len(), 20_000);
            // LAS quantization (scale 1e-4) moves a point by at most 0.87e-4
            let worst = pts
                .iter()
                .map(|p| kind.sdf(p.xyz).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-4, "{} {order}: max |sdf| = {worst}", kind.name());
        }
    }
}

#[test]
fn noisy_points_stay_within_the_noise_and_outliers_in_the_grown_box() {
    let dir = tempfile::tempdir().unwrap();
    let sigma = 0.05;
    for kind in [ShapeKind::PlateHoles, ShapeKind::Torus, ShapeKind::LBracket] {
        let p = dir.path().join("n.las");
        cloud(
            &p,
            kind.name(),
            50_000,
            &["--noise", "0.05", "--outliers", "0.01", "--seed", "2"],
        );
        let (_, pts) = read_las(&p);
        let (lo, hi) = kind.bbox();
        let mut sum2 = 0.0;
        let mut n_surf = 0usize;
        let mut n_out = 0usize;
        for p in &pts {
            if p.class == 7 {
                n_out += 1;
                assert_eq!(p.source, 0);
                for i in 0..3 {
                    let g = 0.1 * (hi[i] - lo[i]);
                    assert!(p.xyz[i] >= lo[i] - g - 1e-4 && p.xyz[i] <= hi[i] + g + 1e-4);
                }
            } else {
                n_surf += 1;
                let d = kind.sdf(p.xyz);
                // 3D Gaussian offset: |n| > 7 sigma has probability ~1e-10
                assert!(d.abs() < 7.0 * sigma, "{}: |sdf| {d}", kind.name());
                sum2 += d * d;
            }
        }
        assert_eq!(n_out, 500, "exactly 1 % outliers");
        // the distance to a flat face is one Gaussian coordinate: rms ~ sigma
        let rms = (sum2 / n_surf as f64).sqrt();
        assert!(
            rms > 0.8 * sigma && rms < 1.1 * sigma,
            "{}: rms distance {rms}",
            kind.name()
        );
    }
}

/// Closed-form face areas of the plate with holes.
fn plate_areas() -> (f64, f64, f64) {
    let top = 100.0 * 80.0 - 4.0 * PI * 36.0;
    let holes = 4.0 * 2.0 * PI * 6.0 * 20.0;
    let total = 2.0 * top + 2.0 * (100.0 * 20.0 + 80.0 * 20.0) + holes;
    (top, holes, total)
}

#[test]
fn sampling_is_area_uniform_in_every_order() {
    let dir = tempfile::tempdir().unwrap();
    let (top, holes, total) = plate_areas();
    let n = 200_000usize;
    for order in ["shuffled", "sorted-z", "tiles", "scanlines", "sorted-x"] {
        let p = dir.path().join("u.las");
        cloud(
            &p,
            "plate_holes",
            n as u64,
            &["--order", order, "--seed", "9"],
        );
        let (_, pts) = read_las(&p);
        let on_top = pts
            .iter()
            .filter(|p| (p.xyz[2] - 20.0).abs() < 1e-6)
            .count();
        let in_holes = pts
            .iter()
            .filter(|p| {
                sdf::PLATE_HOLES
                    .iter()
                    .any(|h| ((p.xyz[0] - h[0]).hypot(p.xyz[1] - h[1]) - 6.0).abs() < 1e-3)
            })
            .count();
        for (got, area) in [(on_top, top), (in_holes, holes)] {
            let want = n as f64 * area / total;
            // 5 binomial standard deviations
            let sd = (want * (1.0 - area / total)).sqrt();
            assert!(
                (got as f64 - want).abs() < 5.0 * sd,
                "{order}: {got} points, expected {want:.0} +- {sd:.0}"
            );
        }
        // within the top face, points avoid the holes and fill the rest evenly:
        // the quadrant x<0,y<0 holds a quarter of them
        let q = pts
            .iter()
            .filter(|p| (p.xyz[2] - 20.0).abs() < 1e-6 && p.xyz[0] < 0.0 && p.xyz[1] < 0.0)
            .count();
        let want = on_top as f64 / 4.0;
        assert!(
            (q as f64 - want).abs() < 5.0 * (want * 0.75).sqrt(),
            "{order}: quadrant {q}"
        );
    }
}

/// For each z-slab [a, a + 1) with points: (count, first index, last index).
fn slab_spans(pts: &[Pt], z0: f64, slabs: usize) -> Vec<(usize, usize, usize)> {
    let mut s = vec![(0usize, usize::MAX, 0usize); slabs];
    for (i, p) in pts.iter().enumerate() {
        let k = (p.xyz[2] - z0).floor();
        if k >= 0.0 && (k as usize) < slabs {
            let e = &mut s[k as usize];
            e.0 += 1;
            e.1 = e.1.min(i);
            e.2 = e.2.max(i);
        }
    }
    s
}

#[test]
fn ordered_output_delivers_each_z_slab_in_a_short_stretch() {
    let dir = tempfile::tempdir().unwrap();
    let n = 200_000usize;
    let args =
        |order: &'static str| vec!["--order", order, "--noise", "0.05", "--outliers", "0.001"];

    // sorted-z: nondecreasing z up to the cell size (0.5) plus noise
    let p = dir.path().join("z.las");
    cloud(&p, "torus", n as u64, &args("sorted-z"));
    let (_, pts) = read_las(&p);
    let mut run_max = f64::NEG_INFINITY;
    let mut worst_back = 0.0f64;
    for q in pts.iter().filter(|p| p.class != 7) {
        run_max = run_max.max(q.xyz[2]);
        worst_back = worst_back.max(run_max - q.xyz[2]);
    }
    assert!(
        worst_back < 0.5 + 8.0 * 0.05,
        "sorted-z goes back {worst_back}"
    );
    for (count, first, last) in slab_spans(&pts, 0.0, 96) {
        if count > 500 {
            let span = last - first + 1;
            assert!(
                span < 3 * count,
                "sorted-z: {count} slab points spread over {span}"
            );
        }
    }

    // tiles (10-unit cubes, z-major) and scanlines (1-unit lines): a slab's
    // points lie within one or two layers, a small part of the file
    for (order, frac) in [("tiles", 0.3), ("scanlines", 0.05)] {
        cloud(&p, "torus", n as u64, &args(order));
        let (_, pts) = read_las(&p);
        for (count, first, last) in slab_spans(&pts, 0.0, 96) {
            if count > 500 {
                let span = last - first + 1;
                assert!(
                    (span as f64) < frac * n as f64,
                    "{order}: slab of {count} points spread over {span}"
                );
            }
        }
    }

    // shuffled: every slab is spread over (nearly) the whole file
    cloud(&p, "torus", n as u64, &args("shuffled"));
    let (_, pts) = read_las(&p);
    for (count, first, last) in slab_spans(&pts, 0.0, 96) {
        if count > 500 {
            assert!(
                last - first > n * 9 / 10,
                "shuffled slab not spread: {first}..{last}"
            );
        }
    }
}

#[test]
fn translate_moves_the_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.las");
    cloud(
        &p,
        "sphere",
        10_000,
        &["--translate", "500000,4000000,-20", "--scale", "0.001"],
    );
    let (h, pts) = read_las(&p);
    let t = h.transforms();
    assert_eq!(
        (t.x.offset, t.y.offset, t.z.offset),
        (499940.0, 3999940.0, -30.0)
    );
    let worst = pts
        .iter()
        .map(|p| {
            ShapeKind::Sphere
                .sdf([p.xyz[0] - 500000.0, p.xyz[1] - 4000000.0, p.xyz[2] + 20.0])
                .abs()
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn permute_writes_the_same_points_in_random_order() {
    let dir = tempfile::tempdir().unwrap();
    let n = 100_000usize;
    let a = dir.path().join("ordered.las");
    let b = dir.path().join("permuted.las");
    let args = [
        "--order",
        "sorted-z",
        "--noise",
        "0.05",
        "--outliers",
        "0.002",
        "--seed",
        "6",
    ];
    cloud(&a, "tube", n as u64, &args);
    let mut pargs = args.to_vec();
    pargs.push("--permute");
    cloud(&b, "tube", n as u64, &pargs);
    let (_, pa) = read_las(&a);
    let (_, pb) = read_las(&b);
    let key = |p: &Pt| (p.xyz.map(|v| (v * 1e4).round() as i64), p.class, p.source);
    let mut ka: Vec<_> = pa.iter().map(key).collect();
    let mut kb: Vec<_> = pb.iter().map(key).collect();
    assert_ne!(ka, kb, "the order changed");
    ka.sort_unstable();
    kb.sort_unstable();
    assert!(ka == kb, "the same multiset of points");
    // and the permuted file is as spread as a shuffled one
    for (count, first, last) in slab_spans(&pb, 0.0, 100) {
        if count > 300 {
            assert!(
                last - first > n * 9 / 10,
                "permuted slab not spread: {first}..{last}"
            );
        }
    }
}

#[test]
fn gaps_are_empty_and_the_rest_is_sampled_evenly() {
    let dir = tempfile::tempdir().unwrap();
    let n = 100_000usize;
    let gaps_json = dir.path().join("gaps.json");
    let g = gaps_json.to_str().unwrap().to_string();
    let mut tops = Vec::new();
    for order in [
        vec!["--order", "shuffled"],
        vec!["--order", "sorted-z"],
        vec!["--order", "tiles", "--permute"],
    ] {
        let p = dir.path().join("g.las");
        let mut args = order.clone();
        args.extend(["--gaps", "6", "--gaps-out", &g, "--seed", "3"]);
        cloud(&p, "plate_holes", n as u64, &args);
        let gaps: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&gaps_json).unwrap()).unwrap();
        let gaps: Vec<([f64; 3], f64)> = gaps
            .as_array()
            .unwrap()
            .iter()
            .map(|g| {
                let c = g["centre"].as_array().unwrap();
                let c = [0, 1, 2].map(|i| c[i].as_f64().unwrap());
                (c, g["radius"].as_f64().unwrap())
            })
            .collect();
        assert_eq!(gaps.len(), 6);
        let (_, pts) = read_las(&p);
        assert_eq!(pts.len(), n, "{order:?}: the point count is kept");
        for q in &pts {
            assert!(ShapeKind::PlateHoles.sdf(q.xyz).abs() < 1e-4);
            for (c, r) in &gaps {
                let d = (0..3)
                    .map(|i| (q.xyz[i] - c[i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(d > r - 1e-3, "{order:?}: point {:?} inside a gap", q.xyz);
            }
        }
        tops.push(
            pts.iter()
                .filter(|p| (p.xyz[2] - 20.0).abs() < 1e-6)
                .count(),
        );
    }
    // every order samples the uncovered surface alike (5 binomial sigmas)
    let (a, b, c) = (tops[0] as f64, tops[1] as f64, tops[2] as f64);
    let sd = (a * (1.0 - a / n as f64)).sqrt();
    assert!(
        (a - b).abs() < 5.0 * sd * 1.5 && (a - c).abs() < 5.0 * sd * 1.5,
        "{tops:?}"
    );
}
