//! The slab tiling along the slicing axis.
//!
//! A tiling is an increasing list of edges `e_0 < e_1 < … < e_n` in heights
//! `t = p·normal`. Slab `i` is the half-open interval `[e_i, e_{i+1})`, except
//! the last, which is closed `[e_{n-1}, e_n]`, so the slabs cover `[e_0, e_n]`
//! with no gap and every height in it belongs to exactly one slab. Edges are
//! computed once and stored; [`Tiling::slab_of`] compares against the stored
//! values, so a point exactly on an edge and the record's `range` always agree.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::array::SliceArray;
use crate::numfmt::num;
use crate::{Error, Result};

/// At most this many slices (a guard against `--thickness 1e-9`).
pub const MAX_SLICES: u64 = 10_000_000;

/// A slicing the parameters cannot give ([`Tiling::uniform`],
/// [`Tiling::with_count`]).
fn refused(what: String) -> Error {
    Error::usage(what, "choose a larger --thickness or fewer --slices")
}

/// `--range A..B`: an interval along the axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisRange {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl FromStr for AxisRange {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("'{s}' is not a range: use A..B with A < B, e.g. 10..250.5");
        let (a, b) = s.split_once("..").ok_or_else(bad)?;
        let lo: f64 = a.trim().parse().map_err(|_| bad())?;
        let hi: f64 = b.trim().parse().map_err(|_| bad())?;
        if !lo.is_finite() || !hi.is_finite() || lo >= hi {
            return Err(bad());
        }
        Ok(AxisRange { lo, hi })
    }
}

impl fmt::Display for AxisRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}..{}",
            crate::numfmt::num(self.lo),
            crate::numfmt::num(self.hi)
        )
    }
}

/// The slabs along the axis; see the module documentation. The edges are
/// a [`SliceArray`]: with millions of slabs they live in a mapped scratch
/// file, not in the process's anonymous memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Tiling {
    edges: SliceArray<f64>,
    /// For uniform tilings `(anchor, thickness, shift)`: interior edge `i`
    /// is near `anchor + (i + shift) * thickness`, which lets `slab_of` guess
    /// in O(1) before the exact fix-up against the stored edges.
    uniform: Option<(f64, f64, i64)>,
}

impl Tiling {
    /// Slabs of `thickness` from `lo`; the last one ends at `hi` (and is
    /// thinner when `hi - lo` is not a multiple of the thickness). The
    /// edges of many slabs are mapped from a scratch file
    /// ([`SliceArray::from_fn`]), whose I/O error is returned as such.
    pub fn uniform(lo: f64, hi: f64, thickness: f64) -> Result<Self> {
        if thickness.is_nan() || thickness <= 0.0 || !thickness.is_finite() {
            return Err(refused(format!(
                "thickness must be a positive number, got {}",
                num(thickness)
            )));
        }
        if !lo.is_finite() || !hi.is_finite() || hi < lo {
            return Err(refused(format!(
                "bad slicing interval {}..{}",
                num(lo),
                num(hi)
            )));
        }
        let span = hi - lo;
        // ceil with a relative tolerance so 20/1.0 gives 20, not 21
        let raw = span / thickness;
        let mut n = raw.ceil();
        if n - raw > 1.0 - 1e-9 {
            n -= 1.0;
        }
        let n = n.max(1.0);
        if n > MAX_SLICES as f64 {
            return Err(refused(format!(
                "thickness {} over {} gives {} slices, more than the limit of {MAX_SLICES}",
                num(thickness),
                num(span),
                crate::numfmt::approx(n, 3)
            )));
        }
        let n = n as usize;
        let last = hi.max(lo + f64::EPSILON.max(lo.abs() * f64::EPSILON));
        let edges = SliceArray::from_fn(n + 1, |i| {
            if i < n {
                lo + i as f64 * thickness
            } else {
                last
            }
        })?;
        if edges.windows(2).any(|w| w[0] >= w[1]) {
            return Err(refused(format!(
                "thickness {} is too small for coordinates near {}: slab edges coincide",
                num(thickness),
                num(lo)
            )));
        }
        Ok(Tiling {
            edges,
            uniform: Some((lo, thickness, 0)),
        })
    }

    /// `count` slabs of equal thickness over `[lo, hi]` (errors as
    /// [`Tiling::uniform`]'s).
    pub fn with_count(lo: f64, hi: f64, count: u64) -> Result<Self> {
        if count == 0 || count > MAX_SLICES {
            return Err(refused(format!(
                "slice count must be 1..={MAX_SLICES}, got {count}"
            )));
        }
        let span = (hi - lo).max(f64::EPSILON);
        let t = span / count as f64;
        let n = count as usize;
        let edges =
            SliceArray::from_fn(n + 1, |i| if i < n { lo + i as f64 * t } else { lo + span })?;
        if edges.windows(2).any(|w| w[0] >= w[1]) {
            return Err(refused(format!(
                "{count} slices are too many for the interval {}..{}: slab edges coincide",
                num(lo),
                num(hi)
            )));
        }
        Ok(Tiling {
            edges,
            uniform: Some((lo, t, 0)),
        })
    }

    /// A tiling from explicit edges (strictly increasing, finite, at least two).
    pub fn from_edges(edges: Vec<f64>) -> Result<Self, String> {
        Self::from_array(SliceArray::from_vec(edges))
    }

    /// [`Tiling::from_edges`] of an array (e.g. one loaded from a journal).
    pub fn from_array(edges: SliceArray<f64>) -> Result<Self, String> {
        if edges.len() < 2 {
            return Err("a tiling needs at least two edges".into());
        }
        if edges.iter().any(|e| !e.is_finite()) || edges.windows(2).any(|w| w[0] >= w[1]) {
            return Err("tiling edges must be finite and strictly increasing".into());
        }
        Ok(Tiling {
            edges,
            uniform: None,
        })
    }

    /// The uniform-grid hint `(anchor, thickness, shift)`, if uniform.
    pub fn uniform_hint(&self) -> Option<(f64, f64, i64)> {
        self.uniform
    }

    /// Rebuilds a tiling from [`Tiling::edges`] and [`Tiling::uniform_hint`]
    /// (e.g. from a journal); the edges are validated.
    pub fn from_parts(
        edges: SliceArray<f64>,
        uniform: Option<(f64, f64, i64)>,
    ) -> Result<Self, String> {
        let mut t = Tiling::from_array(edges)?;
        if let Some((a, th, _)) = uniform {
            if a.is_finite() && th.is_finite() && th > 0.0 {
                t.uniform = uniform;
            }
        }
        Ok(t)
    }

    /// The edges and the uniform hint, for [`Tiling::from_parts`].
    pub fn into_parts(self) -> (SliceArray<f64>, Option<(f64, f64, i64)>) {
        (self.edges, self.uniform)
    }

    /// Number of slabs.
    pub fn len(&self) -> usize {
        self.edges.len() - 1
    }

    /// Always false: a tiling has at least one slab.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The edges `e_0..=e_n`.
    pub fn edges(&self) -> &[f64] {
        &self.edges
    }

    /// The interval `[t0, t1]` of slab `i`.
    pub fn range(&self, i: usize) -> [f64; 2] {
        [self.edges[i], self.edges[i + 1]]
    }

    /// The mid-plane height of slab `i`.
    pub fn mid(&self, i: usize) -> f64 {
        0.5 * (self.edges[i] + self.edges[i + 1])
    }

    /// First and last edge.
    pub fn span(&self) -> [f64; 2] {
        [self.edges[0], self.edges[self.edges.len() - 1]]
    }

    /// Lowers the first edge / raises the last one so `[lo, hi]` is covered
    /// (used when the measured extent exceeds the header's bounds).
    pub fn extend_to(&mut self, lo: f64, hi: f64) {
        let n = self.edges.len();
        if lo < self.edges[0] {
            self.edges[0] = lo;
        }
        if hi > self.edges[n - 1] {
            self.edges[n - 1] = hi;
        }
    }

    /// Keeps slabs `first..=last` only (their edges unchanged; copied like
    /// [`SliceArray::copy_of`], whose I/O error is returned).
    pub fn trim(&self, first: usize, last: usize) -> Result<Tiling> {
        let last = last.min(self.len() - 1);
        let first = first.min(last);
        Ok(Tiling {
            edges: SliceArray::copy_of(&self.edges[first..=last + 1])?,
            uniform: self.uniform.map(|(a, th, s)| (a, th, s + first as i64)),
        })
    }

    /// The slab holding height `t`, or `None` outside `[e_0, e_n]` (or NaN).
    #[inline]
    pub fn slab_of(&self, t: f64) -> Option<usize> {
        self.locator().slab_of(t)
    }

    /// The lookup of [`Tiling::slab_of`] prepared once for many heights
    /// (the binning loops): the reciprocal thickness instead of a division
    /// per point.
    #[inline]
    pub fn locator(&self) -> Locator<'_> {
        Locator {
            edges: &self.edges,
            guess: self
                .uniform
                .map(|(anchor, th, shift)| (anchor, 1.0 / th, shift)),
        }
    }

    /// Like [`Tiling::slab_of`], but heights outside the tiling go to the
    /// first / last slab (for a tiling that must cover the whole cloud).
    #[inline]
    pub fn slab_of_clamped(&self, t: f64) -> usize {
        self.locator().slab_of_clamped(t)
    }
}

/// A prepared [`Tiling::slab_of`] (see [`Tiling::locator`]).
#[derive(Debug, Clone, Copy)]
pub struct Locator<'a> {
    edges: &'a [f64],
    /// `(anchor, 1 / thickness, shift)` of a uniform tiling.
    guess: Option<(f64, f64, i64)>,
}

impl Locator<'_> {
    /// [`Tiling::slab_of`].
    #[inline(always)]
    pub fn slab_of(&self, t: f64) -> Option<usize> {
        let e = self.edges;
        let n = e.len() - 1;
        if !(t >= e[0] && t <= e[n]) {
            return None;
        }
        if t == e[n] {
            return Some(n - 1);
        }
        let mut i = match self.guess {
            Some((anchor, inv, shift)) => {
                // truncation, not `floor` (a library call without SSE4.1):
                // the fix-up below corrects the one-off of negative values
                // and of the rounded reciprocal
                let g = ((t - anchor) * inv) as i64 - shift;
                g.clamp(0, n as i64 - 1) as usize
            }
            None => e.partition_point(|&x| x <= t).saturating_sub(1).min(n - 1),
        };
        // exact fix-up against the stored edges: e[i] <= t < e[i+1]
        while i > 0 && t < e[i] {
            i -= 1;
        }
        while i + 1 < n && t >= e[i + 1] {
            i += 1;
        }
        Some(i)
    }

    /// [`Tiling::slab_of_clamped`] when `clamp` (heights outside go to the
    /// end slabs, `Some` always), else [`Tiling::slab_of`].
    #[inline(always)]
    pub fn slab(&self, t: f64, clamp: bool) -> Option<usize> {
        if clamp {
            Some(self.slab_of_clamped(t))
        } else {
            self.slab_of(t)
        }
    }

    /// [`Tiling::slab_of_clamped`].
    #[inline(always)]
    pub fn slab_of_clamped(&self, t: f64) -> usize {
        match self.slab_of(t) {
            Some(i) => i,
            None if t < self.edges[0] => 0,
            None => self.edges.len() - 2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn uniform_counts_and_edges() {
        let t = Tiling::uniform(0.0, 20.0, 1.0).unwrap();
        assert_eq!(t.len(), 20);
        assert_eq!(t.range(0), [0.0, 1.0]);
        assert_eq!(t.range(19), [19.0, 20.0]);
        let t = Tiling::uniform(0.0, 20.5, 1.0).unwrap();
        assert_eq!(t.len(), 21);
        assert_eq!(t.range(20), [20.0, 20.5]);
        let t = Tiling::uniform(5.0, 5.0, 1.0).unwrap();
        assert_eq!(t.len(), 1);
        assert!(t.slab_of(5.0) == Some(0));
        assert!(Tiling::uniform(0.0, 1.0, 0.0).is_err());
        assert!(Tiling::uniform(0.0, 1.0, f64::NAN).is_err());
        assert!(Tiling::uniform(0.0, 1e9, 1e-9).is_err());
        let c = Tiling::with_count(-1.0, 1.0, 4).unwrap();
        assert_eq!(c.edges(), &[-1.0, -0.5, 0.0, 0.5, 1.0]);
    }

    #[test]
    fn points_exactly_on_boundaries() {
        let t = Tiling::uniform(0.0, 3.0, 1.0).unwrap();
        assert_eq!(t.slab_of(0.0), Some(0));
        assert_eq!(t.slab_of(1.0), Some(1)); // half-open: an edge starts the next slab
        assert_eq!(t.slab_of(2.0), Some(2));
        assert_eq!(t.slab_of(3.0), Some(2)); // the last slab is closed
        assert_eq!(t.slab_of(-1e-12), None);
        assert_eq!(t.slab_of(3.0 + 1e-12), None);
        assert_eq!(t.slab_of(f64::NAN), None);
        assert_eq!(t.slab_of(1.0 - f64::EPSILON), Some(0));
        // thickness 0.1 does not divide exactly in binary: the stored edges decide
        let t = Tiling::uniform(0.0, 1.0, 0.1).unwrap();
        for i in 1..t.len() {
            let e = t.edges()[i];
            assert_eq!(t.slab_of(e), Some(i), "edge {i} = {e}");
            assert_eq!(t.slab_of(f64::from_bits(e.to_bits() - 1)), Some(i - 1));
        }
        assert_eq!(t.slab_of_clamped(-5.0), 0);
        assert_eq!(t.slab_of_clamped(5.0), t.len() - 1);
    }

    #[test]
    fn explicit_edges() {
        let t = Tiling::from_edges(vec![0.0, 0.5, 2.0, 2.25]).unwrap();
        assert_eq!(t.slab_of(0.49), Some(0));
        assert_eq!(t.slab_of(0.5), Some(1));
        assert_eq!(t.slab_of(2.0), Some(2));
        assert_eq!(t.slab_of(2.25), Some(2));
        assert!(Tiling::from_edges(vec![0.0, 0.0]).is_err());
        assert!(Tiling::from_edges(vec![1.0]).is_err());
    }

    #[test]
    fn range_parses() {
        assert_eq!(
            "-2.5..10".parse::<AxisRange>(),
            Ok(AxisRange { lo: -2.5, hi: 10.0 })
        );
        assert!("3..1".parse::<AxisRange>().is_err());
        assert!("1-3".parse::<AxisRange>().is_err());
    }

    proptest! {
        /// Every height in the span is in exactly one slab, and that slab's
        /// half-open (last: closed) range contains it.
        #[test]
        fn slabs_tile_without_gap_or_overlap(
            lo in -1e6f64..1e6, span in 1e-3f64..1e4, th_frac in 0.001f64..1.0,
            probes in proptest::collection::vec(0.0f64..=1.0, 1..200),
            on_edges in proptest::collection::vec(0usize..10_000, 0..50),
        ) {
            let hi = lo + span;
            let th = span * th_frac;
            let t = Tiling::uniform(lo, hi, th).unwrap();
            let mut hs: Vec<f64> = probes.iter().map(|f| lo + f * span).collect();
            hs.extend(on_edges.iter().map(|&k| t.edges()[k % t.edges().len()]));
            for h in hs {
                let i = t.slab_of(h).expect("inside the span");
                let [a, b] = t.range(i);
                let last = i + 1 == t.len();
                prop_assert!(a <= h && (h < b || (last && h <= b)));
                // no other slab contains it
                for j in [i.wrapping_sub(1), i + 1] {
                    if j < t.len() {
                        let [c, d] = t.range(j);
                        let lastj = j + 1 == t.len();
                        prop_assert!(!(c <= h && (h < d || (lastj && h <= d))));
                    }
                }
            }
            // edges strictly increasing: no empty or inverted slab
            prop_assert!(t.edges().windows(2).all(|w| w[0] < w[1]));
        }
    }
}
