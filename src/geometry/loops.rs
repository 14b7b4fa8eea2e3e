//! Loops of a slice: nesting by containment, orientation, open/closed, gap
//! spans, and the spline through each loop's feature points.
//!
//! * **Holes**: a loop's depth is the number of other closed loops that
//!   contain it (tested at a point of the loop); odd depth is a hole, at any
//!   nesting depth (an island in a hole is an outer loop again).
//! * **Orientation**: outer loops counter-clockwise, holes clockwise.
//! * **Closure**: an open piece (a wall with an occlusion gap) is closed by
//!   a straight span between its ends when the closed shape is plausible —
//!   its roundness `4πA/P²` is at least `closure_roundness` (a half circle
//!   closed by its diameter has 0.75, an L closed by its diagonal 0.54, a
//!   straight wall ~0) and the span is no longer than the piece itself.
//!   The span is flagged in `gaps`; otherwise the loop is `closed: false`.

use glam::DVec2;

use super::hull::{contains, signed_area};
use super::spline::{interpolate_closed, BSpline2, Parametrization};
use super::{GapSpan, Loop2};

/// A loop before nesting: feature points, their C0 flags and gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct RawLoop {
    /// Ordered feature points.
    pub points: Vec<DVec2>,
    /// C0 (corner) flag per feature point.
    pub corners: Vec<bool>,
    /// Closed (possibly through flagged gaps) or open.
    pub closed: bool,
    /// Bridged gaps.
    pub gaps: Vec<GapSpan>,
    /// Input points of the component.
    pub support: usize,
}

/// Roundness `4πA/P²` of a closed polygon (1 for a circle).
pub fn roundness(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    let per: f64 = (0..n).map(|i| poly[i].distance(poly[(i + 1) % n])).sum();
    if per <= 0.0 {
        return 0.0;
    }
    4.0 * std::f64::consts::PI * signed_area(poly).abs() / (per * per)
}

/// Closes an open piece by a straight span from its last point to its first
/// when plausible (module doc); marks the span's ends as corners.
pub fn close_open(mut l: RawLoop, closure_roundness: f64) -> RawLoop {
    let n = l.points.len();
    if l.closed || n < 3 {
        return l;
    }
    let span = l.points[n - 1].distance(l.points[0]);
    let arc: f64 = l.points.windows(2).map(|w| w[0].distance(w[1])).sum();
    if span <= arc && roundness(&l.points) >= closure_roundness {
        l.closed = true;
        l.corners[0] = true;
        l.corners[n - 1] = true;
        l.gaps.push(GapSpan {
            after_feature: n - 1,
            length: span,
        });
    }
    l
}

fn reverse(l: &mut RawLoop) {
    let n = l.points.len();
    l.points.reverse();
    l.corners.reverse();
    for g in &mut l.gaps {
        g.after_feature = (2 * n - 2 - g.after_feature) % n;
    }
}

/// Nests, orients and splines the loops; outer loops come before holes.
pub fn assemble(raw: Vec<RawLoop>) -> Vec<Loop2> {
    let polys: Vec<&[DVec2]> = raw.iter().map(|l| l.points.as_slice()).collect();
    let depth: Vec<usize> = (0..raw.len())
        .map(|i| {
            let probe = raw[i].points[0];
            (0..raw.len())
                .filter(|&j| j != i && raw[j].closed && contains(polys[j], probe))
                .count()
        })
        .collect();
    let mut out: Vec<(usize, Loop2)> = Vec::with_capacity(raw.len());
    for (mut l, d) in raw.into_iter().zip(depth) {
        let hole = l.closed && d % 2 == 1;
        if l.closed {
            let ccw = signed_area(&l.points) > 0.0;
            if ccw == hole {
                reverse(&mut l);
            }
        }
        let spline = fit_spline(&l.points, &l.corners, l.closed);
        out.push((
            d,
            Loop2 {
                closed: l.closed,
                hole,
                feature_points: l.points,
                spline,
                gaps: l.gaps,
                points: l.support,
            },
        ));
    }
    out.sort_by_key(|(d, _)| *d);
    out.into_iter().map(|(_, l)| l).collect()
}

/// The curve through a loop's feature points: for a closed loop the closed
/// cubic B-spline of [`interpolate_closed`] (centripetal parameters, C0 at
/// the corners, exact straight segments between consecutive corners); an
/// open loop, or a closed one the interpolation rejects, gets the exact
/// degree-1 B-spline of its feature polyline.
pub fn fit_spline(points: &[DVec2], corners: &[bool], closed: bool) -> BSpline2 {
    if closed {
        if let Ok(s) = interpolate_closed(points, corners, Parametrization::Centripetal) {
            return s;
        }
    }
    polyline_spline(points, closed)
}

/// The feature polyline as a degree-1 B-spline with chord-length knots
/// (`len(knots) == len(control_points) + 2`).
pub fn polyline_spline(points: &[DVec2], closed: bool) -> BSpline2 {
    let mut ctrl = points.to_vec();
    if closed && !points.is_empty() {
        ctrl.push(points[0]);
    }
    let mut knots = Vec::with_capacity(ctrl.len() + 2);
    let mut t = 0.0;
    knots.push(0.0);
    knots.push(0.0);
    for w in ctrl.windows(2) {
        t += w[0].distance(w[1]).max(1e-12);
        knots.push(t);
    }
    if let Some(&last) = knots.last() {
        knots.push(last);
    }
    if ctrl.len() < 2 {
        knots.truncate(ctrl.len() + 2);
    }
    BSpline2 {
        degree: 1,
        knots,
        control_points: ctrl,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: DVec2, h: f64, ccw: bool) -> RawLoop {
        let mut p = vec![
            c + DVec2::new(-h, -h),
            c + DVec2::new(h, -h),
            c + DVec2::new(h, h),
            c + DVec2::new(-h, h),
        ];
        if !ccw {
            p.reverse();
        }
        RawLoop {
            points: p,
            corners: vec![true; 4],
            closed: true,
            gaps: vec![],
            support: 100,
        }
    }

    #[test]
    fn nesting_three_deep() {
        let raw = vec![
            square(DVec2::ZERO, 1.0, true),
            square(DVec2::ZERO, 10.0, false),
            square(DVec2::ZERO, 5.0, true),
            square(DVec2::new(30.0, 0.0), 2.0, false),
        ];
        let loops = assemble(raw);
        let holes: Vec<bool> = loops.iter().map(|l| l.hole).collect();
        // depths 0 (two outers), 1 (the 5-square), 2 (the 1-square island)
        assert_eq!(holes, vec![false, false, true, false]);
        for l in &loops {
            let a = signed_area(&l.feature_points);
            assert_eq!(a > 0.0, !l.hole, "orientation");
            let s = &l.spline;
            assert_eq!(s.knots.len(), s.control_points.len() + s.degree + 1);
            assert_eq!(s.control_points[0], *s.control_points.last().unwrap());
        }
    }

    #[test]
    fn open_piece_closure() {
        let half: Vec<DVec2> = (0..=20)
            .map(|i| {
                let a = i as f64 / 20.0 * std::f64::consts::PI;
                DVec2::new(a.cos(), a.sin()) * 10.0
            })
            .collect();
        let l = RawLoop {
            corners: vec![false; half.len()],
            points: half,
            closed: false,
            gaps: vec![],
            support: 10,
        };
        let c = close_open(l, 0.2);
        assert!(c.closed);
        assert_eq!(c.gaps.len(), 1);
        assert!((c.gaps[0].length - 20.0).abs() < 1e-9);
        let wall: Vec<DVec2> = (0..=20)
            .map(|i| DVec2::new(i as f64, 0.01 * (i % 2) as f64))
            .collect();
        let l = RawLoop {
            corners: vec![false; wall.len()],
            points: wall,
            closed: false,
            gaps: vec![],
            support: 10,
        };
        assert!(!close_open(l, 0.2).closed);
    }

    #[test]
    fn reversing_keeps_gap_segments() {
        let mut l = square(DVec2::ZERO, 1.0, false);
        l.gaps.push(GapSpan {
            after_feature: 1,
            length: 2.0,
        });
        let (a, b) = (l.points[1], l.points[2]);
        reverse(&mut l);
        let g = l.gaps[0].after_feature;
        let (c, d) = (l.points[g], l.points[(g + 1) % 4]);
        assert!((c == b && d == a) || (c == a && d == b));
    }
}
