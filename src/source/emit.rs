//! Reader machinery shared by every format: the chunk buffer that feeds a
//! sink (with bounds and the non-finite count), and a seeded reservoir sampler.

use glam::DVec3;

use super::kernels::Probe;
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

/// Statistics of a read that fills its own chunk buffers (the fast binary
/// paths): drops non-finite points from a filled chunk and tracks bounds.
#[derive(Debug, Default)]
pub(crate) struct ChunkStats {
    pub(crate) points: u64,
    pub(crate) skipped: u64,
    lo: Option<DVec3>,
    hi: Option<DVec3>,
}

impl ChunkStats {
    /// Removes non-finite points from `buf` (counting them) and updates bounds.
    #[inline]
    pub(crate) fn take(&mut self, buf: &mut Vec<DVec3>) {
        // `v * 0` is 0 for finite v and NaN otherwise (a sum of finite values
        // may overflow to inf, which also gives NaN: then the slow filter runs,
        // which is still correct): one branch-free pass
        // tells whether the chunk needs filtering.
        let mut probe = 0.0f64;
        for p in buf.iter() {
            probe += (p.x + p.y + p.z) * 0.0;
        }
        if probe != 0.0 {
            let before = buf.len();
            buf.retain(|p| p.is_finite());
            self.skipped += (before - buf.len()) as u64;
        }
        self.take_finite(buf);
    }

    /// [`ChunkStats::take`] for a chunk filled by one of the
    /// [`super::kernels`] loops: a clean probe already holds the chunk's
    /// bounds; any other chunk goes through the exact filter, which moves the
    /// finite points to the front. Returns how many points are kept.
    #[inline]
    pub(crate) fn take_probed(&mut self, buf: &mut [DVec3], probe: &Probe) -> usize {
        if probe.clean() {
            self.points += buf.len() as u64;
            self.lo = Some(self.lo.map_or(probe.lo, |l| l.min(probe.lo)));
            self.hi = Some(self.hi.map_or(probe.hi, |h| h.max(probe.hi)));
            return buf.len();
        }
        let mut kept = 0;
        for i in 0..buf.len() {
            if buf[i].is_finite() {
                buf[kept] = buf[i];
                kept += 1;
            }
        }
        self.skipped += (buf.len() - kept) as u64;
        self.take_finite(&buf[..kept]);
        kept
    }

    /// Updates bounds for a chunk known to hold only finite points.
    #[inline]
    pub(crate) fn take_finite(&mut self, buf: &[DVec3]) {
        let Some(first) = buf.first() else { return };
        // Plain comparisons (the values are finite) compile to min/max
        // instructions without NaN handling.
        let (mut l, mut h) = (first.to_array(), first.to_array());
        for p in buf {
            let a = p.to_array();
            for k in 0..3 {
                l[k] = if a[k] < l[k] { a[k] } else { l[k] };
                h[k] = if a[k] > h[k] { a[k] } else { h[k] };
            }
        }
        let (lo, hi) = (DVec3::from_array(l), DVec3::from_array(h));
        self.points += buf.len() as u64;
        self.lo = Some(self.lo.map_or(lo, |l| l.min(lo)));
        self.hi = Some(self.hi.map_or(hi, |h| h.max(hi)));
    }

    /// The final statistics.
    pub(crate) fn finish(self, bytes: u64) -> ReadStats {
        let bounds = match (self.lo, self.hi) {
            (Some(lo), Some(hi)) => Some(Bounds {
                min: lo.to_array(),
                max: hi.to_array(),
            }),
            _ => None,
        };
        ReadStats {
            points: self.points,
            skipped_nonfinite: self.skipped,
            bytes,
            bounds,
        }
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
