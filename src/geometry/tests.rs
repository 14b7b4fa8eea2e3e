//! End-to-end tests of `extract_outline` on generated slices with known truth.

use super::*;

/// Deterministic pseudo-random numbers (SplitMix64) for test clouds.
pub struct Rng(u64);
#[allow(dead_code)]
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Points along a closed polygon, `per_unit` per unit length, with noise.
pub fn sample_polygon(poly: &[DVec2], per_unit: f64, sigma: f64, rng: &mut Rng) -> Vec<DVec2> {
    let mut out = Vec::new();
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let n = (a.distance(b) * per_unit).round() as usize;
        for _ in 0..n {
            let t = rng.uniform();
            out.push(a + (b - a) * t + DVec2::new(rng.normal(), rng.normal()) * sigma);
        }
    }
    out
}

fn circle(c: DVec2, r: f64, n: usize) -> Vec<DVec2> {
    (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            c + DVec2::new(a.cos(), a.sin()) * r
        })
        .collect()
}

fn max_dist_to_polygon(pts: &[DVec2], poly: &[DVec2]) -> f64 {
    pts.iter()
        .map(|&p| {
            (0..poly.len())
                .map(|i| {
                    let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                    let ab = b - a;
                    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
                    p.distance(a + ab * t)
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

#[test]
fn degenerate_inputs_never_panic() {
    let p = ExtractParams::default();
    for pts in [
        vec![],
        vec![DVec2::ONE],
        vec![DVec2::ONE, DVec2::ZERO],
        vec![DVec2::splat(3.0); 1000],
        (0..100)
            .map(|i| DVec2::new(i as f64, 2.0 * i as f64))
            .collect(),
        vec![DVec2::new(f64::NAN, 1.0), DVec2::INFINITY, DVec2::ZERO],
    ] {
        let o = extract_outline(&pts, &p);
        assert!(o.loops.is_empty(), "{pts:?}");
        assert!(!o.notes.is_empty() || pts.len() >= 100, "{o:?}");
    }
}

#[test]
fn rectangle_wall_band_keeps_its_corners() {
    let mut rng = Rng::new(1);
    let rect = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(40.0, 0.0),
        DVec2::new(40.0, 20.0),
        DVec2::new(0.0, 20.0),
    ];
    let pts = sample_polygon(&rect, 15.0, 0.05, &mut rng);
    let o = extract_outline(&pts, &ExtractParams::default());
    assert_eq!(o.loops.len(), 1, "{o:?}");
    let l = &o.loops[0];
    assert!(l.closed && !l.hole);
    let d = max_dist_to_polygon(&l.feature_points, &rect);
    assert!(d < 0.1, "feature points off the rectangle by {d}");
    for c in &rect {
        let near = l
            .feature_points
            .iter()
            .map(|p| p.distance(*c))
            .fold(f64::INFINITY, f64::min);
        assert!(near < 0.15, "corner {c:?} rounded off by {near}");
    }
}

#[test]
fn plate_with_holes_curve_like() {
    let mut rng = Rng::new(2);
    let outer = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(100.0, 0.0),
        DVec2::new(100.0, 80.0),
        DVec2::new(0.0, 80.0),
    ];
    let mut pts = sample_polygon(&outer, 12.0, 0.05, &mut rng);
    for c in [
        DVec2::new(20.0, 20.0),
        DVec2::new(80.0, 20.0),
        DVec2::new(20.0, 60.0),
        DVec2::new(80.0, 60.0),
    ] {
        pts.extend(sample_polygon(&circle(c, 6.0, 200), 12.0, 0.05, &mut rng));
    }
    // a few far outliers
    for _ in 0..5 {
        pts.push(DVec2::new(
            rng.uniform() * 200.0 - 50.0,
            rng.uniform() * 200.0 - 50.0,
        ));
    }
    let o = extract_outline(&pts, &ExtractParams::default());
    assert_eq!(o.loops.len(), 5, "{:?}", o.notes);
    assert_eq!(o.loops.iter().filter(|l| l.hole).count(), 4);
    assert!(!o.loops[0].hole);
    assert!(o.outlier_points >= 5);
}

#[test]
fn plate_with_holes_area_like() {
    // a filled face with four holes, wall bands at every edge
    let mut rng = Rng::new(3);
    let centres = [
        DVec2::new(20.0, 20.0),
        DVec2::new(80.0, 20.0),
        DVec2::new(20.0, 60.0),
        DVec2::new(80.0, 60.0),
    ];
    let mut pts = Vec::new();
    while pts.len() < 60_000 {
        let p = DVec2::new(rng.uniform() * 100.0, rng.uniform() * 80.0);
        if centres.iter().all(|c| c.distance(p) > 6.0) {
            pts.push(p + DVec2::new(rng.normal(), rng.normal()) * 0.05);
        }
    }
    let outer = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(100.0, 0.0),
        DVec2::new(100.0, 80.0),
        DVec2::new(0.0, 80.0),
    ];
    pts.extend(sample_polygon(&outer, 12.0, 0.05, &mut rng));
    for c in centres {
        pts.extend(sample_polygon(&circle(c, 6.0, 200), 12.0, 0.05, &mut rng));
    }
    let o = extract_outline(&pts, &ExtractParams::default());
    assert_eq!(
        o.loops.len(),
        5,
        "{:?}",
        o.loops
            .iter()
            .map(|l| l.feature_points.len())
            .collect::<Vec<_>>()
    );
    assert_eq!(o.loops.iter().filter(|l| l.hole).count(), 4);
    // walls as dense per unit length as the face per unit area (slab ~1
    // thick); without heights the face pulls the outline inwards locally, by
    // at most about ε/4 (ε ≈ 1.6 here)
    let d = max_dist_to_polygon(&o.loops[0].feature_points, &outer);
    assert!(d < 0.4 && d < 0.25 * o.epsilon, "{d} (ε {})", o.epsilon);
}

#[test]
fn subsample_mask_is_order_independent_and_near_the_cap() {
    let mut rng = Rng::new(11);
    let pts: Vec<DVec2> = (0..20_000)
        .map(|_| DVec2::new(rng.uniform(), rng.uniform()))
        .collect();
    let hs: Vec<f64> = (0..pts.len()).map(|_| rng.uniform() - 0.5).collect();
    let keep = super::subsample_mask(&pts, &hs, 5_000);
    let n = keep.iter().filter(|&&k| k).count();
    assert!((4_700..5_300).contains(&n), "{n}");
    // reversed order: the same points kept
    let rp: Vec<DVec2> = pts.iter().rev().copied().collect();
    let rh: Vec<f64> = hs.iter().rev().copied().collect();
    let rkeep = super::subsample_mask(&rp, &rh, 5_000);
    let rev: Vec<bool> = rkeep.into_iter().rev().collect();
    assert_eq!(keep, rev);
}

#[test]
fn a_slab_denser_than_max_points_is_thinned_and_keeps_its_loops() {
    // a plate section with four holes, 8× denser than in
    // `plate_with_holes_curve_like`, heights spread across the slab
    let mut rng = Rng::new(12);
    let outer = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(100.0, 0.0),
        DVec2::new(100.0, 80.0),
        DVec2::new(0.0, 80.0),
    ];
    let mut pts = sample_polygon(&outer, 100.0, 0.05, &mut rng);
    for c in [DVec2::new(20.0, 20.0), DVec2::new(80.0, 60.0)] {
        pts.extend(sample_polygon(&circle(c, 6.0, 200), 100.0, 0.05, &mut rng));
    }
    let hs: Vec<f64> = (0..pts.len()).map(|_| rng.uniform() - 0.5).collect();
    let params = ExtractParams {
        max_points: 10_000,
        ..ExtractParams::default()
    };
    let o = extract_outline_slab(&pts, &hs, &params);
    assert!(
        o.notes.iter().any(|n| n.starts_with("thinned")),
        "{:?}",
        o.notes
    );
    assert_eq!(o.loops.len(), 3, "{:?}", o.notes);
    assert_eq!(o.loops.iter().filter(|l| l.hole).count(), 2);
    let all = extract_outline_slab(
        &pts,
        &hs,
        &ExtractParams {
            max_points: 0,
            ..ExtractParams::default()
        },
    );
    assert!(!all.notes.iter().any(|n| n.starts_with("thinned")));
    assert_eq!(all.loops.len(), 3);
    // the thinned outline stays on the walls
    let d = max_dist_to_polygon(&o.loops[0].feature_points, &outer);
    assert!(d < 0.3, "{d}");
}

#[test]
fn walls_under_a_hole_do_not_join_the_sections_beside_it() {
    // (the walls under the hole joined the two with this sampling before
    // `slab` dropped the points beyond a face)
    assert_eq!(hole_leg(11), 2);
}

/// The loops of [`walls_under_a_hole_do_not_join_the_sections_beside_it`]'s
/// slab sampled with `seed` (checked when there are two).
fn hole_leg(seed: u64) -> usize {
    // a leg x ∈ [-50, -35], y ∈ [-30, 30] with a horizontal through-hole
    // along x (radius 7.7, bottom 0.31 below the mid-plane): the section is
    // two rectangles, y ≤ -2.16 and y ≥ 2.16. The slab holds the hole's
    // bottom (a face beside the mid-plane) and the leg's outer walls below
    // it, which cross no mid-plane and must not join the two.
    let mut rng = Rng::new(seed);
    let (r, zc) = (7.7, -0.31 + 7.7);
    let per_area = 10.5;
    let mut p3: Vec<[f64; 3]> = Vec::new();
    let mut push = |x: f64, y: f64, z: f64, rng: &mut Rng| {
        let q = [
            x + 0.05 * rng.normal(),
            y + 0.05 * rng.normal(),
            z + 0.05 * rng.normal(),
        ];
        if (-0.5..0.5).contains(&q[2]) {
            p3.push(q);
        }
    };
    // the outer walls x = -50, -35 (outside the hole) and y = ±30
    for x in [-50.0, -35.0] {
        for _ in 0..(60.0 * per_area) as usize {
            let (y, z) = (-30.0 + 60.0 * rng.uniform(), rng.uniform() - 0.5);
            if y * y + (z - zc) * (z - zc) >= r * r {
                push(x, y, z, &mut rng);
            }
        }
    }
    for y in [-30.0, 30.0] {
        for _ in 0..(15.0 * per_area) as usize {
            let (x, z) = (-50.0 + 15.0 * rng.uniform(), rng.uniform() - 0.5);
            push(x, y, z, &mut rng);
        }
    }
    // the hole's bottom, up to the slab's top
    let half = ((zc - 0.6) / r).acos();
    for _ in 0..(15.0 * 2.0 * half * r * per_area) as usize {
        let (x, a) = (
            -50.0 + 15.0 * rng.uniform(),
            half * (2.0 * rng.uniform() - 1.0),
        );
        push(x, r * a.sin(), zc - r * a.cos(), &mut rng);
    }
    let pts: Vec<DVec2> = p3.iter().map(|q| DVec2::new(q[0], q[1])).collect();
    let hs: Vec<f64> = p3.iter().map(|q| q[2]).collect();
    let o = extract_outline_slab(&pts, &hs, &ExtractParams::default());
    if o.loops.len() != 2 {
        return o.loops.len();
    }
    let edge = (2.0 * r * 0.31 - 0.31 * 0.31f64).sqrt();
    for l in &o.loops {
        assert!(!l.hole && l.gaps.is_empty());
        // each loop stays on one side of the hole, its edge near the hole's
        let near = l
            .feature_points
            .iter()
            .map(|p| p.y.abs())
            .fold(f64::INFINITY, f64::min);
        assert!((near - edge).abs() < 0.3, "{near} vs {edge}");
        assert!(l.feature_points.iter().all(|p| p.y.abs() > edge - 0.3));
    }
    o.loops.len()
}

/// A slab through a thin-walled tube (r 10, wall 0.6, ε about 2: the skins
/// join in the ε-graph): an outline and a bore, at both skins, whatever the
/// scale (1e-3 … 1e3) — the skins test works in units of ε.
#[test]
fn a_thin_tube_wall_is_an_outline_and_a_bore_at_every_scale() {
    let mut rng = Rng::new(21);
    let (mut pts, mut hs) = (Vec::new(), Vec::new());
    for r in [10.0, 9.4] {
        for _ in 0..(r * 60.0) as usize {
            let a = rng.uniform() * std::f64::consts::TAU;
            let rr = r + 0.02 * rng.normal();
            pts.push(DVec2::new(a.cos(), a.sin()) * rr);
            hs.push(rng.uniform() - 0.5);
        }
    }
    for k in [1e-3, 1.0, 1e3] {
        let p: Vec<DVec2> = pts.iter().map(|&q| q * k).collect();
        let h: Vec<f64> = hs.iter().map(|&z| z * k).collect();
        let out = extract_outline_slab(&p, &h, &ExtractParams::default());
        assert!(
            out.epsilon > 0.6 * k,
            "scale {k}: ε {} does not join the skins",
            out.epsilon
        );
        let radii: Vec<(bool, f64)> = out
            .loops
            .iter()
            .map(|l| {
                let m = l.feature_points.iter().map(|q| q.length()).sum::<f64>()
                    / l.feature_points.len() as f64;
                (l.hole, m / k)
            })
            .collect();
        assert_eq!(radii.len(), 2, "scale {k}: {radii:?} {:?}", out.notes);
        assert!(
            radii.iter().any(|&(h, r)| !h && (r - 10.0).abs() < 0.05),
            "scale {k}: {radii:?}"
        );
        assert!(
            radii.iter().any(|&(h, r)| h && (r - 9.4).abs() < 0.05),
            "scale {k}: {radii:?}"
        );
    }
}

/// A plate's section with two small holes, one of them near an edge: both
/// are well sampled (dozens of points, radius over 4 σ), but one is below
/// ε across and the other within ε of the outline. Each is a hole at its
/// radius (`small`); before, the first was dropped as an outlier and the
/// second joined into the outline's band.
#[test]
fn small_holes_below_epsilon_and_near_an_edge_are_holes() {
    let mut rng = Rng::new(21);
    let square = [
        DVec2::new(0.0, 0.0),
        DVec2::new(100.0, 0.0),
        DVec2::new(100.0, 100.0),
        DVec2::new(0.0, 100.0),
    ];
    let mut pts = sample_polygon(&square, 1.0, 0.1, &mut rng);
    let holes = [(DVec2::new(50.0, 50.0), 4.0), (DVec2::new(17.0, 60.0), 6.0)];
    for &(c, r) in &holes {
        // one point per unit of circumference, at random angles
        for _ in 0..(std::f64::consts::TAU * r).round() as usize {
            let a = rng.uniform() * std::f64::consts::TAU;
            let rr = r + 0.1 * rng.normal();
            pts.push(c + DVec2::new(a.cos(), a.sin()) * rr);
        }
    }
    let out = extract_outline(&pts, &ExtractParams::default());
    assert!(
        out.epsilon > 8.0,
        "ε {} is not above the holes' size",
        out.epsilon
    );
    let found: Vec<&Loop2> = out.loops.iter().filter(|l| l.hole).collect();
    assert_eq!(
        out.loops.len(),
        3,
        "{:?} ε {} loops {:?}",
        out.notes,
        out.epsilon,
        out.loops
            .iter()
            .map(|l| (l.hole, l.points, l.feature_points.len()))
            .collect::<Vec<_>>()
    );
    assert_eq!(found.len(), 2);
    for &(c, r) in &holes {
        let l = found
            .iter()
            .find(|l| l.feature_points[0].distance(c) < 2.0 * r)
            .expect("a hole at each centre");
        for p in &l.feature_points {
            assert!((p.distance(c) - r).abs() < 0.5, "{} vs {r}", p.distance(c));
        }
    }
}

/// Points at random along a closed polygon, one per `step` of its length
/// on average, with noise σ.
fn random_along(poly: &[DVec2], step: f64, sigma: f64, rng: &mut Rng) -> Vec<DVec2> {
    sample_polygon(poly, 1.0 / step, sigma, rng)
}

/// A square beside a circle and a second square, each gap 8 along-curve
/// spacings (under ε, about 18): three outlines, each at its own place
/// (`split_closed_parts`); before, the ε-graph joined the two nearest into
/// one outline drawn around both. The same at scales 1e-3 and 1e3.
#[test]
fn parts_closer_than_epsilon_but_apart_at_the_sampling_scale_stay_apart() {
    let mut rng = Rng::new(5);
    let sq = |x: f64, y: f64, s: f64| {
        [
            DVec2::new(x, y),
            DVec2::new(x + s, y),
            DVec2::new(x + s, y + s),
            DVec2::new(x, y + s),
        ]
    };
    let mut pts = random_along(&sq(0.0, 0.0, 60.0), 1.0, 0.05, &mut rng);
    pts.extend(random_along(&sq(68.0, 0.0, 60.0), 1.0, 0.05, &mut rng));
    let ring = circle(DVec2::new(98.0, 98.0), 30.0, 64);
    pts.extend(random_along(&ring, 1.0, 0.05, &mut rng));
    for k in [1e-3, 1.0, 1e3] {
        let p: Vec<DVec2> = pts.iter().map(|&q| q * k).collect();
        let out = extract_outline(&p, &ExtractParams::default());
        assert!(
            out.epsilon > 8.0 * k,
            "ε {} does not join the parts",
            out.epsilon
        );
        let outer: Vec<&Loop2> = out.loops.iter().filter(|l| !l.hole).collect();
        assert_eq!(
            (outer.len(), out.loops.len()),
            (3, 3),
            "scale {k}: {:?}",
            out.notes
        );
        for c in [
            DVec2::new(30.0, 30.0),
            DVec2::new(98.0, 30.0),
            DVec2::new(98.0, 98.0),
        ] {
            assert!(
                outer
                    .iter()
                    .any(|l| hull::contains(&l.feature_points, c * k)
                        && l.feature_points
                            .iter()
                            .all(|q| q.distance(c * k) < 45.0 * k)),
                "scale {k}: no outline of its own around {c}"
            );
        }
    }
}

/// One circle sampled with gaps of a few spacings (more than the chain
/// radii the split tries): its arcs are apart at the sampling scale, but
/// none closes on its own points, so it stays one loop.
#[test]
fn a_ring_broken_by_sampling_gaps_is_not_split_into_closed_pieces() {
    let mut rng = Rng::new(9);
    let mut pts = Vec::new();
    let r = 50.0;
    for arc in 0..6 {
        let a0 = arc as f64 / 6.0 * std::f64::consts::TAU;
        // 0.8 of each sixth measured, one point per unit of length
        for _ in 0..(0.8 * std::f64::consts::TAU * r / 6.0) as usize {
            let a = a0 + rng.uniform() * 0.8 * std::f64::consts::TAU / 6.0;
            pts.push(DVec2::new(a.cos(), a.sin()) * (r + 0.05 * rng.normal()));
        }
    }
    let out = extract_outline(&pts, &ExtractParams::default());
    assert_eq!(out.loops.len(), 1, "{:?}", out.notes);
    assert!(!out.loops[0].hole);
    for q in &out.loops[0].feature_points {
        assert!(
            (q.length() - r).abs() < 2.0,
            "{} off the circle",
            q.length()
        );
    }
}

/// A pin's section of 65 points at random along a circle: ε, six
/// sixth-neighbour distances, is as wide as the part, so its one
/// ε-component is smaller than 2ε. Its size is no evidence of clutter (its
/// points lie along a curve, `components::scatter`), so it keeps its
/// outline — in most draws: in some the random gaps along the circle are
/// wider than both the sampling scale (where `small` would close it) and
/// the ring's thinning cells, and it gives no closed loop. Before, every
/// draw was dropped as an outlier. The outline lies inside the circle
/// (area about 0.65 of the truth): the centring's window, a fraction of ε,
/// reaches the far side of a ring this small.
#[test]
fn a_small_ring_narrower_than_two_epsilon_keeps_its_outline() {
    let mut small = 0;
    let mut kept = 0;
    for seed in 0..16u64 {
        let mut rng = Rng::new(900 + seed);
        let pts: Vec<DVec2> = (0..65)
            .map(|_| {
                let a = rng.uniform() * std::f64::consts::TAU;
                DVec2::new(a.cos(), a.sin()) * 1.15 + DVec2::new(rng.normal(), rng.normal()) * 0.01
            })
            .collect();
        let out = extract_outline(&pts, &ExtractParams::default());
        let (lo, hi) = grid::bounds(&pts);
        if lo.distance(hi) >= 2.0 * out.epsilon {
            continue;
        }
        small += 1;
        assert_eq!(out.outlier_points, 0, "seed {seed}: {:?}", out.notes);
        let outer: Vec<&Loop2> = out.loops.iter().filter(|l| !l.hole && l.closed).collect();
        if outer.len() == 1 {
            let area = hull::signed_area(&outer[0].feature_points).abs();
            let truth = std::f64::consts::PI * 1.15 * 1.15;
            assert!(
                (0.5 * truth..1.1 * truth).contains(&area),
                "seed {seed}: area {area} against {truth}"
            );
            kept += 1;
        }
    }
    assert!(small >= 12, "only {small} draws under 2ε");
    assert!(
        kept >= small - 3,
        "{kept} of {small} draws kept their outline"
    );
}

/// A slab beyond the part holds only outliers (mixed pixels, spread over
/// the bounding box): their own ε is as wide as their spread, so they are
/// one component under 2ε — scattered over an area, not along a curve, so
/// they are reported as outliers and give no loop.
#[test]
fn a_slab_of_scattered_outliers_gives_no_loop_and_counts_them() {
    for seed in 0..8u64 {
        let mut rng = Rng::new(700 + seed);
        let n = 40 + 20 * seed as usize;
        let pts: Vec<DVec2> = (0..n)
            .map(|_| DVec2::new(rng.uniform(), rng.uniform()) * 100.0)
            .collect();
        let out = extract_outline(&pts, &ExtractParams::default());
        assert!(
            out.loops.is_empty(),
            "seed {seed}: {} loops",
            out.loops.len()
        );
        assert_eq!(out.outlier_points, n, "seed {seed}: {:?}", out.notes);
    }
}

/// A wall seen from one side (a straight band of points that closes on
/// nothing) stays an open loop, and the record says what an open loop
/// means rather than leaving it to be read as a section.
#[test]
fn an_open_band_says_it_is_open() {
    let mut rng = Rng::new(5);
    let pts: Vec<DVec2> = (0..400)
        .map(|_| DVec2::new(rng.uniform() * 50.0, 0.05 * rng.normal()))
        .collect();
    let out = extract_outline(&pts, &ExtractParams::default());
    assert!(!out.loops.is_empty(), "{:?}", out.notes);
    assert!(out.loops.iter().all(|l| !l.closed), "{:?}", out.loops.len());
    assert!(
        out.notes.iter().any(|n| n.contains("open loop")),
        "{:?}",
        out.notes
    );
}

/// The slab of a sphere's cap (radius 50, noise σ 0.05 along the radius,
/// 1600 points per unit², a slab 0.1 thick at 3 units above the pole, as in
/// the 50M-point sphere of issue 21): the surface meets the plane at about
/// 20°, so the slab holds a band about ε wide around a circle of radius
/// 17.1. The section is that one circle. Taken out as a closed part at the
/// sampling scale, the band used to leave the sparse tails of its spread
/// behind, which traced loops of their own — a ring with a hole.
#[test]
fn a_sphere_caps_band_is_one_loop() {
    let mut rng = Rng::new(50);
    let (r, sigma, t) = (50.0f64, 0.05f64, 0.1f64);
    let mid = -r + 3.05;
    let zone = (mid - t / 2.0 - 4.0 * sigma, mid + t / 2.0 + 4.0 * sigma);
    let count = (1600.0 * std::f64::consts::TAU * r * (zone.1 - zone.0)) as usize;
    let (mut pts, mut hs) = (Vec::new(), Vec::new());
    for _ in 0..count {
        // uniform on the sphere's zone (Archimedes: uniform in z)
        let z = zone.0 + rng.uniform() * (zone.1 - zone.0);
        let a = rng.uniform() * std::f64::consts::TAU;
        let rho = (r * r - z * z).max(0.0).sqrt();
        let p = glam::DVec3::new(rho * a.cos(), rho * a.sin(), z);
        let q = p * (1.0 + sigma * rng.normal() / r);
        let h = q.z - mid;
        if h.abs() < t / 2.0 {
            pts.push(DVec2::new(q.x, q.y));
            hs.push(h);
        }
    }
    let out = extract_outline_slab(&pts, &hs, &ExtractParams::default());
    let truth = std::f64::consts::PI * (r * r - mid * mid);
    assert_eq!(out.loops.len(), 1, "{} points: {:?}", pts.len(), out.notes);
    let area = hull::signed_area(&out.loops[0].feature_points).abs();
    assert!(
        (area / truth - 1.0).abs() < 0.02,
        "area {area} against {truth}"
    );
}
