//! Pass 0 (only when needed): bounds, moments for `--axis pca`, and a
//! bounded uniform random sample from which the point spacing is estimated
//! for the default thickness (by [`crate::source::spacing`], the same
//! estimator `xsect info` uses).

use glam::DVec3;

use crate::slicing::Moments;
use crate::source::{spacing, Bounds, PointSample};

/// Size of the reservoir sample (what `xsect info` asks sources for).
pub const SAMPLE_POINTS: usize = 4 * spacing::SAMPLE_POINTS;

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

    /// The reservoir sample, for [`crate::source::spacing::estimate`].
    pub fn sample(&self) -> PointSample {
        PointSample {
            points: self.sample.clone(),
            population: self.count,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reservoir_is_uniform_and_bounded() {
        let mut st = CloudStats::default();
        let pts: Vec<DVec3> = (0..1_000_000)
            .map(|i| DVec3::new(i as f64, 0.0, 5.0))
            .collect();
        for c in pts.chunks(4096) {
            st.add(c);
        }
        let s = st.sample();
        assert_eq!(s.population, 1_000_000);
        assert_eq!(s.points.len(), SAMPLE_POINTS);
        // uniform: the mean index of the sample is near the middle
        let mean = s.points.iter().map(|p| p.x).sum::<f64>() / s.points.len() as f64;
        assert!((mean - 500_000.0).abs() < 10_000.0, "{mean}");
        assert_eq!(st.bounds.max, [999_999.0, 0.0, 5.0]);
        assert!((st.moments.mean().x - 499_999.5).abs() < 1e-6);
    }

    #[test]
    fn tiny_or_degenerate_clouds() {
        let mut st = CloudStats::default();
        st.add(&[DVec3::ONE; 5]);
        assert_eq!(st.sample().points.len(), 5);
        assert_eq!(st.moments.principal_axis(), None);
    }
}
