//! The result of one slice, as handed from the workers to the writers, and
//! its `curves.jsonl` form (one JSON object per line; see README.md).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::geometry::{GapSpan, Loop2, SliceOutline};
use crate::slicing::SliceFrame;

/// The plane of a record: origin on the mid-plane and an orthonormal frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneRecord {
    /// A point on the slice's mid-plane.
    pub origin: [f64; 3],
    /// Unit normal (slicing direction).
    pub normal: [f64; 3],
    /// First in-plane axis.
    pub u: [f64; 3],
    /// Second in-plane axis.
    pub v: [f64; 3],
}

impl From<&SliceFrame> for PlaneRecord {
    fn from(f: &SliceFrame) -> Self {
        PlaneRecord {
            origin: f.origin.to_array(),
            normal: f.normal.to_array(),
            u: f.u.to_array(),
            v: f.v.to_array(),
        }
    }
}

impl PlaneRecord {
    /// The frame this record describes.
    pub fn frame(&self) -> SliceFrame {
        SliceFrame {
            origin: DVec3::from_array(self.origin),
            normal: DVec3::from_array(self.normal),
            u: DVec3::from_array(self.u),
            v: DVec3::from_array(self.v),
        }
    }
}

/// One loop of a slice, in world coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopRecord {
    /// True when the loop closes on measured points.
    pub closed: bool,
    /// True for a hole (odd nesting depth).
    pub hole: bool,
    /// B-spline degree.
    pub degree: usize,
    /// Knot vector: `len == control_points.len() + degree + 1`.
    pub knots: Vec<f64>,
    /// Control points, world coordinates, on the slice's mid-plane.
    pub control_points: Vec<[f64; 3]>,
    /// Ordered feature points the spline interpolates, world coordinates.
    pub feature_points: Vec<[f64; 3]>,
    /// Occlusion gaps (not measured) and how each was filled.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gaps: Vec<GapSpan>,
    /// Number of slice points in this loop's component.
    pub points: usize,
    /// Set when this hole was not measured in this slice (or only in
    /// small part) and was carried over from an earlier slice that
    /// measured it (see `carry`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub carried: Option<CarriedFrom>,
}

/// What a loop is, as the drawing writers colour it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopKind {
    /// An outer boundary.
    Outer,
    /// A hole measured in its slice.
    Hole,
    /// A hole carried over from another slice ([`LoopRecord::carried`]).
    CarriedHole,
}

/// Where a carried loop comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CarriedFrom {
    /// The slice whose measured loop this one copies (moved onto this plane).
    pub slice: u64,
    /// Fraction of the loop's outline measured in this slice (0: none).
    pub measured: f64,
}

impl LoopRecord {
    /// Outer boundary, measured hole or carried hole.
    pub fn kind(&self) -> LoopKind {
        match (self.hole, self.carried.is_some()) {
            (false, _) => LoopKind::Outer,
            (true, false) => LoopKind::Hole,
            (true, true) => LoopKind::CarriedHole,
        }
    }

    /// Lifts a plane loop into world coordinates through `frame`.
    pub fn from_loop(l: &Loop2, frame: &SliceFrame) -> Self {
        LoopRecord {
            closed: l.closed,
            hole: l.hole,
            degree: l.spline.degree,
            knots: l.spline.knots.clone(),
            control_points: l
                .spline
                .control_points
                .iter()
                .map(|q| frame.lift(*q).to_array())
                .collect(),
            feature_points: l
                .feature_points
                .iter()
                .map(|q| frame.lift(*q).to_array())
                .collect(),
            gaps: l.gaps.clone(),
            points: l.points,
            carried: None,
        }
    }
}

/// Everything known about one finished slice: the unit of work handed from
/// the workers to the writers, and one line of `curves.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SliceRecord {
    /// Slice index along the axis, from 0.
    pub slice: u64,
    /// The slice's mid-plane frame.
    pub plane: PlaneRecord,
    /// The slab as `[t0, t1)` with `t = dot(p, normal)`.
    pub range: [f64; 2],
    /// Points that fell in the slab.
    pub points: u64,
    /// The loops found.
    pub loops: Vec<LoopRecord>,
    /// Points dropped as outliers.
    #[serde(default)]
    pub outliers: usize,
    /// Neighbourhood radius ε used for this slice.
    #[serde(default)]
    pub epsilon: f64,
    /// Notes about degenerate input.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Set when extraction failed on this slice; `loops` is then empty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl SliceRecord {
    /// Builds the record of slice `index` from its outline.
    pub fn from_outline(
        index: u64,
        frame: &SliceFrame,
        range: [f64; 2],
        points: u64,
        outline: &SliceOutline,
    ) -> Self {
        SliceRecord {
            slice: index,
            plane: frame.into(),
            range,
            points,
            loops: outline
                .loops
                .iter()
                .map(|l| LoopRecord::from_loop(l, frame))
                .collect(),
            outliers: outline.outlier_points,
            epsilon: outline.epsilon,
            notes: outline.notes.clone(),
            error: None,
        }
    }

    /// The record of a slice whose extraction failed.
    pub fn failed(
        index: u64,
        frame: &SliceFrame,
        range: [f64; 2],
        points: u64,
        error: String,
    ) -> Self {
        SliceRecord {
            slice: index,
            plane: frame.into(),
            range,
            points,
            loops: Vec::new(),
            outliers: 0,
            epsilon: 0.0,
            notes: Vec::new(),
            error: Some(error),
        }
    }

    /// The record as one line of `curves.jsonl`, newline included.
    pub fn to_json_line(&self) -> String {
        // Serialising plain data with finite floats cannot fail; non-finite
        // floats become `null`, which the validator reports.
        let mut s = serde_json::to_string(self).unwrap_or_else(|e| {
            format!("{{\"slice\":{},\"error\":\"serialise: {e}\"}}", self.slice)
        });
        s.push('\n');
        s
    }
}
