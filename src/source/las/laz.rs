//! LASzip-compressed LAS (COPC files included) through the `las` crate's LAZ
//! reader, streamed chunk by chunk; x, y, z are taken from the decompressed
//! raw records and converted like uncompressed LAS.
//!
//! Before the `las`/`laz` crates see the file, [`LazSource::new`] checks the
//! laszip VLR (item sizes add up to the record length) and the chunk table
//! (its entry count is bounded by the bytes that hold it, its byte counts by
//! the file, its point counts by the header), so corrupt counts cannot drive
//! allocations. With a chunk table, decoding runs in parallel on all cores
//! (`las` feature `laz-parallel`); without one (LAZ 1.0 point-wise files) it
//! runs on one thread.
//!
//! Known limit: the compressed payload of a chunk is not validated; a corrupt
//! layered (point format 6–10) chunk can make the `laz` crate allocate up to
//! the 4 GiB a layer-size field can state before the read fails.

use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use glam::DVec3;
use las::{LazParallelism, PointDataBuilder, ReaderOptions};

use super::{is_laszip_vlr, LasLayout};
use crate::error::Location;
use crate::source::{
    ChunkSink, Emitter, FileBytes, ParChunkSink, PointSource, ReadStats, SourceDetails, SourceInfo,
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
}

fn le_u16(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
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
        let chunk_size = if laz_vlr.uses_variable_size_chunks() {
            0
        } else {
            u64::from(laz_vlr.chunk_size())
        };
        let mut parallel_ok = false;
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
                Some(t) => {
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
                    parallel_ok = true;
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
        })
    }

    fn read_with(
        &self,
        parallel: bool,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
        let path = self.path();
        let laz_err = |what: String| {
            Error::bad_input(
                path,
                None,
                what,
                "the LAZ file is corrupt or incomplete: copy it again, or re-compress it with laszip/`pdal translate`",
            )
        };
        let mut stats = ReadStats::default();
        if self.layout.point_count == 0 {
            return Ok(stats);
        }
        let par = parallel && self.parallel_ok;
        let opts = ReaderOptions::default().with_laz_parallelism(if par {
            LazParallelism::Yes
        } else {
            LazParallelism::No
        });
        let cursor = Cursor::new(self.bytes.clone());
        let mut reader = catch_unwind(AssertUnwindSafe(|| las::Reader::with_options(cursor, opts)))
            .map_err(|_| laz_err("the LAZ reader crashed on this file's header".into()))?
            .map_err(|e| laz_err(format!("cannot open the LAZ stream: {e}")))?;
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
        let batch = if par {
            (self.chunk_size.min(1 << 20) * threads).max(chunk_points as u64)
        } else {
            (chunk_points as u64).clamp(1, 1 << 20)
        };
        let mut pd = PointDataBuilder::new().for_header(reader.header()).build();
        let scale = self.layout.raw.scale;
        let offset = self.layout.raw.offset;
        let mut em = Emitter::new(chunk_points, |c: &[DVec3]| sink(c));
        let mut done = 0u64;
        loop {
            let n = catch_unwind(AssertUnwindSafe(|| reader.fill_points(batch, &mut pd)))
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
            for r in pd.raw_bytes().chunks_exact(rl) {
                let x = i32::from_le_bytes([r[0], r[1], r[2], r[3]]);
                let y = i32::from_le_bytes([r[4], r[5], r[6], r[7]]);
                let z = i32::from_le_bytes([r[8], r[9], r[10], r[11]]);
                em.push(DVec3::new(
                    f64::from(x) * scale[0] + offset[0],
                    f64::from(y) * scale[1] + offset[1],
                    f64::from(z) * scale[2] + offset[2],
                ))?;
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
        stats = em.finish(true)?;
        stats.bytes = self.bytes.len_u64() - self.layout.point_offset;
        Ok(stats)
    }
}

/// The chunk-table offset stored at the start of the point data (or, when a
/// writer could not update it, in the last 8 bytes), if it points inside the file.
fn chunk_table_offset(bytes: &[u8], s: u64) -> Option<u64> {
    let len = bytes.len() as u64;
    let at = |o: u64| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&bytes[o as usize..o as usize + 8]);
        i64::from_le_bytes(a)
    };
    let valid = |t: i64| t > s as i64 && (t as u64).checked_add(8).is_some_and(|e| e <= len);
    let t = at(s);
    if valid(t) {
        return Some(t as u64);
    }
    if len >= 8 && len - 8 >= s {
        let t = at(len - 8);
        if valid(t) {
            return Some(t as u64);
        }
    }
    None
}

impl PointSource for LazSource {
    fn info(&self) -> &SourceInfo {
        &self.info
    }

    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats> {
        self.read_with(true, chunk_points, sink)
    }

    fn read_parallel(
        &self,
        chunk_points: usize,
        threads: usize,
        sink: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        self.read_with(threads > 1, chunk_points, &mut |c: &[DVec3]| sink(c))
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
