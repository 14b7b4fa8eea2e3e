//! Opening a LAZ file: the laszip VLR and the chunk table checked before the
//! `las`/`laz` crates see the file, so corrupt counts cannot drive
//! allocations ([`LazSource::new`]), and every decoded point checked against
//! the header's bounds.

use super::*;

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
}

/// The header's bounds widened by half a scale step (and a relative 1e-12)
/// for its rounding: every decoded point must lie inside. `None` when the
/// header sets no usable bounds (all six zero, non-finite or min > max):
/// then nothing is checked here (the run plans from the scanned extent).
pub(super) fn header_box(raw: &crate::source::las::raw::RawHeader) -> Option<(DVec3, DVec3)> {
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
pub(super) fn outside_bounds(
    bounds: Option<(DVec3, DVec3)>,
    probe: &kernels::Probe,
    pts: &[DVec3],
    raw: &crate::source::las::raw::RawHeader,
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

pub(super) fn le_u16(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}

/// The byte range and point count of every chunk of a fixed-size table
/// that holds points, the first starting at `data` (after the chunk-table
/// offset): `chunk_size` points each, the last chunk the rest.
pub(super) fn chunk_spans(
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

/// The chunk-table offset stored at the start of the point data (or, when a
/// writer could not update it, in the last 8 bytes), if it points inside the
/// file, and whether it was the one at the start (where the `laz` crate's own
/// decoder looks for it).
pub(super) fn chunk_table_offset(bytes: &[u8], s: u64) -> Option<(u64, bool)> {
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

/// Checks the layer sizes at the start of every layered chunk (point formats
/// 6–10): `[first point, record_length bytes][u32 count][u32 size per layer]`
/// must fit in the chunk, so no layer size can drive an allocation; and the
/// chunk's own point count must be `counts[i]`, what the header's point count
/// and the chunk table leave for it (a header declaring more points than the
/// chunks hold would otherwise decode garbage points past a chunk's end).
pub(super) fn check_layered_chunks(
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
