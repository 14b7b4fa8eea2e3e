//! Pass 0 (only when needed): bounds, moments for `--axis pca`, and a
//! bounded random sample from which the point spacing is estimated for the
//! default thickness.

use std::collections::HashMap;

use glam::DVec3;

use crate::slicing::Moments;
use crate::source::Bounds;

/// Size of the reservoir sample used for the spacing estimate.
pub const SAMPLE_POINTS: usize = 100_000;

/// What pass 0 learns.
#[derive(Debug, Clone)]
pub struct CloudStats {
    /// Measured bounds.
    pub bounds: Bounds,
    /// Mean and covariance.
    pub moments: Moments,
    /// Points seen.
    pub count: u64,
    sample: Vec<DVec3>,
    rng: u64,
}

impl Default for CloudStats {
    fn default() -> Self {
        CloudStats {
            bounds: Bounds::empty(),
            moments: Moments::default(),
            count: 0,
            sample: Vec::new(),
            rng: 0x9E37_79B9_7F4A_7C15,
        }
    }
}

fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl CloudStats {
    /// Adds a chunk of points.
    pub fn add(&mut self, points: &[DVec3]) {
        for &p in points {
            self.bounds.include(p);
            self.moments.add(p);
            self.count += 1;
            if self.sample.len() < SAMPLE_POINTS {
                self.sample.push(p);
            } else {
                // reservoir sampling (algorithm R), deterministic seed
                let j = splitmix(&mut self.rng) % self.count;
                if (j as usize) < SAMPLE_POINTS {
                    self.sample[j as usize] = p;
                }
            }
        }
    }

    /// Estimated point spacing of the cloud, `sqrt(surface area per point)`,
    /// assuming it samples a surface: the median nearest-neighbour distance
    /// within the random sample, scaled by `sqrt(sample / count)` (on a
    /// surface, distances fall with the square root of the density) and
    /// divided by `sqrt(ln 2 / π) ≈ 0.47`, the median nearest-neighbour
    /// distance of a random (Poisson) sample of unit density. `None` for
    /// fewer than 10 points.
    pub fn spacing(&self) -> Option<f64> {
        let s = &self.sample;
        if s.len() < 10 {
            return None;
        }
        let mut b = Bounds::empty();
        s.iter().for_each(|p| b.include(*p));
        let diag = b.diagonal();
        if diag.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        // cell so that a surface sample puts a few points per cell
        let cell = (diag / (s.len() as f64).sqrt() * 2.0).max(diag * 1e-9);
        let key = |p: DVec3| {
            let q = (p - DVec3::from_array(b.min)) / cell;
            (q.x as i64, q.y as i64, q.z as i64)
        };
        let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
        for (i, p) in s.iter().enumerate() {
            grid.entry(key(*p)).or_default().push(i as u32);
        }
        let mut nn: Vec<f64> = Vec::with_capacity(s.len());
        for (i, p) in s.iter().enumerate() {
            let (cx, cy, cz) = key(*p);
            let mut best = f64::INFINITY;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(v) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                            for &j in v {
                                if j as usize != i {
                                    let d = p.distance_squared(s[j as usize]);
                                    if d > 0.0 && d < best {
                                        best = d;
                                    }
                                }
                            }
                        }
                    }
                }
            }
            if best.is_finite() {
                nn.push(best.sqrt());
            }
        }
        if nn.is_empty() {
            return None;
        }
        let mid = nn.len() / 2;
        let (_, m, _) = nn.select_nth_unstable_by(mid, f64::total_cmp);
        let poisson_median = (std::f64::consts::LN_2 / std::f64::consts::PI).sqrt();
        Some(*m * (s.len() as f64 / self.count as f64).sqrt() / poisson_median)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_of_a_regular_grid_surface() {
        // a 1000 × 1000 grid of spacing 0.1 on a plane: 1M points, sample 100k
        let mut st = CloudStats::default();
        let mut chunk = Vec::new();
        for i in 0..1000 {
            chunk.clear();
            for j in 0..1000 {
                chunk.push(DVec3::new(i as f64 * 0.1, j as f64 * 0.1, 5.0));
            }
            st.add(&chunk);
        }
        assert_eq!(st.count, 1_000_000);
        let s = st.spacing().unwrap();
        assert!(s > 0.08 && s < 0.12, "spacing {s}");
        assert_eq!(st.bounds.max, [99.9, 99.9, 5.0]);
    }

    #[test]
    fn tiny_or_degenerate_clouds() {
        let mut st = CloudStats::default();
        st.add(&[DVec3::ONE; 5]);
        assert_eq!(st.spacing(), None);
        st.add(&[DVec3::ONE; 50]);
        assert_eq!(st.spacing(), None);
    }
}
