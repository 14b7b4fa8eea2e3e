//! Uncompressed LAS: point records hand-parsed straight from the memory
//! mapping (x, y, z are the first 12 bytes of every point format), converted
//! to world coordinates as `X * scale + offset` in f64.
//!
//! The header checks in [`LasLayout::parse`] guarantee that every declared
//! record lies inside the file and that every converted coordinate is finite,
//! so the hot loop has no per-point checks besides the slice bounds.

use std::path::Path;

use glam::DVec3;

use super::LasLayout;
use crate::source::emit::{merge_stats, ChunkStats, SplitMix};
use crate::source::kernels;
use crate::source::{
    ChunkSink, FileBytes, ParChunkSink, PointSample, PointSource, ReadStats, SourceDetails,
    SourceInfo,
};
use crate::Result;

/// An uncompressed LAS file.
#[derive(Debug)]
pub struct LasSource {
    info: SourceInfo,
    layout: LasLayout,
    bytes: FileBytes,
}

#[inline(always)]
fn i32_at(r: &[u8], o: usize) -> i32 {
    i32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]])
}

impl LasSource {
    /// Wraps a validated layout (see [`super::open`]).
    pub fn new(path: &Path, bytes: FileBytes, layout: LasLayout) -> Self {
        let info = layout.source_info(path, bytes.len_u64());
        LasSource {
            info,
            layout,
            bytes,
        }
    }

    /// The validated header.
    pub fn layout(&self) -> &LasLayout {
        &self.layout
    }

    /// The bytes of records `first..first + count`.
    fn records(&self, first: u64, count: u64) -> &[u8] {
        let rl = self.layout.record_length;
        let start = (self.layout.point_offset + first * rl) as usize;
        let end = start + (count * rl) as usize;
        &self.bytes[start..end]
    }

    #[inline(always)]
    fn to_world(&self, x: i32, y: i32, z: i32) -> DVec3 {
        let s = &self.layout.raw.scale;
        let o = &self.layout.raw.offset;
        DVec3::new(
            f64::from(x) * s[0] + o[0],
            f64::from(y) * s[1] + o[1],
            f64::from(z) * s[2] + o[2],
        )
    }

    /// Reads records `first..first + count` in chunks to `sink`.
    pub fn read_range(
        &self,
        first: u64,
        count: u64,
        chunk_points: usize,
        sink: &mut dyn FnMut(&[DVec3]) -> Result<()>,
    ) -> Result<ReadStats> {
        let rl = self.layout.record_length as usize;
        let cap = chunk_points.clamp(1, 1 << 24);
        let data = self.records(first, count);
        // Allocated (and zeroed) once; each chunk overwrites its front.
        let mut buf = vec![DVec3::ZERO; cap.min(count as usize)];
        let s = self.layout.raw.scale;
        let o = self.layout.raw.offset;
        let mut st = ChunkStats::default();
        for block in data.chunks(cap * rl) {
            let n = (block.len() / rl).min(buf.len());
            let out = &mut buf[..n];
            // One vectorised pass converts and probes the bounds.
            let probe = kernels::las_xyz(block, rl, s, o, out);
            let kept = st.take_probed(out, &probe);
            sink(&out[..kept])?;
        }
        Ok(st.finish(data.len() as u64))
    }
}
/// The fewest records a part of a parallel read gets (fewer parts then).
pub(crate) const MIN_PART_RECORDS: u64 = 1 << 16;

/// Part `part` of `parts` of `0..n` as `(first, count)`: the ranges
/// [`PointSource::read_part`] and `read_parallel` use (`None`: `n` makes
/// fewer parts).
pub(crate) fn part_range(n: u64, part: usize, parts: usize) -> Option<(u64, u64)> {
    split_ranges(n, parts, MIN_PART_RECORDS).get(part).copied()
}

/// Splits `0..n` into at most `parts` contiguous ranges of at least `min` items.
pub(crate) fn split_ranges(n: u64, parts: usize, min: u64) -> Vec<(u64, u64)> {
    let parts = (parts.max(1) as u64).min(n.div_ceil(min.max(1))).max(1);
    let per = n.div_ceil(parts);
    (0..parts)
        .map(|i| (i * per, (n.min((i + 1) * per)).saturating_sub(i * per)))
        .filter(|&(_, c)| c > 0 || n == 0)
        .collect()
}

impl PointSource for LasSource {
    fn info(&self) -> &SourceInfo {
        &self.info
    }

    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats> {
        self.read_range(0, self.layout.point_count, chunk_points, sink)
    }

    fn mapped_bytes(&self) -> Option<&[u8]> {
        Some(&self.bytes)
    }

    fn can_read_parts(&self) -> bool {
        true
    }

    fn read_part(
        &self,
        part: usize,
        parts: usize,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
        match part_range(self.layout.point_count, part, parts) {
            Some((first, count)) => self.read_range(first, count, chunk_points, sink),
            None => Ok(ReadStats::default()),
        }
    }

    fn read_parallel(
        &self,
        chunk_points: usize,
        threads: usize,
        sink: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        let ranges = split_ranges(self.layout.point_count, threads, MIN_PART_RECORDS);
        if ranges.len() <= 1 {
            return self.read(chunk_points, &mut |c: &[DVec3]| sink(c));
        }
        let results: Vec<Result<ReadStats>> = std::thread::scope(|s| {
            let handles: Vec<_> = ranges
                .iter()
                .map(|&(first, count)| {
                    crate::error::spawn_scoped(s, "a LAS reader thread", move || {
                        self.read_range(first, count, chunk_points, &mut |c| sink(c))
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h?.join().unwrap_or_else(|_| {
                        Err(crate::Error::bad_input(
                            self.path(),
                            None,
                            "a reader thread panicked",
                            "this is a bug in xsect; please report it with the file",
                        ))
                    })
                })
                .collect()
        });
        let mut parts = Vec::with_capacity(results.len());
        for r in results {
            parts.push(r?);
        }
        Ok(merge_stats(&parts))
    }

    fn sample(&self, max_points: usize, seed: u64) -> Result<PointSample> {
        let n = self.layout.point_count;
        if n <= max_points as u64 {
            let mut points = Vec::with_capacity(n as usize);
            self.read(1 << 16, &mut |c: &[DVec3]| {
                points.extend_from_slice(c);
                Ok(())
            })?;
            return Ok(PointSample {
                points,
                population: n,
            });
        }
        let mut rng = SplitMix(seed);
        let mut idx: Vec<u64> = (0..max_points).map(|_| rng.below(n)).collect();
        idx.sort_unstable();
        idx.dedup();
        let points = idx
            .iter()
            .map(|&i| {
                let r = self.records(i, 1);
                self.to_world(i32_at(r, 0), i32_at(r, 4), i32_at(r, 8))
            })
            .collect();
        Ok(PointSample {
            points,
            population: n,
        })
    }

    fn details(&self) -> SourceDetails {
        SourceDetails {
            warnings: self.layout.warnings.clone(),
            crs: self.layout.crs.clone(),
            record_length: Some(self.layout.record_length),
            random_access: true,
        }
    }
}
