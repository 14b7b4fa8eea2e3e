//! Exact conversions of xsect's B-splines into the forms CAD readers expect,
//! shared by the writers.
//!
//! xsect's loops are B-splines in standard form (`knots.len() ==
//! control_points.len() + degree + 1`, domain `[knots[p], knots[m-p-1]]`),
//! usually with an unclamped (periodic) knot vector. DXF, STEP and IGES
//! readers evaluate clamped knot vectors (end knots repeated `p + 1` times)
//! the same way, so the CAD writers convert each loop with [`clamped`]: knot
//! insertion (Boehm) at both domain ends, then the knots and control points
//! outside the domain are dropped. The curve and its parameterisation on the
//! domain are unchanged (exactly, up to floating-point rounding).
//!
//! The visual writers draw cubic Bézier segments (SVG paths, canvas 2D) via
//! [`bezier_segments`]: every interior knot raised to multiplicity `p`.

use glam::DVec3;

use crate::record::LoopRecord;

/// A B-spline curve in 3D, in standard form (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Curve3 {
    /// Polynomial degree.
    pub degree: usize,
    /// Knot vector, non-decreasing, `len == control_points.len() + degree + 1`.
    pub knots: Vec<f64>,
    /// Control points.
    pub control_points: Vec<DVec3>,
}

impl Curve3 {
    /// The curve of a loop record, checked with [`Curve3::validate`].
    pub fn from_loop(l: &LoopRecord) -> Result<Self, String> {
        let c = Curve3 {
            degree: l.degree,
            knots: l.knots.clone(),
            control_points: l
                .control_points
                .iter()
                .map(|p| DVec3::from_array(*p))
                .collect(),
        };
        c.validate()?;
        Ok(c)
    }

    /// The parameter domain `[knots[p], knots[m-p-1]]`.
    pub fn domain(&self) -> (f64, f64) {
        let p = self.degree;
        (self.knots[p], self.knots[self.knots.len() - p - 1])
    }

    /// Checks the standard form: degree ≥ 1, enough control points, the knot
    /// count, finite non-decreasing knots, finite control points and a
    /// non-empty domain. The error says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let p = self.degree;
        let n = self.control_points.len();
        if p == 0 || p > 25 {
            return Err(format!("degree {p} is not supported (1 to 25)"));
        }
        if n < p + 1 {
            return Err(format!(
                "{n} control points are too few for degree {p} (need at least {})",
                p + 1
            ));
        }
        if self.knots.len() != n + p + 1 {
            return Err(format!(
                "{} knots for {n} control points of degree {p} (need {})",
                self.knots.len(),
                n + p + 1
            ));
        }
        if let Some(i) = self.knots.iter().position(|k| !k.is_finite()) {
            return Err(format!("knot {i} is not finite"));
        }
        if let Some(i) = self.knots.windows(2).position(|w| w[1] < w[0]) {
            return Err(format!("knots decrease at index {}", i + 1));
        }
        if let Some(i) = self.control_points.iter().position(|q| !q.is_finite()) {
            return Err(format!("control point {i} is not finite"));
        }
        let (a, b) = self.domain();
        if a >= b {
            return Err(format!("empty parameter domain [{a}, {b}]"));
        }
        Ok(())
    }

    /// Inserts knot `u` once (Boehm), for `u` inside the domain (ends
    /// included). Returns false when `u` is outside it.
    fn insert_knot(&mut self, u: f64) -> bool {
        let p = self.degree;
        let n = self.control_points.len();
        // k: a non-empty domain span with knots[k] <= u <= knots[k + 1]
        // (Boehm's formula holds on the closed span).
        let Some(k) = (p..n).find(|&k| {
            self.knots[k] < self.knots[k + 1] && self.knots[k] <= u && u <= self.knots[k + 1]
        }) else {
            return false;
        };
        let old = &self.control_points;
        let mut q = Vec::with_capacity(old.len() + 1);
        q.extend_from_slice(&old[..=k - p]);
        for i in k - p + 1..=k {
            let den = self.knots[i + p] - self.knots[i];
            let alpha = if den > 0.0 {
                (u - self.knots[i]) / den
            } else {
                0.0
            };
            q.push(old[i] * alpha + old[i - 1] * (1.0 - alpha));
        }
        q.extend_from_slice(&old[k..]);
        self.control_points = q;
        self.knots.insert(k + 1, u);
        true
    }

    fn multiplicity(&self, u: f64) -> usize {
        self.knots.iter().filter(|&&k| k == u).count()
    }
}

/// The same curve on its domain as a clamped B-spline: the first and last
/// knots repeated `degree + 1` times, so the curve starts at the first
/// control point and ends at the last. Exact knot insertion, no fitting.
pub fn clamped(curve: &Curve3) -> Curve3 {
    let p = curve.degree;
    let (a, b) = curve.domain();
    let mut c = curve.clone();
    // Insert at the end first: that leaves the indices before `a` alone.
    for u in [b, a] {
        for _ in 0..=p {
            if c.multiplicity(u) > p || !c.insert_knot(u) {
                break;
            }
        }
    }
    let i0 = c.knots.iter().position(|&k| k == a).unwrap_or(0);
    let i1 = c
        .knots
        .iter()
        .rposition(|&k| k == b)
        .unwrap_or(c.knots.len() - 1);
    let knots: Vec<f64> = c.knots[i0..=i1].to_vec();
    let n = knots.len() - p - 1;
    let control_points = c.control_points[i0..i0 + n].to_vec();
    Curve3 {
        degree: p,
        knots,
        control_points,
    }
}

/// The curve as Bézier segments of its own degree: each segment is `degree +
/// 1` control points, in parameter order, covering the domain.
pub fn bezier_segments(curve: &Curve3) -> Vec<Vec<DVec3>> {
    let p = curve.degree;
    let mut c = clamped(curve);
    let (a, b) = c.domain();
    let mut interior: Vec<f64> = c
        .knots
        .iter()
        .copied()
        .filter(|&k| k > a && k < b)
        .collect();
    interior.dedup();
    for u in interior {
        for _ in 0..p {
            if c.multiplicity(u) >= p || !c.insert_knot(u) {
                break;
            }
        }
    }
    let segs = (c.control_points.len() - 1) / p;
    (0..segs)
        .map(|s| c.control_points[s * p..=s * p + p].to_vec())
        .collect()
}

/// The curve as one chain of cubic Bézier segments: `3n + 1` points
/// `p0, c1, c2, p1, c1, c2, p2, …`, for SVG paths and canvas drawing. Exact for
/// degrees 1–3 (degree elevation); higher degrees are approximated by 16
/// straight pieces per Bézier segment (de Casteljau), which xsect's own cubic
/// curves never need.
pub fn cubic_chain(curve: &Curve3) -> Vec<DVec3> {
    let segs = bezier_segments(curve);
    let mut out = Vec::with_capacity(segs.len() * 3 + 1);
    let line = |out: &mut Vec<DVec3>, a: DVec3, b: DVec3| {
        out.push(a + (b - a) / 3.0);
        out.push(a + (b - a) * (2.0 / 3.0));
        out.push(b);
    };
    for seg in &segs {
        if out.is_empty() {
            out.push(seg[0]);
        }
        match seg.len() {
            2 => line(&mut out, seg[0], seg[1]),
            3 => {
                out.push(seg[0] + (seg[1] - seg[0]) * (2.0 / 3.0));
                out.push(seg[2] + (seg[1] - seg[2]) * (2.0 / 3.0));
                out.push(seg[2]);
            }
            4 => out.extend_from_slice(&seg[1..]),
            _ => {
                let mut prev = seg[0];
                for i in 1..=16 {
                    let t = i as f64 / 16.0;
                    let mut w = seg.clone();
                    for r in 1..w.len() {
                        for j in 0..w.len() - r {
                            w[j] = w[j] * (1.0 - t) + w[j + 1] * t;
                        }
                    }
                    line(&mut out, prev, w[0]);
                    prev = w[0];
                }
            }
        }
    }
    out
}

/// True when the curve's two ends meet within `tol` (a closed loop).
pub fn ends_meet(clamped: &Curve3, tol: f64) -> bool {
    match (
        clamped.control_points.first(),
        clamped.control_points.last(),
    ) {
        (Some(a), Some(b)) => a.distance(*b) <= tol,
        _ => false,
    }
}

/// Length of the diagonal of the control points' bounding box (the curve's
/// size, for tolerances).
pub fn size(points: &[DVec3]) -> f64 {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if points.is_empty() {
        0.0
    } else {
        hi.distance(lo)
    }
}

/// A clamped loop ready for a CAD writer: closed loops get exactly equal end
/// points (they differ only by rounding after knot insertion).
pub fn cad_form(curve: &Curve3) -> (Curve3, bool) {
    let mut c = clamped(curve);
    let tol = 1e-9 * size(&c.control_points).max(f64::MIN_POSITIVE);
    let closed = ends_meet(&c, tol);
    if closed {
        let n = c.control_points.len();
        let mid = (c.control_points[0] + c.control_points[n - 1]) * 0.5;
        c.control_points[0] = mid;
        c.control_points[n - 1] = mid;
    }
    (c, closed)
}

/// The distinct knots and their multiplicities (STEP, for example, stores knots so).
pub fn knot_multiplicities(knots: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut values: Vec<f64> = Vec::new();
    let mut mults: Vec<usize> = Vec::new();
    for &k in knots {
        if values.last() == Some(&k) {
            if let Some(m) = mults.last_mut() {
                *m += 1;
            }
        } else {
            values.push(k);
            mults.push(1);
        }
    }
    (values, mults)
}

/// `s` reduced to at most `max` printable ASCII characters (others become
/// `_`), for names inside STEP and IGES headers.
pub fn ascii_name(s: &str, max: usize) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c
            } else {
                '_'
            }
        })
        .take(max)
        .collect()
}

/// A real number in the shortest form that reads back to the same `f64`,
/// always with a decimal point and an upper-case `E` exponent when one is
/// needed (`1.0`, `-0.25`, `1.5E-7`): valid in DXF, STEP and IGES alike.
pub fn real(x: f64) -> String {
    if !x.is_finite() {
        // Validated curves never get here; keep the file parseable anyway.
        return "0.0".to_string();
    }
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((mant, exp)) => {
            let mant = if mant.contains('.') {
                mant.to_string()
            } else {
                format!("{mant}.0")
            };
            format!("{mant}E{exp}")
        }
        None => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic uniform cubic: knots 0..n+3, control points wrapped by 3.
    fn periodic_square() -> Curve3 {
        let base = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(4.0, 0.0, 1.0),
            DVec3::new(4.0, 4.0, 1.0),
            DVec3::new(0.0, 4.0, 1.0),
        ];
        let mut ctrl: Vec<DVec3> = base.to_vec();
        ctrl.extend_from_slice(&base[..3]);
        let knots = (0..ctrl.len() + 4).map(|i| i as f64).collect();
        Curve3 {
            degree: 3,
            knots,
            control_points: ctrl,
        }
    }

    #[test]
    fn uniform_cubic_segments_match_the_closed_form_bezier_points() {
        // For a uniform cubic B-spline the Bézier points of the segment on
        // [i, i+1] with control points P0..P3 are known in closed form.
        let c = periodic_square();
        let segs = bezier_segments(&c);
        assert_eq!(segs.len(), 4);
        for (s, seg) in segs.iter().enumerate() {
            let p = &c.control_points[s..s + 4];
            let want = [
                (p[0] + p[1] * 4.0 + p[2]) / 6.0,
                (p[1] * 2.0 + p[2]) / 3.0,
                (p[1] + p[2] * 2.0) / 3.0,
                (p[1] + p[2] * 4.0 + p[3]) / 6.0,
            ];
            for (g, w) in seg.iter().zip(want) {
                assert!(g.distance(w) < 1e-12, "segment {s}: {g} vs {w}");
            }
        }
        // consecutive segments join, and the loop closes
        for w in segs.windows(2) {
            assert!(w[0][3].distance(w[1][0]) < 1e-12);
        }
        assert!(segs[0][0].distance(segs[3][3]) < 1e-12);
    }

    #[test]
    fn clamped_form_keeps_the_domain_and_closes() {
        let c = periodic_square();
        let (k, closed) = cad_form(&c);
        assert!(closed);
        assert_eq!(k.domain(), c.domain());
        assert_eq!(k.knots.len(), k.control_points.len() + 4);
        assert_eq!(&k.knots[..4], &[3.0; 4]);
        assert_eq!(&k.knots[k.knots.len() - 4..], &[7.0; 4]);
        // start point of the uniform cubic at knot 3: (P0 + 4 P1 + P2) / 6
        let p = &c.control_points;
        let start = (p[0] + p[1] * 4.0 + p[2]) / 6.0;
        assert!(k.control_points[0].distance(start) < 1e-12);
        assert_eq!(k.control_points[0], *k.control_points.last().unwrap());
    }

    #[test]
    fn an_already_clamped_curve_is_unchanged() {
        // rectangle-like cubic with multiplicity-3 interior knots
        let pts: Vec<DVec3> = [
            (0.0, 0.0),
            (1.0, 0.0),
            (2.0, 0.0),
            (3.0, 0.0),
            (3.0, 1.0),
            (3.0, 2.0),
            (3.0, 3.0),
        ]
        .iter()
        .map(|&(x, y)| DVec3::new(x, y, 0.0))
        .collect();
        let c = Curve3 {
            degree: 3,
            knots: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0],
            control_points: pts,
        };
        c.validate().unwrap();
        assert_eq!(clamped(&c), c);
        let segs = bezier_segments(&c);
        assert_eq!(segs.len(), 2);
        assert_eq!(segs[1][0], DVec3::new(3.0, 0.0, 0.0));
    }

    #[test]
    fn cubic_chain_of_a_cubic_is_its_bezier_points_and_elevates_lower_degrees() {
        let c = periodic_square();
        let chain = cubic_chain(&c);
        let segs = bezier_segments(&c);
        assert_eq!(chain.len(), 3 * segs.len() + 1);
        assert_eq!(chain[4..7], segs[1][1..]);
        // a degree-1 closed polygon: every chain point lies on its edges
        let sq = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 0.0)];
        let lin = Curve3 {
            degree: 1,
            knots: vec![0.0, 0.0, 1.0, 2.0, 3.0, 3.0],
            control_points: sq.iter().map(|&(x, y)| DVec3::new(x, y, 0.0)).collect(),
        };
        let ch = cubic_chain(&lin);
        assert_eq!(ch.len(), 10);
        assert!(ch[1].distance(DVec3::new(2.0 / 3.0, 0.0, 0.0)) < 1e-12);
        assert_eq!(ch[3], DVec3::new(2.0, 0.0, 0.0));
    }

    #[test]
    fn validation_names_the_problem() {
        let mut c = periodic_square();
        c.knots.pop();
        assert!(c.validate().unwrap_err().contains("knots"));
        let mut c = periodic_square();
        c.knots[5] = -1.0;
        assert!(c.validate().unwrap_err().contains("decrease"));
        let mut c = periodic_square();
        c.control_points[2].x = f64::NAN;
        assert!(c.validate().unwrap_err().contains("control point 2"));
        let mut c = periodic_square();
        c.degree = 0;
        assert!(c.validate().is_err());
    }

    #[test]
    fn reals_round_trip_with_a_decimal_point() {
        for x in [0.0, 1.0, -0.25, 1.5e-7, 6.02e23, 123456.789, -1e300, 0.1] {
            let s = real(x);
            assert!(s.contains('.'), "{s}");
            assert!(!s.contains('e'), "{s}");
            let back: f64 = s.parse().unwrap();
            assert_eq!(back, x, "{s}");
        }
    }

    #[test]
    fn names_are_short_printable_ascii() {
        assert_eq!(ascii_name("Bogen\u{e4}.igs", 5), "Bogen");
        assert_eq!(ascii_name("a\u{e4}\tb", 10), "a__b");
    }

    #[test]
    fn multiplicities_group_equal_knots() {
        let (v, m) = knot_multiplicities(&[0.0, 0.0, 0.0, 0.0, 1.5, 2.0, 2.0, 2.0, 2.0]);
        assert_eq!(v, vec![0.0, 1.5, 2.0]);
        assert_eq!(m, vec![4, 1, 4]);
    }
}
