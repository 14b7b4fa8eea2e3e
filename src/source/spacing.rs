//! Point-spacing estimate for `xsect info` (and a default slice thickness).
//!
//! Method:
//! 1. Take a uniform random sample of at most [`SAMPLE_POINTS`] finite points
//!    of the whole cloud (by record index for LAS / binary PLY, by reservoir
//!    sampling over one streamed read otherwise).
//! 2. Compute the median nearest-neighbour distance `d_m` inside the sample,
//!    and `d_q` inside a quarter of it, with a uniform grid hash (exact
//!    duplicates are ignored).
//! 3. Thinning inflates nearest-neighbour distances, so the sample is first
//!    thinned on purpose, to at most 1/16 of the cloud, where it behaves like
//!    a Poisson process on a `D`-dimensional set whatever the scan pattern:
//!    the two sample sizes give `D = ln 4 / ln(d̄_q / d̄_m)` (mean NN
//!    distances; clamped to 1..3; scans of surfaces give ≈ 2); the Poisson
//!    median-NN law `V_D d^D λ_s = ln 2` gives the sample's density `λ_s`,
//!    scaled by `N/m` to the cloud's density `λ`. The reported spacing is
//!    `λ^(-1/D)`: the step of a regular sampling with the cloud's density
//!    (for a surface, `sqrt(area / N)`). On a regular grid this is the grid
//!    step; on a random (Poisson) sampling the median nearest-neighbour
//!    distance is about 0.47 × this. Clouds under [`SMALL_CLOUD`] points get
//!    their plain median nearest-neighbour distance.
//!
//! The suggested slice thickness is [`THICKNESS_FACTOR`] × spacing: a slab
//! that thick, crossing a surface sampled every `s`, leaves several points
//! per `s` of cross-section curve.

use std::collections::HashMap;

use glam::DVec3;

use super::PointSample;

/// Points the thinned estimate uses; sources are asked for 4× as many.
pub const SAMPLE_POINTS: usize = 20_000;
/// Clouds smaller than this are measured directly (median NN of all points).
pub const SMALL_CLOUD: u64 = 4096;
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
    nn_stats(points).map(|s| s.0)
}

/// Median and mean (of the lower 90 %) nearest-neighbour distance.
fn nn_stats(points: &[DVec3]) -> Option<(f64, f64)> {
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
    d.sort_unstable_by(f64::total_cmp);
    let keep = (d.len() * 9 / 10).max(1);
    let mean = d[..keep].iter().sum::<f64>() / keep as f64;
    Some((d[d.len() / 2], mean))
}

/// Volume of the unit ball in `d` (possibly fractional) dimensions.
fn unit_ball_volume(d: f64) -> f64 {
    std::f64::consts::PI.powf(d / 2.0) / gamma(d / 2.0 + 1.0)
}

/// The gamma function for x > 0 (Lanczos approximation, g = 7).
fn gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// Estimates the full-cloud spacing from a uniform sample (see the module doc).
///
/// Clouds of fewer than [`SMALL_CLOUD`] points: the median nearest-neighbour
/// distance of all of them. Otherwise the sample is thinned (shuffled) to at
/// most [`SAMPLE_POINTS`] and 1/16 of the cloud (so the sample behaves like a Poisson
/// process of density `λ_s`); its median nearest-neighbour distance `d` and
/// that of a quarter of it give the dimension `D`, `λ_s = ln 2 / (V_D d^D)`,
/// the full density `λ = λ_s N / m`, and the spacing of a regular sampling
/// of that density, `λ^(-1/D)`.
pub fn estimate(sample: &PointSample) -> Option<SpacingEstimate> {
    let n = sample.population.max(sample.points.len() as u64);
    if n < SMALL_CLOUD || sample.points.len() < 256 {
        let d = median_nn(&sample.points)?;
        return Some(SpacingEstimate {
            spacing: d,
            sample_median_nn: d,
            sample_size: sample.points.len(),
            population: n,
            dimension: f64::NAN,
        });
    }
    // Thin to at most 1/16 of the cloud so the sample is Poisson-like.
    // Sources may return the sample in file order (e.g. sorted record
    // indices), and systematic subsets of a file-ordered sample are
    // stratified, not random: shuffle (seeded) before taking subsets.
    let target = (SAMPLE_POINTS as u64).min(n / 16).max(256) as usize;
    let mut shuffled = sample.points.clone();
    let mut rng = super::emit::SplitMix(0x5ca1ab1e);
    for i in (1..shuffled.len()).rev() {
        let j = rng.below(i as u64 + 1) as usize;
        shuffled.swap(i, j);
    }
    shuffled.truncate(target);
    let pts = shuffled;
    let m = pts.len();
    let (d_m, mean_m) = nn_stats(&pts)?;
    let quarter: Vec<DVec3> = pts[..pts.len() / 4].to_vec();
    // Means are less quantized than medians on gridded data; both follow
    // the same power law in the density.
    let mean_q = nn_stats(&quarter).map_or(mean_m * 2.0, |s| s.1);
    let ratio = mean_q / mean_m;
    let dim = if ratio > 1.0 {
        (4f64.ln() / ratio.ln()).clamp(1.0, 3.0)
    } else {
        3.0
    };
    let lambda_sample = std::f64::consts::LN_2 / (unit_ball_volume(dim) * d_m.powf(dim));
    let lambda = lambda_sample * n as f64 / m as f64;
    Some(SpacingEstimate {
        spacing: lambda.powf(-1.0 / dim),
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
        let pts: Vec<DVec3> = (0..4 * SAMPLE_POINTS)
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
        assert!((e.spacing - 0.01).abs() < 0.001, "{e:?}");
        assert!((e.dimension - 2.0).abs() < 0.5, "{e:?}");
    }

    /// A fully sampled 200×200 grid (40 000 points, all in the sample) is
    /// measured like a big one: the grid step.
    #[test]
    fn whole_grid_gives_its_step() {
        let pts: Vec<DVec3> = (0..40_000)
            .map(|i| DVec3::new((i % 200) as f64 * 0.5, (i / 200) as f64 * 0.5, 1.0))
            .collect();
        let e = estimate(&PointSample {
            points: pts,
            population: 40_000,
        })
        .unwrap();
        assert!((e.spacing - 0.5).abs() < 0.08, "{e:?}");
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
