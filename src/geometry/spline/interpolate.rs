//! Interpolation of a closed loop of points by a cubic B-spline: periodic C²
//! when smooth, a C⁰ chain of clamped pieces when some points are corners.
//! The construction is described in the parent module's documentation.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::banded::{CyclicTridiag, TridiagLu};
use super::BSpline2;

/// How the parameter advances from one point to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parametrization {
    /// Steps equal to the chord length `|q_{i+1} − q_i|`: fourth-order
    /// accurate on well-sampled smooth curves, but bulges where long chords
    /// meet short ones.
    ChordLength,
    /// Steps equal to the square root of the chord length (Lee 1989): the
    /// smallest worst case on abruptly uneven spacing. xsect's default (see
    /// the module documentation for the measurements).
    #[default]
    Centripetal,
}

impl Parametrization {
    fn step(self, chord: f64) -> f64 {
        match self {
            Parametrization::ChordLength => chord,
            Parametrization::Centripetal => chord.sqrt(),
        }
    }
}

/// Why a loop could not be interpolated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// Fewer than 3 distinct points after merging consecutive duplicates.
    #[error(
        "a closed spline needs at least 3 distinct points, got {distinct} distinct of {given} \
         given (consecutive duplicates are merged)"
    )]
    TooFewPoints {
        /// Points passed in.
        given: usize,
        /// Distinct points left after merging consecutive duplicates.
        distinct: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {index} is not finite: ({x}, {y})")]
    NonFinite {
        /// Index of the offending point in the input.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
    },
    /// `corners` is neither empty nor one flag per point.
    #[error("{corners} corner flags for {points} points (give one per point, or none)")]
    CornerCount {
        /// Points passed in.
        points: usize,
        /// Corner flags passed in.
        corners: usize,
    },
    /// The points enclose nothing (all on one line) or the system is singular.
    #[error("degenerate loop: {reason}")]
    Degenerate {
        /// What was wrong.
        reason: String,
    },
    /// A [`BSpline2`] does not have the standard form (see [`BSpline2::validate`]).
    #[error("malformed B-spline: {reason}")]
    Malformed {
        /// What was wrong.
        reason: String,
    },
}

/// A closed interpolating spline together with the parameter of every input point.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedInterpolation {
    /// The curve (cubic, standard form, closed).
    pub spline: BSpline2,
    /// `params[i]` is the parameter at which the curve passes through input
    /// point `i` (merged duplicates share one; the curve starts at parameter
    /// 0 at the first corner, or at the first point when there is no corner).
    pub params: Vec<f64>,
}

/// Interpolates a closed loop through `points` (not repeating the first at the end).
///
/// `corners[i]` marks points where the curve may have a tangent discontinuity
/// (C⁰); between two consecutive corners with no points between them the
/// curve is an exact straight segment. `corners` may be empty (no corners).
/// See the [module documentation](super) for the construction.
pub fn interpolate_closed(
    points: &[DVec2],
    corners: &[bool],
    param: Parametrization,
) -> Result<BSpline2, SplineError> {
    interpolate_closed_with_params(points, corners, param).map(|c| c.spline)
}

/// Relative tolerance under which two consecutive points are duplicates.
const DUPLICATE_REL: f64 = 1e-12;
/// Distance (relative to the loop's size) from the line through the first
/// point and the point farthest from it, under which a loop is collinear.
const COLLINEAR_REL: f64 = 1e-10;

/// Like [`interpolate_closed`], also returning the parameter of every input point.
pub fn interpolate_closed_with_params(
    points: &[DVec2],
    corners: &[bool],
    param: Parametrization,
) -> Result<ClosedInterpolation, SplineError> {
    let given = points.len();
    if !corners.is_empty() && corners.len() != given {
        return Err(SplineError::CornerCount {
            points: given,
            corners: corners.len(),
        });
    }
    if let Some(index) = points.iter().position(|p| !p.is_finite()) {
        let p = points[index];
        return Err(SplineError::NonFinite {
            index,
            x: p.x,
            y: p.y,
        });
    }
    if given < 3 {
        return Err(SplineError::TooFewPoints {
            given,
            distinct: distinct_count(points),
        });
    }
    let (lo, hi) = bounds(points);
    let size = (hi - lo).length();
    let center = (lo + hi) * 0.5;
    let magnitude = lo.abs().max(hi.abs()).max_element();
    let dup_tol = DUPLICATE_REL * size + 4.0 * f64::EPSILON * magnitude;

    // Merge consecutive duplicates (and the last point against the first).
    let mut kept: Vec<DVec2> = Vec::with_capacity(given);
    let mut is_corner: Vec<bool> = Vec::with_capacity(given);
    let mut origin_of: Vec<usize> = Vec::with_capacity(given); // input index -> kept index
    for (i, &p) in points.iter().enumerate() {
        let c = corners.get(i).copied().unwrap_or(false);
        match kept.last() {
            Some(&last) if last.distance(p) <= dup_tol => {
                if let Some(flag) = is_corner.last_mut() {
                    *flag |= c;
                }
            }
            _ => {
                kept.push(p);
                is_corner.push(c);
            }
        }
        origin_of.push(kept.len() - 1);
    }
    while kept.len() > 1 && kept[kept.len() - 1].distance(kept[0]) <= dup_tol {
        let removed = kept.len() - 1;
        kept.pop();
        let c = is_corner.pop().unwrap_or(false);
        is_corner[0] |= c;
        for o in origin_of.iter_mut().filter(|o| **o == removed) {
            *o = 0;
        }
    }
    let n = kept.len();
    if n < 3 {
        return Err(SplineError::TooFewPoints { given, distinct: n });
    }
    check_not_collinear(&kept, size)?;

    // Centre the coordinates for the solves (exact data points are copied).
    let local: Vec<DVec2> = kept.iter().map(|&p| p - center).collect();
    let (spline, kept_params) = match is_corner.iter().position(|&c| c) {
        None => periodic(&local, center, param)?,
        Some(first) => cornered(&kept, &local, &is_corner, first, center, param)?,
    };
    if spline.control_points.iter().any(|c| !c.is_finite()) {
        return Err(SplineError::Degenerate {
            reason: "the interpolation system gave non-finite control points \
                     (points too unevenly spaced)"
                .into(),
        });
    }
    let params = origin_of.iter().map(|&k| kept_params[k]).collect();
    Ok(ClosedInterpolation { spline, params })
}

fn bounds(points: &[DVec2]) -> (DVec2, DVec2) {
    points.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

fn distinct_count(points: &[DVec2]) -> usize {
    let mut d: Vec<DVec2> = Vec::new();
    for &p in points {
        if !d.contains(&p) {
            d.push(p);
        }
    }
    d.len()
}

/// Fails when every point lies within `COLLINEAR_REL × size` of one line.
fn check_not_collinear(pts: &[DVec2], size: f64) -> Result<(), SplineError> {
    let o = pts[0];
    let far = pts
        .iter()
        .copied()
        .max_by(|a, b| a.distance_squared(o).total_cmp(&b.distance_squared(o)))
        .unwrap_or(o);
    let dir = (far - o).normalize_or_zero();
    let off = pts
        .iter()
        .map(|&p| (p - o).perp_dot(dir).abs())
        .fold(0.0, f64::max);
    if dir == DVec2::ZERO || off <= COLLINEAR_REL * size {
        return Err(SplineError::Degenerate {
            reason: format!(
                "all {} points lie on one line (max distance {off:.3e} for size {size:.3e}): \
                 the loop encloses no area",
                pts.len()
            ),
        });
    }
    Ok(())
}

/// Cumulative parameters around the loop `pts` (closing chord included):
/// `u.len() == pts.len() + 1`, `u[0] == 0`.
fn loop_params(pts: &[DVec2], param: Parametrization) -> Vec<f64> {
    let n = pts.len();
    let mut u = Vec::with_capacity(n + 1);
    u.push(0.0);
    let mut acc = 0.0;
    for i in 0..n {
        acc += param.step(pts[i].distance(pts[(i + 1) % n]));
        u.push(acc);
    }
    u
}

/// The four cubic basis functions `N_{span-3..=span}` at `t` (NURBS Book A2.2).
fn cubic_basis(knots: &[f64], span: usize, t: f64) -> [f64; 4] {
    let mut n = [1.0, 0.0, 0.0, 0.0];
    let mut left = [0.0; 4];
    let mut right = [0.0; 4];
    for j in 1..=3 {
        left[j] = t - knots[span + 1 - j];
        right[j] = knots[span + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let den = right[r + 1] + left[j - r];
            let temp = if den != 0.0 { n[r] / den } else { 0.0 };
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    n
}

fn singular() -> SplineError {
    SplineError::Degenerate {
        reason: "the interpolation system is singular (points too unevenly spaced)".into(),
    }
}

/// The smooth case: periodic C² cubic through `local` (centred points).
fn periodic(
    local: &[DVec2],
    center: DVec2,
    param: Parametrization,
) -> Result<(BSpline2, Vec<f64>), SplineError> {
    let n = local.len();
    let u = loop_params(local, param);
    let period = u[n];
    let mut knots = Vec::with_capacity(n + 7);
    knots.extend((0..3).map(|j| u[n - 3 + j] - period));
    knots.extend_from_slice(&u);
    knots.extend((1..=3).map(|j| u[j] + period));
    let mut sub = Vec::with_capacity(n);
    let mut diag = Vec::with_capacity(n);
    let mut sup = Vec::with_capacity(n);
    for (i, &ui) in u[..n].iter().enumerate() {
        let b = cubic_basis(&knots, i + 3, ui);
        sub.push(b[0]);
        diag.push(b[1]);
        sup.push(b[2]);
    }
    // Unknown D_i is control point i + 1 (the one peaking at u_i).
    let d = CyclicTridiag::new(sub, diag, sup)
        .solve(local)
        .map_err(|_| singular())?;
    let mut control = Vec::with_capacity(n + 3);
    control.push(d[n - 1] + center);
    control.extend(d.iter().map(|&p| p + center));
    control.push(d[0] + center);
    control.push(d[1] + center);
    let mut params = u;
    params.truncate(n);
    Ok((
        BSpline2 {
            degree: 3,
            knots,
            control_points: control,
        },
        params,
    ))
}

/// The cornered case: starts at corner `first`; a clamped piece per pair of
/// consecutive corners, joined with triple knots.
fn cornered(
    exact: &[DVec2],
    local: &[DVec2],
    is_corner: &[bool],
    first: usize,
    center: DVec2,
    param: Parametrization,
) -> Result<(BSpline2, Vec<f64>), SplineError> {
    let n = exact.len();
    let rot = |j: usize| (j + first) % n;
    let q_exact: Vec<DVec2> = (0..=n).map(|j| exact[rot(j)]).collect();
    let q: Vec<DVec2> = (0..n).map(|j| local[rot(j)]).collect();
    let u = loop_params(&q, param);
    let period = u[n];
    let mut corner_idx: Vec<usize> = (0..n).filter(|&j| is_corner[rot(j)]).collect();
    corner_idx.push(n);

    let mut knots: Vec<f64> = vec![0.0; 4];
    let mut control: Vec<DVec2> = vec![q_exact[0]];
    for (w, pair) in corner_idx.windows(2).enumerate() {
        let (ca, cb) = (pair[0], pair[1]);
        let last_piece = w + 2 == corner_idx.len();
        let us = &u[ca..=cb];
        if cb == ca + 1 {
            // Straight segment, from the exact corners (an axis-parallel edge
            // keeps its coordinate bit for bit).
            let (a, b) = (q_exact[ca], q_exact[cb]);
            control.push(a + (b - a) * (1.0 / 3.0));
            control.push(a + (b - a) * (2.0 / 3.0));
        } else {
            let qs: Vec<DVec2> = (ca..=cb).map(|j| q[j % n]).collect();
            let inner = clamped_piece(&qs, us)?;
            knots.extend_from_slice(&us[1..us.len() - 1]);
            control.extend(inner.iter().map(|&p| p + center));
        }
        control.push(q_exact[cb]);
        if last_piece {
            knots.extend_from_slice(&[period; 4]);
        } else {
            knots.extend_from_slice(&[u[cb]; 3]);
        }
    }
    let params = (0..n).map(|k| u[(k + n - first) % n]).collect();
    Ok((
        BSpline2 {
            degree: 3,
            knots,
            control_points: control,
        },
        params,
    ))
}

/// The control points strictly between the two end corners of a clamped
/// cubic through `q` (centred, at least 3 points) at parameters `u`:
/// `q.len()` of them, for the C² spline with Bessel end tangents.
fn clamped_piece(q: &[DVec2], u: &[f64]) -> Result<Vec<DVec2>, SplineError> {
    let m = q.len();
    if m < 3 {
        return Err(singular());
    }
    let h0 = u[1] - u[0];
    let h1 = u[2] - u[1];
    let d0 = (q[1] - q[0]) * ((2.0 * h0 + h1) / (h0 * (h0 + h1)))
        - (q[2] - q[1]) * (h0 / (h1 * (h0 + h1)));
    let a = u[m - 1] - u[m - 2];
    let b = u[m - 2] - u[m - 3];
    let d1 = (q[m - 1] - q[m - 2]) * ((2.0 * a + b) / (a * (a + b)))
        - (q[m - 2] - q[m - 3]) * (a / (b * (a + b)));
    let p1 = q[0] + d0 * (h0 / 3.0);
    let pm = q[m - 1] - d1 * (a / 3.0);
    // Local clamped knot vector, m + 6 knots.
    let mut knots = Vec::with_capacity(m + 6);
    knots.extend_from_slice(&[u[0]; 3]);
    knots.extend_from_slice(u);
    knots.extend_from_slice(&[u[m - 1]; 3]);
    // Equation k = 1..=m-2: N_k P_k + N_{k+1} P_{k+1} + N_{k+2} P_{k+2} = q_k,
    // unknowns x_j = P_{j+2}, j = 0..m-2.
    let rows = m - 2;
    let mut sub = vec![0.0; rows];
    let mut diag = vec![0.0; rows];
    let mut sup = vec![0.0; rows];
    let mut rhs = vec![DVec2::ZERO; rows];
    for k in 1..=rows {
        let nb = cubic_basis(&knots, 3 + k, u[k]);
        let r = k - 1;
        rhs[r] = q[k];
        if k == 1 {
            rhs[r] -= p1 * nb[0];
        } else {
            sub[r] = nb[0];
        }
        diag[r] = nb[1];
        if k == rows {
            rhs[r] -= pm * nb[2];
        } else {
            sup[r] = nb[2];
        }
    }
    let lu = TridiagLu::factor(&sub, &diag, &sup).map_err(|_| singular())?;
    lu.solve(&mut rhs);
    let mut out = Vec::with_capacity(m);
    out.push(p1);
    out.extend(rhs);
    out.push(pm);
    Ok(out)
}
