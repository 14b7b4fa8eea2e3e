//! Reader machinery shared by every format: the chunk buffer that feeds a
//! sink (with bounds and the non-finite count), and a seeded reservoir sampler.

use glam::DVec3;

use super::{Bounds, PointSample, ReadStats};
use crate::Result;

/// Collects points into chunks of at most `cap` points and hands each full
/// chunk to the sink. Non-finite points are counted and dropped.
pub(crate) struct Emitter<F: FnMut(&[DVec3]) -> Result<()>> {
    buf: Vec<DVec3>,
    cap: usize,
    sink: F,
    points: u64,
    skipped: u64,
    bounds: Bounds,
}

impl<F: FnMut(&[DVec3]) -> Result<()>> Emitter<F> {
    /// A new emitter with chunks of `chunk_points` (at least 1) points.
    pub(crate) fn new(chunk_points: usize, sink: F) -> Self {
        let cap = chunk_points.clamp(1, 1 << 24);
        Emitter {
            buf: Vec::with_capacity(cap),
            cap,
            sink,
            points: 0,
            skipped: 0,
            bounds: Bounds::empty(),
        }
    }

    /// Adds one point (dropped and counted when not finite).
    #[inline]
    pub(crate) fn push(&mut self, p: DVec3) -> Result<()> {
        if !p.is_finite() {
            self.skipped += 1;
            return Ok(());
        }
        self.buf.push(p);
        if self.buf.len() >= self.cap {
            self.flush()?;
        }
        Ok(())
    }

    fn flush_unbounded(&mut self) -> Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        self.points += self.buf.len() as u64;
        (self.sink)(&self.buf)?;
        self.buf.clear();
        Ok(())
    }

    /// Hands the pending points to the sink.
    pub(crate) fn flush(&mut self) -> Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let (mut lo, mut hi) = (self.buf[0], self.buf[0]);
        for p in &self.buf {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        self.bounds.include(lo);
        self.bounds.include(hi);
        self.flush_unbounded()
    }

    /// Flushes and returns the statistics (`bytes` is left to the caller).
    pub(crate) fn finish(mut self, bounded: bool) -> Result<ReadStats> {
        if bounded {
            self.flush()?;
        } else {
            self.flush_unbounded()?;
        }
        Ok(ReadStats {
            points: self.points,
            skipped_nonfinite: self.skipped,
            bytes: 0,
            bounds: (!self.bounds.is_empty()).then_some(self.bounds),
        })
    }
}

/// Merges the statistics of reads of disjoint parts of a file.
pub(crate) fn merge_stats(parts: &[ReadStats]) -> ReadStats {
    let mut out = ReadStats::default();
    let mut b = Bounds::empty();
    for s in parts {
        out.points += s.points;
        out.skipped_nonfinite += s.skipped_nonfinite;
        out.bytes += s.bytes;
        if let Some(sb) = &s.bounds {
            b.union(sb);
        }
    }
    out.bounds = (!b.is_empty()).then_some(b);
    out
}

/// SplitMix64: a tiny seeded generator for reproducible sampling.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform integer in `0..n` (n > 0).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }
}

/// Reservoir sampling (Algorithm R): a uniform sample of a stream of unknown length.
pub(crate) struct Reservoir {
    cap: usize,
    seen: u64,
    points: Vec<DVec3>,
    rng: SplitMix,
}

impl Reservoir {
    /// A reservoir holding at most `cap` points.
    pub(crate) fn new(cap: usize, seed: u64) -> Self {
        Reservoir {
            cap,
            seen: 0,
            points: Vec::with_capacity(cap.min(1 << 20)),
            rng: SplitMix(seed),
        }
    }

    /// Offers one point.
    pub(crate) fn offer(&mut self, p: DVec3) {
        self.seen += 1;
        if self.points.len() < self.cap {
            self.points.push(p);
        } else {
            let j = self.rng.below(self.seen);
            if (j as usize) < self.cap {
                self.points[j as usize] = p;
            }
        }
    }

    /// The sample.
    pub(crate) fn finish(self) -> PointSample {
        PointSample {
            points: self.points,
            population: self.seen,
        }
    }
}
