//! Unit and property tests of the closed spline interpolation and evaluation.

use super::*;
use crate::geometry::hull::{outline_distance, segment_distance};
use glam::DVec2;
use proptest::prelude::*;
use std::f64::consts::TAU;

const BOTH: [Parametrization; 2] = [Parametrization::ChordLength, Parametrization::Centripetal];

fn circle(n: usize, r: f64) -> Vec<DVec2> {
    (0..n)
        .map(|i| DVec2::from_angle(TAU * i as f64 / n as f64) * r)
        .collect()
}

/// Distance without overflow or underflow (tests run at extreme scales too).
fn dist(a: DVec2, b: DVec2) -> f64 {
    let d = a - b;
    d.x.hypot(d.y)
}

fn size_of(pts: &[DVec2]) -> f64 {
    let lo = pts
        .iter()
        .fold(DVec2::splat(f64::INFINITY), |a, &p| a.min(p));
    let hi = pts
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, &p| a.max(p));
    dist(hi, lo)
}

/// Checks the standard form, closure and interpolation of every point.
fn check_invariants(pts: &[DVec2], corners: &[bool], ci: &ClosedInterpolation) {
    let s = &ci.spline;
    s.validate().unwrap();
    assert_eq!(s.degree, 3);
    assert_eq!(s.knots.len(), s.control_points.len() + 4);
    let size = size_of(pts);
    // Absolute rounding of the coordinates themselves (loops far from the origin).
    let magnitude = pts
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    let tol = 1e-10 * size + 16.0 * f64::EPSILON * magnitude;
    let (a, b) = s.domain();
    assert!(a < b);
    let gap = dist(s.eval(a), s.eval(b));
    let gap_tol = 1e-12 * size + 4.0 * f64::EPSILON * magnitude;
    assert!(gap <= gap_tol, "closure gap {gap} for size {size}");
    assert!(s.is_closed(gap_tol));
    assert_eq!(ci.params.len(), pts.len());
    for (i, (&p, &t)) in pts.iter().zip(&ci.params).enumerate() {
        assert!((a..=b).contains(&t), "param {t} outside [{a}, {b}]");
        let e = dist(s.eval(t), p);
        assert!(e <= tol, "point {i} missed by {e} (size {size})");
        if corners.get(i).copied().unwrap_or(false) {
            assert_eq!(s.eval(t), p, "corner {i} not hit exactly");
        }
    }
}

#[test]
fn periodic_circle_interpolates_and_closes() {
    for param in BOTH {
        let pts = circle(16, 2.0);
        let ci = interpolate_closed_with_params(&pts, &[], param).unwrap();
        check_invariants(&pts, &[], &ci);
        assert_eq!(ci.spline.control_points.len(), 16 + 3);
        // Periodic knots: the last three control points repeat the first three.
        let c = &ci.spline.control_points;
        assert_eq!(&c[..3], &c[16..]);
        // Cubic accuracy on a 16-gon: within 1e-4 of the radius everywhere.
        for p in ci.spline.sample(2000) {
            assert!((p.length() - 2.0).abs() < 2e-4 * 2.0, "{p} off the circle");
        }
    }
}

#[test]
fn periodic_spline_is_c2_at_every_knot() {
    let pts: Vec<DVec2> = (0..11)
        .map(|i| {
            let a = TAU * (i as f64 + 0.3 * (i as f64 * 1.7).sin()) / 11.0;
            DVec2::from_angle(a) * (1.0 + 0.4 * (3.0 * a).cos())
        })
        .collect();
    for param in BOTH {
        let s = interpolate_closed(&pts, &[], param).unwrap();
        let (a, b) = s.domain();
        let h = 1e-7 * (b - a);
        for &t in &s.knots[4..s.knots.len() - 4] {
            for order in 0..=2 {
                let l = s.derivative(t - h, order);
                let r = s.derivative(t + h, order);
                let scale = s.derivative(t, order).length().max(1.0);
                assert!(
                    l.distance(r) < 1e-4 * scale,
                    "order {order} jumps at knot {t}: {l} vs {r}"
                );
            }
        }
        // Across the seam as well: the derivatives at both ends agree.
        for order in 1..=2 {
            let d0 = s.derivative(a, order);
            let d1 = s.derivative(b, order);
            assert!(
                d0.distance(d1) < 1e-9 * d0.length().max(1.0),
                "order {order}"
            );
        }
    }
}

#[test]
fn rectangle_of_four_corners_is_the_exact_rectangle() {
    let pts = [
        DVec2::new(0.0, 0.0),
        DVec2::new(4.0, 0.0),
        DVec2::new(4.0, 1.5),
        DVec2::new(0.0, 1.5),
    ];
    let corners = [true; 4];
    for param in BOTH {
        let ci = interpolate_closed_with_params(&pts, &corners, param).unwrap();
        check_invariants(&pts, &corners, &ci);
        let s = &ci.spline;
        for p in s.sample(4000) {
            let d = outline_distance(&pts, p);
            assert!(d <= 1e-15, "{p} is {d} off the rectangle");
        }
        // Uniform sampling covers every edge (the parametrization is linear on a side).
        let samples = s.sample(400);
        for i in 0..4 {
            let mid = (pts[i] + pts[(i + 1) % 4]) * 0.5;
            let near = samples
                .iter()
                .map(|q| q.distance(mid))
                .fold(f64::INFINITY, f64::min);
            assert!(near < 0.1, "edge {i} not covered");
        }
    }
}

#[test]
fn d_shape_keeps_corners_and_straight_edge() {
    // Half circle of radius 1 from (1, 0) to (-1, 0) through (0, 1), closed by the diameter.
    let mut pts: Vec<DVec2> = (0..=12)
        .map(|i| DVec2::from_angle(std::f64::consts::PI * i as f64 / 12.0))
        .collect();
    pts.rotate_left(5); // the loop must not have to start at a corner
    let corners: Vec<bool> = pts
        .iter()
        .map(|p| (p.y.abs() < 1e-12) && (p.x.abs() > 0.5))
        .collect();
    assert_eq!(corners.iter().filter(|&&c| c).count(), 2);
    for param in BOTH {
        let ci = interpolate_closed_with_params(&pts, &corners, param).unwrap();
        check_invariants(&pts, &corners, &ci);
        let s = &ci.spline;
        // Starts at a corner.
        assert!(s.eval(s.domain().0).y.abs() < 1e-15);
        for p in s.sample(3000) {
            if p.y.abs() < 1e-13 {
                assert!(p.x.abs() <= 1.0 + 1e-13);
            } else {
                assert!(p.y > 0.0, "{p} below the diameter");
                assert!((p.length() - 1.0).abs() < 1e-3, "{p} off the arc");
            }
        }
        // C0 at the corners: the tangent turns by ~90 degrees there.
        let (a, _) = s.domain();
        let t_in = s.derivative(s.domain().1, 1).normalize();
        let t_out = s.derivative(a, 1).normalize();
        assert!(t_in.dot(t_out).abs() < 0.05, "{t_in} {t_out}");
    }
}

#[test]
fn single_corner_and_mixed_corners() {
    // A teardrop: one corner at the tip.
    let mut pts = vec![DVec2::new(2.0, 0.0)];
    pts.extend((1..12).map(|i| {
        let a = std::f64::consts::FRAC_PI_4 + 1.5 * std::f64::consts::PI * i as f64 / 12.0;
        DVec2::from_angle(a)
    }));
    let mut corners = vec![false; pts.len()];
    corners[0] = true;
    for param in BOTH {
        let ci = interpolate_closed_with_params(&pts, &corners, param).unwrap();
        check_invariants(&pts, &corners, &ci);
        assert_eq!(ci.spline.eval(0.0), pts[0]);
    }
    // L shape with one rounded (smooth) outer corner.
    let pts = [
        DVec2::new(0.0, 0.0),
        DVec2::new(3.0, 0.0),
        DVec2::new(3.0, 1.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(1.0, 3.0),
        DVec2::new(0.3, 2.9),
        DVec2::new(0.0, 2.5),
    ];
    let corners = [true, true, true, true, true, false, true];
    for param in BOTH {
        let ci = interpolate_closed_with_params(&pts, &corners, param).unwrap();
        check_invariants(&pts, &corners, &ci);
        let s = &ci.spline;
        // The straight edges are exactly straight.
        for w in 0..4 {
            let (ta, tb) = (ci.params[w], ci.params[w + 1]);
            for i in 0..=50 {
                let p = s.eval(ta + (tb - ta) * i as f64 / 50.0);
                assert!(
                    segment_distance(p, pts[w], pts[w + 1]) < 1e-14,
                    "edge {w}: {p}"
                );
            }
        }
    }
}

#[test]
fn degenerate_inputs_give_errors_not_panics() {
    let p = |x: f64, y: f64| DVec2::new(x, y);
    let cp = Parametrization::default();
    assert!(matches!(
        interpolate_closed(&[], &[], cp),
        Err(SplineError::TooFewPoints { given: 0, .. })
    ));
    assert!(matches!(
        interpolate_closed(&[p(0.0, 0.0), p(1.0, 0.0)], &[], cp),
        Err(SplineError::TooFewPoints {
            given: 2,
            distinct: 2
        })
    ));
    assert!(matches!(
        interpolate_closed(&[p(1.0, 1.0); 5], &[], cp),
        Err(SplineError::TooFewPoints {
            given: 5,
            distinct: 1
        })
    ));
    // Two distinct points repeated: still too few.
    assert!(matches!(
        interpolate_closed(
            &[p(0.0, 0.0), p(0.0, 0.0), p(1.0, 0.0), p(0.0, 0.0)],
            &[],
            cp
        ),
        Err(SplineError::TooFewPoints {
            given: 4,
            distinct: 2
        })
    ));
    let collinear: Vec<DVec2> = (0..6).map(|i| p(i as f64, 2.0 * i as f64)).collect();
    for corners in [vec![], vec![true; 6]] {
        let e = interpolate_closed(&collinear, &corners, cp).unwrap_err();
        assert!(matches!(e, SplineError::Degenerate { .. }), "{e}");
        assert!(e.to_string().contains("one line"), "{e}");
    }
    let e = interpolate_closed(&[p(0.0, 0.0), p(f64::NAN, 1.0), p(1.0, 1.0)], &[], cp);
    assert!(matches!(e, Err(SplineError::NonFinite { index: 1, .. })));
    let e = interpolate_closed(&[p(0.0, 0.0), p(1.0, f64::INFINITY), p(1.0, 1.0)], &[], cp);
    assert!(matches!(e, Err(SplineError::NonFinite { index: 1, .. })));
    let e = interpolate_closed(&[p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)], &[true], cp);
    assert!(matches!(
        e,
        Err(SplineError::CornerCount {
            points: 3,
            corners: 1
        })
    ));
}

#[test]
fn consecutive_duplicates_are_dropped() {
    let base = circle(9, 1.0);
    let mut dup = Vec::new();
    let mut dup_corners = Vec::new();
    for (i, &p) in base.iter().enumerate() {
        dup.push(p);
        dup_corners.push(false);
        if i % 3 == 0 {
            dup.push(p);
            dup_corners.push(i == 3); // a corner flag on the copy counts
        }
    }
    dup.push(base[0]); // explicitly closed input
    dup_corners.push(false);
    let mut corners = vec![false; 9];
    corners[3] = true;
    for param in BOTH {
        let a = interpolate_closed_with_params(&base, &corners, param).unwrap();
        let b = interpolate_closed_with_params(&dup, &dup_corners, param).unwrap();
        assert_eq!(a.spline, b.spline);
        check_invariants(&dup, &[], &b);
        assert_eq!(b.params[0], b.params[1]);
        assert_eq!(b.params[dup.len() - 1], b.params[0]);
    }
}

#[test]
fn far_from_origin_and_tiny_loops_stay_accurate() {
    for (offset, scale) in [
        (DVec2::new(6.0e5, 4.2e6), 1.0),
        (DVec2::ZERO, 1e-6),
        (DVec2::ZERO, 1e6),
    ] {
        let pts: Vec<DVec2> = circle(20, 1.0)
            .iter()
            .map(|&p| p * scale + offset)
            .collect();
        for param in BOTH {
            let ci = interpolate_closed_with_params(&pts, &[], param).unwrap();
            check_invariants(&pts, &[], &ci);
        }
    }
}

#[test]
fn very_uneven_spacing_does_not_produce_nan() {
    // Points bunched within 1e-9 of each other next to long chords.
    let mut pts = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(1e-9, 0.0),
        DVec2::new(2e-9, 1e-10),
        DVec2::new(10.0, 0.0),
        DVec2::new(10.0, 10.0),
        DVec2::new(0.0, 10.0),
    ];
    for param in BOTH {
        match interpolate_closed_with_params(&pts, &[], param) {
            Ok(ci) => {
                assert!(ci.spline.control_points.iter().all(|c| c.is_finite()));
                ci.spline.validate().unwrap();
            }
            Err(e) => assert!(matches!(e, SplineError::Degenerate { .. }), "{e}"),
        }
    }
    pts.truncate(4);
    for param in BOTH {
        if let Ok(s) = interpolate_closed(&pts, &[true, false, false, true], param) {
            assert!(s.control_points.iter().all(|c| c.is_finite()));
        }
    }
}

#[test]
fn derivatives_match_finite_differences() {
    let pts: Vec<DVec2> = (0..8)
        .map(|i| {
            let a = TAU * i as f64 / 8.0;
            DVec2::new(3.0 * a.cos(), 1.0 * a.sin())
        })
        .collect();
    let s = interpolate_closed(&pts, &[], Parametrization::ChordLength).unwrap();
    let (a, b) = s.domain();
    for i in 1..40 {
        let t = a + (b - a) * (i as f64 + 0.37) / 40.0;
        let h = 1e-5;
        for order in 1..=3 {
            let fd = (s.derivative(t + h, order - 1) - s.derivative(t - h, order - 1)) / (2.0 * h);
            let d = s.derivative(t, order);
            let tol = if order == 3 { 1e-2 } else { 1e-5 } * d.length().max(1.0);
            // The third derivative is piecewise constant: skip the spans' ends.
            let near_knot = s.knots.iter().any(|&k| (k - t).abs() < 2.0 * h);
            if !near_knot {
                assert!(fd.distance(d) < tol, "order {order} at {t}: {fd} vs {d}");
            }
        }
        assert_eq!(s.derivative(t, 4), DVec2::ZERO);
    }
}

#[test]
fn evaluation_of_malformed_splines_does_not_panic() {
    let bad = [
        BSpline2::default(),
        BSpline2 {
            degree: 3,
            knots: vec![0.0, 1.0],
            control_points: vec![DVec2::ZERO; 4],
        },
        BSpline2 {
            degree: 9,
            knots: vec![0.0; 20],
            control_points: vec![DVec2::ZERO; 10],
        },
        BSpline2 {
            degree: 1,
            knots: vec![0.0, 0.0, 0.0, 0.0],
            control_points: vec![DVec2::ZERO; 2],
        },
    ];
    for s in &bad {
        assert!(s.validate().is_err());
        assert!(s.eval(0.5).is_nan());
        assert!(s.derivative(0.5, 1).is_nan());
        assert!(!s.is_closed(1.0));
        assert_eq!(s.sample(3).len(), 3);
    }
    let s = interpolate_closed(&circle(5, 1.0), &[], Parametrization::default()).unwrap();
    assert!(s.eval(f64::NAN).is_nan());
    // Outside the domain the parameter is clamped.
    let (a, b) = s.domain();
    assert_eq!(s.eval(a - 10.0), s.eval(a));
    assert_eq!(s.eval(b + 10.0), s.eval(b));
}

#[test]
fn sample_is_uniform_in_parameter_and_matches_eval() {
    let s = interpolate_closed(
        &circle(7, 1.0),
        &[true, false, true, false, false, true, false],
        Parametrization::default(),
    )
    .unwrap();
    let (a, b) = s.domain();
    let n = 333;
    let pts = s.sample(n);
    assert_eq!(pts.len(), n);
    for (i, p) in pts.iter().enumerate() {
        let t = a + (b - a) * (i as f64 / n as f64);
        assert!(p.distance(s.eval(t)) < 1e-15, "{i}");
    }
    assert!(s.sample(0).is_empty());
}

// ---- property tests ----

/// A star-shaped loop: sorted random angles (gaps at least `min_gap` of the
/// mean) and radii in `[r_lo, 1]`.
fn star(gaps: &[f64], radii: &[f64]) -> Vec<DVec2> {
    let total: f64 = gaps.iter().sum();
    let mut acc = 0.0;
    gaps.iter()
        .zip(radii)
        .map(|(g, r)| {
            let p = DVec2::from_angle(TAU * acc / total) * *r;
            acc += g;
            p
        })
        .collect()
}

fn transform(pts: &[DVec2], angle: f64, scale: f64, shift: DVec2) -> Vec<DVec2> {
    let rot = DVec2::from_angle(angle);
    pts.iter().map(|&p| rot.rotate(p) * scale + shift).collect()
}

fn arb_loop() -> impl Strategy<Value = (Vec<DVec2>, Vec<bool>)> {
    (3usize..40).prop_flat_map(|n| {
        (
            prop::collection::vec(0.2f64..1.0, n),
            prop::collection::vec(0.3f64..1.0, n),
            prop::collection::vec(prop::bool::weighted(0.3), n),
            prop::bool::ANY,
        )
            .prop_map(|(gaps, radii, corners, convex)| {
                let radii = if convex {
                    vec![1.0; radii.len()]
                } else {
                    radii
                };
                (star(&gaps, &radii), corners)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn prop_interpolates_closes_and_has_standard_form((pts, corners) in arb_loop(), centripetal in any::<bool>()) {
        let param = if centripetal { Parametrization::Centripetal } else { Parametrization::ChordLength };
        let ci = interpolate_closed_with_params(&pts, &corners, param).unwrap();
        check_invariants(&pts, &corners, &ci);
        let none = interpolate_closed_with_params(&pts, &[], param).unwrap();
        check_invariants(&pts, &[], &none);
    }

    #[test]
    fn prop_equivariant_under_similarity(
        (pts, corners) in arb_loop(),
        angle in 0.0f64..TAU,
        log_scale in -6.0f64..6.0,
        sx in -1e4f64..1e4,
        sy in -1e4f64..1e4,
        centripetal in any::<bool>(),
    ) {
        let param = if centripetal { Parametrization::Centripetal } else { Parametrization::ChordLength };
        let scale = 10f64.powf(log_scale);
        let shift = DVec2::new(sx, sy) * scale;
        let moved = transform(&pts, angle, scale, shift);
        let a = interpolate_closed(&pts, &corners, param).unwrap();
        let b = interpolate_closed(&moved, &corners, param).unwrap();
        prop_assert_eq!(a.knots.len(), b.knots.len());
        let expect = transform(&a.sample(300), angle, scale, shift);
        let got = b.sample(300);
        let tol = 1e-9 * scale * (1.0 + shift.length() / scale);
        for (e, g) in expect.iter().zip(&got) {
            prop_assert!(e.distance(*g) <= tol, "{} vs {} (tol {})", e, g, tol);
        }
    }

    #[test]
    fn prop_straight_runs_between_corners_are_straight((pts, corners) in arb_loop()) {
        let ci = interpolate_closed_with_params(&pts, &corners, Parametrization::default()).unwrap();
        let n = pts.len();
        for i in 0..n {
            let j = (i + 1) % n;
            if corners[i] && corners[j] {
                let (ta, mut tb) = (ci.params[i], ci.params[j]);
                if tb <= ta { tb = ci.spline.domain().1; }
                for k in 0..=20 {
                    let p = ci.spline.eval(ta + (tb - ta) * k as f64 / 20.0);
                    prop_assert!(segment_distance(p, pts[i], pts[j]) < 1e-12, "edge {}: {}", i, p);
                }
            }
        }
    }
}

// ---- the parametrization study's claims, pinned (see examples/spline_params.rs) ----

/// Signed distance to the rounded rectangle of half extents `half`, radius `r`.
fn rounded_rect_sdf(p: DVec2, half: DVec2, r: f64) -> f64 {
    let q = p.abs() - (half - DVec2::splat(r));
    q.max(DVec2::ZERO).length() + q.x.max(q.y).min(0.0) - r
}

/// Points of the 4 x 2 rectangle with 0.3 fillets as a convex hull sees it:
/// `k + 1` points on each quarter arc, none inside the straight edges.
fn hull_like_rounded_rect(k: usize) -> Vec<DVec2> {
    let (half, r) = (DVec2::new(2.0, 1.0), 0.3);
    let centers = [
        DVec2::new(half.x - r, -half.y + r),
        DVec2::new(half.x - r, half.y - r),
        DVec2::new(-half.x + r, half.y - r),
        DVec2::new(-half.x + r, -half.y + r),
    ];
    let mut pts = Vec::new();
    for (c, center) in centers.iter().enumerate() {
        for j in 0..=k {
            let a = -0.5 * std::f64::consts::PI
                + 0.5 * std::f64::consts::PI * (c as f64 + j as f64 / k as f64);
            pts.push(*center + DVec2::from_angle(a) * r);
        }
    }
    pts
}

fn max_rounded_rect_error(s: &BSpline2) -> f64 {
    s.sample(4000)
        .iter()
        .map(|&p| rounded_rect_sdf(p, DVec2::new(2.0, 1.0), 0.3).abs())
        .fold(0.0, f64::max)
}

#[test]
fn centripetal_bulges_less_on_hull_like_fillets() {
    for k in [1, 3, 5] {
        let pts = hull_like_rounded_rect(k);
        let chord = interpolate_closed(&pts, &[], Parametrization::ChordLength).unwrap();
        let centri = interpolate_closed(&pts, &[], Parametrization::Centripetal).unwrap();
        let (ec, ep) = (
            max_rounded_rect_error(&chord),
            max_rounded_rect_error(&centri),
        );
        // Study (relative to the 4.47 diagonal): chord 1.2e-1 / 2.9e-2 / 1.7e-2,
        // centripetal 2.3e-2 / 4.6e-3 / 2.6e-3.
        assert!(ep < 0.5 * ec, "k={k}: centripetal {ep} vs chord {ec}");
        assert!(ep < 0.025 * 4.48, "k={k}: centripetal error {ep}");
    }
}

#[test]
fn chord_length_is_fourth_order_on_irregular_circles() {
    // Irregular (deterministic) spacing, gaps in [1, 3]; halve the spacing twice.
    let circle_err = |n: usize, param| {
        let gaps: Vec<f64> = (0..n).map(|i| 2.0 + ((i as f64) * 2.399).sin()).collect();
        let total: f64 = gaps.iter().sum();
        let mut acc = 0.0;
        let pts: Vec<DVec2> = gaps
            .iter()
            .map(|g| {
                let p = DVec2::from_angle(TAU * acc / total);
                acc += g;
                p
            })
            .collect();
        let s = interpolate_closed(&pts, &[], param).unwrap();
        s.sample(8000)
            .iter()
            .map(|p| (p.length() - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let chord: Vec<f64> = [24, 48, 96]
        .iter()
        .map(|&n| circle_err(n, Parametrization::ChordLength))
        .collect();
    let centri: Vec<f64> = [24, 48, 96]
        .iter()
        .map(|&n| circle_err(n, Parametrization::Centripetal))
        .collect();
    // O(h^4): about 16x per halving (allow 10x); centripetal is only O(h^2).
    assert!(
        chord[0] / chord[1] > 10.0 && chord[1] / chord[2] > 10.0,
        "{chord:?}"
    );
    assert!(centri[1] / centri[2] < 8.0, "{centri:?}");
    assert!(chord[2] < centri[2] / 10.0, "{chord:?} vs {centri:?}");
}

#[test]
fn collinear_points_between_corners_stay_on_the_edge_and_monotone() {
    for xs in [
        vec![0.0, 0.01, 0.02, 1.0],
        vec![0.0, 0.5, 0.51, 0.52, 1.0],
        vec![0.0, 0.9, 0.99, 1.0],
        vec![0.0, 0.3, 0.31, 0.9, 1.0],
    ] {
        let mut pts: Vec<DVec2> = xs.iter().map(|&x| DVec2::new(4.0 * x, 0.0)).collect();
        let last = pts.len() - 1;
        pts.push(DVec2::new(4.0, 2.0));
        pts.push(DVec2::new(0.0, 2.0));
        let corners: Vec<bool> = (0..pts.len()).map(|i| i == 0 || i >= last).collect();
        for param in BOTH {
            let ci = interpolate_closed_with_params(&pts, &corners, param).unwrap();
            check_invariants(&pts, &corners, &ci);
            let (t0, t1) = (ci.params[0], ci.params[last]);
            let mut prev = -1.0;
            for i in 0..=2000 {
                let p = ci.spline.eval(t0 + (t1 - t0) * i as f64 / 2000.0);
                assert!(
                    p.y.abs() < 1e-14 && (0.0..=4.0).contains(&p.x),
                    "{xs:?}: {p}"
                );
                assert!(p.x >= prev, "{xs:?} {param:?}: folds back at {p}");
                prev = p.x;
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Points on a coarse grid: many duplicates, collinear runs and
    /// degenerate loops. Either a valid closed spline or a clear error.
    #[test]
    fn prop_degenerate_inputs_error_or_valid(
        raw in prop::collection::vec((0i32..4, 0i32..4, any::<bool>()), 0..12),
        centripetal in any::<bool>(),
    ) {
        let param = if centripetal { Parametrization::Centripetal } else { Parametrization::ChordLength };
        let pts: Vec<DVec2> = raw.iter().map(|&(x, y, _)| DVec2::new(x as f64, y as f64)).collect();
        let corners: Vec<bool> = raw.iter().map(|&(_, _, c)| c).collect();
        match interpolate_closed_with_params(&pts, &corners, param) {
            Ok(ci) => {
                prop_assert!(ci.spline.control_points.iter().all(|c| c.is_finite()));
                check_invariants(&pts, &corners, &ci);
            }
            Err(SplineError::TooFewPoints { .. }) | Err(SplineError::Degenerate { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
    }
}

/// The curve point halfway (in parameter) between input points `a` and `b`,
/// following the loop forward from `a` (wrapping across the seam).
fn segment_mid(ci: &ClosedInterpolation, a: usize, b: usize) -> DVec2 {
    let (lo, hi) = ci.spline.domain();
    let (ta, mut tb) = (ci.params[a], ci.params[b]);
    if tb <= ta {
        tb += hi - lo;
    }
    let mut t = 0.5 * (ta + tb);
    if t > hi {
        t -= hi - lo;
    }
    ci.spline.eval(t)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// Reversing the points or starting the loop elsewhere traces the same curve.
    #[test]
    fn prop_same_curve_for_reversed_or_rotated_input(
        (pts, corners) in arb_loop(),
        shift in 0usize..40,
        centripetal in any::<bool>(),
    ) {
        let param = if centripetal { Parametrization::Centripetal } else { Parametrization::ChordLength };
        let n = pts.len();
        let shift = shift % n;
        let fwd = interpolate_closed_with_params(&pts, &corners, param).unwrap();
        let rev_pts: Vec<DVec2> = pts.iter().rev().copied().collect();
        let rev_corners: Vec<bool> = corners.iter().rev().copied().collect();
        let rev = interpolate_closed_with_params(&rev_pts, &rev_corners, param).unwrap();
        let mut rot_pts = pts.clone();
        rot_pts.rotate_left(shift);
        let mut rot_corners = corners.clone();
        rot_corners.rotate_left(shift);
        let rot = interpolate_closed_with_params(&rot_pts, &rot_corners, param).unwrap();
        let tol = 1e-9 * size_of(&pts);
        for i in 0..n {
            let j = (i + 1) % n;
            let m = segment_mid(&fwd, i, j);
            // In the reversed loop, point i is at n-1-i and the segment runs j -> i.
            let mr = segment_mid(&rev, n - 1 - j, n - 1 - i);
            prop_assert!(m.distance(mr) <= tol, "reversed: segment {}: {} vs {}", i, m, mr);
            let mo = segment_mid(&rot, (i + n - shift) % n, (j + n - shift) % n);
            prop_assert!(m.distance(mo) <= tol, "rotated: segment {}: {} vs {}", i, m, mo);
        }
    }
}

#[test]
fn extreme_scales_give_the_scaled_curve() {
    let base = circle(7, 1.0);
    let corners = [false, true, false, false, true, true, false];
    for param in BOTH {
        let unit = interpolate_closed(&base, &corners, param)
            .unwrap()
            .sample(200);
        for scale in [1e-300, 1e-150, 1e150, 1e300] {
            let pts: Vec<DVec2> = base.iter().map(|&p| p * scale).collect();
            let ci = interpolate_closed_with_params(&pts, &corners, param)
                .unwrap_or_else(|e| panic!("{scale:e} {param:?}: {e}"));
            check_invariants(&pts, &corners, &ci);
            for (a, b) in ci.spline.sample(200).iter().zip(&unit) {
                assert!((*a / scale).distance(*b) < 1e-12, "{scale:e} {param:?}");
            }
        }
    }
    // Near the top of the range: a clear error or a finite curve, never NaN.
    let huge: Vec<DVec2> = base.iter().map(|&p| p * (f64::MAX / 4.0)).collect();
    for param in BOTH {
        match interpolate_closed(&huge, &corners, param) {
            Ok(s) => {
                assert!(s.control_points.iter().all(|c| c.is_finite()));
                s.validate().unwrap();
            }
            Err(e) => assert!(matches!(e, SplineError::Degenerate { .. }), "{e}"),
        }
    }
}
