//! `xsect-gen truth`: loop counts, hole flags, orientation and areas of exact
//! sections against closed-form values, and agreement with the sampled cloud.

mod gen_common;
#[allow(dead_code)]
#[path = "../tools/xsect-gen/sdf.rs"]
mod sdf;

use std::f64::consts::PI;

use gen_common::*;
use serde_json::Value;

/// `axis` is x, y, z or an oblique normal "NX,NY,NZ".
fn truth(shape: &str, axis: &str, at: f64) -> Value {
    let at = at.to_string();
    let flag = if axis.contains(',') {
        "--normal"
    } else {
        "--axis"
    };
    // 0.1 keeps the debug-build tests quick; arcs stay within 1e-6 relative area
    let out = run_ok(&[
        "truth",
        "--shape",
        shape,
        flag,
        axis,
        "--at",
        &at,
        "--resolution",
        "0.1",
    ]);
    serde_json::from_slice(&out.stdout).expect("truth prints JSON")
}

fn shoelace(points: &[Value]) -> f64 {
    let p: Vec<[f64; 2]> = points
        .iter()
        .map(|q| [q[0].as_f64().unwrap(), q[1].as_f64().unwrap()])
        .collect();
    let mut a = 0.0;
    for i in 0..p.len() {
        let (q, r) = (p[i], p[(i + 1) % p.len()]);
        a += q[0] * r[1] - r[0] * q[1];
    }
    0.5 * a
}

/// Checks loop counts and net area; holes clockwise, outer loops counterclockwise.
fn check(shape: &str, axis: &str, at: f64, outer: usize, holes: usize, area: f64, rel: f64) {
    let t = truth(shape, axis, at);
    let loops = t["loops"].as_array().unwrap();
    let n_holes = loops.iter().filter(|l| l["hole"] == true).count();
    assert_eq!(
        (loops.len() - n_holes, n_holes),
        (outer, holes),
        "{shape} {axis}={at}: loops"
    );
    let mut net = 0.0;
    for l in loops {
        let a = shoelace(l["points"].as_array().unwrap());
        assert_eq!(
            a < 0.0,
            l["hole"] == true,
            "{shape} {axis}={at}: orientation"
        );
        assert!((a.abs() - l["area"].as_f64().unwrap()).abs() < 1e-9 * a.abs().max(1.0));
        net += a;
    }
    assert!(
        (net - area).abs() <= rel * area,
        "{shape} {axis}={at}: area {net}, expected {area}"
    );
    assert!((t["area"].as_f64().unwrap() - net).abs() < 1e-6);
}

#[test]
fn loop_counts_and_areas_match_closed_forms() {
    // plate z=10: 1 outer + 4 holes
    check(
        "plate_holes",
        "z",
        10.0,
        1,
        4,
        8000.0 - 4.0 * PI * 36.0,
        1e-5,
    );
    // plate x=-30 cuts through two holes (y = +-22, r = 6): 3 rectangles
    check("plate_holes", "x", -30.0, 3, 0, 20.0 * (80.0 - 24.0), 1e-9);
    // x = -25: chord half-width sqrt(36 - 25)
    let w = 11f64.sqrt();
    check(
        "plate_holes",
        "x",
        -25.0,
        3,
        0,
        20.0 * (80.0 - 4.0 * w),
        1e-9,
    );
    // tube z=50: outer + hole
    check("tube", "z", 50.0, 1, 1, PI * (1600.0 - 900.0), 1e-5);
    // tube y=0 (frame z, x): two wall rectangles 10 x 100
    check("tube", "y", 0.0, 2, 0, 2.0 * 10.0 * 100.0, 1e-9);
    // two posts z=50: 2 separate circles
    check("two_posts", "z", 50.0, 2, 0, PI * (225.0 + 144.0), 1e-5);
    check("two_posts", "y", 0.0, 2, 0, 100.0 * (30.0 + 24.0), 1e-9);
    // sphere: circle of radius sqrt(r^2 - d^2)
    check("sphere", "z", 30.0, 1, 0, PI * (2500.0 - 400.0), 1e-5);
    check("sphere", "x", 40.0, 1, 0, PI * (2500.0 - 1600.0), 1e-5);
    // torus (axis y, centre z=48): z=48 gives the two tube discs; y=0 an annulus
    check("torus", "z", 48.0, 2, 0, 2.0 * PI * 169.0, 1e-5);
    check(
        "torus",
        "y",
        0.0,
        1,
        1,
        PI * (48.0f64.powi(2) - 22.0f64.powi(2)),
        1e-5,
    );
    // off-axis torus plane: 1 loop (area checked against numerical integration)
    check("torus", "z", 78.0, 1, 0, torus_section_area(30.0), 1e-4);
    // box with pocket: below the floor a rectangle; above it outer + pocket hole
    check("box_pocket", "z", 10.0, 1, 0, 7000.0, 1e-9);
    check("box_pocket", "z", 20.0, 1, 1, 7000.0 - 2500.0, 1e-9);
    // y=0 (frame z, x): U profile
    check(
        "box_pocket",
        "y",
        0.0,
        1,
        0,
        100.0 * 40.0 - 50.0 * 25.0,
        1e-9,
    );
    // L-bracket: base with the z-hole; leg split in 2 by the x-hole at z=50
    check("l_bracket", "z", 5.0, 1, 1, 100.0 * 60.0 - PI * 64.0, 1e-5);
    check("l_bracket", "z", 50.0, 2, 0, 15.0 * (60.0 - 16.0), 1e-9);
    check("l_bracket", "z", 70.0, 1, 0, 15.0 * 60.0, 1e-9);
    // x=-40 through the leg (frame y, z): rectangle 60 x 80 with the x-hole
    check("l_bracket", "x", -40.0, 1, 1, 60.0 * 80.0 - PI * 64.0, 1e-5);
    // outside the shape: nothing
    check("sphere", "z", 120.0, 0, 0, 0.0, 0.0);

    // oblique planes (the pipeline's SliceFrame): a sphere gives a circle of
    // radius sqrt(r^2 - d^2), d the centre's distance to the plane
    let d = 40.0 - 50.0 / 3f64.sqrt();
    check("sphere", "1,1,1", 40.0, 1, 0, PI * (2500.0 - d * d), 1e-5);
    // a tube cut 20 degrees off its axis through its middle: elliptic annulus, area / cos
    let phi = 20f64.to_radians();
    let n = format!("{},0,{}", phi.sin(), phi.cos());
    check(
        "tube",
        &n,
        50.0 * phi.cos(),
        1,
        1,
        PI * 700.0 / phi.cos(),
        1e-5,
    );
}

#[test]
fn oblique_frame_is_the_pipelines() {
    let t = truth("torus", "0.3,-0.2,1", 50.0);
    let f = xsect::slicing::SliceFrame::new(glam::DVec3::new(0.3, -0.2, 1.0), 50.0);
    let get = |k: &str| -> Vec<f64> {
        t["frame"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    for (k, want) in [
        ("origin", f.origin),
        ("normal", f.normal),
        ("u", f.u),
        ("v", f.v),
    ] {
        let got = get(k);
        for i in 0..3 {
            assert!((got[i] - want[i]).abs() < 1e-12, "{k}");
        }
    }
    // the loops' vertices lie on the torus surface
    for l in t["loops"].as_array().unwrap() {
        for q in l["points"].as_array().unwrap() {
            let (u, v) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
            let p = f.lift(glam::DVec2::new(u, v));
            let d = sdf::ShapeKind::Torus.sdf(p.to_array());
            assert!(d.abs() < 1e-9, "vertex {u},{v} is {d} off the surface");
        }
    }
}

/// Area of the torus section at height d above its centre, by the midpoint rule
/// over x of the chord 2 sqrt(r^2 - (sqrt(x^2 + d^2) - R)^2).
fn torus_section_area(d: f64) -> f64 {
    let (big_r, r) = sdf::TORUS;
    let n = 400_000;
    let (a, b) = (-(big_r + r), big_r + r);
    let h = (b - a) / n as f64;
    (0..n)
        .map(|i| {
            let x = a + (i as f64 + 0.5) * h;
            let q = r * r - ((x * x + d * d).sqrt() - big_r).powi(2);
            2.0 * q.max(0.0).sqrt() * h
        })
        .sum()
}

#[test]
fn truth_boundary_is_where_the_cloud_is() {
    // noise-free points near the plane z = at lie on the truth loops
    let dir = tempfile::tempdir().unwrap();
    for (shape, at) in [("plate_holes", 10.0), ("torus", 48.0), ("l_bracket", 50.0)] {
        let p = dir.path().join("c.las");
        cloud(&p, shape, 200_000, &["--seed", "4"]);
        let (_, pts) = read_las(&p);
        let t = truth(shape, "z", at);
        let segs: Vec<([f64; 2], [f64; 2])> = t["loops"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|l| {
                let p: Vec<[f64; 2]> = l["points"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|q| [q[0].as_f64().unwrap(), q[1].as_f64().unwrap()])
                    .collect();
                (0..p.len())
                    .map(|i| (p[i], p[(i + 1) % p.len()]))
                    .collect::<Vec<_>>()
            })
            .collect();
        let near: Vec<&Pt> = pts
            .iter()
            .filter(|q| (q.xyz[2] - at).abs() < 0.01)
            .collect();
        assert!(
            near.len() >= 10,
            "{shape}: {} points near the plane",
            near.len()
        );
        for q in near {
            let d = segs
                .iter()
                .map(|&(a, b)| seg_dist([q.xyz[0], q.xyz[1]], a, b))
                .fold(f64::INFINITY, f64::min);
            // walls are vertical at these heights: only quantization and the
            // arc polygons' sagitta (< 1e-3) separate points from the loops
            assert!(d < 2e-3, "{shape}: point {:?} is {d} from the truth", q.xyz);
        }
    }
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn list_names_every_shape() {
    let out = run_ok(&["list", "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    for k in sdf::ALL_SHAPES {
        assert!(names.contains(&k.name()));
    }
    // the plate's surface area is the closed form
    let plate = &v[0];
    let top = 8000.0 - 4.0 * PI * 36.0;
    let want = 2.0 * top + 2.0 * (2000.0 + 1600.0) + 4.0 * 2.0 * PI * 6.0 * 20.0;
    assert!((plate["surface_area"].as_f64().unwrap() - want).abs() < 1e-6);
}
