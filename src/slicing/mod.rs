//! Slice geometry in 3D: the slicing direction, the slice frames and the slab tiling.

pub mod adaptive;
pub mod array;
pub mod direction;
pub mod tiling;

pub use direction::{Axis, Moments};
pub use tiling::{AxisRange, Locator, Tiling};

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// A right-handed orthonormal frame of one slice plane: `u × v = normal`.
///
/// `origin` lies on the slice's mid-plane; a point `p` has plane
/// coordinates `((p - origin)·u, (p - origin)·v)` and height `t = p·normal`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SliceFrame {
    /// A point on the mid-plane.
    pub origin: DVec3,
    /// Unit normal: the slicing direction.
    pub normal: DVec3,
    /// First in-plane axis.
    pub u: DVec3,
    /// Second in-plane axis.
    pub v: DVec3,
}

impl SliceFrame {
    /// The frame for `normal` (need not be unit length) with its origin at
    /// height `t` along it. For the coordinate axes: z → (u, v) = (x, y),
    /// x → (y, z), y → (z, x), the same choice as the evaluation harness.
    pub fn new(normal: DVec3, t: f64) -> Self {
        let n = normal.normalize();
        let a = n.abs();
        let ax = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let hint = if a[ax] > 1.0 - 1e-12 {
            // cyclic choice for axis-aligned normals
            let mut h = DVec3::ZERO;
            h[(ax + 1) % 3] = 1.0;
            h
        } else {
            let min = if a.x <= a.y && a.x <= a.z {
                0
            } else if a.y <= a.z {
                1
            } else {
                2
            };
            let mut h = DVec3::ZERO;
            h[min] = 1.0;
            h
        };
        let u = (hint - n * hint.dot(n)).normalize();
        let v = n.cross(u);
        SliceFrame {
            origin: n * t,
            normal: n,
            u,
            v,
        }
    }

    /// Plane coordinates of a world point (its projection onto the plane).
    #[inline]
    pub fn project(&self, p: DVec3) -> DVec2 {
        let d = p - self.origin;
        DVec2::new(d.dot(self.u), d.dot(self.v))
    }

    /// The world point on the mid-plane at plane coordinates `q`.
    #[inline]
    pub fn lift(&self, q: DVec2) -> DVec3 {
        self.origin + self.u * q.x + self.v * q.y
    }

    /// Height of a world point along the normal.
    #[inline]
    pub fn height(&self, p: DVec3) -> f64 {
        p.dot(self.normal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_frames_match_the_harness() {
        let f = SliceFrame::new(DVec3::Z, 2.0);
        assert_eq!((f.u, f.v), (DVec3::X, DVec3::Y));
        let f = SliceFrame::new(DVec3::X, 0.0);
        assert_eq!((f.u, f.v), (DVec3::Y, DVec3::Z));
        let f = SliceFrame::new(DVec3::Y, 0.0);
        assert_eq!((f.u, f.v), (DVec3::Z, DVec3::X));
    }

    #[test]
    fn oblique_frame_is_orthonormal_and_round_trips() {
        let f = SliceFrame::new(DVec3::new(0.3, -0.2, 1.0), 5.0);
        assert!((f.u.length() - 1.0).abs() < 1e-12);
        assert!(f.u.dot(f.normal).abs() < 1e-12);
        assert!((f.u.cross(f.v) - f.normal).length() < 1e-12);
        assert!((f.height(f.origin) - 5.0).abs() < 1e-12);
        let q = DVec2::new(1.5, -2.5);
        assert!((f.project(f.lift(q)) - q).length() < 1e-12);
    }
}
