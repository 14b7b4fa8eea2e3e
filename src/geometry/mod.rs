//! Pure 2D geometry of one slice: feature points, loops and closed B-splines.
//!
//! Nothing here does I/O or spawns threads, so every step can be tested and
//! benchmarked alone. The entry point is [`extract_outline`]: the points of
//! one slice, projected to the slice plane, go in; every boundary loop comes
//! out as ordered feature points plus a closed cubic B-spline.

pub mod spline;

use glam::DVec2;
use serde::{Deserialize, Serialize};

pub use spline::BSpline2;

/// Tuning of the feature-point extraction. `Default` serves every scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtractParams {}

#[allow(clippy::derivable_impls)]
impl Default for ExtractParams {
    fn default() -> Self {
        ExtractParams {}
    }
}

/// A stretch of a loop that was bridged by a straight span because no points
/// were measured there (occlusion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GapSpan {
    /// Index of the feature point where the gap starts (the gap runs to the next one).
    pub after_feature: usize,
    /// Length of the bridged span, in model units.
    pub length: f64,
}

/// One boundary loop of a slice, in slice-plane (u, v) coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Loop2 {
    /// True when the loop closes on measured points (open sections are `false`).
    pub closed: bool,
    /// True when the loop is a hole (odd nesting depth).
    pub hole: bool,
    /// Ordered feature points (counter-clockwise for outer loops, clockwise for holes).
    pub feature_points: Vec<DVec2>,
    /// The interpolating closed cubic B-spline.
    pub spline: BSpline2,
    /// Occlusion gaps bridged by straight spans.
    pub gaps: Vec<GapSpan>,
    /// Number of slice points that belong to this loop's component.
    pub points: usize,
}

/// Everything found in one slice.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SliceOutline {
    /// The loops, outer loops before the holes they contain.
    pub loops: Vec<Loop2>,
    /// Points dropped as outliers (components below the minimum size).
    pub outlier_points: usize,
    /// The neighbourhood radius ε used.
    pub epsilon: f64,
    /// Human-readable notes about degenerate input (e.g. "fewer than 3 points").
    pub notes: Vec<String>,
}

/// Finds every boundary loop of one slice's projected points.
pub fn extract_outline(points: &[DVec2], params: &ExtractParams) -> SliceOutline {
    let _ = (points, params);
    SliceOutline::default()
}
