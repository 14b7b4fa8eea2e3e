//! Pass 1: how many points each slice receives, and the measured extent
//! along the axis. The counts drive count-based completion in
//! [`crate::binning`].

use glam::DVec3;

use crate::slicing::array::SliceArray;
use crate::slicing::Tiling;
use crate::Result;

/// What the histogram pass counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    /// Points per slice (mapped from a scratch file when there are many
    /// slices, see `slicing::array`).
    pub counts: SliceArray<u64>,
    /// Points outside an explicit `--range` (dropped).
    pub outside: u64,
    /// Smallest and largest height seen (`[inf, -inf]` when empty).
    pub extent: [f64; 2],
    /// Whether heights outside the tiling were clamped to the end slabs
    /// (whole-cloud tilings) rather than dropped (explicit `--range`).
    pub clamp: bool,
}

impl Histogram {
    /// An empty histogram over `tiling`.
    pub fn new(tiling: &Tiling, clamp: bool) -> Result<Self> {
        Ok(Histogram {
            counts: SliceArray::zeros(tiling.len())?,
            outside: 0,
            extent: [f64::INFINITY, f64::NEG_INFINITY],
            clamp,
        })
    }

    /// Counts a chunk of points.
    pub fn add(&mut self, tiling: &Tiling, normal: DVec3, points: &[DVec3]) {
        let tiling = tiling.locator();
        // the counts' slice once per chunk, not a dereference per point
        let counts = &mut *self.counts;
        for p in points {
            let t = p.dot(normal);
            self.extent[0] = self.extent[0].min(t);
            self.extent[1] = self.extent[1].max(t);
            match tiling.slab(t, self.clamp) {
                Some(i) => counts[i] += 1,
                None => self.outside += 1,
            }
        }
    }

    /// Adds the counts of `other` (a histogram over the same tiling).
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a += b;
        }
        self.outside += other.outside;
        self.extent[0] = self.extent[0].min(other.extent[0]);
        self.extent[1] = self.extent[1].max(other.extent[1]);
    }

    /// The first and last slab holding points (`(0, 0)` when none does):
    /// the slabs [`Histogram::finish_clamped`] keeps.
    pub fn occupied(&self) -> (usize, usize) {
        let first = self.counts.iter().position(|&c| c > 0).unwrap_or(0);
        let last = self.counts.iter().rposition(|&c| c > 0).unwrap_or(0);
        (first, last)
    }

    /// Points counted into slices.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Finishes a whole-cloud tiling: extends the end slabs to the measured
    /// extent (the clamped points are already counted there) and drops empty
    /// slabs at both ends (a header's bounds may be looser than the points).
    pub fn finish_clamped(mut self, mut tiling: Tiling) -> Result<(Tiling, SliceArray<u64>)> {
        if self.total() == 0 {
            return Ok((tiling, self.counts));
        }
        tiling.extend_to(self.extent[0], self.extent[1]);
        let (first, last) = self.occupied();
        if first == 0 && last + 1 == self.counts.len() {
            return Ok((tiling, self.counts));
        }
        // the new end slabs still hold the extreme points: they are the first
        // and last non-empty slabs, and the extension above reached them
        // only if they were the original ends; extend again to be sure.
        let mut t = tiling.trim(first, last)?;
        t.extend_to(self.extent[0], self.extent[1]);
        self.counts = SliceArray::copy_of(&self.counts[first..=last])?;
        Ok((t, self.counts))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_with_boundary_points_and_clamping() {
        let tiling = Tiling::uniform(0.0, 4.0, 1.0).unwrap();
        let mut h = Histogram::new(&tiling, true).unwrap();
        let pts: Vec<DVec3> = [1.0, 1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]
            .iter()
            .map(|&z| DVec3::new(0.0, 0.0, z))
            .collect();
        h.add(&tiling, DVec3::Z, &pts);
        assert_eq!(&*h.counts, &[0, 2, 2, 4]);
        let (t, c) = h.finish_clamped(tiling).unwrap();
        // leading empty slab dropped, last slab extended to 4.5
        assert_eq!(&*c, &[2, 2, 4]);
        assert_eq!(t.edges(), &[1.0, 2.0, 3.0, 4.5]);
        for p in &pts {
            let i = t.slab_of(p.z).unwrap();
            let [a, b] = t.range(i);
            assert!(a <= p.z && p.z <= b);
        }

        let mut h = Histogram::new(&Tiling::uniform(0.0, 4.0, 1.0).unwrap(), false).unwrap();
        h.add(&Tiling::uniform(0.0, 4.0, 1.0).unwrap(), DVec3::Z, &pts);
        assert_eq!(&*h.counts, &[0, 2, 2, 3]);
        assert_eq!(h.outside, 1);
    }
}
