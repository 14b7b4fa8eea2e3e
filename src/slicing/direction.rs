//! The slicing direction: `x|y|z|pca|NX,NY,NZ`, and the streaming moments
//! (mean and covariance) from which `pca` is computed.

use std::fmt;
use std::str::FromStr;

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// The slicing direction as the user gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Axis {
    /// Slices perpendicular to x.
    X,
    /// Slices perpendicular to y.
    Y,
    /// Slices perpendicular to z.
    Z,
    /// Slices perpendicular to the cloud's principal axis (largest variance).
    Pca,
    /// Slices perpendicular to an explicit vector (any length but zero).
    Vector(DVec3),
}

impl Axis {
    /// The unit normal for fixed directions; `None` for [`Axis::Pca`], which
    /// needs the cloud's [`Moments`] (see [`Moments::principal_axis`]).
    pub fn fixed_normal(&self) -> Option<DVec3> {
        match self {
            Axis::X => Some(DVec3::X),
            Axis::Y => Some(DVec3::Y),
            Axis::Z => Some(DVec3::Z),
            Axis::Pca => None,
            Axis::Vector(v) => Some(unit(*v)),
        }
    }
}

/// `v` scaled to unit length, divided by its largest component first so
/// that neither huge components (1e300: the length overflows) nor tiny ones
/// (1e-300: it underflows) lose the direction; NaN for a zero vector.
pub fn unit(v: DVec3) -> DVec3 {
    let m = v.abs().max_element();
    (v / m).normalize()
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Axis::X => write!(f, "x"),
            Axis::Y => write!(f, "y"),
            Axis::Z => write!(f, "z"),
            Axis::Pca => write!(f, "pca"),
            Axis::Vector(v) => {
                let n = crate::numfmt::num;
                write!(f, "{},{},{}", n(v.x), n(v.y), n(v.z))
            }
        }
    }
}

impl FromStr for Axis {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "x" => return Ok(Axis::X),
            "y" => return Ok(Axis::Y),
            "z" => return Ok(Axis::Z),
            "pca" => return Ok(Axis::Pca),
            _ => {}
        }
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let bad = || {
            format!("'{s}' is not an axis: use x, y, z, pca or a vector NX,NY,NZ (e.g. 0,0.5,1)")
        };
        if parts.len() != 3 {
            return Err(bad());
        }
        let mut c = [0.0; 3];
        for (i, p) in parts.iter().enumerate() {
            c[i] = p.parse::<f64>().map_err(|_| bad())?;
            if !c[i].is_finite() {
                return Err(bad());
            }
        }
        let v = DVec3::from_array(c);
        if !unit(v).is_finite() {
            return Err(format!("axis vector '{s}' has zero length"));
        }
        Ok(Axis::Vector(v))
    }
}

/// Streaming first and second moments of a point set: count, mean and
/// covariance, accumulated in one pass with Welford's update (numerically
/// stable for clouds far from the origin, e.g. UTM coordinates).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moments {
    n: u64,
    mean: DVec3,
    /// Sum of outer products of deviations (the co-moment matrix), row-major.
    m2: [[f64; 3]; 3],
}

impl Moments {
    /// Adds one point.
    #[inline]
    pub fn add(&mut self, p: DVec3) {
        self.n += 1;
        let d = p - self.mean;
        self.mean += d / self.n as f64;
        let d2 = p - self.mean;
        let a = d.to_array();
        let b = d2.to_array();
        for (i, row) in self.m2.iter_mut().enumerate() {
            for (j, m) in row.iter_mut().enumerate() {
                *m += a[i] * b[j];
            }
        }
    }

    /// Number of points added.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The mean (0 when empty).
    pub fn mean(&self) -> DVec3 {
        self.mean
    }

    /// The (population) covariance matrix; zero when fewer than two points.
    pub fn covariance(&self) -> DMat3 {
        if self.n < 2 {
            return DMat3::ZERO;
        }
        let k = 1.0 / self.n as f64;
        let m = self.m2;
        // symmetrise (the Welford update is symmetric only up to rounding)
        let s = |i: usize, j: usize| 0.5 * (m[i][j] + m[j][i]) * k;
        DMat3::from_cols(
            DVec3::new(s(0, 0), s(1, 0), s(2, 0)),
            DVec3::new(s(0, 1), s(1, 1), s(2, 1)),
            DVec3::new(s(0, 2), s(1, 2), s(2, 2)),
        )
    }

    /// The unit eigenvector of the largest covariance eigenvalue: the
    /// direction along which the cloud is longest. Its sign is fixed so that
    /// its largest-magnitude component is positive (deterministic output).
    /// `None` when the cloud has fewer than two distinct points.
    pub fn principal_axis(&self) -> Option<DVec3> {
        let (vals, vecs) = symmetric_eigen(self.covariance());
        let k = (0..3).max_by(|&a, &b| vals[a].total_cmp(&vals[b]))?;
        if vals[k].is_nan() || vals[k] <= 0.0 {
            return None;
        }
        let v = vecs[k].normalize();
        let a = v.abs();
        let big = if a.x >= a.y && a.x >= a.z {
            v.x
        } else if a.y >= a.z {
            v.y
        } else {
            v.z
        };
        Some(if big < 0.0 { -v } else { v })
    }
}

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations.
/// Returns eigenvalues and the matching unit eigenvectors.
fn symmetric_eigen(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = [[0.0f64; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m.col(j)[i];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..64 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let diag = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < f64::MIN_POSITIVE {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A' = Jᵀ A J with the rotation J in the (p, q) plane
            for row in a.iter_mut() {
                let akp = row[p];
                let akq = row[q];
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in v.iter_mut() {
                let vkp = row[p];
                let vkq = row[q];
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    let vals = [a[0][0], a[1][1], a[2][2]];
    let vecs = [0, 1, 2].map(|k| DVec3::new(v[0][k], v[1][k], v[2][k]));
    (vals, vecs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_axes_and_vectors() {
        assert_eq!("x".parse::<Axis>(), Ok(Axis::X));
        assert_eq!(" Z ".parse::<Axis>(), Ok(Axis::Z));
        assert_eq!("PCA".parse::<Axis>(), Ok(Axis::Pca));
        let a: Axis = "0, 0.5,1".parse().unwrap();
        assert_eq!(a, Axis::Vector(DVec3::new(0.0, 0.5, 1.0)));
        let n = a.fixed_normal().unwrap();
        assert!((n.length() - 1.0).abs() < 1e-12);
        // huge and tiny components keep their direction
        let n = "1e300,0,1e300"
            .parse::<Axis>()
            .unwrap()
            .fixed_normal()
            .unwrap();
        assert!(
            (n - DVec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-12,
            "{n}"
        );
        let n = "1e300,0,1".parse::<Axis>().unwrap().fixed_normal().unwrap();
        assert!((n - DVec3::X).length() < 1e-12, "{n}");
        let n = "0,-1e-300,0"
            .parse::<Axis>()
            .unwrap()
            .fixed_normal()
            .unwrap();
        assert_eq!(n, -DVec3::Y);
        assert_eq!(
            "1e300,0,1".parse::<Axis>().unwrap().to_string(),
            "1e300,0,1"
        );
        for bad in [
            "w", "1,2", "1,2,3,4", "0,0,0", "a,b,c", "nan,0,1", "inf,0,0",
        ] {
            assert!(bad.parse::<Axis>().is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn moments_match_two_pass_covariance_far_from_origin() {
        let pts: Vec<DVec3> = (0..1000)
            .map(|i| {
                let f = i as f64;
                DVec3::new(
                    500_000.0 + (f * 0.37).sin() * 10.0,
                    4_000_000.0 + f * 0.01,
                    (f * 0.11).cos(),
                )
            })
            .collect();
        let mut m = Moments::default();
        pts.iter().for_each(|p| m.add(*p));
        let mean = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
        assert!((m.mean() - mean).length() < 1e-6);
        let cov = m.covariance();
        for i in 0..3 {
            for j in 0..3 {
                let direct: f64 = pts
                    .iter()
                    .map(|p| (p[i] - mean[i]) * (p[j] - mean[j]))
                    .sum::<f64>()
                    / pts.len() as f64;
                assert!((cov.col(j)[i] - direct).abs() < 1e-6 * (1.0 + direct.abs()));
            }
        }
    }

    #[test]
    fn principal_axis_of_a_long_oblique_rod() {
        let dir = DVec3::new(1.0, 2.0, -0.5).normalize();
        let mut m = Moments::default();
        for i in 0..2000 {
            let s = i as f64 * 0.05 - 50.0;
            let wob = DVec3::new((i as f64).sin(), (i as f64 * 1.7).cos(), 0.0) * 0.5;
            m.add(DVec3::new(10.0, -3.0, 7.0) + dir * s + wob);
        }
        let a = m.principal_axis().unwrap();
        assert!(a.dot(dir).abs() > 0.9995, "{a:?} vs {dir:?}");
        // the sign convention: largest component positive (y here)
        assert!(a.y > 0.0);
    }

    #[test]
    fn eigen_of_diagonal_and_degenerate() {
        let (vals, _) = symmetric_eigen(DMat3::from_diagonal(DVec3::new(3.0, 1.0, 2.0)));
        let mut v = vals;
        v.sort_by(f64::total_cmp);
        assert_eq!(v, [1.0, 2.0, 3.0]);
        let mut m = Moments::default();
        m.add(DVec3::ONE);
        m.add(DVec3::ONE);
        assert_eq!(m.principal_axis(), None);
    }
}
