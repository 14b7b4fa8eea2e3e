//! Closed loops smaller than the ε scale: a small hole, pin or bore whose
//! whole section is one ε-graph component a few ε across.
//!
//! ε (6 × the 6th-neighbour spacing, [`epsilon`](super::epsilon)) is the
//! scale at which the rest of the extraction reads a slice, and at that
//! scale a ring less than about three ε across has no hollow: its thinning
//! cells (ε/3) cover its inside, and its rim walks close over it. Yet such
//! a ring is well sampled by the standards of curve reconstruction. The
//! NN-crust recovers a closed curve from an r-sample with r ≤ 1/3 (every
//! point of the curve within a third of its local feature size of a
//! sample); a circle's local feature size is its radius R, so spacing
//! a ≤ 2R/3, that is **at least 3π ≈ 10 samples** around it, whatever its
//! size relative to ε. With noise the same holds while the noise is small
//! against the feature size; here a ring needs **R ≥ [`NOISE_RATIO`] × the
//! points' spread across it** (a robust σ), so that its two sides are more
//! than 8 σ apart and its centre is empty.
//!
//! A component then is a small closed loop when, measured on its own raw
//! points around their centroid:
//!
//! * it holds at least [`MIN_SAMPLES`] points (the sampling condition);
//! * split into sectors around the centre of about [`PER_SECTOR`] points,
//!   each sector's median radius is the loop there; the smallest of these
//!   radii is at least [`NOISE_RATIO`] × the points' spread across the
//!   loop (a robust σ from each point's radius against its two
//!   neighbours' around the centre, so that an ellipse, a tilted bore's
//!   section, is not penalised for being one) — at two standard errors
//!   of that σ (a median over m points is good to about 1/√m, so the test
//!   is `nearest ≥ NOISE_RATIO σ (1 + 2/√m)`: a uniformly filled clump of
//!   10–16 points passes it 0.3–1 % of the time instead of 2–5 %),
//!   and at most [`HOLLOW_SHARE`] of the points lie within half their
//!   sector's radius of the centre (a hollow, not a filled blob: a
//!   uniformly filled disc has 25 % there, a Gaussian ring with R = 4σ
//!   about 2 %);
//! * it is an r-sample of itself with **r < [`MAX_SAMPLING_RATIO`] = 1**:
//!   every chord between consecutive points is shorter than twice the
//!   smallest sector radius (the feature size of the loop at its
//!   narrowest; times the cosine of half a sector's angle, by which a
//!   sector's median radius can overstate the distance to a straight
//!   stretch). The NN-crust's guarantee needs r ≤ 1/3; at r ≥ 1 no
//!   reconstruction can tell a closed curve from others through the same
//!   points (two parallel stretches of a thin wall, a dash of a profile
//!   line across it, look like a ring with two gaps as wide as it is), so
//!   that is where the data stops separating them;
//! * its points in angular order are a closed chain at the sampling scale
//!   (each within `chain` of the next: the radius of the graph that
//!   separated it, so two clumps or a short stretch of a curve are not a
//!   ring), and no angular gap between them is wider than a uniform
//!   sampling of the ring would show by chance: the largest of m spacings
//!   of a random sample of a circle is about `(ln m)` mean spacings, and
//!   exceeds `(ln m + GAP_SLACK)` with probability about `e^-GAP_SLACK`
//!   (2 %); a wider gap is an arc (a hole seen from one side), which this
//!   does not close.
//!
//! The chain radius comes from the slice's median spacing, and that must
//! be **measured on other points** than the candidate's (a witness: the
//! surface the loop sits beside), or "gaps no wider than the sampling"
//! says nothing — any evenly spread handful of points, scattered outliers
//! alone in a slab, chains at twice its own spacing. While a candidate
//! holds less than [`WITNESS_SHARE`] of the slice's points the slice's
//! median is set by the others; a larger one is tested at the spacing
//! measured on the rest of the slice alone (two parts side by side
//! witness each other), and with fewer than [`MIN_SAMPLES`] other points
//! it keeps the ordinary ε-scale treatment.
//!
//! The loop is then the curve through the sectors' median radii (at their
//! points' median angles), the middle of the band; it is refined at the loop's own scale rather than at ε.
//!
//! Anything that fails these tests keeps the rest of the extraction's
//! treatment.

use glam::DVec2;

/// Radius of the graph in which small loops are looked for first, × the
/// median k-th-neighbour distance (about 6 along-curve spacings at k = 6):
/// a closed curve's own gaps stay below it (the largest of m random
/// spacings is about `ln m` of them), and a loop farther than that from
/// every other point is apart at the sampling scale even where ε (18
/// spacings) joins it to a nearby edge.
pub const FINE_SCALE: f64 = 2.0;

/// Fewest points around a closed loop (NN-crust's r ≤ 1/3: 3π samples).
pub const MIN_SAMPLES: usize = 10;

/// Median radius over radial spread (robust σ) a ring must reach.
pub const NOISE_RATIO: f64 = 4.0;

/// Largest share of points within half the median radius of the centre.
pub const HOLLOW_SHARE: f64 = 0.05;

/// The largest angular gap may be `ln m + GAP_SLACK` mean spacings.
pub const GAP_SLACK: f64 = 4.0;

/// Largest r of the r-sample a small loop must be: its widest chord
/// between consecutive points below `2 r ×` its smallest sector radius.
pub const MAX_SAMPLING_RATIO: f64 = 1.0;

/// Largest share of the slice's points a candidate may hold (below half,
/// the slice's median spacing is set by the other points).
pub const WITNESS_SHARE: f64 = 0.5;

/// Points per sector of the loop's polygon.
pub const PER_SECTOR: usize = 4;

/// A small closed loop found in a component's points.
#[derive(Debug, Clone, PartialEq)]
pub struct SmallLoop {
    /// The loop's polygon, counter-clockwise: through each filled sector's
    /// points' median angle and median radius, the radius interpolated
    /// linearly in angle between them.
    pub polygon: Vec<DVec2>,
    /// Its centre (the points' centroid).
    pub centre: DVec2,
    /// Median distance of the points from the centre.
    pub radius: f64,
    /// Robust standard deviation of the points' distances from the loop
    /// (per sector, across the curve).
    pub spread: f64,
}

/// The small closed loop through `points` (one component's raw points),
/// consecutive points around it at most `chain` apart, or `None` when the
/// tests of the module doc fail.
pub fn small_loop(points: &[DVec2], chain: f64) -> Option<SmallLoop> {
    let m = points.len();
    if m < MIN_SAMPLES {
        return None;
    }
    let centre = points.iter().copied().sum::<DVec2>() / m as f64;
    // (angle, radius, point) around the centre
    let mut polar: Vec<(f64, f64, DVec2)> = points
        .iter()
        .map(|&p| {
            let d = p - centre;
            (d.y.atan2(d.x), d.length(), p)
        })
        .collect();
    if polar
        .iter()
        .any(|(a, r, _)| !a.is_finite() || !r.is_finite())
    {
        return None;
    }
    polar.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let tau = std::f64::consts::TAU;
    let widest = (0..m)
        .map(|i| {
            let next = if i + 1 < m {
                polar[i + 1].0
            } else {
                polar[0].0 + tau
            };
            next - polar[i].0
        })
        .fold(0.0f64, f64::max);
    let mean_gap = tau / m as f64;
    if widest > ((m as f64).ln() + GAP_SLACK) * mean_gap {
        return None;
    }
    // consecutive points around the centre are neighbours at the sampling
    // scale: a closed chain, not two clumps or a short stretch of a curve
    // seen from its middle
    let widest_chord = (0..m)
        .map(|i| polar[i].2.distance(polar[(i + 1) % m].2))
        .fold(0.0f64, f64::max);
    if widest_chord > chain {
        return None;
    }
    // per-sector median radius, sectors of about PER_SECTOR points
    let sectors = (m / PER_SECTOR).clamp(8, 256);
    let sector_of = |a: f64| {
        let k = (((a + std::f64::consts::PI) / tau) * sectors as f64) as usize;
        k.min(sectors - 1)
    };
    let mut per: Vec<Vec<(f64, f64)>> = vec![Vec::new(); sectors];
    for &(a, r, _) in &polar {
        per[sector_of(a)].push((a, r));
    }
    // per filled sector: its points' median angle and median radius
    let mids: Vec<Option<(f64, f64)>> = per
        .iter()
        .map(|v| {
            if v.is_empty() {
                return None;
            }
            let mut a: Vec<f64> = v.iter().map(|p| p.0).collect();
            let mut r: Vec<f64> = v.iter().map(|p| p.1).collect();
            Some((median(&mut a), median(&mut r)))
        })
        .collect();
    let mut line = Vec::with_capacity(sectors);
    for k in 0..sectors {
        // an empty sector takes the mean of its nearest filled neighbours
        let r = mids[k].map(|m| m.1).or_else(|| {
            let prev = (1..sectors).find_map(|j| mids[(k + sectors - j) % sectors]);
            let next = (1..sectors).find_map(|j| mids[(k + j) % sectors]);
            match (prev, next) {
                (Some(a), Some(b)) => Some(0.5 * (a.1 + b.1)),
                (a, b) => a.or(b).map(|m| m.1),
            }
        })?;
        line.push(r);
    }
    // the spread across the curve: each point's radius against the mean of
    // its two neighbours' around the centre (Gaussian noise σ on all three
    // makes the difference σ·√1.5; a smooth loop's own change of radius
    // between neighbours is far below the noise where it matters; a filled
    // clump's radii jump between neighbours), robust over the loop
    let mut dev: Vec<f64> = (0..m)
        .map(|i| (polar[i].1 - 0.5 * (polar[(i + m - 1) % m].1 + polar[(i + 1) % m].1)).abs())
        .collect();
    let spread = 1.4826 * median(&mut dev) / 1.5f64.sqrt();
    let nearest = line.iter().copied().fold(f64::INFINITY, f64::min);
    if nearest.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        || nearest < NOISE_RATIO * spread * (1.0 + 2.0 / (m as f64).sqrt())
    {
        return None;
    }
    // the sampling condition against the loop's own feature size: no
    // chord between consecutive points as long as the loop's diameter at
    // its narrowest (an r-sample with r < 1, past which no reconstruction
    // can tell a closed curve from other curves through the same points)
    // (a sector's median radius overstates the distance to a straight
    // stretch by up to 1 / cos of half the sector's angle)
    let half_sector = std::f64::consts::PI / sectors as f64;
    if widest_chord >= MAX_SAMPLING_RATIO * 2.0 * nearest * half_sector.cos() {
        return None;
    }
    let inner = polar
        .iter()
        .filter(|&&(a, r, _)| r < 0.5 * line[sector_of(a)])
        .count();
    if inner as f64 > HOLLOW_SHARE * m as f64 {
        return None;
    }
    let mut radii: Vec<f64> = polar.iter().map(|&(_, r, _)| r).collect();
    let radius = median(&mut radii);
    // the radius between the sectors' (median angle, median radius) nodes
    // is interpolated linearly in angle: a circle stays a circle rather
    // than a polygon inside it
    let nodes: Vec<(f64, f64)> = mids.iter().flatten().copied().collect();
    if nodes.is_empty() {
        return None;
    }
    let count = (4 * nodes.len()).max(32);
    let mut polygon = Vec::with_capacity(count);
    let mut j = 0;
    for i in 0..count {
        let a = -std::f64::consts::PI + (i as f64 + 0.5) / count as f64 * tau;
        while j < nodes.len() && nodes[j].0 < a {
            j += 1;
        }
        let (prev, next) = if j == 0 {
            let p = nodes[nodes.len() - 1];
            ((p.0 - tau, p.1), nodes[0])
        } else if j == nodes.len() {
            let n = nodes[0];
            (nodes[j - 1], (n.0 + tau, n.1))
        } else {
            (nodes[j - 1], nodes[j])
        };
        let t = if next.0 > prev.0 {
            ((a - prev.0) / (next.0 - prev.0)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let r = prev.1 + t * (next.1 - prev.1);
        polygon.push(centre + r * DVec2::new(a.cos(), a.sin()));
    }
    Some(SmallLoop {
        polygon,
        centre,
        radius,
        spread,
    })
}

/// Median of `v` (reordered); 0 for an empty slice.
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::geometry::tests::Rng;

    fn ring(n: usize, r: f64, sigma: f64, arc: f64, rng: &mut Rng) -> Vec<DVec2> {
        (0..n)
            .map(|_| {
                let a = rng.uniform() * arc;
                let rr = r + sigma * rng.normal();
                DVec2::new(3.0 + rr * a.cos(), -2.0 + rr * a.sin())
            })
            .collect()
    }

    #[test]
    fn a_noisy_ring_of_forty_points_is_a_loop_at_its_radius() {
        let mut rng = Rng::new(7);
        let pts = ring(40, 6.0, 0.45, std::f64::consts::TAU, &mut rng);
        let l = small_loop(&pts, 6.0).expect("a ring");
        assert!((l.radius - 6.0).abs() < 0.4, "{}", l.radius);
        for p in &l.polygon {
            let r = p.distance(DVec2::new(3.0, -2.0));
            assert!((r - 6.0).abs() < 1.0, "{r}");
        }
        assert!(crate::geometry::hull::signed_area(&l.polygon) > 0.0);
    }

    #[test]
    fn a_filled_blob_an_arc_and_too_few_points_are_not() {
        let mut rng = Rng::new(11);
        let blob: Vec<DVec2> = (0..200)
            .map(|_| DVec2::new(rng.uniform(), rng.uniform()))
            .collect();
        assert!(small_loop(&blob, 3.0).is_none());
        let arc = ring(60, 5.0, 0.1, 0.6 * std::f64::consts::TAU, &mut rng);
        assert!(small_loop(&arc, 3.0).is_none());
        let few = ring(9, 5.0, 0.0, std::f64::consts::TAU, &mut rng);
        assert!(small_loop(&few, 3.0).is_none());
        let noisy = ring(80, 1.0, 0.4, std::f64::consts::TAU, &mut rng);
        assert!(small_loop(&noisy, 3.0).is_none());
    }

    #[test]
    fn a_tilted_bores_ellipse_is_a_loop() {
        let mut rng = Rng::new(5);
        let pts: Vec<DVec2> = (0..60)
            .map(|_| {
                let a = rng.uniform() * std::f64::consts::TAU;
                let e = 0.3 * rng.normal();
                DVec2::new((12.0 + e) * a.cos(), (5.0 + e) * a.sin())
            })
            .collect();
        let l = small_loop(&pts, 6.0).expect("an ellipse");
        for p in &l.polygon {
            let q = DVec2::new(p.x / 12.0, p.y / 5.0).length();
            assert!((q - 1.0).abs() < 0.12, "{q}");
        }
    }

    #[test]
    fn scaling_scales_the_loop() {
        let mut rng = Rng::new(3);
        let pts = ring(50, 4.0, 0.2, std::f64::consts::TAU, &mut rng);
        let a = small_loop(&pts, 6.0).expect("a ring");
        for k in [1e-3, 1e3] {
            let s: Vec<DVec2> = pts.iter().map(|&p| p * k).collect();
            let b = small_loop(&s, 6.0 * k).expect("a ring");
            assert_eq!(a.polygon.len(), b.polygon.len());
            for (p, q) in a.polygon.iter().zip(&b.polygon) {
                assert!((*p * k - *q).length() <= 1e-9 * k.max(1.0));
            }
        }
    }

    #[test]
    fn a_dash_of_a_thin_wall_is_not_a_ring() {
        // two parallel stretches 26 apart and 28 long, open at both ends
        // (a profile line across a wall two spacings thick): every test but
        // the sampling condition passes; its end chords are as long as it
        // is wide, r = 1
        let mut rng = Rng::new(13);
        let pts: Vec<DVec2> = (0..16)
            .map(|i| {
                let y = if i % 2 == 0 { -13.0 } else { 13.0 };
                DVec2::new(-14.0 + 28.0 * rng.uniform(), y + 0.5 * rng.normal())
            })
            .collect();
        assert!(small_loop(&pts, 30.0).is_none());
        // closed by points across its ends, the same is a (square) loop
        let mut closed = pts.clone();
        for i in 0..8 {
            let y = -13.0 + 26.0 * (i as f64 + 0.5) / 8.0;
            closed.push(DVec2::new(if i % 2 == 0 { -14.0 } else { 14.0 }, y));
        }
        assert!(small_loop(&closed, 30.0).is_some());
    }
}
