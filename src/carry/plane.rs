//! A slice's loops in its plane coordinates and what the carry measures on
//! them: the measured fraction, the distance of a track's outline, coverage.

use super::index::EdgeGrid;
use super::*;

pub(super) fn perimeter(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].distance(poly[(i + 1) % n])).sum()
}

/// A loop of the current slice in its plane coordinates.
pub(super) struct PlaneLoop {
    pub(super) poly: Vec<DVec2>,
    /// Per feature point: whether it was measured (not put in a gap).
    pub(super) measured: Vec<bool>,
    /// Length of the outline between measured feature points.
    pub(super) measured_len: f64,
    /// Per edge (feature point i to i + 1): whether it was measured.
    pub(super) edge_measured: Vec<bool>,
    pub(super) lo: DVec2,
    pub(super) hi: DVec2,
}

impl PlaneLoop {
    pub(super) fn of(l: &LoopRecord, frame: &SliceFrame) -> Self {
        let poly: Vec<DVec2> = l
            .feature_points
            .iter()
            .map(|p| frame.project(DVec3::from_array(*p)))
            .collect();
        let n = poly.len();
        let mut measured = vec![true; n];
        // edge i runs from feature point i to i + 1; a gap's edges are not measured
        let mut edge_measured = vec![true; n];
        for g in &l.gaps {
            for k in 0..=g.inserted {
                if n > 0 {
                    edge_measured[(g.after_feature + k) % n] = false;
                }
                if k > 0 && n > 0 {
                    measured[(g.after_feature + k) % n] = false;
                }
            }
        }
        let measured_len = (0..n)
            .filter(|&i| edge_measured[i])
            .map(|i| poly[i].distance(poly[(i + 1) % n]))
            .sum();
        let (lo, hi) = bounds(&poly);
        PlaneLoop {
            poly,
            measured,
            measured_len,
            edge_measured,
            lo,
            hi,
        }
    }

    /// Fraction of the loop's own outline, by length, that was measured.
    pub(super) fn measured_fraction(&self) -> f64 {
        let own = perimeter(&self.poly);
        if own > 0.0 {
            self.measured_len / own
        } else {
            0.0
        }
    }

    /// Farthest distance of the loop's outline (every edge, sampled: a
    /// flagged gap fill, or a chord that closed a partial arc) from
    /// `track`'s outline.
    pub(super) fn stray_distance(&self, track: &[DVec2]) -> f64 {
        let n = self.poly.len();
        let mut worst = 0.0f64;
        for i in 0..n {
            let (a, b) = (self.poly[i], self.poly[(i + 1) % n]);
            for k in 0..8 {
                worst = worst.max(outline_distance(track, a.lerp(b, k as f64 / 8.0)));
            }
        }
        worst
    }

    /// Fraction of this (track) loop's outline, by length, within `tol` of
    /// `other`'s measured edges: how much of the hole `other` saw.
    pub(super) fn covered_by(&self, other: &PlaneLoop, tol: f64) -> f64 {
        let grid = EdgeGrid::new(&other.poly, |e| other.edge_measured[e], tol);
        let n = self.poly.len();
        let (mut near, mut all) = (0.0, 0.0);
        let mut hint = 0;
        for i in 0..n {
            let (a, b) = (self.poly[i], self.poly[(i + 1) % n]);
            let w = a.distance(b);
            all += w;
            if grid.near_from(a.lerp(b, 0.5), tol, &mut hint) {
                near += w;
            }
        }
        if all > 0.0 {
            near / all
        } else {
            0.0
        }
    }

    /// The 90th percentile of the measured feature points' distances from
    /// `track`'s outline: how closely this slice's walls follow it.
    pub(super) fn measured_deviation(&self, track: &[DVec2]) -> f64 {
        let mut d: Vec<f64> = self
            .poly
            .iter()
            .zip(&self.measured)
            .filter(|(_, m)| **m)
            .map(|(p, _)| outline_distance(track, *p))
            .collect();
        if d.is_empty() {
            return 0.0;
        }
        let k = (d.len() * 9 / 10).min(d.len() - 1);
        *d.select_nth_unstable_by(k, f64::total_cmp).1
    }

    /// Fraction of measured feature points within `tol` of `track`'s outline.
    pub(super) fn near_fraction(&self, track: &[DVec2], tol: f64) -> f64 {
        let grid = EdgeGrid::new(track, |_| true, tol);
        let (mut near, mut all) = (0usize, 0usize);
        let mut hint = 0;
        for (p, m) in self.poly.iter().zip(&self.measured) {
            if *m {
                all += 1;
                if grid.near_from(*p, tol, &mut hint) {
                    near += 1;
                }
            }
        }
        if all == 0 {
            0.0
        } else {
            near as f64 / all as f64
        }
    }
}
