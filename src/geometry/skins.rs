//! The two skins of a thin wall: a band of wall points whose cross-profile
//! shows two density ridges is two boundaries, not one.
//!
//! A slab through a tube, a pipe or a sheet-metal tray holds the points of
//! both skins of each wall. When the wall is thinner than ε (six times the
//! sixth-neighbour spacing: 18 along-curve spacings in a slab one sample
//! thick), the ε-graph joins the skins into one ring band, and the band's
//! single centred curve fills the bore. Curve-reconstruction theory says
//! what the data can separate: the NN-crust recovers a curve from samples
//! no farther apart than about a third of the local feature size, and a
//! wall of thickness `t` has a local feature size of `t / 2`; with noise σ
//! the two skins are distinct only while `t` clearly exceeds the spread of
//! each. Both conditions are tested on the slice's own points, per sample
//! of the band's curve:
//!
//! * a window of the raw points, [`ALONG`] ε along the curve on either side
//!   and [`ACROSS`] ε across it (the graph joins thinning centroids up to
//!   ε apart, each within half a cell diagonal of its points: two joined
//!   skins are at most about 1.5 ε apart), gives the normal offsets of
//!   the points;
//! * the offsets split in two at their widest gap are two ridges when each
//!   side holds at least [`MIN_SIDE`] of the window (and [`MIN_POINTS`]
//!   points: enough samples per skin, the sampling condition) and the gap
//!   is at least [`GAP_RATIO`] times the sum of the two sides' standard
//!   deviations (the noise condition: a single noisy skin, or an inclined
//!   wall's uniform band, never shows such a gap) — or a smaller gap with
//!   the sides' means far apart for their spread ([`ASHMAN_D`]);
//! * the offsets are taken from the curve, not from its tangent line: over
//!   the window's half-length `a` a curve of curvature κ departs from its
//!   tangent by κ a² / 2, as much as the wall's thickness on a small
//!   tube, so each offset is corrected by the curvature of the samples
//!   (the circle through the samples half a window before and after);
//! * with heights, the offsets are first taken at the mid-plane: a wall
//!   inclined to the slicing plane spreads each skin across the band by
//!   its slope times the height, and both skins of one wall share that
//!   slope, so the window's least-squares slope of offset on height (not
//!   biased by the two skins, whose heights are alike) is removed;
//! * with heights, each ridge must reach both sides of the mid-plane: two
//!   skins of one wall both cross it, while a wall with a step inside the
//!   slab puts one ridge above and one below.
//!
//! * a ridge the curve itself runs along elsewhere is not a second skin:
//!   a thin strip whose two skins are already one ring (the section of a
//!   rib, of a lying tube's wall) passes both of them, and a ridge within
//!   half the ridges' separation (and half the sample step) of a sample
//!   farther along the curve than the window is that ring's other side.
//!
//! A closed band splits into two closed loops; an open band (the section
//! of a rib or of a wall seen end on) into one closed loop around the
//! material, its right skin out and its left skin back.
//!
//! A band is split when at least [`MIN_FRACTION`] of its samples show two
//! ridges; the offsets of both ridges are then filled in along the curve
//! where one sample did not show them, and smoothed by a running median.
//! A band where some samples show two ridges but fewer than that fraction
//! is reported by [`Split::Unresolved`]: walls closer than the data can
//! separate.

use glam::DVec2;

use super::grid::SortedGrid;
use super::refine::{tangent, Sorted};

/// Half-length of the window along the curve, × ε.
pub const ALONG: f64 = 0.5;
/// Samples on either side of a sample for its curvature (at the sample
/// step of a quarter ε: half a window).
pub const CURVATURE_SPAN: usize = 2;
/// Half-width of the window across the curve, × ε.
pub const ACROSS: f64 = 1.5;
/// Minimum share of the window's points on each side of the gap.
pub const MIN_SIDE: f64 = 0.15;
/// Minimum number of points on each side of the gap.
pub const MIN_POINTS: usize = 4;
/// Minimum gap between the two ridges, × the sum of their standard
/// deviations.
pub const GAP_RATIO: f64 = 1.5;
/// Two closer ridges are accepted on the separation of their means instead:
/// a gap of at least `MIN_GAP_RATIO` times the sum of the sides' standard
/// deviations and Ashman's D (mean separation over pooled deviation) of at
/// least [`ASHMAN_D`]. Two Gaussian skins of spread σ a distance `t` apart
/// have D ≈ t / σ; one Gaussian skin cut anywhere gives D ≤ about 3.2, a
/// uniform band (an inclined wall) cut in its middle 2√3 ≈ 3.46, so 4.5
/// separates walls down to about 4.5 σ where the gap test alone needs 7 σ.
pub const MIN_GAP_RATIO: f64 = 0.5;
/// See [`MIN_GAP_RATIO`].
pub const ASHMAN_D: f64 = 4.5;
/// Minimum share of a band's samples showing two ridges for the band to
/// be split.
pub const MIN_FRACTION: f64 = 0.5;
/// Share of a band's samples showing two ridges above which a band left
/// whole is reported as unresolved.
pub const UNRESOLVED_FRACTION: f64 = 0.2;
/// A first look at every `COARSE`-th window decides a band is one skin
/// when fewer than half [`UNRESOLVED_FRACTION`] of those windows (at least
/// 8) show two ridges; every other window is looked at only after that.
/// Measured: looking at only every third window throughout (three
/// quarter-ε steps, still less than a window's length) costs IoU 0.01–0.09
/// on thin tubes, the ridges between being interpolated, so the full pass
/// looks at every window.
pub const COARSE: usize = 4;
/// Half-width (samples) of the running median over the ridge offsets.
pub const MEDIAN: usize = 4;

/// What [`split`] found for one band.
#[derive(Debug, Clone, PartialEq)]
pub enum Split {
    /// One skin (or too little evidence of two to say otherwise).
    One,
    /// Two skins: the one on the right of the curve's direction and the one
    /// on its left, both in the curve's order.
    Two {
        /// The skin on the right of the curve.
        right: Vec<DVec2>,
        /// The skin on the left of the curve.
        left: Vec<DVec2>,
    },
    /// Two ridges in this share of the samples: more than chance, fewer
    /// than [`MIN_FRACTION`].
    Unresolved(f64),
}

/// The two ridges of one window's offsets (`offs`, with heights `hs` when
/// known): `(right, left)` ridge offsets (medians), if there are two.
fn ridges(
    offs: &mut [(f64, f64)],
    has_heights: bool,
    scratch: &mut (Vec<f64>, Vec<f64>),
) -> Option<(f64, f64)> {
    let n = offs.len();
    let min_side = MIN_POINTS.max((MIN_SIDE * n as f64).ceil() as usize);
    if n < 2 * min_side {
        return None;
    }
    offs.sort_by(|a, b| a.0.total_cmp(&b.0));
    // prefix sums of the offsets and their squares: each side's spread
    let (s, s2) = scratch;
    s.clear();
    s.resize(n + 1, 0.0);
    s2.clear();
    s2.resize(n + 1, 0.0);
    for (i, &(o, _)) in offs.iter().enumerate() {
        s[i + 1] = s[i] + o;
        s2[i + 1] = s2[i] + o * o;
    }
    let sd = |a: usize, b: usize| {
        let m = (b - a) as f64;
        let mean = (s[b] - s[a]) / m;
        ((s2[b] - s2[a]) / m - mean * mean).max(0.0).sqrt()
    };
    let mut best: Option<(f64, usize)> = None;
    for j in min_side..=n - min_side {
        let gap = offs[j].0 - offs[j - 1].0;
        let spread = sd(0, j) + sd(j, n);
        let score = gap / spread.max(1e-300);
        if best.is_none_or(|b| score > b.0) {
            best = Some((score, j));
        }
    }
    let (score, j) = best?;
    // Ashman's D of the two sides: the separation of their means in units
    // of their pooled spread
    let mean = |a: usize, b: usize| (s[b] - s[a]) / (b - a) as f64;
    let (sa, sb) = (sd(0, j), sd(j, n));
    let d = (mean(j, n) - mean(0, j)) / ((0.5 * (sa * sa + sb * sb)).sqrt()).max(1e-300);
    if score < GAP_RATIO && (score < MIN_GAP_RATIO || d < ASHMAN_D) {
        return None;
    }
    if has_heights {
        let crosses =
            |side: &[(f64, f64)]| side.iter().any(|p| p.1 > 0.0) && side.iter().any(|p| p.1 < 0.0);
        if !crosses(&offs[..j]) || !crosses(&offs[j..]) {
            return None;
        }
    }
    Some((offs[j / 2].0, offs[(j + n) / 2].0))
}

/// Looks for two skins along the curve `samples` (resampled at a fraction
/// of ε and centred; closed or open) in the slice's raw points `raw` of
/// the band's ε-graph component `comp` (a skin of another component is a
/// separate loop already).
pub fn split(samples: &[DVec2], raw: &Sorted, comp: Option<u32>, eps: f64, closed: bool) -> Split {
    let n = samples.len();
    if n < 8 || eps.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Split::One;
    }
    let along = ALONG * eps;
    let across = ACROSS * eps;
    let mut found: Vec<Option<(f64, f64)>> = vec![None; n];
    let mut normals = vec![DVec2::ZERO; n];
    let mut offs: Vec<(f64, f64)> = Vec::new();
    let curve = SortedGrid::new(samples, eps);
    // samples this far apart along the curve (index steps) are not the
    // same stretch of it: twice the window's half-length at the resampling
    // step (a quarter ε), and a margin
    let near = (4.0 * 2.0 * ALONG).ceil() as usize + 2;
    let index_gap = |i: usize, j: usize| {
        let d = i.abs_diff(j);
        if closed {
            d.min(n - d)
        } else {
            d
        }
    };
    for (i, nrm) in normals.iter_mut().enumerate() {
        *nrm = tangent(samples, i, 2, closed).perp();
    }
    let mut scratch = (Vec::new(), Vec::new());
    let mut window = |i: usize, found: &mut Vec<Option<(f64, f64)>>| {
        let nrm = normals[i];
        let t = -nrm.perp();
        let b = samples[i];
        let kappa = curvature(samples, i, closed);
        offs.clear();
        raw.for_each_near_in(b, across, comp, |p, h| {
            let d = p - b;
            let (a, o) = (d.dot(t), d.dot(nrm));
            if a.abs() <= along && o.abs() <= across {
                offs.push((o - 0.5 * kappa * a * a, h.unwrap_or(0.0)));
            }
        });
        if raw.has_heights() {
            at_mid_plane(&mut offs);
        }
        found[i] = ridges(&mut offs, raw.has_heights(), &mut scratch).filter(|&(r, l)| {
            // half the separation, plus half the resampling step (a ridge
            // between two samples)
            let tol = 0.5 * (l - r).abs() + 0.125 * eps;
            let traversed = |o: f64| {
                let mut hit = false;
                curve.for_each_within(b + nrm * o, tol, |j, _| {
                    hit |= index_gap(i, j) > near;
                });
                hit
            };
            !traversed(r) && !traversed(l)
        });
    };
    // a first look at every `COARSE`-th window: most bands are one skin,
    // and show it there
    let looked = n.div_ceil(COARSE);
    for i in (0..n).step_by(COARSE) {
        window(i, &mut found);
    }
    let seen = found.iter().filter(|f| f.is_some()).count();
    if looked >= 8 && (seen as f64) < 0.5 * UNRESOLVED_FRACTION * looked as f64 {
        return Split::One;
    }
    for i in (0..n).filter(|i| i % COARSE != 0) {
        window(i, &mut found);
    }
    let hits = found.iter().filter(|f| f.is_some()).count();
    let share = hits as f64 / n as f64;
    if share < MIN_FRACTION {
        return if share >= UNRESOLVED_FRACTION {
            Split::Unresolved(share)
        } else {
            Split::One
        };
    }
    let fill = |pick: fn((f64, f64)) -> f64| -> Vec<f64> {
        let known: Vec<usize> = (0..n).filter(|&i| found[i].is_some()).collect();
        let value = |i: usize| found[i].map_or(0.0, pick);
        let mut v = vec![0.0; n];
        for (k, &a) in known.iter().enumerate() {
            if k + 1 == known.len() && !closed {
                v[a..].fill(value(a));
                continue;
            }
            let b = known[(k + 1) % known.len()];
            let span = (b + n - a) % n;
            let span = if span == 0 { n } else { span };
            for s in 0..span {
                let w = s as f64 / span as f64;
                v[(a + s) % n] = value(a) * (1.0 - w) + value(b) * w;
            }
        }
        if !closed {
            let first = known[0];
            let head = value(first);
            v[..first].fill(head);
        }
        running_median(&v, MEDIAN, closed)
    };
    let right = fill(|r| r.0);
    let left = fill(|r| r.1);
    Split::Two {
        right: (0..n).map(|i| samples[i] + normals[i] * right[i]).collect(),
        left: (0..n).map(|i| samples[i] + normals[i] * left[i]).collect(),
    }
}

/// Signed curvature (positive turning left) of `samples` at `i`: the
/// circle through the samples [`CURVATURE_SPAN`] before and after it.
fn curvature(samples: &[DVec2], i: usize, closed: bool) -> f64 {
    let n = samples.len();
    let k = CURVATURE_SPAN;
    let (a, c) = if closed {
        ((i + n - k) % n, (i + k) % n)
    } else {
        (i.saturating_sub(k), (i + k).min(n - 1))
    };
    if a == i || c == i {
        return 0.0;
    }
    let (a, b, c) = (samples[a], samples[i], samples[c]);
    let den = (b - a).length() * (c - b).length() * (c - a).length();
    if den <= 0.0 {
        return 0.0;
    }
    2.0 * (b - a).perp_dot(c - b) / den
}

/// Removes from the window's offsets `(offset, height)` their
/// least-squares slope on height: each offset becomes the offset at the
/// mid-plane of a wall with the window's common slope.
fn at_mid_plane(offs: &mut [(f64, f64)]) {
    let n = offs.len() as f64;
    if offs.len() < 3 {
        return;
    }
    let (mo, mh) = offs
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut cov, mut var) = (0.0, 0.0);
    for &(o, h) in offs.iter() {
        cov += (o - mo) * (h - mh);
        var += (h - mh) * (h - mh);
    }
    if var <= 0.0 {
        return;
    }
    let g = cov / var;
    for p in offs.iter_mut() {
        p.0 -= g * p.1;
    }
}

/// Running median of a sequence (cyclic when `closed`) over `± m` items.
fn running_median(v: &[f64], m: usize, closed: bool) -> Vec<f64> {
    let n = v.len();
    let mut w = Vec::with_capacity(2 * m + 1);
    (0..n)
        .map(|i| {
            w.clear();
            for j in 0..=2 * m {
                let k = i + n + j;
                if closed {
                    w.push(v[(k - m) % n]);
                } else if (m..m + n).contains(&(k - n)) {
                    w.push(v[k - n - m]);
                }
            }
            w.sort_by(f64::total_cmp);
            w[w.len() / 2]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::grid::Grid;

    /// [`split`] of `samples` over the points `pts` (no heights, ε 2).
    fn split_over(pts: &[DVec2], samples: &[DVec2], closed: bool) -> Split {
        let grid = Grid::new(pts, 1.0);
        split(samples, &Sorted::new(&grid, pts, None), None, 2.0, closed)
    }

    /// Mean distance of `pts` from the origin.
    fn mean_radius(pts: &[DVec2]) -> f64 {
        pts.iter().map(|p| p.length()).sum::<f64>() / pts.len() as f64
    }

    fn ring(r: f64, n: usize, phase: f64) -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let a = (i as f64 + phase) / n as f64 * std::f64::consts::TAU;
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    /// A tube's two skins, 0.5 apart, joined into one band at ε 2: split.
    #[test]
    fn two_skins_of_a_thin_wall_are_two_ridges() {
        let mut pts = ring(10.0, 600, 0.0);
        pts.extend(ring(9.5, 570, 0.3));
        match split_over(&pts, &ring(9.75, 250, 0.0), true) {
            Split::Two { right, left } => {
                let (r, l) = (mean_radius(&right), mean_radius(&left));
                // counter-clockwise: the right is outside
                assert!((r - 10.0).abs() < 0.02, "outer skin at {r}");
                assert!((l - 9.5).abs() < 0.02, "inner skin at {l}");
            }
            other => panic!("expected two skins, got {other:?}"),
        }
    }

    /// A small tube (radius ε) whose wall is thinner than the curve's
    /// departure from its tangent over the window: still two skins.
    #[test]
    fn curvature_does_not_hide_the_second_skin() {
        let mut pts = ring(2.0, 300, 0.0);
        pts.extend(ring(1.75, 260, 0.5));
        match split_over(&pts, &ring(2.0, 60, 0.0), true) {
            Split::Two { left, .. } => {
                let l = mean_radius(&left);
                assert!((l - 1.75).abs() < 0.03, "inner skin at {l}");
            }
            other => panic!("expected two skins, got {other:?}"),
        }
    }

    /// A thin strip whose outline is already one ring (the curve runs
    /// along both long sides) is not split again.
    #[test]
    fn a_ring_around_a_thin_strip_is_not_split() {
        let mut pts = Vec::new();
        for i in 0..=400 {
            let x = i as f64 * 0.05;
            pts.push(DVec2::new(x, 0.0));
            pts.push(DVec2::new(x, 0.6));
        }
        for j in 1..12 {
            pts.push(DVec2::new(0.0, j as f64 * 0.05));
            pts.push(DVec2::new(20.0, j as f64 * 0.05));
        }
        // the ring, counter-clockwise, a quarter ε between samples
        let mut samples = Vec::new();
        for i in 0..=40 {
            samples.push(DVec2::new(i as f64 * 0.5, 0.0));
        }
        samples.push(DVec2::new(20.0, 0.3));
        for i in (0..=40).rev() {
            samples.push(DVec2::new(i as f64 * 0.5, 0.6));
        }
        samples.push(DVec2::new(0.0, 0.3));
        assert_eq!(split_over(&pts, &samples, true), Split::One);
    }

    /// The section of a thin rib traced as an open band: two skins.
    #[test]
    fn an_open_band_of_two_skins_splits() {
        let mut pts = Vec::new();
        for i in 0..=400 {
            let x = i as f64 * 0.05;
            pts.push(DVec2::new(x, 0.0));
            pts.push(DVec2::new(x + 0.02, 0.6));
        }
        let samples: Vec<DVec2> = (0..=40).map(|i| DVec2::new(i as f64 * 0.5, 0.3)).collect();
        match split_over(&pts, &samples, false) {
            Split::Two { right, left } => {
                assert!(right.iter().all(|p| p.y.abs() < 0.02), "{right:?}");
                assert!(left.iter().all(|p| (p.y - 0.6).abs() < 0.02), "{left:?}");
            }
            other => panic!("expected two skins, got {other:?}"),
        }
    }

    proptest::proptest! {
        /// Any points and any curve (duplicates, collinear, far apart, open
        /// or closed): no panic, and two skins are finite and follow the
        /// curve sample by sample.
        #[test]
        fn any_input_gives_a_finite_answer(
            pts in proptest::collection::vec((-1e3f64..1e3, -1e3f64..1e3, -5f64..5.0), 0..300),
            curve in proptest::collection::vec((-1e3f64..1e3, -1e3f64..1e3), 0..80),
            eps in 1e-6f64..1e3,
            closed in proptest::bool::ANY,
            heights in proptest::bool::ANY,
        ) {
            let xy: Vec<DVec2> = pts.iter().map(|p| DVec2::new(p.0, p.1)).collect();
            let hs: Vec<f64> = pts.iter().map(|p| p.2).collect();
            let samples: Vec<DVec2> = curve.iter().map(|p| DVec2::new(p.0, p.1)).collect();
            if xy.is_empty() {
                return Ok(());
            }
            let grid = Grid::new(&xy, eps);
            let raw = Sorted::new(&grid, &xy, heights.then_some(&hs[..]));
            if let Split::Two { right, left } = split(&samples, &raw, None, eps, closed) {
                proptest::prop_assert_eq!(right.len(), samples.len());
                proptest::prop_assert_eq!(left.len(), samples.len());
                proptest::prop_assert!(right.iter().chain(&left).all(|p| p.is_finite()));
            }
        }
    }

    /// Noisy skins 5.5 σ apart, sampled sparsely (about 20 points per skin
    /// and window: a gap too small for the gap test alone, means far apart
    /// for their spread): two; a uniform band as wide (an inclined wall's
    /// shadow, no heights): one.
    #[test]
    fn close_noisy_skins_are_two_and_a_uniform_band_is_one() {
        let mut rng = crate::geometry::tests::Rng::new(5);
        let sigma = 0.04;
        let mut pts = Vec::new();
        for r in [10.0, 10.0 - 5.5 * sigma] {
            for p in ring(r, 600, rng.uniform()) {
                pts.push(p * (1.0 + sigma / r * rng.normal()));
            }
        }
        let samples = ring(10.0, 250, 0.0);
        assert!(matches!(
            split_over(&pts, &samples, true),
            Split::Two { .. }
        ));
        let band: Vec<DVec2> = ring(10.0, 1200, 0.0)
            .into_iter()
            .map(|p| p * (1.0 - 7.0 * sigma / 10.0 * rng.uniform()))
            .collect();
        assert_eq!(split_over(&band, &samples, true), Split::One);
    }

    /// One noisy skin (σ a fifth of ε) stays one.
    #[test]
    fn one_noisy_skin_is_one_ridge() {
        // the same SplitMix64 sequence the tests' generator gives
        let mut rng = crate::geometry::tests::Rng::new(0x9e3779b97f4a7c15);
        let pts: Vec<DVec2> = ring(10.0, 1200, 0.0)
            .into_iter()
            .map(|p| p * (1.0 + 0.04 * rng.normal()))
            .collect();
        assert_eq!(split_over(&pts, &ring(10.0, 250, 0.0), true), Split::One);
    }
}
