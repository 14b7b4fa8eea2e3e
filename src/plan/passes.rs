//! The read passes of planning: pass 0's scan and pass 1's count, on one
//! thread (teeing the decoded points into the cache) or on every thread
//! (one histogram per part of the file, hashing the input behind the
//! readers).

use glam::DVec3;

use super::histogram::Histogram;
use super::{Planner, Reading, Slabs};
use crate::progress::Progress;
use crate::source::cache::RawPointWriter;
use crate::source::hash::{combine_digests, ShareHasher};
use crate::source::{ParChunkSink, PointSource, ReadStats, CHUNK_POINTS};
use crate::Result;

/// Starts a pass over `src` on `progress` (bytes per point from the file
/// size and the header's count, for the bytes shown).
fn begin_pass(src: &dyn PointSource, name: &str, progress: &Progress) {
    let info = src.info();
    let bpp = match info.point_count {
        Some(n) if n > 0 => info.file_size as f64 / n as f64,
        _ => 0.0,
    };
    progress.begin_pass(name, info.point_count, bpp);
}

impl Planner {
    /// One read pass over `src`, feeding chunks to `f`, optionally teeing them
    /// into the decoded-point cache.
    pub(super) fn read_pass(
        &self,
        src: &dyn PointSource,
        name: &str,
        tee: Option<&mut RawPointWriter>,
        progress: &Progress,
        f: &mut dyn FnMut(&[DVec3]),
    ) -> Result<ReadStats> {
        begin_pass(src, name, progress);
        let mut tee = tee;
        let st = src.read(CHUNK_POINTS, &mut |c: &[DVec3]| {
            crate::signals::check()?;
            if let Some(w) = tee.as_deref_mut() {
                w.write(c)?;
            }
            f(c);
            progress.advance(c.len() as u64);
            Ok(())
        })?;
        progress.end_pass();
        Ok(st)
    }

    /// [`Planner::read_pass`] on all threads, chunks in any order (no tee).
    fn read_pass_parallel(
        &self,
        src: &dyn PointSource,
        name: &str,
        progress: &Progress,
        f: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        begin_pass(src, name, progress);
        let st = src.read_parallel(CHUNK_POINTS, self.threads, &|c: &[DVec3]| {
            crate::signals::check()?;
            f(c)?;
            progress.advance(c.len() as u64);
            Ok(())
        })?;
        progress.end_pass();
        Ok(st)
    }

    /// Pass 1 on one thread per part of `src` ([`PointSource::read_part`]):
    /// one histogram per part.
    fn count_parts(
        &self,
        src: &dyn PointSource,
        slabs: Slabs<'_>,
        hash: bool,
        progress: &Progress,
    ) -> Result<(ReadStats, Vec<Histogram>, Option<u64>)> {
        let Slabs {
            tiling,
            normal,
            clamp,
        } = slabs;
        begin_pass(src, "pass 1 count", progress);
        let parts = self.threads;
        // with `hash`, each thread also hashes its share of the mapped file
        // a little behind its reader (`ShareHasher`), while the bytes are in
        // cache: the resume fingerprint's content hash at almost no cost
        let bytes = if hash { src.mapped_bytes() } else { None };
        let per_part = src
            .info()
            .point_count
            .map(|n| (n / parts as u64).max(1) as f64);
        type Counted = (ReadStats, Histogram, Option<Vec<u64>>);
        let results: Vec<Result<Counted>> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..parts)
                .map(|p| {
                    crate::error::spawn_scoped(s, "a counting thread", move || {
                        let mut h = Histogram::new(tiling, clamp)?;
                        let mut hasher = bytes.map(|b| ShareHasher::new(b, p, parts));
                        let mut seen = 0u64;
                        let st = src.read_part(p, parts, CHUNK_POINTS, &mut |c: &[DVec3]| {
                            crate::signals::check()?;
                            h.add(tiling, normal, c);
                            progress.advance(c.len() as u64);
                            seen += c.len() as u64;
                            if let (Some(hs), Some(n)) = (hasher.as_mut(), per_part) {
                                hs.advance(seen as f64 / n);
                            }
                            Ok(())
                        })?;
                        Ok((st, h, hasher.map(ShareHasher::finish)))
                    })
                })
                .collect();
            hs.into_iter()
                .map(|h| h.and_then(|h| crate::error::join_pass_thread(h, "a counting thread")))
                .collect()
        });
        progress.end_pass();
        let mut stats = Vec::with_capacity(parts);
        let mut hists = Vec::with_capacity(parts);
        let mut digests = Vec::new();
        for r in results {
            let (st, h, d) = r?;
            stats.push(st);
            hists.push(h);
            digests.extend(d.unwrap_or_default());
        }
        let content = bytes.map(|b| combine_digests(b.len() as u64, digests));
        Ok((crate::source::merge_stats(&stats), hists, content))
    }

    /// Pass 1 over `source` (or the decoded cache `reread` once it exists):
    /// the histogram over `tiling`, on one thread when the decoded points
    /// are teed into the cache, else on every thread (`part_counts` gets each
    /// part's counts when the source reads by parts).
    pub(super) fn count_pass(
        &self,
        source: &dyn PointSource,
        reading: &mut Reading,
        tee: Option<&mut RawPointWriter>,
        slabs: Slabs<'_>,
        progress: &Progress,
    ) -> Result<(ReadStats, Histogram)> {
        let Slabs {
            tiling,
            normal,
            clamp,
        } = slabs;
        let Reading {
            reread,
            part_counts,
            content,
        } = reading;
        let mut h = Histogram::new(tiling, clamp)?;
        let src: &dyn PointSource = match reread.as_ref() {
            Some(r) => r,
            None => source,
        };
        *part_counts = None;
        let st = match tee {
            // the decoded points are written in order: one thread
            Some(w) => self.read_pass(src, "pass 1 count", Some(w), progress, &mut |c| {
                h.add(tiling, normal, c)
            })?,
            // one histogram per part, kept for the parallel binning
            None if self.threads > 1 && src.can_read_parts() => {
                // the input itself (not the decoded cache), hashed once
                let hash = reread.is_none() && content.is_none();
                let (st, parts, hashed) = self.count_parts(src, slabs, hash, progress)?;
                if hashed.is_some() {
                    *content = hashed;
                }
                for part in &parts {
                    h.merge(part);
                }
                *part_counts = Some(parts.into_iter().map(|p| p.counts).collect());
                st
            }
            // each chunk counted under a lock (a histogram per chunk would
            // allocate and merge one counter per slice for every chunk)
            None => {
                let shared = std::sync::Mutex::new(&mut h);
                self.read_pass_parallel(src, "pass 1 count", progress, &|c: &[DVec3]| {
                    shared
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .add(tiling, normal, c);
                    Ok(())
                })?
            }
        };
        Ok((st, h))
    }
}
