//! Closed cubic B-splines interpolating a loop's feature points (paper §5, Lee 1999).
//!
//! [`interpolate_closed`] turns one loop's ordered feature points into a
//! [`BSpline2`] in the standard (scipy / DXF-style) form; [`BSpline2`]
//! evaluates it (de Boor), differentiates it and samples it.
//!
//! # Construction
//!
//! Input clean-up: consecutive duplicates (closer than `1e-12 ×` the loop's
//! size, including the last point against the first) are merged, a merged
//! point being a corner if any of its copies was. Fewer than 3 distinct
//! points, collinear points and non-finite coordinates are a [`SplineError`].
//!
//! Parameters: `u_0 = 0`, `u_{i+1} = u_i + |q_{i+1} − q_i|^e` around the
//! whole loop (including the closing chord), `e = 1` for
//! [`Parametrization::ChordLength`], `e = ½` for
//! [`Parametrization::Centripetal`]; the period is `L = u_N`.
//!
//! * **No corner: periodic C² spline.** Knots `t_{i+3} = u_i` (i = 0..N),
//!   extended periodically by three knots on each side
//!   (`t_{j+N} = t_j + L`); `N + 3` control points of which the last three
//!   repeat the first three. Interpolating `q_i` at `u_i` gives a cyclic
//!   tridiagonal system (three non-zero basis functions at a knot), solved in
//!   O(N) by the Thomas algorithm with a Sherman–Morrison correction for the
//!   two corner entries, plus one step of iterative refinement.
//! * **Corners: a C⁰ chain of clamped C² pieces.** The curve starts at the
//!   first corner. Between two consecutive corners `c_a`, `c_b` the piece is
//!   the clamped cubic spline through `q_{c_a} ..= q_{c_b}` with single
//!   interior knots at their parameters and Bessel end tangents (the
//!   derivative of the parabola through the three end points), a tridiagonal
//!   system solved in O(m). Pieces join with knot multiplicity 3 (= degree, so
//!   the contract's `W-MULT` never fires): at a corner the curve passes
//!   through a control point that *is* the corner, bit for bit. Two
//!   consecutive corners with nothing between them give an exact straight
//!   segment (four control points on the chord at 0, ⅓, ⅔, 1), so a rectangle
//!   given as its four corners comes back as that rectangle. The first and
//!   last knots have multiplicity 4, and the first and last control points
//!   are the same corner, so the loop closes exactly.
//!
//! In both cases the result is the standard form
//! `knots.len() == control_points.len() + 3 + 1`, domain
//! `[knots[3], knots[len − 4]] = [0, L]`, non-decreasing knots, interior
//! multiplicity at most 3, every input point interpolated at its parameter
//! ([`ClosedInterpolation::params`]). The interpolation is affine-invariant
//! in the points (rows of the system sum to 1) and the parameters scale
//! uniformly, so translated, rotated or scaled input gives the transformed
//! curve; reversed or cyclically shifted input traces the same curve
//! (property tests). The solves work on coordinates centred on the bounding
//! box, so loops far from the origin keep their accuracy (up to the rounding
//! of the coordinates themselves).
//!
//! # Verification
//!
//! `tests/spline_scipy.rs` evaluates the curves with
//! `scipy.interpolate.BSpline` on `[t_k, t_{m−k−1}]` (as the eval harness
//! does) and rebuilds each loop with scipy's `make_interp_spline` (periodic,
//! or per piece with the Bessel end derivatives): both agree with ours within
//! 4e-16 × the loop's size (2e-10 for a loop 4·10⁶ from the origin, i.e. a
//! few ulps of its coordinates); `contract.py` reports nothing on them.
//!
//! # Cost
//!
//! O(n) time and memory in the number of points; `cargo bench --bench
//! spline` (thread CPU time, one core, uneven star loops): interpolation
//! 16 M points/s at 100 and 10k points (13–15 M with a corner every 10th
//! point), 8 M points/s at 100k (memory-bound: ~130 bytes per point in
//! flight); evaluation by [`BSpline2::sample`] about 35–40 M points/s.
//!
//! # Choice of parametrization
//!
//! Measured by `cargo run --release --example spline_params`: points sampled
//! from exact curves, the spline sampled densely and compared with the true
//! curve; symmetric Hausdorff distance relative to the bounding-box diagonal,
//! worst of 20 random seeds where the sampling is random ("gaps 1..4": gaps
//! drawn uniformly between 1 and 4 units; "noise": ±0.2 % of the size on each
//! coordinate; "hull-like": a rounded rectangle as its convex hull sees it,
//! `k + 1` points per quarter fillet and none along the straight edges).
//!
//! | shape, sampling                        | chord-length | centripetal |
//! |----------------------------------------|-------------:|------------:|
//! | circle, uniform n=16                    | 2.3e-5 | 2.3e-5 |
//! | circle, n=16 gaps 1..4                  | 8.7e-4 | 9.8e-3 |
//! | circle, n=48 gaps 1..4                  | 8.6e-6 | 1.1e-3 |
//! | circle, n=48 gaps 1..10                 | 1.6e-5 | 1.9e-3 |
//! | ellipse 3:1, uniform in angle n=16      | 1.5e-3 | 5.0e-4 |
//! | ellipse 3:1, n=48 gaps 1..4             | 2.2e-4 | 1.3e-3 |
//! | star 1+0.3cos5θ, n=48 gaps 1..10        | 8.3e-3 | 1.4e-2 |
//! | rounded rect 4×2 r=0.3, n=48 gaps 1..4  | 5.1e-3 | 7.8e-3 |
//! | rounded rect, hull-like k=1             | 1.2e-1 | 2.3e-2 |
//! | rounded rect, hull-like k=3             | 2.9e-2 | 4.6e-3 |
//! | rounded rect, hull-like k=5             | 1.7e-2 | 2.6e-3 |
//! | rounded rect, hull-like k=5, long edges split to ≤ 3× the arc spacing | 7.4e-4 | 3.6e-4 |
//! | half disk (2 corners flagged), arc n=8 gaps 1..4 | 1.4e-3 | 1.4e-2 |
//! | circle, n=200 gaps 1..4, noise          | 3.5e-3 | 3.4e-3 |
//! | rounded rect, n=200 gaps 1..4, noise    | 2.7e-3 | 2.2e-3 |
//!
//! The overshoot (largest distance *outside* the true shape) follows the same
//! pattern: on the hull-like rectangle it is the whole error (the curve bulges
//! past the straight edges): 1.2e-1 chord-length vs 2.3e-2 centripetal at
//! k=1. No sampling gave a self-crossing curve with either.
//!
//! Reading: chord-length is fourth-order accurate (error ÷16 per halving of
//! the spacing, Floater 2006; pinned by a test) and 10–100× better on clean,
//! irregularly spaced smooth curves; centripetal is only second-order there,
//! but it is 2–7× better wherever long chords meet short ones across a change
//! of curvature — exactly the pattern of hull vertices on filleted parts —
//! and slightly better once the points carry noise, which real slices always
//! do (there the noise, not the parametrization, dominates the error).
//! **Default: [`Parametrization::Centripetal`]**, for its bounded worst case;
//! chord-length stays available for clean, densely sampled smooth loops.

mod banded;
mod interpolate;
#[cfg(test)]
mod tests;

pub use interpolate::{
    interpolate_closed, interpolate_closed_with_params, ClosedInterpolation, Parametrization,
    SplineError,
};

use glam::DVec2;
use serde::{Deserialize, Serialize};

/// Highest degree [`BSpline2`] evaluates (xsect itself only makes cubics).
pub const MAX_DEGREE: usize = 7;

/// A B-spline curve in the plane, in the standard form:
/// `knots.len() == control_points.len() + degree + 1`, domain
/// `[knots[degree], knots[knots.len() - degree - 1]]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BSpline2 {
    /// Polynomial degree (3 for xsect's curves).
    pub degree: usize,
    /// Non-decreasing knot vector.
    pub knots: Vec<f64>,
    /// Control points.
    pub control_points: Vec<DVec2>,
}

impl BSpline2 {
    /// True when the lengths are consistent and the domain is non-empty
    /// (cheap: does not scan the knots; see [`BSpline2::validate`]).
    fn is_evaluable(&self) -> bool {
        let p = self.degree;
        let n = self.control_points.len();
        (1..=MAX_DEGREE).contains(&p)
            && n > p
            && self.knots.len() == n + p + 1
            && self.knots[p] < self.knots[n]
    }

    /// Full structural check of the standard form: degree in `1..=MAX_DEGREE`,
    /// at least `degree + 1` finite control points, `knots.len() ==
    /// control_points.len() + degree + 1`, finite non-decreasing knots, a
    /// non-empty domain and interior knot multiplicity at most `degree`.
    pub fn validate(&self) -> Result<(), SplineError> {
        let bad = |reason: String| Err(SplineError::Malformed { reason });
        let p = self.degree;
        let n = self.control_points.len();
        if !(1..=MAX_DEGREE).contains(&p) {
            return bad(format!("degree {p} outside 1..={MAX_DEGREE}"));
        }
        if n <= p {
            return bad(format!("{n} control points, need at least {}", p + 1));
        }
        if self.knots.len() != n + p + 1 {
            return bad(format!(
                "{} knots for {n} control points of degree {p} (need {})",
                self.knots.len(),
                n + p + 1
            ));
        }
        if let Some(i) = self.control_points.iter().position(|c| !c.is_finite()) {
            return bad(format!("control point {i} is not finite"));
        }
        if let Some(i) = self.knots.iter().position(|k| !k.is_finite()) {
            return bad(format!("knot {i} is not finite"));
        }
        if let Some(i) = self.knots.windows(2).position(|w| w[1] < w[0]) {
            return bad(format!("knots decrease at index {}", i + 1));
        }
        let (a, b) = (self.knots[p], self.knots[n]);
        if a >= b {
            return bad(format!("empty domain [{a}, {b}]"));
        }
        let inner = &self.knots[p + 1..n];
        let mut run = 0;
        for (i, k) in inner.iter().enumerate() {
            run = if i > 0 && *k == inner[i - 1] {
                run + 1
            } else {
                1
            };
            if run > p {
                return bad(format!("interior knot {k} has multiplicity > degree {p}"));
            }
        }
        Ok(())
    }

    /// The parameter domain `[knots[degree], knots[len - degree - 1]]`
    /// (`(NaN, NaN)` if the lengths are inconsistent).
    pub fn domain(&self) -> (f64, f64) {
        if !self.is_evaluable() {
            return (f64::NAN, f64::NAN);
        }
        let n = self.control_points.len();
        (self.knots[self.degree], self.knots[n])
    }

    /// Index `k` of the knot span holding `t` (`knots[k] <= t < knots[k+1]`,
    /// `degree <= k < n`); the last non-empty span at the domain's end.
    /// Only call on an evaluable spline, with `t` clamped to the domain.
    fn span(&self, t: f64) -> usize {
        let p = self.degree;
        let n = self.control_points.len();
        let k = &self.knots;
        let (a, b) = (k[p], k[n]);
        if t >= b {
            let mut s = n - 1;
            while s > p && k[s] >= b {
                s -= 1;
            }
            return s;
        }
        if t <= a || t.is_nan() {
            let mut s = p;
            while s + 1 < n && k[s + 1] <= a {
                s += 1;
            }
            return s;
        }
        let count = k[p..=n].partition_point(|&x| x <= t);
        (p + count.max(1) - 1).min(n - 1)
    }

    /// The point at parameter `t` (de Boor's algorithm). `t` is clamped to the
    /// [domain](BSpline2::domain); a malformed spline (inconsistent lengths,
    /// degree above [`MAX_DEGREE`]) gives `(NaN, NaN)` rather than a panic.
    pub fn eval(&self, t: f64) -> DVec2 {
        if !self.is_evaluable() {
            return DVec2::NAN;
        }
        let (a, b) = self.domain();
        let t = t.clamp(a, b);
        let k = self.span(t);
        self.eval_in_span(k, t)
    }

    fn eval_in_span(&self, k: usize, t: f64) -> DVec2 {
        let p = self.degree;
        let mut d = [DVec2::ZERO; MAX_DEGREE + 1];
        d[..=p].copy_from_slice(&self.control_points[k - p..=k]);
        de_boor_local(&self.knots, k, p, &mut d[..=p], t)
    }

    /// The `order`-th derivative with respect to the parameter at `t`
    /// (`order == 0` is [`BSpline2::eval`]; above the degree it is zero). At a
    /// knot where the curve is only C⁰ (a corner) this is the derivative from
    /// the right, except at the domain's end where it is from the left.
    pub fn derivative(&self, t: f64, order: usize) -> DVec2 {
        if !self.is_evaluable() {
            return DVec2::NAN;
        }
        let p = self.degree;
        if order == 0 {
            return self.eval(t);
        }
        if order > p {
            return DVec2::ZERO;
        }
        let (a, b) = self.domain();
        let t = t.clamp(a, b);
        let k = self.span(t);
        let knots = &self.knots;
        let mut d = [DVec2::ZERO; MAX_DEGREE + 1];
        d[..=p].copy_from_slice(&self.control_points[k - p..=k]);
        // Differentiate the local coefficients: d[j] <-> coefficient index i = k - p + j.
        for q in 1..=order {
            for j in (q..=p).rev() {
                let i = k - p + j;
                let den = knots[i + p - q + 1] - knots[i];
                // den spans [knots[k], knots[k+1]] so it is > 0 for a valid spline.
                let f = if den > 0.0 {
                    (p - q + 1) as f64 / den
                } else {
                    0.0
                };
                d[j] = (d[j] - d[j - 1]) * f;
            }
        }
        let pp = p - order;
        de_boor_local(knots, k, pp, &mut d[order..=p], t)
    }

    /// `n` points at parameters `a + i·(b − a)/n`, `i = 0..n`, uniformly over
    /// the domain `[a, b]`; the end `b` is not included (on a closed loop it
    /// repeats the start). O(n + number of knots).
    pub fn sample(&self, n: usize) -> Vec<DVec2> {
        if n == 0 {
            return Vec::new();
        }
        if !self.is_evaluable() {
            return vec![DVec2::NAN; n];
        }
        let (a, b) = self.domain();
        let last = self.control_points.len() - 1;
        let mut k = self.span(a);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let t = (a + (b - a) * (i as f64 / n as f64)).min(b);
            while k < last && self.knots[k + 1] <= t {
                k += 1;
            }
            out.push(self.eval_in_span(k, t));
        }
        out
    }

    /// True when the curve returns to its start: `|C(a) − C(b)| <= tol`
    /// (an absolute distance in model units).
    pub fn is_closed(&self, tol: f64) -> bool {
        if !self.is_evaluable() {
            return false;
        }
        let (a, b) = self.domain();
        self.eval(a).distance(self.eval(b)) <= tol
    }
}

/// de Boor's recursion on the `p + 1` local coefficients `d` of span `k`
/// (`d[j]` belongs to coefficient index `k - p + j`); returns the value at `t`.
fn de_boor_local(knots: &[f64], k: usize, p: usize, d: &mut [DVec2], t: f64) -> DVec2 {
    for r in 1..=p {
        for j in (r..=p).rev() {
            let i = k + j - p;
            let den = knots[i + p + 1 - r] - knots[i];
            let alpha = if den > 0.0 { (t - knots[i]) / den } else { 0.0 };
            d[j] = d[j - 1] * (1.0 - alpha) + d[j] * alpha;
        }
    }
    d[p]
}
