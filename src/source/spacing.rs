//! Point-spacing estimate for `xsect info` (and a default slice thickness).
//!
//! Method:
//! 1. Take a uniform random sample of at most [`SAMPLE_POINTS`] finite points
//!    of the whole cloud (by record index for LAS / binary PLY, by reservoir
//!    sampling over one streamed read otherwise).
//! 2. Compute the median nearest-neighbour distance `d_m` inside the sample,
//!    and `d_q` inside a quarter of it, with a uniform grid hash (exact
//!    duplicates are ignored).
//! 3. Thinning inflates nearest-neighbour distances: for points on a
//!    `D`-dimensional set, spacing scales as `density^(-1/D)`. The two sample
//!    sizes give `D = ln 4 / ln(d_q / d_m)` (clamped to 1..3; scans of
//!    surfaces give ≈ 2), and the full-density spacing is
//!    `d_m · (m / N)^(1/D)` for a sample of `m` of the `N` points. When the
//!    sample is the whole cloud no correction is applied.
//!
//! The suggested slice thickness is [`THICKNESS_FACTOR`] × spacing: a slab
//! that thick, crossing a surface sampled every `s`, leaves several points
//! per `s` of cross-section curve.

use std::collections::HashMap;

use glam::DVec3;

use super::PointSample;

/// Largest sample the estimator uses.
pub const SAMPLE_POINTS: usize = 20_000;
/// Suggested slice thickness, in multiples of the spacing.
pub const THICKNESS_FACTOR: f64 = 3.0;

/// The estimate and how it was made.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SpacingEstimate {
    /// Estimated median nearest-neighbour spacing of the full cloud.
    pub spacing: f64,
    /// Median nearest-neighbour distance inside the sample.
    pub sample_median_nn: f64,
    /// Points in the sample.
    pub sample_size: usize,
    /// Points the sample was drawn from.
    pub population: u64,
    /// Estimated dimension of the sampled set (1 curve, 2 surface, 3 volume).
    pub dimension: f64,
}

impl SpacingEstimate {
    /// The suggested slice thickness.
    pub fn suggested_thickness(&self) -> f64 {
        THICKNESS_FACTOR * self.spacing
    }
}

/// Median nearest-neighbour distance (ignoring exact duplicates).
pub fn median_nn(points: &[DVec3]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let (mut lo, mut hi) = (points[0], points[0]);
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let ext = hi - lo;
    let diag = ext.length();
    if diag <= 0.0 || !diag.is_finite() {
        return None;
    }
    let axes: Vec<f64> = ext
        .to_array()
        .into_iter()
        .filter(|e| *e > diag * 1e-6)
        .collect();
    let k = axes.len().max(1) as f64;
    let vol: f64 = axes.iter().product();
    let h = (vol / points.len() as f64).powf(1.0 / k).max(diag * 1e-9);
    let key = |p: &DVec3| {
        let c = ((*p - lo) / h).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i as u32);
    }
    let max_ring: i64 = if k >= 3.0 { 6 } else { 24 };
    let mut d: Vec<f64> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let c = key(p);
        let mut best = f64::INFINITY;
        for r in 0..=max_ring {
            for dx in -r..=r {
                for dy in -r..=r {
                    for dz in -r..=r {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != r {
                            continue;
                        }
                        if let Some(cell) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            for &j in cell {
                                if j as usize != i {
                                    let dd = p.distance_squared(points[j as usize]);
                                    if dd > 0.0 && dd < best {
                                        best = dd;
                                    }
                                }
                            }
                        }
                    }
                }
            }
            // Anything outside ring r is at least r·h away.
            if best.sqrt() <= r as f64 * h {
                break;
            }
        }
        if best.is_finite() {
            d.push(best.sqrt());
        }
    }
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    d.select_nth_unstable_by(mid, f64::total_cmp);
    Some(d[mid])
}

/// Estimates the full-cloud spacing from a uniform sample (see the module doc).
pub fn estimate(sample: &PointSample) -> Option<SpacingEstimate> {
    let m = sample.points.len();
    let d_m = median_nn(&sample.points)?;
    let n = sample.population.max(m as u64);
    if (m as u64) >= n || m < 64 {
        return Some(SpacingEstimate {
            spacing: d_m,
            sample_median_nn: d_m,
            sample_size: m,
            population: n,
            dimension: f64::NAN,
        });
    }
    let quarter: Vec<DVec3> = sample.points.iter().step_by(4).copied().collect();
    let d_q = median_nn(&quarter).unwrap_or(d_m * 2.0);
    let ratio = d_q / d_m;
    let dim = if ratio > 1.0 {
        (4f64.ln() / ratio.ln()).clamp(1.0, 3.0)
    } else {
        3.0
    };
    let spacing = d_m * (m as f64 / n as f64).powf(1.0 / dim);
    Some(SpacingEstimate {
        spacing,
        sample_median_nn: d_m,
        sample_size: m,
        population: n,
        dimension: dim,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::emit::SplitMix;

    /// A 1000×1000 grid of spacing 0.01 on a plane: the estimate from a
    /// 20 000-point random sample must come back close to 0.01.
    #[test]
    fn thinned_grid_spacing_is_corrected() {
        let n = 1000u64;
        let mut rng = SplitMix(7);
        let pts: Vec<DVec3> = (0..SAMPLE_POINTS)
            .map(|_| {
                let i = rng.below(n * n);
                DVec3::new((i % n) as f64 * 0.01, (i / n) as f64 * 0.01, 5.0)
            })
            .collect();
        let e = estimate(&PointSample {
            points: pts,
            population: n * n,
        })
        .unwrap();
        assert!((e.spacing - 0.01).abs() < 0.004, "{e:?}");
        assert!((e.dimension - 2.0).abs() < 0.5, "{e:?}");
    }

    #[test]
    fn full_sample_is_uncorrected() {
        let pts: Vec<DVec3> = (0..100)
            .map(|i| DVec3::new(i as f64 * 0.5, 0.0, 0.0))
            .collect();
        let e = estimate(&PointSample {
            points: pts,
            population: 100,
        })
        .unwrap();
        assert!((e.spacing - 0.5).abs() < 1e-12);
    }
}
