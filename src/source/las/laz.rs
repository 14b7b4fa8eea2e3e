//! LASzip-compressed LAS (COPC files included) through the `las` crate's LAZ
//! reader, streamed chunk by chunk; x, y, z are taken from the decompressed
//! raw records and converted like uncompressed LAS.
//!
//! Before the `las`/`laz` crates see the file, [`LazSource::new`] checks the
//! laszip VLR (item sizes add up to the record length) and the chunk table
//! (its entry count is bounded by the bytes that hold it, its byte counts by
//! the file, its point counts by the header), so corrupt counts cannot drive
//! allocations. With a fixed-size chunk table at the start of the point
//! data (what laszip writes by default), the chunks are decoded straight from
//! the mapping by the `laz` crate's sequential decoder, one per thread, each
//! thread seeking to its chunks and converting its own pieces (at most the
//! reader's chunk of points) to world coordinates; no copy of the compressed
//! data. `read` hands the pieces over in file order through one bounded
//! channel per thread (`decode_chunks`); `read_parallel`, whose sink takes
//! chunks in any order from any thread, lets each thread take the next chunk
//! not yet taken and call the sink itself (`decode_chunks_unordered`): no
//! thread waits for another. Figures in BENCHMARKS.md. A variable-size table
//! (COPC) is decoded through the `las` crate's
//! parallel reader (`las` feature `laz-parallel`), which does its own chunk
//! bookkeeping; without a table (LAZ 1.0 point-wise files) decoding runs on
//! one thread.
//!
//! For layered chunks (point formats 6–10) the per-chunk layer sizes are
//! checked against the chunk's byte count too (the `laz` crate allocates each
//! layer by its declared size). The `las` crate is handed a view of the file
//! whose header counts only the VLRs really present and no EVLRs, so its own
//! header parse cannot allocate by a corrupt count either. Decoder panics
//! on corrupt payloads are caught and reported as errors.
//!
//! Known limit: without a chunk table (LAZ 1.0 point-wise files, or a lost
//! table) layered chunks cannot be located, so their layer sizes go unchecked.

use std::io::{Cursor, Read, Seek, SeekFrom};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glam::DVec3;
use las::{LazParallelism, PointDataBuilder, ReaderOptions};

use super::{is_laszip_vlr, LasLayout};
use crate::error::Location;
use crate::source::emit::{merge_stats, ChunkStats};
use crate::source::kernels;
use crate::source::{
    ChunkSink, FileBytes, ParChunkSink, PointSource, ReadStats, SourceDetails, SourceInfo,
};
use crate::{Error, Result};

/// A LAZ file.
#[derive(Debug)]
pub struct LazSource {
    info: SourceInfo,
    layout: LasLayout,
    bytes: FileBytes,
    /// Points per chunk (fixed-size chunk tables), for batching parallel decodes.
    chunk_size: u64,
    /// True when a valid chunk table allows parallel decoding.
    parallel_ok: bool,
    /// The laszip VLR and, per compressed chunk, its byte range in the file
    /// and its point count, when the file has points and a valid fixed-size
    /// chunk table whose offset is at the start of the point data: each chunk
    /// then decodes on its own ([`LazSource::decode_chunks`]).
    chunks: Option<(laz::LazVlr, Vec<ChunkSpan>)>,
    /// True for the layered compressor (3: point formats 6–10).
    layered: bool,
}

/// Where one compressed chunk lies and how many points it holds.
#[derive(Debug, Clone, Copy)]
struct ChunkSpan {
    /// Byte offset of the chunk in the file.
    start: u64,
    /// Index of its first point.
    first: u64,
    /// Its compressed size and point count.
    entry: laz::laszip::ChunkTableEntry,
}

/// The header's bounds widened by half a scale step (and a relative 1e-12)
/// for its rounding: every decoded point must lie inside. `None` when the
/// header sets no usable bounds (all six zero, non-finite or min > max):
/// then nothing is checked here (the run plans from the scanned extent).
fn header_box(raw: &super::raw::RawHeader) -> Option<(DVec3, DVec3)> {
    let (min, max) = (DVec3::from_array(raw.min), DVec3::from_array(raw.max));
    if !min.is_finite() || !max.is_finite() || min.cmpgt(max).any() {
        return None;
    }
    if min == DVec3::ZERO && max == DVec3::ZERO {
        return None;
    }
    let tol = DVec3::from_array(raw.scale).abs() * 0.5
        + DVec3::splat(1e-9)
        + min.abs().max(max.abs()) * 1e-12;
    Some((min - tol, max + tol))
}

/// When a decoded piece (`pts`, whose extent `probe` measured) holds a
/// point outside `bounds`: a sentence naming the first such point.
fn outside_bounds(
    bounds: Option<(DVec3, DVec3)>,
    probe: &kernels::Probe,
    pts: &[DVec3],
    raw: &super::raw::RawHeader,
) -> Option<String> {
    let (lo, hi) = bounds?;
    if !probe.lo.cmplt(lo).any() && !probe.hi.cmpgt(hi).any() {
        return None;
    }
    let p = pts
        .iter()
        .find(|p| p.cmplt(lo).any() || p.cmpgt(hi).any())?;
    Some(format!(
        "a point decodes to ({}, {}, {}), outside the header's bounds ({}, {}, {}) to ({}, {}, {}): the compressed data is corrupt",
        p.x, p.y, p.z, raw.min[0], raw.min[1], raw.min[2], raw.max[0], raw.max[1], raw.max[2]
    ))
}

fn le_u16(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}

/// The byte range and point count of every chunk of a fixed-size table
/// that holds points, the first starting at `data` (after the chunk-table
/// offset): `chunk_size` points each, the last chunk the rest.
fn chunk_spans(
    entries: &[laz::laszip::ChunkTableEntry],
    data: u64,
    chunk_size: u64,
    point_count: u64,
) -> Vec<ChunkSpan> {
    let mut spans = Vec::with_capacity(entries.len());
    let (mut at, mut left) = (data, point_count);
    for e in entries {
        if left == 0 {
            break;
        }
        let n = chunk_size.min(left);
        let mut entry = *e;
        entry.point_count = n;
        spans.push(ChunkSpan {
            start: at,
            first: point_count - left,
            entry,
        });
        at += e.byte_count;
        left -= n;
    }
    spans
}

impl LazSource {
    /// Checks the laszip VLR and chunk table of a compressed LAS layout.
    pub fn new(path: &Path, bytes: FileBytes, mut layout: LasLayout) -> Result<LazSource> {
        let bad = |at: u64, what: String| {
            Error::bad_input(
                path,
                Some(Location::Byte(at)),
                what,
                "the LAZ file is corrupt or incomplete: copy it again, or re-compress it with laszip/`pdal translate`",
            )
        };
        let Some(vlr) = layout.vlrs.iter().find(|v| is_laszip_vlr(v)).cloned() else {
            return Err(bad(
                104,
                "point format byte marks the points as LASzip-compressed, but there is no laszip VLR"
                    .into(),
            ));
        };
        let d = vlr.data(&bytes);
        if d.len() < 34 {
            return Err(bad(
                vlr.data_offset,
                format!("laszip VLR is {} bytes, at least 34 expected", d.len()),
            ));
        }
        let compressor = le_u16(d, 0);
        if compressor > 3 {
            return Err(bad(
                vlr.data_offset,
                format!("unknown LAZ compressor type {compressor}"),
            ));
        }
        let n_items = usize::from(le_u16(d, 32));
        if d.len() < 34 + 6 * n_items || n_items == 0 {
            return Err(bad(
                vlr.data_offset + 32,
                format!(
                    "laszip VLR declares {n_items} items but holds {} bytes",
                    d.len()
                ),
            ));
        }
        let item_bytes: u64 = (0..n_items)
            .map(|i| u64::from(le_u16(d, 34 + 6 * i + 2)))
            .sum();
        if item_bytes != layout.record_length {
            return Err(bad(
                vlr.data_offset + 34,
                format!(
                    "laszip items describe {item_bytes}-byte points but the header's record length is {}",
                    layout.record_length
                ),
            ));
        }
        let laz_vlr = laz::LazVlr::from_buffer(d)
            .map_err(|e| bad(vlr.data_offset, format!("unreadable laszip VLR: {e}")))?;
        // Variable-size chunks are told apart only by the chunk table; the
        // pointwise compressor (1) has neither chunks nor a table, so the
        // marker there is corruption (the `laz` decoder would panic on it).
        if compressor == 1 && laz_vlr.uses_variable_size_chunks() {
            return Err(bad(
                vlr.data_offset + 12,
                "laszip VLR declares variable-size chunks (chunk size 4294967295) for the pointwise compressor, which has no chunks".into(),
            ));
        }
        let chunk_size = if laz_vlr.uses_variable_size_chunks() {
            0
        } else {
            u64::from(laz_vlr.chunk_size())
        };
        // The decoder allocates a whole chunk: a chunk size beyond both the
        // point count and 1M points can only be corruption.
        if chunk_size > layout.point_count.max(1 << 20) {
            return Err(bad(
                vlr.data_offset + 12,
                format!(
                    "laszip VLR declares {chunk_size} points per chunk, more than the {} points of the file",
                    layout.point_count
                ),
            ));
        }
        let mut parallel_ok = false;
        let mut chunks = None;
        let len = bytes.len_u64();
        let s = layout.point_offset;
        if layout.point_count > 0 && (compressor == 2 || compressor == 3) {
            if s + 8 > len {
                return Err(bad(
                    s,
                    "the point data is missing (file ends at the chunk-table offset)".into(),
                ));
            }
            match chunk_table_offset(&bytes, s) {
                Some((t, at_start)) => {
                    let n = u64::from(u32::from_le_bytes([
                        bytes[t as usize + 4],
                        bytes[t as usize + 5],
                        bytes[t as usize + 6],
                        bytes[t as usize + 7],
                    ]));
                    if n > t - s || n > layout.point_count.saturating_add(1) {
                        return Err(bad(
                            t + 4,
                            format!(
                                "chunk table declares {n} chunks, more than the {} points / {} compressed bytes allow",
                                layout.point_count,
                                t - s
                            ),
                        ));
                    }
                    let mut cur = Cursor::new(&bytes[..]);
                    cur.set_position(s);
                    let table = catch_unwind(AssertUnwindSafe(|| {
                        laz::laszip::ChunkTable::read_from(&mut cur, &laz_vlr)
                    }))
                    .map_err(|_| bad(t, "corrupt chunk table (decoder crashed)".into()))?
                    .map_err(|e| bad(t, format!("corrupt chunk table: {e}")))?;
                    let entries = table.as_ref();
                    let total_bytes: u64 = entries.iter().map(|e| e.byte_count).sum();
                    if total_bytes > t - s {
                        return Err(bad(
                            t,
                            format!(
                                "chunk table's chunks hold {total_bytes} bytes, but only {} lie between the point data and the table",
                                t - s
                            ),
                        ));
                    }
                    if chunk_size == 0 {
                        let pts: u64 = entries.iter().map(|e| e.point_count).sum();
                        if pts != layout.point_count {
                            return Err(bad(
                                t,
                                format!(
                                    "chunk table's chunks hold {pts} points but the header declares {}",
                                    layout.point_count
                                ),
                            ));
                        }
                    } else if (entries.len() as u64).saturating_mul(chunk_size) < layout.point_count
                    {
                        return Err(bad(
                            107,
                            format!(
                                "header declares {} points but the {} chunks of {chunk_size} hold at most {}",
                                layout.point_count,
                                entries.len(),
                                entries.len() as u64 * chunk_size
                            ),
                        ));
                    }
                    if compressor == 3 {
                        // the points each chunk must hold: `chunk_size` each
                        // and the rest in the last, or the table's counts
                        let mut left = layout.point_count;
                        let counts: Vec<u64> = entries
                            .iter()
                            .map(|e| {
                                let n = if chunk_size > 0 {
                                    chunk_size.min(left)
                                } else {
                                    e.point_count.min(left)
                                };
                                left -= n;
                                n
                            })
                            .collect();
                        check_layered_chunks(
                            &bytes,
                            s + 8,
                            entries,
                            &counts,
                            d,
                            n_items,
                            layout.record_length,
                        )
                        .map_err(|(at, what)| bad(at, what))?;
                    }
                    parallel_ok = true;
                    // fixed-size chunks only: the sequential decoder's seek
                    // takes a point's place in its chunk as the index modulo
                    // that chunk's count, right only when all are equal
                    // (COPC's variable chunks keep the `las` crate's path)
                    if chunk_size > 0 && at_start {
                        chunks = Some((
                            laz_vlr.clone(),
                            chunk_spans(entries, s + 8, chunk_size, layout.point_count),
                        ));
                    }
                }
                None => layout
                    .warnings
                    .push("no LAZ chunk table: decoding runs on one thread".into()),
            }
        }
        let info = layout.source_info(path, len);
        Ok(LazSource {
            info,
            layout,
            bytes,
            chunk_size: chunk_size.max(1),
            parallel_ok,
            chunks,
            layered: compressor == 3,
        })
    }

    /// Bytes of the file from the point data on (`ReadStats::bytes`).
    fn point_bytes(&self) -> u64 {
        self.bytes.len_u64() - self.layout.point_offset
    }

    fn read_with(
        &self,
        threads: usize,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
        // (`chunks` is only set for a file with points)
        if let Some((vlr, spans)) = &self.chunks {
            return self.decode_chunks(vlr, spans, threads, chunk_points, sink);
        }
        let parallel = threads > 1;
        let path = self.path();
        let laz_err = |what: String| {
            Error::bad_input(
                path,
                None,
                what,
                "the LAZ file is corrupt or incomplete: copy it again, or re-compress it with laszip/`pdal translate`",
            )
        };
        if self.layout.point_count == 0 {
            return Ok(ReadStats::default());
        }
        let par = parallel && self.parallel_ok;
        let opts = ReaderOptions::default().with_laz_parallelism(if par {
            LazParallelism::Yes
        } else {
            LazParallelism::No
        });
        let cursor = SanitizedFile::new(self.bytes.clone(), &self.layout);
        let mut reader = catch_unwind(AssertUnwindSafe(|| las::Reader::with_options(cursor, opts)))
            .map_err(|_| laz_err("the LAZ reader crashed on this file's header".into()))?
            .map_err(|e| laz_err(format!("cannot open the LAZ stream: {e}")))?;
        let batch = if par {
            (self.chunk_size.min(1 << 20) * threads as u64).max(chunk_points as u64)
        } else {
            (chunk_points as u64).clamp(1, 1 << 20)
        };
        let mut pd = PointDataBuilder::new().for_header(reader.header()).build();
        let (scale, offset) = (self.layout.raw.scale, self.layout.raw.offset);
        let bounds = header_box(&self.layout.raw);
        let piece = chunk_points.clamp(1, 1 << 24);
        let mut st = ChunkStats::default();
        let mut buf = Vec::new();
        let mut done = 0u64;
        // Our header parse is authoritative for the count (the `las` crate
        // may prefer the other of the legacy / 64-bit counts).
        while done < self.layout.point_count {
            let want = batch.min(self.layout.point_count - done);
            let n = catch_unwind(AssertUnwindSafe(|| reader.fill_points(want, &mut pd)))
                .map_err(|_| {
                    laz_err(format!(
                        "the LAZ decoder crashed after {done} points (corrupt compressed data)"
                    ))
                })?
                .map_err(|e| laz_err(format!("LAZ decoding failed after {done} points: {e}")))?;
            if n == 0 {
                break;
            }
            let rl = pd.record_len();
            let n = n.min(want);
            for block in pd.raw_bytes()[..n as usize * rl].chunks(piece * rl) {
                buf.resize(block.len() / rl, DVec3::ZERO);
                let probe = kernels::las_xyz(block, rl, scale, offset, &mut buf);
                if let Some(what) = outside_bounds(bounds, &probe, &buf, &self.layout.raw) {
                    return Err(laz_err(format!(
                        "LAZ decoding failed after {done} points: {what}"
                    )));
                }
                let kept = st.take_probed(&mut buf, &probe);
                if kept > 0 {
                    sink(&buf[..kept])?;
                }
            }
            done += n;
        }
        if done < self.layout.point_count {
            return Err(Error::bad_input(
                path,
                None,
                format!(
                    "the LAZ stream ended after {done} of the {} points the header declares",
                    self.layout.point_count
                ),
                "the file is incomplete: copy it again",
            ));
        }
        Ok(st.finish(self.point_bytes()))
    }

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
    fn decode_chunks(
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
    fn decode_chunks_unordered(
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
struct ChunkDecoding<'a> {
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
    raw: &'a super::raw::RawHeader,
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
struct Piece {
    pts: Vec<DVec3>,
    probe: kernels::Probe,
}

/// Pieces of `piece` (≥ 1) points each of `threads` (≥ 1) decoding threads may hold
/// ready ahead of the sink: the pieces of the largest chunk and one more, so
/// that a thread can decode its whole next chunk while the sink is busy with
/// the other threads' chunks; at least 2, and together at most
/// [`AHEAD_BYTES`] of points.
fn pieces_ahead(spans: &[ChunkSpan], piece: u64, threads: usize) -> usize {
    let largest = spans.iter().map(|s| s.entry.point_count).max().unwrap_or(0);
    let want = largest.div_ceil(piece) + 1;
    let cap = AHEAD_BYTES / threads as u64 / (piece * std::mem::size_of::<DVec3>() as u64);
    want.min(cap).max(2) as usize
}

/// At most this many bytes at the end of a point-wise compressed chunk
/// (point formats 0–5) are left unread by the decoder: the arithmetic
/// encoder ends a chunk with up to a few bytes that only keep the decoder
/// from reading past it.
const CHUNK_END_SLACK: u64 = 4;

/// The sequential laszip decoder over the mapped file.
type ChunkDecoder<'a> = laz::LasZipDecompressor<'a, Cursor<&'a [u8]>>;

/// The most point memory the decoding threads of
/// [`LazSource::decode_chunks`] hold ready ahead of the sink together
/// ([`pieces_ahead`]): 8 MiB, against a default LAZ chunk of 50,000 points
/// (1.2 MB of points).
const AHEAD_BYTES: u64 = 8 << 20;

/// Checks the layer sizes at the start of every layered chunk (point formats
/// 6–10): `[first point, record_length bytes][u32 count][u32 size per layer]`
/// must fit in the chunk, so no layer size can drive an allocation; and the
/// chunk's own point count must be `counts[i]`, what the header's point count
/// and the chunk table leave for it (a header declaring more points than the
/// chunks hold would otherwise decode garbage points past a chunk's end).
fn check_layered_chunks(
    bytes: &[u8],
    first_chunk: u64,
    entries: &[laz::laszip::ChunkTableEntry],
    counts: &[u64],
    vlr: &[u8],
    n_items: usize,
    record_length: u64,
) -> std::result::Result<(), (u64, String)> {
    let mut layers = 0u64;
    for i in 0..n_items {
        let ty = le_u16(vlr, 34 + 6 * i);
        let size = le_u16(vlr, 34 + 6 * i + 2);
        layers += match ty {
            10 => 9,
            11 | 13 => 1,
            12 => 2,
            14 => u64::from(size),
            _ => return Ok(()), // not a layered item: nothing to check here
        };
    }
    let head = record_length + 4 + 4 * layers;
    let mut at = first_chunk;
    for (i, e) in entries.iter().enumerate() {
        if e.byte_count == 0 {
            continue;
        }
        let end = at + e.byte_count;
        if at + head > end || end > bytes.len() as u64 {
            return Err((
                at,
                format!(
                    "LAZ chunk {i} ({} bytes) is too short for its layer table",
                    e.byte_count
                ),
            ));
        }
        let mut p = (at + record_length) as usize;
        let holds = u64::from(u32::from_le_bytes([
            bytes[p],
            bytes[p + 1],
            bytes[p + 2],
            bytes[p + 3],
        ]));
        let want = counts.get(i).copied().unwrap_or(0);
        if holds != want {
            return Err((
                at,
                format!(
                    "LAZ chunk {i} holds {holds} points, but the header's point count and the chunk table give it {want}"
                ),
            ));
        }
        p += 4;
        let mut sum = 0u64;
        for _ in 0..layers {
            sum += u64::from(u32::from_le_bytes([
                bytes[p],
                bytes[p + 1],
                bytes[p + 2],
                bytes[p + 3],
            ]));
            p += 4;
        }
        if at + head + sum > end {
            return Err((
                at,
                format!(
                    "LAZ chunk {i}: its layers declare {sum} bytes but the chunk holds {}",
                    e.byte_count - head
                ),
            ));
        }
        at = end;
    }
    Ok(())
}

/// The file as the `las` crate sees it: the header's VLR count replaced by
/// the number of VLRs really present and the EVLR count set to 0, so the
/// crate's own header parse cannot be driven by a corrupt count (it
/// allocates VLR/EVLR payloads by their declared lengths).
#[derive(Debug)]
struct SanitizedFile {
    bytes: FileBytes,
    header: Vec<u8>,
    pos: u64,
}

impl SanitizedFile {
    fn new(bytes: FileBytes, layout: &LasLayout) -> Self {
        let hs = usize::from(layout.raw.header_size).min(bytes.len());
        let mut header = bytes[..hs].to_vec();
        let n_vlrs = layout.vlr_count;
        if header.len() >= 104 {
            header[100..104].copy_from_slice(&n_vlrs.to_le_bytes());
        }
        if header.len() >= 247 && layout.raw.number_of_evlrs.is_some() {
            header[235..243].copy_from_slice(&0u64.to_le_bytes());
            header[243..247].copy_from_slice(&0u32.to_le_bytes());
        }
        SanitizedFile {
            bytes,
            header,
            pos: 0,
        }
    }
}

impl Read for SanitizedFile {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let pos = self.pos as usize;
        let n = if pos < self.header.len() {
            let src = &self.header[pos..];
            let n = src.len().min(buf.len());
            buf[..n].copy_from_slice(&src[..n]);
            n
        } else if pos < self.bytes.len() {
            let src = &self.bytes[pos..];
            let n = src.len().min(buf.len());
            buf[..n].copy_from_slice(&src[..n]);
            n
        } else {
            0
        };
        self.pos += n as u64;
        Ok(n)
    }
}

impl Seek for SanitizedFile {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        let len = self.bytes.len() as i128;
        let new = match to {
            SeekFrom::Start(o) => o as i128,
            SeekFrom::End(d) => len + d as i128,
            SeekFrom::Current(d) => self.pos as i128 + d as i128,
        };
        if new < 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "seek before the start of the file",
            ));
        }
        self.pos = new.min(u64::MAX as i128) as u64;
        Ok(self.pos)
    }
}

/// The chunk-table offset stored at the start of the point data (or, when a
/// writer could not update it, in the last 8 bytes), if it points inside the
/// file, and whether it was the one at the start (where the `laz` crate's own
/// decoder looks for it).
fn chunk_table_offset(bytes: &[u8], s: u64) -> Option<(u64, bool)> {
    let len = bytes.len() as u64;
    let at = |o: u64| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&bytes[o as usize..o as usize + 8]);
        i64::from_le_bytes(a)
    };
    let valid = |t: i64| t > s as i64 && (t as u64).checked_add(8).is_some_and(|e| e <= len);
    let t = at(s);
    if valid(t) {
        return Some((t as u64, true));
    }
    if len >= 8 && len - 8 >= s {
        let t = at(len - 8);
        if valid(t) {
            return Some((t as u64, false));
        }
    }
    None
}

impl PointSource for LazSource {
    fn info(&self) -> &SourceInfo {
        &self.info
    }

    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        self.read_with(threads, chunk_points, sink)
    }

    fn read_parallel(
        &self,
        chunk_points: usize,
        threads: usize,
        sink: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        match &self.chunks {
            Some((vlr, spans)) if threads > 1 => {
                self.decode_chunks_unordered(vlr, spans, threads, chunk_points, sink)
            }
            _ => self.read_with(threads, chunk_points, &mut |c: &[DVec3]| sink(c)),
        }
    }

    fn details(&self) -> SourceDetails {
        SourceDetails {
            warnings: self.layout.warnings.clone(),
            crs: self.layout.crs.clone(),
            record_length: Some(self.layout.record_length),
            random_access: false,
        }
    }
}
