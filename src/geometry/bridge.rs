//! Filling an occlusion gap between two measured ends of a wall.
//!
//! A wall broken by an occluder leaves two ends, `a` (where the measured
//! wall runs into the gap) and `b` (where it comes out). What lies between
//! was not measured; the loop record flags the span in `gaps` whatever is
//! put there. The fill is the simplest shape that continues *both* sides,
//! tried in this order:
//!
//! 1. **Arc**: a circle fitted (algebraic least squares) to the walls next
//!    to both ends — each side up to `max(chord, 8ε)` long — fits every one
//!    of those points within `max(ε/2, R/50)`, its tangents at `a` and `b`
//!    agree with the walls' directions within 20°, and the arc sweeps at
//!    most 180° and no more than the measured walls it was fitted to
//!    subtend. A bore or a shaft with an arc missing comes back round.
//! 2. **Corner**: both walls are straight near their ends (within
//!    `max(ε/10, L/200)` over the longest run `L` of at most `max(chord, 4ε)`
//!    and at least `max(3ε, chord/4)` that is straight — a curved wall is
//!    straight over a short enough run), they turn by 15°–165°,
//!    and their lines meet ahead of `a` and behind `b` no farther than 3.5
//!    chords in all (an acute tip of 36° has legs 3.2 chords long), and no wall is extended by more than twice its
//!    measured straight run: the corner point is inserted. Two straight
//!    walls turning back (165°–180°, the hidden end of a box) get two
//!    corners: the shorter wall is extended square to the other's end. A box with one corner
//!    hidden keeps its corner.
//! 3. **Curve**: a cubic Hermite leaving `a` and arriving at `b` along the
//!    walls' directions (line fits over the last 2ε), when both walls turn
//!    the same way by at most 90° each against the chord and by 10° or
//!    more in all; its tangent
//!    length `chord / cos²(φ/4)` (`φ` the total turn) follows a circle
//!    closely, so a smooth wall that is not a circle still comes back
//!    near its true course.
//! 4. **Straight span** otherwise (a straight wall's gap, an S bend).
//!
//! Pure geometry: no I/O, no state.

use glam::DVec2;
use serde::{Deserialize, Serialize};

/// How a gap was filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GapFill {
    /// A straight span from end to end.
    #[default]
    Straight,
    /// A circular arc continuing both walls.
    Arc,
    /// The two walls' lines extended to their intersection.
    Corner,
    /// A smooth cubic leaving and arriving along the walls' directions.
    Curve,
}

/// The points to insert between the two ends, their corner flags, and
/// whether the two ends themselves are corners.
#[derive(Debug, Clone, PartialEq)]
pub struct Bridge {
    /// The kind of fill.
    pub fill: GapFill,
    /// Points strictly between `a` and `b`, in order.
    pub points: Vec<DVec2>,
    /// Corner (C0) flag per inserted point.
    pub corners: Vec<bool>,
    /// Whether `a` and `b` become corners (true for straight and corner fills).
    pub ends_are_corners: bool,
}

impl Bridge {
    /// A corner fill: one corner point, the ends corners too (straight sides).
    fn corner(x: DVec2) -> Self {
        Bridge {
            fill: GapFill::Corner,
            points: vec![x],
            corners: vec![true],
            ends_are_corners: true,
        }
    }

    /// A smooth fill: no corners, the ends not corners either.
    fn smooth(fill: GapFill, points: Vec<DVec2>) -> Self {
        Bridge {
            fill,
            corners: vec![false; points.len()],
            points,
            ends_are_corners: false,
        }
    }
}

/// Largest arc a fill may sweep.
const MAX_SWEEP: f64 = std::f64::consts::PI;
/// Angle between a fitted tangent and the measured wall direction.
const TANGENT_TOL_DEG: f64 = 20.0;
/// A curve fill needs the walls to turn by at least this much in all.
const MIN_CURVE_TURN_DEG: f64 = 10.0;
/// Arc fills are sampled at this angular step.
const ARC_STEP: f64 = std::f64::consts::PI / 24.0;

/// Fills the gap between the end of `before` (its last point is `a`) and
/// the start of `after` (its first point is `b`). `before` runs towards the
/// gap, `after` away from it; they may be the same piece (a wall closing on
/// itself), in which case `shared` is true and each side uses at most half
/// of it. `eps` is the slice's neighbourhood radius.
pub fn fill_gap(before: &[DVec2], after: &[DVec2], shared: bool, eps: f64) -> Bridge {
    let straight = Bridge {
        fill: GapFill::Straight,
        points: Vec::new(),
        corners: Vec::new(),
        ends_are_corners: true,
    };
    let (Some(&a), Some(&b)) = (before.last(), after.first()) else {
        return straight;
    };
    let chord = a.distance(b);
    if eps.is_nan() || eps <= 0.0 || !chord.is_finite() || chord <= 2.0 * eps {
        return straight;
    }
    let avail = |p: &[DVec2]| {
        let len = length(p);
        if shared {
            0.5 * len
        } else {
            len
        }
    };
    let (avail_a, avail_b) = (avail(before), avail(after));
    // arc
    let l_arc = chord.max(8.0 * eps);
    let side_a = tail(before, l_arc.min(avail_a), eps);
    let side_b = head(after, l_arc.min(avail_b), eps);
    if let Some(br) = arc_fill(&side_a, &side_b, a, b, eps) {
        return br;
    }
    // corner: the longest straight run next to each end, down to 3ε (a
    // wall may turn another corner soon after the end)
    let straight_run = |take: &dyn Fn(f64) -> Vec<DVec2>, avail: f64| {
        let mut len = chord.max(4.0 * eps).min(avail);
        // a curved wall is straight over a short enough run: demand a run
        // of a quarter of the gap at least, straight within a tight tolerance
        while len >= (3.0 * eps).max(0.25 * chord) {
            let side = take(len);
            if let Some((_, _, worst)) = line_fit(&side) {
                if worst <= line_tol(&side, eps) {
                    return Some(side);
                }
            }
            len *= 0.7;
        }
        None
    };
    let side_a = straight_run(&|l| tail(before, l, eps), avail_a);
    let side_b = straight_run(&|l| head(after, l, eps), avail_b);
    if let (Some(side_a), Some(side_b)) = (side_a, side_b) {
        if let Some(br) = corner_fill(&side_a, &side_b, a, b, chord, eps) {
            return br;
        }
    }
    // smooth curve
    let side_a = tail(before, (2.0 * eps).min(avail_a), eps);
    let side_b = head(after, (2.0 * eps).min(avail_b), eps);
    if let Some(br) = hermite_fill(&side_a, &side_b, a, b) {
        return br;
    }
    straight
}

/// Length of the polyline `p`.
pub(crate) fn length(p: &[DVec2]) -> f64 {
    p.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// The last `len` of polyline `p`, resampled at spacing ≤ `eps`, ending at
/// `p`'s last point (returned in `p`'s order).
fn tail(p: &[DVec2], len: f64, eps: f64) -> Vec<DVec2> {
    let mut rev: Vec<DVec2> = p.iter().rev().copied().collect();
    rev = head(&rev, len, eps);
    rev.reverse();
    rev
}

/// The first `len` of polyline `p`, resampled at spacing ≤ `eps`.
fn head(p: &[DVec2], len: f64, eps: f64) -> Vec<DVec2> {
    let mut out = Vec::new();
    let Some(&first) = p.first() else {
        return out;
    };
    out.push(first);
    let mut run = 0.0;
    for w in p.windows(2) {
        let seg = w[0].distance(w[1]);
        if seg <= 0.0 {
            continue;
        }
        let take = seg.min(len - run);
        let n = (take / eps).ceil().max(1.0) as usize;
        for k in 1..=n {
            out.push(w[0] + (w[1] - w[0]) * (take * k as f64 / n as f64 / seg));
        }
        run += take;
        if run >= len {
            break;
        }
    }
    out
}

/// Direction of travel at the end of `side_a` (into the gap) and at the
/// start of `side_b` (out of it), from points about `2ε` back.
fn end_directions(side_a: &[DVec2], side_b: &[DVec2], eps: f64) -> Option<(DVec2, DVec2)> {
    let a = *side_a.last()?;
    let b = *side_b.first()?;
    let back = side_a
        .iter()
        .rev()
        .find(|p| p.distance(a) >= 2.0 * eps)
        .copied()?;
    let fwd = side_b
        .iter()
        .find(|p| p.distance(b) >= 2.0 * eps)
        .copied()?;
    Some(((a - back).try_normalize()?, (fwd - b).try_normalize()?))
}

/// Algebraic (Kåsa) circle fit: centre and radius.
pub fn fit_circle(pts: &[DVec2]) -> Option<(DVec2, f64)> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let m = pts.iter().copied().sum::<DVec2>() / n as f64;
    // minimise Σ (x² + y² + D x + E y + F)² over centred coordinates
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz, mut sz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in pts {
        let d = *p - m;
        let z = d.length_squared();
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
        sxz += d.x * z;
        syz += d.y * z;
        sz += z;
    }
    // with centred data Σx = Σy = 0, so F = -Σz/n and the 2x2 system gives D, E
    let det = sxx * syy - sxy * sxy;
    if det.is_nan() || det.abs() <= 1e-12 * (sxx + syy).powi(2) {
        return None;
    }
    let d = -(sxz * syy - syz * sxy) / det;
    let e = -(syz * sxx - sxz * sxy) / det;
    let f = -sz / n as f64;
    let c = DVec2::new(-d / 2.0, -e / 2.0);
    let r2 = c.length_squared() - f;
    if r2.is_nan() || r2 <= 0.0 {
        return None;
    }
    let r = r2.sqrt();
    (c.is_finite() && r.is_finite()).then_some((c + m, r))
}

fn arc_fill(side_a: &[DVec2], side_b: &[DVec2], a: DVec2, b: DVec2, eps: f64) -> Option<Bridge> {
    let (da, db) = end_directions(side_a, side_b, eps)?;
    let mut pts: Vec<DVec2> = side_a.to_vec();
    pts.extend_from_slice(side_b);
    let (c, r) = fit_circle(&pts)?;
    let chord = a.distance(b);
    if r > 50.0 * chord {
        return None;
    }
    let tol = (0.5 * eps).max(r / 50.0);
    if pts.iter().any(|p| (p.distance(c) - r).abs() > tol) {
        return None;
    }
    // orientation: counter-clockwise about c when the travel at a is +perp
    let ccw = da.dot((a - c).perp()) > 0.0;
    let tangent = |p: DVec2| {
        let t = (p - c).perp().normalize_or_zero();
        if ccw {
            t
        } else {
            -t
        }
    };
    let cos_tol = TANGENT_TOL_DEG.to_radians().cos();
    if tangent(a).dot(da) < cos_tol || tangent(b).dot(db) < cos_tol {
        return None;
    }
    let ang = |p: DVec2| (p - c).y.atan2((p - c).x);
    let tau = std::f64::consts::TAU;
    let mut sweep = (ang(b) - ang(a)).rem_euclid(tau);
    if !ccw {
        sweep = (tau - sweep).rem_euclid(tau);
    }
    // never more than half a circle, nor more than was measured next to it
    let measured = angle_covered(side_a, c) + angle_covered(side_b, c);
    if !(sweep > 0.0 && sweep <= MAX_SWEEP.min(measured)) {
        return None;
    }
    let n = (sweep / ARC_STEP).ceil().max(2.0) as usize;
    let a0 = ang(a);
    let sign = if ccw { 1.0 } else { -1.0 };
    // the inserted points run on the circle; the ends stay where measured
    let points: Vec<DVec2> = (1..n)
        .map(|k| {
            let t = a0 + sign * sweep * k as f64 / n as f64;
            c + DVec2::new(t.cos(), t.sin()) * r
        })
        .collect();
    Some(Bridge::smooth(GapFill::Arc, points))
}

/// Angle a polyline subtends about `c` (sum of its segments' turns).
fn angle_covered(p: &[DVec2], c: DVec2) -> f64 {
    p.windows(2)
        .map(|w| {
            let (u, v) = (w[0] - c, w[1] - c);
            u.perp_dot(v).atan2(u.dot(v)).abs()
        })
        .sum()
}

/// Least-squares line (centroid, unit direction) and the largest distance of
/// a point from it.
fn line_fit(pts: &[DVec2]) -> Option<(DVec2, DVec2, f64)> {
    let (c, dir) = super::refine::fit_line(pts)?;
    let worst = pts
        .iter()
        .map(|p| (*p - c).perp_dot(dir).abs())
        .fold(0.0, f64::max);
    Some((c, dir, worst))
}

/// Two straight walls running back the way they came (the end of a box or
/// a slot hidden): the one that stops short is extended square to the
/// other's end, giving two corners — at most twice its measured run.
#[allow(clippy::too_many_arguments)]
fn box_end(
    side_a: &[DVec2],
    side_b: &[DVec2],
    a: DVec2,
    b: DVec2,
    la: DVec2,
    lb: DVec2,
    eps: f64,
) -> Option<Bridge> {
    let s = (b - a).dot(la);
    let x = if s > eps {
        (s <= 2.0 * length(side_a)).then(|| a + la * s)?
    } else if s < -eps {
        let t = (b - a).dot(lb);
        (t > 0.0 && t <= 2.0 * length(side_b)).then(|| b - lb * t)?
    } else {
        return None;
    };
    Some(Bridge::corner(x))
}

/// A cubic Hermite curve leaving `a` along the wall's direction and
/// arriving at `b` along the other's, when the two walls turn the same way
/// by at most 90° each relative to the chord (no S bends). The tangent
/// length `chord / cos²(φ/4)`, `φ` the total turn, reproduces a circular
/// arc closely.
fn hermite_fill(side_a: &[DVec2], side_b: &[DVec2], a: DVec2, b: DVec2) -> Option<Bridge> {
    let eps_dir = 0.5 * length(side_a).min(length(side_b));
    if eps_dir.is_nan() || eps_dir <= 0.0 {
        return None;
    }
    let (da0, db0) = end_directions(side_a, side_b, eps_dir / 2.0)?;
    // directions from a line fit over each side (steadier than two points)
    let (_, mut da, _) = line_fit(side_a)?;
    let (_, mut db, _) = line_fit(side_b)?;
    if da.dot(da0) < 0.0 {
        da = -da;
    }
    if db.dot(db0) < 0.0 {
        db = -db;
    }
    let u = (b - a).try_normalize()?;
    let ta = da.perp_dot(u).atan2(da.dot(u));
    let tb = u.perp_dot(db).atan2(u.dot(db));
    let right = std::f64::consts::FRAC_PI_2;
    if ta * tb <= 0.0 || ta.abs() > right || tb.abs() > right {
        return None;
    }
    let phi = (ta + tb).abs();
    // a wall that hardly turns is straight across
    if phi < MIN_CURVE_TURN_DEG.to_radians() {
        return None;
    }
    let chord = a.distance(b);
    let m = chord / (phi / 4.0).cos().powi(2);
    let n = ((phi / ARC_STEP).ceil() as usize).clamp(2, 48);
    let points: Vec<DVec2> = (1..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let (t2, t3) = (t * t, t * t * t);
            let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
            let h10 = t3 - 2.0 * t2 + t;
            let h01 = -2.0 * t3 + 3.0 * t2;
            let h11 = t3 - t2;
            a * h00 + da * (m * h10) + b * h01 + db * (m * h11)
        })
        .collect();
    Some(Bridge::smooth(GapFill::Curve, points))
}

/// How far a straight wall's points may lie from its fitted line.
fn line_tol(side: &[DVec2], eps: f64) -> f64 {
    (0.1 * eps).max(length(side) / 200.0)
}

fn corner_fill(
    side_a: &[DVec2],
    side_b: &[DVec2],
    a: DVec2,
    b: DVec2,
    chord: f64,
    eps: f64,
) -> Option<Bridge> {
    let (da, db) = end_directions(side_a, side_b, eps)?;
    let (ca, mut la, wa) = line_fit(side_a)?;
    let (cb, mut lb, wb) = line_fit(side_b)?;
    if wa > line_tol(side_a, eps) || wb > line_tol(side_b, eps) {
        return None;
    }
    if la.dot(da) < 0.0 {
        la = -la;
    }
    if lb.dot(db) < 0.0 {
        lb = -lb;
    }
    let turn = la.perp_dot(lb).atan2(la.dot(lb)).abs().to_degrees();
    if turn > 165.0 {
        return box_end(side_a, side_b, a, b, la, lb, eps);
    }
    if turn < 15.0 {
        return None;
    }
    let den = la.perp_dot(lb);
    let s = (cb - ca).perp_dot(lb) / den;
    let x = ca + la * s;
    if !x.is_finite() {
        return None;
    }
    let ahead = (x - a).dot(la) >= -eps && (b - x).dot(lb) >= -eps;
    if !ahead || x.distance(a) + x.distance(b) > 3.5 * chord + 2.0 * eps {
        return None;
    }
    // a straight wall is extended by at most twice its measured straight run
    if x.distance(a) > 2.0 * length(side_a) || x.distance(b) > 2.0 * length(side_b) {
        return None;
    }
    Some(Bridge::corner(x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn arc(c: DVec2, r: f64, a0: f64, a1: f64, n: usize) -> Vec<DVec2> {
        (0..=n)
            .map(|k| {
                let t = a0 + (a1 - a0) * k as f64 / n as f64;
                c + DVec2::new(t.cos(), t.sin()) * r
            })
            .collect()
    }

    #[test]
    fn circle_fit_recovers_a_circle() {
        let p = arc(DVec2::new(3.0, -2.0), 6.0, 0.3, 2.0, 30);
        let (c, r) = fit_circle(&p).unwrap();
        assert!(c.distance(DVec2::new(3.0, -2.0)) < 1e-9, "{c}");
        assert!((r - 6.0).abs() < 1e-9);
        assert!(fit_circle(&p[..2]).is_none());
        let line: Vec<DVec2> = (0..10).map(|i| DVec2::new(i as f64, 0.0)).collect();
        assert!(fit_circle(&line).is_none());
    }

    #[test]
    fn a_bore_missing_half_its_arc_comes_back_round() {
        // clockwise hole of r = 6, measured from 100° to 350° going clockwise
        // is the same as ccw from -10° to 250°: the piece runs ccw here
        let c = DVec2::new(-30.0, -22.0);
        let piece = arc(c, 6.0, (-10f64).to_radians(), 250f64.to_radians(), 60);
        let n = piece.len();
        let br = fill_gap(&piece, &piece, true, 0.4);
        assert_eq!(br.fill, GapFill::Arc, "{br:?}");
        assert!(!br.ends_are_corners);
        for p in &br.points {
            assert!((p.distance(c) - 6.0).abs() < 0.02);
        }
        // the fill runs from 250° on to 350°: through 300°
        let mid = c + DVec2::new(300f64.to_radians().cos(), 300f64.to_radians().sin()) * 6.0;
        assert!(br.points.iter().any(|p| p.distance(mid) < 0.6), "{br:?}");
        assert!(br.points[0].distance(piece[n - 1]) < 1.0);
    }

    #[test]
    fn a_hidden_box_corner_is_recovered() {
        // a 20 x 10 box's wall running ccw, the corner (20, 10) hidden
        let before: Vec<DVec2> = (0..=16).map(|i| DVec2::new(i as f64, 0.0)).collect();
        let mut before = before;
        before.extend((1..=10).map(|i| DVec2::new(16.0 + 0.4 * i as f64, 0.0)));
        before.extend((1..=6).map(|i| DVec2::new(20.0, i as f64)));
        // before ends at (20, 6); after starts at (16, 10) running to (0, 10):
        // both straight runs are longer than half the gap
        let after: Vec<DVec2> = (0..=16)
            .map(|i| DVec2::new(16.0 - i as f64, 10.0))
            .collect();
        let br = fill_gap(&before, &after, false, 0.3);
        assert_eq!(br.fill, GapFill::Corner, "{br:?}");
        assert!(br.points[0].distance(DVec2::new(20.0, 10.0)) < 1e-6);
    }

    #[test]
    fn a_smooth_non_circular_wall_gets_a_curve() {
        // an ellipse 22 x 10 missing its top (60°..120° of the parameter)
        let e = |t: f64| DVec2::new(10.0 * t.cos(), 22.0 * t.sin());
        let piece: Vec<DVec2> = (0..=100)
            .map(|k| e((120.0 + 300.0 * k as f64 / 100.0f64).to_radians()))
            .collect();
        let br = fill_gap(&piece, &piece, true, 0.3);
        assert_eq!(br.fill, GapFill::Curve, "{br:?}");
        // closer to the true top (0, 22) than the chord (y = 19.05)
        let top = br.points.iter().map(|p| p.y).fold(f64::MIN, f64::max);
        assert!((top - 22.0).abs() < 1.5, "{top}");
    }

    #[test]
    fn a_hidden_star_tip_is_recovered() {
        // the tip (0, 30) of a 36° spike, both flanks hidden over their last
        // 8 units (tip legs 3.2 chords long)
        let half = 18f64.to_radians();
        let tip = DVec2::new(0.0, 30.0);
        let left = DVec2::new(-half.sin(), -half.cos());
        let right = DVec2::new(half.sin(), -half.cos());
        // running ccw: up the right flank, down the left one
        let before: Vec<DVec2> = (0..=20).map(|i| tip + right * (28.0 - i as f64)).collect();
        let after: Vec<DVec2> = (0..=20).map(|i| tip + left * (8.0 + i as f64)).collect();
        let br = fill_gap(&before, &after, false, 0.5);
        assert_eq!(br.fill, GapFill::Corner, "{br:?}");
        assert!(br.points[0].distance(tip) < 1e-6, "{br:?}");
    }

    #[test]
    fn a_hidden_box_end_gets_two_corners() {
        // a 60 x 15 box running ccw: bottom wall stops at (20, 0), the right
        // wall is hidden, the top wall resumes at (30, 15)
        let before: Vec<DVec2> = (0..=50)
            .map(|i| DVec2::new(-30.0 + i as f64, 0.0))
            .collect();
        let after: Vec<DVec2> = (0..=60)
            .map(|i| DVec2::new(30.0 - i as f64, 15.0))
            .collect();
        let br = fill_gap(&before, &after, false, 0.5);
        assert_eq!(br.fill, GapFill::Corner, "{br:?}");
        assert!(
            br.points[0].distance(DVec2::new(30.0, 0.0)) < 1e-6,
            "{br:?}"
        );
        assert!(br.ends_are_corners);
    }

    #[test]
    fn a_straight_wall_gets_a_straight_span() {
        let before: Vec<DVec2> = (0..=10).map(|i| DVec2::new(i as f64, 0.0)).collect();
        let after: Vec<DVec2> = (15..=25).map(|i| DVec2::new(i as f64, 0.0)).collect();
        let br = fill_gap(&before, &after, false, 0.3);
        assert_eq!(br.fill, GapFill::Straight);
        assert!(br.points.is_empty() && br.ends_are_corners);
    }

    #[test]
    fn degenerate_input_gives_a_straight_span() {
        let br = fill_gap(&[], &[], false, 0.3);
        assert_eq!(br.fill, GapFill::Straight);
        let p = [DVec2::ZERO, DVec2::X];
        assert_eq!(fill_gap(&p, &p, true, 0.0).fill, GapFill::Straight);
        let q = [DVec2::new(f64::NAN, 0.0)];
        assert_eq!(fill_gap(&q, &p, false, 0.3).fill, GapFill::Straight);
        // an arc that would sweep more than was measured: not invented
        let piece = arc(DVec2::ZERO, 6.0, 0.0, 60f64.to_radians(), 20);
        let br = fill_gap(&piece, &piece, true, 0.2);
        assert_ne!(br.fill, GapFill::Arc, "{br:?}");
        let _ = PI;
    }
}
