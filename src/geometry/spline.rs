//! Closed cubic B-splines interpolating a loop's feature points (paper §5, Lee 1999).

use glam::DVec2;
use serde::{Deserialize, Serialize};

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
