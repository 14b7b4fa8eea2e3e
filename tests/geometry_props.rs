//! Property tests of `extract_outline` against known ground truth: random
//! convex polygons, star shapes, annuli and nested holes, sampled as noisy
//! wall bands; rigid motions and uniform scaling; point order.

use std::f64::consts::TAU;

use glam::DVec2;
use proptest::prelude::*;
use xsect::geometry::{extract_outline, ExtractParams, SliceOutline};

/// Deterministic noise for the samples (the shape comes from proptest).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (TAU * self.uniform()).cos()
    }
}

/// Noisy samples along a closed polygon, `per_unit` per unit length.
fn sample(poly: &[DVec2], per_unit: f64, sigma: f64, rng: &mut Rng) -> Vec<DVec2> {
    let mut out = Vec::new();
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let n = (a.distance(b) * per_unit).ceil() as usize;
        for _ in 0..n {
            let t = rng.uniform();
            out.push(a + (b - a) * t + DVec2::new(rng.normal(), rng.normal()) * sigma);
        }
    }
    out
}

fn area(p: &[DVec2]) -> f64 {
    (0..p.len())
        .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
        .sum::<f64>()
        * 0.5
}

fn seg_dist(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

fn dist_to_poly(p: DVec2, poly: &[DVec2]) -> f64 {
    (0..poly.len())
        .map(|i| seg_dist(p, poly[i], poly[(i + 1) % poly.len()]))
        .fold(f64::INFINITY, f64::min)
}

/// Symmetric Hausdorff distance between two closed polylines (densified).
fn hausdorff(a: &[DVec2], b: &[DVec2]) -> f64 {
    let dense = |p: &[DVec2]| -> Vec<DVec2> {
        let mut v = Vec::new();
        for i in 0..p.len() {
            let (x, y) = (p[i], p[(i + 1) % p.len()]);
            let n = (x.distance(y) / 0.2).ceil().max(1.0) as usize;
            for k in 0..n {
                v.push(x + (y - x) * (k as f64 / n as f64));
            }
        }
        v
    };
    let da = dense(a);
    let db = dense(b);
    let h1 = da.iter().map(|&p| dist_to_poly(p, b)).fold(0.0, f64::max);
    let h2 = db.iter().map(|&p| dist_to_poly(p, a)).fold(0.0, f64::max);
    h1.max(h2)
}

/// Sutherland–Hodgman: `subject` clipped by the convex CCW polygon `clip`.
fn clip_convex(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let mut out = subject.to_vec();
    for i in 0..clip.len() {
        let (a, b) = (clip[i], clip[(i + 1) % clip.len()]);
        let inside = |p: DVec2| (b - a).perp_dot(p - a) >= 0.0;
        let input = std::mem::take(&mut out);
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            let isect = |p: DVec2, q: DVec2| {
                let d = q - p;
                let den = (b - a).perp_dot(d);
                let t = (b - a).perp_dot(p - a) / -den;
                p + d * t
            };
            match (inside(p), inside(q)) {
                (true, true) => out.push(q),
                (true, false) => out.push(isect(p, q)),
                (false, true) => {
                    out.push(isect(p, q));
                    out.push(q);
                }
                (false, false) => {}
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

fn iou_convex(ours: &[DVec2], truth: &[DVec2]) -> f64 {
    let inter = area(&clip_convex(ours, truth)).abs();
    let (a, b) = (area(ours).abs(), area(truth).abs());
    inter / (a + b - inter)
}

/// A dense sampling of the output spline of each loop.
fn curves(o: &SliceOutline) -> Vec<Vec<DVec2>> {
    o.loops.iter().map(|l| l.spline.sample(400)).collect()
}

fn convex_polygon() -> impl Strategy<Value = Vec<DVec2>> {
    (prop::collection::vec(0.0..1.0f64, 3..9), 15.0..40.0f64).prop_map(|(cuts, r)| {
        let mut a: Vec<f64> = cuts.iter().map(|c| c * TAU).collect();
        a.sort_by(f64::total_cmp);
        a.dedup_by(|x, y| (*x - *y).abs() < 0.5);
        if a.len() < 3 {
            a = vec![0.0, 2.1, 4.2];
        }
        // the angular gaps must stay below pi for the polygon to hold the centre
        let mut pts: Vec<DVec2> = a.iter().map(|t| DVec2::new(t.cos(), t.sin()) * r).collect();
        let n = pts.len();
        let ok = (0..n).all(|i| {
            let next = if i + 1 < n { a[i + 1] } else { a[0] + TAU };
            next - a[i] < 2.6
        });
        if !ok {
            pts = (0..6)
                .map(|k| {
                    let t = k as f64 / 6.0 * TAU;
                    DVec2::new(t.cos(), t.sin()) * r
                })
                .collect();
        }
        pts
    })
}

fn star() -> impl Strategy<Value = Vec<DVec2>> {
    (4usize..8, 25.0..40.0f64, 0.45..0.75f64).prop_map(|(k, r, inner)| {
        (0..2 * k)
            .map(|i| {
                let t = i as f64 / (2 * k) as f64 * TAU;
                let rr = if i % 2 == 0 { r } else { r * inner };
                DVec2::new(t.cos(), t.sin()) * rr
            })
            .collect()
    })
}

fn circle(c: DVec2, r: f64) -> Vec<DVec2> {
    (0..256)
        .map(|i| {
            let t = i as f64 / 256.0 * TAU;
            c + DVec2::new(t.cos(), t.sin()) * r
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn convex_polygons_come_back(poly in convex_polygon(), seed in 0u64..1000) {
        let pts = sample(&poly, 15.0, 0.05, &mut Rng(seed));
        let o = extract_outline(&pts, &ExtractParams::default());
        prop_assert_eq!(o.loops.len(), 1);
        let l = &o.loops[0];
        prop_assert!(l.closed && !l.hole);
        let c = &curves(&o)[0];
        let iou = iou_convex(c, &poly);
        prop_assert!(iou > 0.99, "IoU {}", iou);
        let h = hausdorff(c, &poly);
        prop_assert!(h < 0.4, "Hausdorff {}", h);
    }

    #[test]
    fn stars_come_back(poly in star(), seed in 0u64..1000) {
        let pts = sample(&poly, 15.0, 0.05, &mut Rng(seed));
        let o = extract_outline(&pts, &ExtractParams::default());
        prop_assert_eq!(o.loops.len(), 1);
        let c = &curves(&o)[0];
        // sharp star tips (down to ~40 degrees) cost up to ~ε/3
        let h = hausdorff(c, &poly);
        prop_assert!(h < 0.5, "Hausdorff {}", h);
        let ra = area(c).abs() / area(&poly).abs();
        prop_assert!((ra - 1.0).abs() < 0.01, "area ratio {}", ra);
    }

    #[test]
    fn annuli_give_an_outer_loop_and_a_hole(r_in in 5.0..20.0f64, gap in 4.0..20.0f64, seed in 0u64..1000) {
        let r_out = r_in + gap;
        let mut rng = Rng(seed);
        let mut pts = sample(&circle(DVec2::ZERO, r_out), 15.0, 0.05, &mut rng);
        pts.extend(sample(&circle(DVec2::ZERO, r_in), 15.0, 0.05, &mut rng));
        let o = extract_outline(&pts, &ExtractParams::default());
        prop_assert_eq!(o.loops.len(), 2);
        prop_assert!(!o.loops[0].hole && o.loops[1].hole);
        let cs = curves(&o);
        for (c, r) in cs.iter().zip([r_out, r_in]) {
            let mean = c.iter().map(|p| p.length()).sum::<f64>() / c.len() as f64;
            prop_assert!((mean - r).abs() < 0.05, "radius {} vs {}", mean, r);
        }
        // outer CCW, hole CW
        prop_assert!(area(&o.loops[0].feature_points) > 0.0);
        prop_assert!(area(&o.loops[1].feature_points) < 0.0);
    }

    #[test]
    fn motions_and_scaling_give_the_same_loops(
        poly in star(), angle in 0.0..TAU, shift in (-1e4..1e4f64, -1e4..1e4f64),
        scale in 0.2..5.0f64, seed in 0u64..1000,
    ) {
        let pts = sample(&poly, 15.0, 0.05, &mut Rng(seed));
        let rot = DVec2::from_angle(angle);
        let t = DVec2::new(shift.0, shift.1);
        let moved: Vec<DVec2> = pts.iter().map(|&p| rot.rotate(p) * scale + t).collect();
        let p = ExtractParams::default();
        let a = extract_outline(&pts, &p);
        let b = extract_outline(&moved, &p);
        prop_assert_eq!(a.loops.len(), b.loops.len());
        prop_assert!((b.epsilon / a.epsilon - scale).abs() < 0.05 * scale);
        let ca: Vec<DVec2> = curves(&a)[0].iter().map(|&q| rot.rotate(q) * scale + t).collect();
        let cb = &curves(&b)[0];
        let h = hausdorff(&ca, cb);
        // the thinning grid is not moved with the points: each run's
        // centroids sit up to half a cell diagonal (0.24 ε) from where the
        // other's would, and a sharp star tip is cut by up to ε/3 depending
        // on where the cells fall (`stars_come_back`), so the two curves
        // agree up to about 0.6 ε (a recorded case: 0.53 ε, scale 0.2)
        prop_assert!(h < 0.6 * b.epsilon, "Hausdorff {} at scale {} (ε {})", h, scale, b.epsilon);
    }

    #[test]
    fn point_order_does_not_matter(poly in convex_polygon(), seed in 0u64..1000) {
        let pts = sample(&poly, 15.0, 0.05, &mut Rng(seed));
        let mut shuffled = pts.clone();
        let mut rng = Rng(seed ^ 0xABCD);
        for i in (1..shuffled.len()).rev() {
            let j = (rng.uniform() * (i + 1) as f64) as usize;
            shuffled.swap(i, j.min(i));
        }
        let p = ExtractParams::default();
        let a = extract_outline(&pts, &p);
        let b = extract_outline(&shuffled, &p);
        prop_assert_eq!(a.loops.len(), b.loops.len());
        let h = hausdorff(&curves(&a)[0], &curves(&b)[0]);
        prop_assert!(h < 0.1, "Hausdorff {}", h);
    }
}

#[test]
fn nested_holes_alternate() {
    // square 100, hole 60, island 30, hole 10 inside the island
    let sq = |h: f64| {
        vec![
            DVec2::new(-h, -h),
            DVec2::new(h, -h),
            DVec2::new(h, h),
            DVec2::new(-h, h),
        ]
    };
    let mut rng = Rng(5);
    let mut pts = Vec::new();
    for h in [50.0, 30.0, 15.0, 5.0] {
        pts.extend(sample(&sq(h), 15.0, 0.05, &mut rng));
    }
    let o = extract_outline(&pts, &ExtractParams::default());
    assert_eq!(o.loops.len(), 4);
    let mut by_size: Vec<(f64, bool)> = o
        .loops
        .iter()
        .map(|l| (area(&l.feature_points).abs(), l.hole))
        .collect();
    by_size.sort_by(|a, b| b.0.total_cmp(&a.0));
    let holes: Vec<bool> = by_size.iter().map(|x| x.1).collect();
    assert_eq!(holes, vec![false, true, false, true]);
    for ((a, _), h) in by_size.iter().zip([50.0, 30.0, 15.0, 5.0]) {
        let want = 4.0 * h * h;
        assert!((a / want - 1.0).abs() < 0.01, "{a} vs {want}");
    }
    // squares keep their corners: every true corner has a feature point
    // within 0.15, and the outer square comes back exactly straight: all its
    // feature points are corners on the square
    for h in [50.0, 30.0, 15.0, 5.0] {
        for c in sq(h) {
            let d = o
                .loops
                .iter()
                .flat_map(|l| l.feature_points.iter())
                .map(|p| p.distance(c))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.15, "corner {c:?} missed by {d}");
        }
    }
    let outer = o
        .loops
        .iter()
        .max_by(|a, b| {
            area(&a.feature_points)
                .abs()
                .total_cmp(&area(&b.feature_points).abs())
        })
        .unwrap();
    let sq50 = sq(50.0);
    for p in &outer.feature_points {
        let d = (0..4)
            .map(|i| {
                let (a, b) = (sq50[i], sq50[(i + 1) % 4]);
                let t = ((*p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                p.distance(a + (b - a) * t)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(d < 0.1, "{p:?} off the square by {d}");
    }
    // straight edges: consecutive feature points on an edge are collinear
    let fp = &outer.feature_points;
    for w in 0..fp.len() {
        let (a, b, c) = (fp[w], fp[(w + 1) % fp.len()], fp[(w + 2) % fp.len()]);
        let turn = (b - a).perp_dot(c - b).abs() / ((b - a).length() * (c - b).length());
        assert!(
            !(1e-9..=0.5).contains(&turn),
            "a bend of {turn} on a straight edge"
        );
    }
}
