//! Decoding a fixed-size chunk table straight from the mapping: one `laz`
//! sequential decoder per thread, chunks handed to the sink in file order
//! ([`LazSource::decode_chunks`], for `read`) or in any order
//! ([`LazSource::decode_chunks_unordered`], for `read_parallel`).

use super::*;

impl LazSource {
    /// Decodes the chunks in file order for [`PointSource::read`]: on the
    /// calling thread, or on `threads` threads of their own, chunk `c` on
    /// thread `c mod threads`, each chunk as soon as its thread is free (no
    /// join between batches, where the threads would wait for the one that
    /// drew the slowest chunk). The pieces are handed to the sink in file
    /// order, from one bounded channel per thread holding up to
    /// [`pieces_ahead`] pieces: enough for a thread to decode its next chunks
    /// while the sink takes the other threads' chunks (with room for fewer,
    /// the threads wait on the sink, see BENCHMARKS.md). The emitted pieces'
    /// buffers go back to their thread for its next piece.
    pub(super) fn decode_chunks(
        &self,
        vlr: &laz::LazVlr,
        spans: &[ChunkSpan],
        threads: usize,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
        let job = ChunkDecoding::new(self, vlr, chunk_points);
        let threads = threads.min(spans.len()).max(1);
        let mut st = ChunkStats::default();
        // hands a piece of chunk `c` to the sink and returns its buffer
        let mut emit = |c: usize, got: std::result::Result<Piece, String>| -> Result<Vec<DVec3>> {
            let Piece { mut pts, probe } = got.map_err(|e| job.error(&spans[c], c, &e))?;
            let kept = st.take_probed(&mut pts, &probe);
            if kept > 0 {
                sink(&pts[..kept])?;
            }
            Ok(pts)
        };
        if threads == 1 {
            let mut dec = job.decoder();
            let (mut raw, mut buf) = (Vec::new(), Vec::new());
            for (c, span) in spans.iter().enumerate() {
                let sought = job.seek(&mut dec, span);
                for (n, last) in job.pieces(span) {
                    let got = sought.clone().and_then(|()| {
                        job.decode(&mut dec, n, last, &mut raw, std::mem::take(&mut buf))
                    });
                    buf = emit(c, got)?;
                }
            }
        } else {
            let ahead = pieces_ahead(spans, job.piece, threads);
            std::thread::scope(|scope| -> Result<()> {
                let mut rxs = Vec::with_capacity(threads);
                // per thread, the emitted pieces' buffers going back to it
                let mut backs = Vec::with_capacity(threads);
                for t in 0..threads {
                    let (tx, rx) = crossbeam_channel::bounded(ahead);
                    let (back_tx, back_rx) = crossbeam_channel::bounded::<Vec<DVec3>>(ahead + 1);
                    rxs.push(rx);
                    backs.push(back_tx);
                    let job = &job;
                    // a thread that cannot start is an error (the scope
                    // joins the ones started, whose channels close)
                    crate::error::spawn_scoped(scope, "a LAZ decoding thread", move || {
                        let mut dec = job.decoder();
                        let mut raw = Vec::new();
                        for span in spans.iter().skip(t).step_by(threads) {
                            let sought = job.seek(&mut dec, span);
                            for (n, last) in job.pieces(span) {
                                let buf = back_rx.try_recv().unwrap_or_default();
                                let r = sought
                                    .clone()
                                    .and_then(|()| job.decode(&mut dec, n, last, &mut raw, buf));
                                let failed = r.is_err();
                                // a closed channel: the reader stopped
                                if tx.send(r).is_err() || failed {
                                    return;
                                }
                            }
                        }
                    })?;
                }
                for (c, span) in spans.iter().enumerate() {
                    for _ in job.pieces(span) {
                        let got = rxs[c % threads]
                            .recv()
                            .map_err(|_| "a LAZ decoding thread stopped".to_string())
                            .and_then(|r| r);
                        let buf = emit(c, got)?;
                        // a full return channel: the thread has enough; drop it
                        let _ = backs[c % threads].try_send(buf);
                    }
                }
                Ok(())
            })?;
        }
        Ok(st.finish(self.point_bytes()))
    }

    /// Decodes the chunks for [`PointSource::read_parallel`], whose sink
    /// takes chunks from any thread in any order: each of `threads` threads
    /// takes the next chunk not yet taken, decodes it and hands its pieces to
    /// the sink itself. No thread waits for another (nor for the sink on
    /// another thread), and the points never move between cores. The first
    /// error (the sink's, or the decoder's on the earliest failing chunk)
    /// stops every thread at its next chunk.
    pub(super) fn decode_chunks_unordered(
        &self,
        vlr: &laz::LazVlr,
        spans: &[ChunkSpan],
        threads: usize,
        chunk_points: usize,
        sink: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        let job = ChunkDecoding::new(self, vlr, chunk_points);
        let threads = threads.min(spans.len()).max(1);
        let next = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        // one thread's share: its statistics, or the chunk it failed on and why
        let work = || -> std::result::Result<ReadStats, (usize, Error)> {
            let mut dec = job.decoder();
            let (mut raw, mut buf) = (Vec::new(), Vec::new());
            let mut st = ChunkStats::default();
            while !stop.load(Ordering::Relaxed) {
                let c = next.fetch_add(1, Ordering::Relaxed);
                let Some(span) = spans.get(c) else { break };
                let fail = |e: Error| {
                    stop.store(true, Ordering::Relaxed);
                    (c, e)
                };
                job.seek(&mut dec, span)
                    .map_err(|e| fail(job.error(span, c, &e)))?;
                for (n, last) in job.pieces(span) {
                    let Piece { mut pts, probe } = job
                        .decode(&mut dec, n, last, &mut raw, std::mem::take(&mut buf))
                        .map_err(|e| fail(job.error(span, c, &e)))?;
                    let kept = st.take_probed(&mut pts, &probe);
                    if kept > 0 {
                        sink(&pts[..kept]).map_err(fail)?;
                    }
                    buf = pts;
                }
            }
            Ok(st.finish(0))
        };
        let results: Vec<std::result::Result<ReadStats, (usize, Error)>> =
            std::thread::scope(|scope| {
                let handles: Vec<_> = (0..threads)
                    .map(|_| crate::error::spawn_scoped(scope, "a LAZ decoding thread", work))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        h.map_err(|e| (usize::MAX, e))?.join().unwrap_or_else(|_| {
                            Err((
                                usize::MAX,
                                Error::bad_input(
                                    self.path(),
                                    None,
                                    "a LAZ decoding thread panicked",
                                    "this is a bug in xsect; please report it with the file",
                                ),
                            ))
                        })
                    })
                    .collect()
            });
        let mut parts = Vec::with_capacity(results.len());
        let mut first_error: Option<(usize, Error)> = None;
        for r in results {
            match r {
                Ok(st) => parts.push(st),
                Err((c, e)) => {
                    if first_error.as_ref().is_none_or(|(f, _)| c < *f) {
                        first_error = Some((c, e));
                    }
                }
            }
        }
        if let Some((_, e)) = first_error {
            return Err(e);
        }
        let mut stats = merge_stats(&parts);
        stats.bytes = self.point_bytes();
        Ok(stats)
    }
}

/// What every decoding thread of [`LazSource::decode_chunks`] and
/// [`LazSource::decode_chunks_unordered`] needs: the mapped file, the laszip
/// VLR, the record layout and the piece size. A chunk is decoded in pieces of
/// at most the reader's chunk of points, so memory does not depend on the
/// chunk size the file declares, and each piece is converted to world
/// coordinates on the thread that decoded it.
pub(super) struct ChunkDecoding<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    vlr: &'a laz::LazVlr,
    point_offset: u64,
    /// Bytes per decompressed record.
    rl: usize,
    scale: [f64; 3],
    offset: [f64; 3],
    /// Points per piece.
    piece: u64,
    /// The header, for its bounds in messages.
    raw: &'a crate::source::las::raw::RawHeader,
    /// Where decoded points must lie ([`header_box`]).
    bounds: Option<(DVec3, DVec3)>,
    /// True for the layered compressor (point formats 6–10), whose chunks
    /// are read whole by their layer sizes.
    layered: bool,
}

impl<'a> ChunkDecoding<'a> {
    fn new(src: &'a LazSource, vlr: &'a laz::LazVlr, chunk_points: usize) -> Self {
        ChunkDecoding {
            path: src.path(),
            bytes: &src.bytes,
            vlr,
            point_offset: src.layout.point_offset,
            rl: vlr.items_size() as usize,
            scale: src.layout.raw.scale,
            offset: src.layout.raw.offset,
            piece: chunk_points.clamp(1, 1 << 24) as u64,
            raw: &src.layout.raw,
            bounds: header_box(&src.layout.raw),
            layered: src.layered,
        }
    }

    /// A sequential decoder over the mapped file, which seeks to each chunk
    /// by the chunk table (no copy of the input).
    fn decoder(&self) -> std::result::Result<ChunkDecoder<'a>, String> {
        let mut cur = Cursor::new(self.bytes);
        cur.set_position(self.point_offset);
        catch_unwind(AssertUnwindSafe(|| {
            laz::LasZipDecompressor::new(cur, self.vlr.clone())
        }))
        .map_err(|_| "the LAZ decoder crashed on the chunk table".to_string())?
        .map_err(|e| e.to_string())
    }

    /// Moves `dec` to the first point of `span`.
    fn seek(
        &self,
        dec: &mut std::result::Result<ChunkDecoder<'a>, String>,
        span: &ChunkSpan,
    ) -> std::result::Result<(), String> {
        let d = dec.as_mut().map_err(|e| e.clone())?;
        catch_unwind(AssertUnwindSafe(|| d.seek(span.first)))
            .map_err(|_| "the LAZ decoder crashed (corrupt compressed data)".to_string())?
            .map_err(|e| e.to_string())
    }

    /// The pieces of a chunk: each one's point count, and for the last one
    /// the chunk itself, whose byte count [`ChunkDecoding::decode`] checks
    /// once its points are decoded.
    fn pieces<'s>(
        &self,
        span: &'s ChunkSpan,
    ) -> impl Iterator<Item = (usize, Option<&'s ChunkSpan>)> + use<'s> {
        let (n, piece) = (span.entry.point_count, self.piece);
        (0..n).step_by(piece as usize).map(move |a| {
            let k = (n - a).min(piece);
            (k as usize, (a + k == n).then_some(span))
        })
    }

    /// The next `n` points of the chunk being decoded: decompressed into the
    /// thread's `raw` records, then converted into `pts`. Both buffers are
    /// reused from piece to piece (a fresh buffer per piece costs a page
    /// fault per 4 KiB, and its release an unmap that stalls the other
    /// threads' faults).
    ///
    /// After the last piece of a chunk (`last`), the decoder must have read
    /// the chunk's bytes as the chunk table counts them: a layered chunk
    /// (point formats 6–10) exactly, a point-wise one up to the few bytes
    /// the arithmetic coder pads its end with ([`CHUNK_END_SLACK`]). Corrupt
    /// compressed data derails the decoder, which then reads more or fewer
    /// bytes than were written, even when every point it makes up lies
    /// inside the header's bounds (or the bounds are unusable).
    fn decode(
        &self,
        dec: &mut std::result::Result<ChunkDecoder<'a>, String>,
        n: usize,
        last: Option<&ChunkSpan>,
        raw: &mut Vec<u8>,
        mut pts: Vec<DVec3>,
    ) -> std::result::Result<Piece, String> {
        let d = dec.as_mut().map_err(|e| e.clone())?;
        raw.resize(n * self.rl, 0);
        catch_unwind(AssertUnwindSafe(|| d.decompress_many(raw)))
            .map_err(|_| "the LAZ decoder crashed (corrupt compressed data)".to_string())?
            .map_err(|e| e.to_string())?;
        pts.resize(n, DVec3::ZERO);
        let probe = kernels::las_xyz(raw, self.rl, self.scale, self.offset, &mut pts);
        if let Some(what) = outside_bounds(self.bounds, &probe, &pts, self.raw) {
            return Err(what);
        }
        if let Some(span) = last {
            let read = dec
                .as_ref()
                .map_or(0, |d| d.get().position())
                .saturating_sub(span.start);
            let want = span.entry.byte_count;
            let slack = if self.layered { 0 } else { CHUNK_END_SLACK };
            if read > want || want - read > slack {
                // the last chunk's count is what the header's count leaves
                let count = if span.first + span.entry.point_count == self.raw.point_count() {
                    format!(
                        ", or the header's point count ({}, which leaves this chunk {} points) is wrong",
                        self.raw.point_count(),
                        span.entry.point_count
                    )
                } else {
                    String::new()
                };
                return Err(format!(
                    "decoding its points read {read} bytes, but the chunk table says the chunk holds {want}: the compressed data is corrupt{count}"
                ));
            }
        }
        Ok(Piece { pts, probe })
    }

    /// The error for chunk `c` (`span`) failing with `what`.
    fn error(&self, span: &ChunkSpan, c: usize, what: &str) -> Error {
        Error::bad_input(
            self.path,
            Some(Location::Byte(span.start)),
            format!(
                "LAZ decoding failed in chunk {c} (points {} to {}): {what}",
                span.first,
                span.first + span.entry.point_count
            ),
            "the LAZ file is corrupt or incomplete: copy it again, or re-compress it with laszip/`pdal translate`",
        )
    }
}

/// A decoded piece of a chunk: its points in world coordinates and what the
/// conversion saw of them.
pub(super) struct Piece {
    pts: Vec<DVec3>,
    probe: kernels::Probe,
}

/// Pieces of `piece` (≥ 1) points each of `threads` (≥ 1) decoding threads may hold
/// ready ahead of the sink: the pieces of the largest chunk and one more, so
/// that a thread can decode its whole next chunk while the sink is busy with
/// the other threads' chunks; at least 2, and together at most
/// [`AHEAD_BYTES`] of points.
pub(super) fn pieces_ahead(spans: &[ChunkSpan], piece: u64, threads: usize) -> usize {
    let largest = spans.iter().map(|s| s.entry.point_count).max().unwrap_or(0);
    let want = largest.div_ceil(piece) + 1;
    let cap = AHEAD_BYTES / threads as u64 / (piece * std::mem::size_of::<DVec3>() as u64);
    want.min(cap).max(2) as usize
}

/// At most this many bytes at the end of a point-wise compressed chunk
/// (point formats 0–5) are left unread by the decoder: the arithmetic
/// encoder ends a chunk with up to a few bytes that only keep the decoder
/// from reading past it.
pub(super) const CHUNK_END_SLACK: u64 = 4;

/// The sequential laszip decoder over the mapped file.
pub(super) type ChunkDecoder<'a> = laz::LasZipDecompressor<'a, Cursor<&'a [u8]>>;

/// The most point memory the decoding threads of
/// [`LazSource::decode_chunks`] hold ready ahead of the sink together
/// ([`pieces_ahead`]): 8 MiB, against a default LAZ chunk of 50,000 points
/// (1.2 MB of points).
pub(super) const AHEAD_BYTES: u64 = 8 << 20;
