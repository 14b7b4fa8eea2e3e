//! Loops of a slice: nesting by containment, orientation, open/closed, gap
//! spans, and the spline through each loop's feature points.
//!
//! * **Holes**: a loop's depth is the number of other closed loops that
//!   contain it (tested at a point of the loop); odd depth is a hole, at any
//!   nesting depth (an island in a hole is an outer loop again).
//! * **Orientation**: outer loops counter-clockwise, holes clockwise.
//! * **Chaining** ([`chain_open`]): open pieces of one wall broken by
//!   occlusion or sparse scan lines are joined end to end by bridges (each
//!   flagged in `gaps`), the bridge that best continues both walls first,
//!   a bridge never longer than `max_gap` nor than three times the shorter
//!   piece it joins.
//! * **Closure**: an open piece (a wall with an occlusion gap) is closed
//!   over the gap between its ends when the closed shape is plausible — its
//!   roundness `4πA/P²` with a straight span is at least
//!   `closure_roundness` (a half circle closed by its diameter has 0.75, an
//!   L closed by its diagonal 0.54, a straight wall ~0) and the span is no
//!   longer than the piece itself — or, whatever the shape, when the span
//!   is at most [`SMALL_GAP_SHARE`] of the closed loop's perimeter: a wall
//!   that comes back to within a few per cent of its own length of where it
//!   started is a loop with a sampling or occlusion gap (a pocketed block's
//!   C-shaped section has roundness 0.2 but a gap of 0.4 % of its length),
//!   while a straight or L-shaped fragment's ends are a large share of it
//!   apart. The span is flagged in `gaps`; otherwise the loop is
//!   `closed: false`.
//! * **Fill**: every bridged gap is filled by [`bridge::fill_gap`] — an arc
//!   when a circle continues both sides, the corner where two straight
//!   walls meet, else a straight span — and its record says which
//!   (`fill`) and how many feature points were put in it (`inserted`).

use glam::DVec2;

#[cfg(test)]
use super::bridge::GapFill;
use super::bridge::{fill_gap, length, Bridge};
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

/// Closes an open piece over the gap from its last point to its first when
/// plausible (module doc), filling the gap by [`fill_gap`].
pub fn close_open(mut l: RawLoop, closure_roundness: f64, eps: f64) -> RawLoop {
    let n = l.points.len();
    if l.closed || n < 3 {
        return l;
    }
    let span = l.points[n - 1].distance(l.points[0]);
    if closes_plausibly(&l.points, span, closure_roundness) {
        let br = fill_gap(&l.points, &l.points, true, eps);
        l.closed = true;
        append_bridge(&mut l, br, span);
    }
    l
}

/// The closure test of [`close_open`]: the open polyline `points`, closed
/// by a span of length `span`, is plausible as a loop when the span is no
/// longer than the polyline and either a small share of the loop
/// ([`SMALL_GAP_SHARE`]) or the closed shape's roundness is at least
/// `closure_roundness`.
fn closes_plausibly(points: &[DVec2], span: f64, closure_roundness: f64) -> bool {
    let len = length(points);
    span <= len
        && (span <= SMALL_GAP_SHARE * (len + span) || roundness(points) >= closure_roundness)
}

/// A piece whose ends are at most this share of the closed loop's
/// perimeter apart closes whatever its roundness (module doc).
pub const SMALL_GAP_SHARE: f64 = 0.05;

/// Appends `br`'s points after `l`'s last point and records the gap from
/// that point on; marks the ends as corners where the fill says so. The
/// point after the bridge is the next one appended (or, closing, the first).
fn append_bridge(l: &mut RawLoop, br: Bridge, span: f64) {
    let from = l.points.len() - 1;
    if br.ends_are_corners {
        l.corners[from] = true;
    }
    l.gaps.push(GapSpan {
        after_feature: from,
        length: span,
        fill: br.fill,
        inserted: br.points.len(),
    });
    l.points.extend(br.points);
    l.corners.extend(br.corners);
}

/// Drops the open pieces shorter than `min_len` (remnants of a cap face, a
/// few stray scan-line hits: no wall), except a fragment at least `eps`
/// long with an end within three times its length (and `max_gap`) of an
/// end of a piece at least `min_len` long — the last stretch of a wall up
/// to a tip, cut off by a sparse patch, which [`chain_open`] can bridge
/// back. A rescued fragment keeps no support (`support = 0`), so that
/// [`chain_open`] drops a chain made of rescued fragments alone.
pub fn drop_fragments(pieces: Vec<RawLoop>, min_len: f64, max_gap: f64, eps: f64) -> Vec<RawLoop> {
    let ends = |p: &RawLoop| match (p.points.first(), p.points.last()) {
        (Some(&a), Some(&b)) => vec![a, b],
        _ => Vec::new(),
    };
    let long_ends: Vec<DVec2> = pieces
        .iter()
        .filter(|p| length(&p.points) >= min_len)
        .flat_map(ends)
        .collect();
    pieces
        .into_iter()
        .filter_map(|p| {
            let len = length(&p.points);
            if len >= min_len {
                return Some(p);
            }
            let reach = (3.0 * len).min(max_gap);
            let continues = len >= eps
                && ends(&p)
                    .iter()
                    .any(|e| long_ends.iter().any(|q| q.distance(*e) <= reach));
            continues.then_some(RawLoop { support: 0, ..p })
        })
        .collect()
}

/// Joins open pieces (walls broken by occlusion gaps or sparse scan lines)
/// into loops: of the pairs of free piece ends not farther apart than
/// `max_gap` nor than three times the shorter of the two pieces, the cheapest is
/// bridged first — cost = distance × (1 + 2 × how far the bridge turns
/// off each wall, summed over both ends as `1 − cos`), so a wall is continued rather than joined to its
/// neighbour across the material — each end at most once (a piece's own two ends
/// may close it, when the closed piece passes [`close_open`]'s test), until no pair is left. A chain that comes back to its
/// start is a closed loop with every bridge flagged in `gaps`; a chain that
/// does not is closed by [`close_open`] when plausible, else stays open. A
/// chain with no support (rescued fragments alone, see [`drop_fragments`])
/// is dropped.
pub fn chain_open(
    pieces: Vec<RawLoop>,
    max_gap: f64,
    closure_roundness: f64,
    eps: f64,
) -> Vec<RawLoop> {
    let m = pieces.len();
    if m == 0 {
        return pieces;
    }
    // end 2i = start of piece i, end 2i+1 = its last point
    let end_pt = |e: usize| {
        let p = &pieces[e / 2].points;
        if e % 2 == 0 {
            p[0]
        } else {
            p[p.len() - 1]
        }
    };
    let lens: Vec<f64> = pieces.iter().map(|p| length(&p.points)).collect();
    // outward direction at each end, from a point about 2ε inside the piece
    let out_dir = |e: usize| {
        let p = &pieces[e / 2].points;
        let tip = end_pt(e);
        let inner = if e % 2 == 0 {
            p.iter().find(|q| q.distance(tip) >= 2.0 * eps)
        } else {
            p.iter().rev().find(|q| q.distance(tip) >= 2.0 * eps)
        };
        inner
            .and_then(|q| (tip - *q).try_normalize())
            .unwrap_or(DVec2::ZERO)
    };
    let dirs: Vec<DVec2> = (0..2 * m).map(out_dir).collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for a in 0..2 * m {
        for b in a + 1..2 * m {
            let d = end_pt(a).distance(end_pt(b));
            // a bridge is never longer than three times the shorter piece
            // it joins: stray fragments cannot string themselves across a
            // slice
            // a piece's own two ends close it only where `close_open`
            // would: a short, nearly straight fragment is not a sliver loop
            let implausible_self =
                a / 2 == b / 2 && !closes_plausibly(&pieces[a / 2].points, d, closure_roundness);
            if !implausible_self && d <= max_gap && d <= 3.0 * lens[a / 2].min(lens[b / 2]) {
                // a bridge that carries both walls on costs its length; one
                // that turns off them (across a wall to its neighbour)
                // costs up to 9 times as much
                let u = (end_pt(b) - end_pt(a))
                    .try_normalize()
                    .unwrap_or(DVec2::ZERO);
                let turn = (1.0 - dirs[a].dot(u)) + (1.0 - dirs[b].dot(-u));
                pairs.push((d * (1.0 + 2.0 * turn), a, b));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut link = vec![usize::MAX; 2 * m];
    for (_, a, b) in pairs {
        if link[a] == usize::MAX && link[b] == usize::MAX {
            link[a] = b;
            link[b] = a;
        }
    }
    let mut used = vec![false; m];
    let mut out = Vec::new();
    // walk chains: start at pieces with a free end first, then cycles
    let mut order: Vec<usize> = (0..m)
        .filter(|&i| link[2 * i] == usize::MAX || link[2 * i + 1] == usize::MAX)
        .collect();
    order.extend(0..m);
    for start in order {
        if used[start] {
            continue;
        }
        // enter at the free end if any, so the chain runs to the other end
        let mut entry = if link[2 * start] == usize::MAX || link[2 * start + 1] != usize::MAX {
            2 * start
        } else {
            2 * start + 1
        };
        let mut acc = RawLoop {
            points: Vec::new(),
            corners: Vec::new(),
            closed: false,
            gaps: Vec::new(),
            support: 0,
        };
        let first = entry;
        let mut closed = false;
        loop {
            let i = entry / 2;
            used[i] = true;
            let p = &pieces[i];
            let (mut pts, mut cs) = (p.points.clone(), p.corners.clone());
            if entry % 2 == 1 {
                pts.reverse();
                cs.reverse();
            }
            if let Some(&last) = acc.points.last() {
                let br = fill_gap(&acc.points, &pts, false, eps);
                if br.ends_are_corners {
                    cs[0] = true;
                }
                append_bridge(&mut acc, br, last.distance(pts[0]));
            }
            acc.support += p.support;
            acc.points.extend(pts);
            acc.corners.extend(cs);
            let next = link[entry ^ 1];
            if next == first {
                let span = acc.points[acc.points.len() - 1].distance(acc.points[0]);
                let br = fill_gap(&acc.points, &acc.points, true, eps);
                if br.ends_are_corners {
                    acc.corners[0] = true;
                }
                append_bridge(&mut acc, br, span);
                closed = true;
                break;
            }
            if next == usize::MAX || used[next / 2] {
                break;
            }
            entry = next;
        }
        acc.closed = closed;
        // a chain of rescued fragments alone (no support, see
        // `drop_fragments`) continues no wall
        if acc.points.len() >= 3 && acc.support > 0 {
            out.push(if closed {
                acc
            } else {
                close_open(acc, closure_roundness, eps)
            });
        }
    }
    out
}

fn reverse(l: &mut RawLoop) {
    let n = l.points.len();
    l.points.reverse();
    l.corners.reverse();
    // a gap from feature a over k inserted points to a + k + 1 runs, reversed,
    // from n - 1 - (a + k + 1) to n - 1 - a
    for g in &mut l.gaps {
        g.after_feature = (2 * n - 2 - g.after_feature - g.inserted) % n;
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

    /// An open piece along the circle of radius `r` from `a0` to `a1`
    /// degrees, `n` segments.
    fn arc_piece(r: f64, a0: f64, a1: f64, n: usize) -> RawLoop {
        let pts: Vec<DVec2> = (0..=n)
            .map(|k| {
                let t = (a0 + (a1 - a0) * k as f64 / n as f64).to_radians();
                DVec2::new(t.cos(), t.sin()) * r
            })
            .collect();
        RawLoop {
            corners: vec![false; pts.len()],
            points: pts,
            closed: false,
            gaps: vec![],
            support: n + 1,
        }
    }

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
        let c = close_open(l, 0.2, 0.3);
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
        assert!(!close_open(l, 0.2, 0.3).closed);
    }

    #[test]
    fn broken_rectangle_is_chained_back_together() {
        // a 20 x 10 rectangle wall in 4 pieces, gaps of 2 at each corner,
        // pieces in random directions
        let piece = |a: DVec2, b: DVec2| {
            let pts: Vec<DVec2> = (0..=10).map(|i| a + (b - a) * (i as f64 / 10.0)).collect();
            RawLoop {
                corners: vec![false; pts.len()],
                points: pts,
                closed: false,
                gaps: vec![],
                support: 11,
            }
        };
        let pieces = vec![
            piece(DVec2::new(1.0, 0.0), DVec2::new(19.0, 0.0)),
            piece(DVec2::new(9.0, 10.0), DVec2::new(9.0, 10.0).with_x(1.0)).clone(),
            piece(DVec2::new(20.0, 9.0), DVec2::new(20.0, 1.0)),
            piece(DVec2::new(0.0, 1.0), DVec2::new(0.0, 9.0)),
            piece(DVec2::new(19.0, 10.0), DVec2::new(11.0, 10.0)),
        ];
        let out = chain_open(pieces, 5.0, 0.2, 0.3);
        assert_eq!(out.len(), 1, "{out:?}");
        let l = &out[0];
        assert!(l.closed);
        assert_eq!(l.gaps.len(), 5);
        assert_eq!(l.support, 55);
        let a = signed_area(&l.points).abs();
        assert!((a - 200.0).abs() < 10.0, "{a}");
        for g in &l.gaps {
            assert!(g.length < 2.5, "{g:?}");
        }
    }

    #[test]
    fn reversing_keeps_gap_segments() {
        let mut l = square(DVec2::ZERO, 1.0, false);
        l.gaps.push(GapSpan {
            after_feature: 1,
            length: 2.0,
            fill: GapFill::Straight,
            inserted: 0,
        });
        let (a, b) = (l.points[1], l.points[2]);
        reverse(&mut l);
        let g = l.gaps[0].after_feature;
        let (c, d) = (l.points[g], l.points[(g + 1) % 4]);
        assert!((c == b && d == a) || (c == a && d == b));
        // a gap over inserted points: 6 points, the gap from 1 over 2, 3 to 4
        // and a closing gap from 5 over nothing to 0
        let pts: Vec<DVec2> = (0..6)
            .map(|i| DVec2::new(i as f64, (i * i) as f64))
            .collect();
        let mut l = RawLoop {
            corners: vec![false; 6],
            points: pts.clone(),
            closed: true,
            gaps: vec![
                GapSpan {
                    after_feature: 1,
                    length: 1.0,
                    fill: GapFill::Arc,
                    inserted: 2,
                },
                GapSpan {
                    after_feature: 5,
                    length: 1.0,
                    fill: GapFill::Straight,
                    inserted: 0,
                },
            ],
            support: 6,
        };
        reverse(&mut l);
        let ends = |g: &GapSpan| {
            let e = (g.after_feature + g.inserted + 1) % 6;
            (l.points[g.after_feature], l.points[e])
        };
        assert_eq!(ends(&l.gaps[0]), (pts[4], pts[1]));
        assert_eq!(ends(&l.gaps[1]), (pts[0], pts[5]));
    }

    #[test]
    fn a_bore_broken_in_two_is_chained_round() {
        // a circle r = 6 in two arcs with gaps of 60° and 40°
        let pieces = vec![
            arc_piece(6.0, 0.0, 150.0, 30),
            arc_piece(6.0, 210.0, 320.0, 30),
        ];
        let out = chain_open(pieces, 8.0, 0.2, 0.3);
        assert_eq!(out.len(), 1);
        let l = &out[0];
        assert!(l.closed);
        assert_eq!(l.gaps.len(), 2);
        for g in &l.gaps {
            assert_eq!(g.fill, GapFill::Arc, "{g:?}");
            assert!(g.inserted >= 1);
        }
        for p in &l.points {
            assert!((p.length() - 6.0).abs() < 0.02, "{p}");
        }
        let a = signed_area(&l.points).abs();
        assert!((a - std::f64::consts::PI * 36.0).abs() < 1.5, "{a}");
    }

    #[test]
    fn a_tube_broken_by_one_occluder_stays_two_rings() {
        // walls r = 40 and r = 30 both missing 100°..140°: the ends of the
        // two walls are closer to each other (10) than along the outer
        // wall (27)
        let arc = |r: f64| arc_piece(r, 140.0, 460.0, 120);
        let out = chain_open(vec![arc(40.0), arc(30.0)], 40.0, 0.2, 0.5);
        assert_eq!(out.len(), 2, "{out:?}");
        for l in &out {
            assert!(l.closed);
            assert_eq!(l.gaps.len(), 1);
            let r = l.points[0].length();
            for p in &l.points {
                assert!((p.length() - r).abs() < 0.05, "{p} {r}");
            }
        }
    }

    #[test]
    fn a_wall_fragment_inside_a_wide_gap_is_chained_in() {
        // a ring r = 13: 0°..144° measured, a 30° fragment at 237°..267°,
        // the rest hidden; each sub-gap (93°, chord 18.9) is 2.8 times the
        // fragment's length
        let pieces = vec![
            arc_piece(13.0, 0.0, 144.0, 48),
            arc_piece(13.0, 237.0, 267.0, 10),
        ];
        let out = chain_open(pieces, 25.0, 0.2, 1.0);
        assert_eq!(out.len(), 1, "{out:?}");
        assert!(out[0].closed);
        assert_eq!(out[0].gaps.len(), 2);
    }

    #[test]
    fn a_short_straightish_fragment_never_closes_on_itself() {
        // scanner torus slice: a ring r = 13 seen from −120° to 74°, and a
        // 19° fragment at 148°..167°, each sub-gap over three times its
        // length, so it is not chained in; closing it on itself would make
        // a sliver loop of its own
        let pieces = vec![
            arc_piece(13.0, -120.0, 74.0, 60),
            arc_piece(13.0, 148.0, 167.0, 8),
        ];
        let out = chain_open(pieces, 25.7, 0.2, 1.3);
        let closed: Vec<&RawLoop> = out.iter().filter(|l| l.closed).collect();
        assert_eq!(closed.len(), 1, "{out:?}");
        assert!(closed[0].points.len() > 60);
        assert!(out.iter().any(|l| !l.closed && l.points.len() <= 9));
    }

    #[test]
    fn a_fragment_continuing_a_wall_is_kept_a_stray_one_dropped() {
        // a wall along y = 0 from x = 0 to 40, a 4-long fragment beyond a
        // 6-wide gap (x = 46..50), and a stray 4-long fragment far away
        let line = |x0: f64, x1: f64, y: f64, n: usize| RawLoop {
            points: (0..=n)
                .map(|k| DVec2::new(x0 + (x1 - x0) * k as f64 / n as f64, y))
                .collect(),
            corners: vec![false; n + 1],
            closed: false,
            gaps: vec![],
            support: 50,
        };
        let pieces = vec![
            line(0.0, 40.0, 0.0, 40),
            line(46.0, 50.0, 0.0, 4),
            line(0.0, 4.0, 30.0, 4),
        ];
        let kept = drop_fragments(pieces, 10.0, 50.0, 1.0);
        assert_eq!(kept.len(), 2, "{kept:?}");
        assert_eq!(kept[0].support, 50);
        assert_eq!(kept[1].support, 0);
        assert!(kept[1].points[0].x >= 46.0);
        // the rescued fragment joins the wall: one piece, support of the wall
        let chained = chain_open(kept, 50.0, 0.2, 1.0);
        assert_eq!(chained.len(), 1, "{chained:?}");
        assert_eq!(chained[0].support, 50);
        assert_eq!(chained[0].gaps.len(), 1);
    }
}
