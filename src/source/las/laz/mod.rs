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

mod decode;
mod fallback;
mod validate;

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

use validate::{header_box, outside_bounds};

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

impl LazSource {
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
        self.read_through_las(threads, chunk_points, sink)
    }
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
