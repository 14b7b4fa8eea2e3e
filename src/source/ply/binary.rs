//! Binary PLY bodies (little- or big-endian). Elements before the vertices
//! are skipped record by record (fixed-size ones in one step); fixed-stride
//! vertices are checked against the file length at open and then read by
//! index (so several threads can read disjoint ranges).

use std::path::Path;

use glam::DVec3;

use super::header::{fixed_size, shown, walk_to_vertices, Encoding, Field, PlyHeader, Scalar};
use super::VertexLayout;
use crate::error::Location;
use crate::source::emit::{merge_stats, SplitMix};
use crate::source::kernels;
use crate::source::{Emitter, ParChunkSink, PointSample, ReadStats};
use crate::{Error, Result};

fn truncated(path: &Path, at: usize, what: String) -> Error {
    Error::bad_input(
        path,
        Some(Location::Byte(at as u64)),
        what,
        "the file is truncated or its element counts are wrong: copy or export it again",
    )
}

/// Walks one record of `fields` (of element `el`) from `pos`: decodes the
/// x, y, z it reads into `vals` (only the vertex record reads any) and skips
/// the rest; returns the position after it, never past the end of `bytes`.
#[inline]
fn walk_record(
    path: &Path,
    bytes: &[u8],
    el: &str,
    fields: &[Field],
    mut pos: usize,
    be: bool,
    vals: &mut [f64; 3],
) -> Result<usize> {
    let ends_inside = || {
        // (the elements before the vertices are not named `vertex`)
        let what = if el == "vertex" {
            "file ends inside a vertex record".into()
        } else {
            format!("file ends inside an `{el}` record")
        };
        truncated(path, bytes.len(), what)
    };
    for f in fields {
        match *f {
            Field::Skip(n) => {
                pos = pos.saturating_add(n as usize);
                if pos > bytes.len() {
                    return Err(ends_inside());
                }
            }
            Field::Read { axis, ty } => {
                let Some(b) = bytes.get(pos..).filter(|b| b.len() >= ty.size()) else {
                    return Err(ends_inside());
                };
                vals[usize::from(axis)] = ty.decode(b, be);
                pos += ty.size();
            }
            // never past the end
            Field::List { count, item } => pos = skip_list(path, bytes, el, count, item, pos, be)?,
        }
    }
    Ok(pos)
}

/// Skips one list (its count, then its items) at `pos`.
fn skip_list(
    path: &Path,
    bytes: &[u8],
    el: &str,
    count: Scalar,
    item: Scalar,
    pos: usize,
    be: bool,
) -> Result<usize> {
    let Some(b) = bytes.get(pos..).filter(|b| b.len() >= count.size()) else {
        return Err(truncated(
            path,
            pos.min(bytes.len()),
            format!("file ends inside a list of element `{el}`"),
        ));
    };
    let n = count.decode(b, be);
    if n < 0.0 {
        return Err(Error::bad_input(
            path,
            Some(Location::Byte(pos as u64)),
            format!("negative list length {n} in element `{el}`"),
            "the file is corrupt: copy or export it again",
        ));
    }
    let end = pos
        .saturating_add(count.size())
        .saturating_add((n as usize).saturating_mul(item.size()));
    if end > bytes.len() {
        return Err(truncated(
            path,
            bytes.len(),
            format!("file ends inside a list of {n} items of element `{el}`"),
        ));
    }
    Ok(end)
}

/// Skips all `count` records of element `el` (fields `fields`) from `pos`.
fn skip_element(
    path: &Path,
    bytes: &[u8],
    el: &str,
    count: u64,
    fields: &[Field],
    pos: usize,
    encoding: Encoding,
) -> Result<usize> {
    if let Some(size) = fixed_size(fields, encoding) {
        let need = u128::from(count) * u128::from(size);
        if pos as u128 + need > bytes.len() as u128 {
            return Err(truncated(
                path,
                bytes.len(),
                format!(
                    "element `{el}` declares {count} records of {size} bytes from byte {pos}, more than the file holds",
                ),
            ));
        }
        return Ok(pos + need as usize);
    }
    let be = encoding == Encoding::BinaryBigEndian;
    let mut p = pos;
    for _ in 0..count {
        p = walk_record(path, bytes, el, fields, p, be, &mut [0.0; 3])?;
    }
    Ok(p)
}

/// Skips the elements before the vertices; returns the vertex layout and
/// checks that fixed-stride vertices fit in the file.
pub fn locate_vertices(path: &Path, bytes: &[u8], h: &PlyHeader) -> Result<VertexLayout> {
    let mut pos = h.body_offset;
    let rec = walk_to_vertices(path, bytes, h, &mut |name, count, fields| {
        pos = skip_element(path, bytes, &shown(name), count, fields, pos, h.encoding)?;
        Ok(())
    })?;
    let count = rec.count;
    let mut v = VertexLayout {
        count,
        types: rec.types,
        start: pos,
        start_line: h.body_line,
        stride: None,
        offsets: [0; 3],
        fields: rec.fields,
    };
    if let Some(stride) = fixed_size(&v.fields, h.encoding) {
        let mut off = 0usize;
        for f in &v.fields {
            match *f {
                Field::Skip(n) => off += n as usize,
                Field::Read { axis, ty } => {
                    v.offsets[usize::from(axis)] = off;
                    off += ty.size();
                }
                Field::List { .. } => {}
            }
        }
        let need = u128::from(count) * u128::from(stride);
        if pos as u128 + need > bytes.len() as u128 {
            let have = (bytes.len() - pos.min(bytes.len())) as u64 / stride.max(1);
            return Err(truncated(
                path,
                bytes.len(),
                format!(
                    "truncated vertex data: the header declares {count} vertices of {stride} bytes from byte {pos}, but the file ({} bytes) holds only {have}",
                    bytes.len()
                ),
            ));
        }
        v.stride = Some(stride as usize);
    }
    Ok(v)
}

#[inline(always)]
fn f32le(b: &[u8], o: usize) -> f64 {
    let a = b
        .get(o..o + 4)
        .and_then(|s| s.first_chunk::<4>())
        .copied()
        .unwrap_or([0; 4]);
    f64::from(f32::from_le_bytes(a))
}

#[inline(always)]
fn f64le(b: &[u8], o: usize) -> f64 {
    let a = b
        .get(o..o + 8)
        .and_then(|s| s.first_chunk::<8>())
        .copied()
        .unwrap_or([0; 8]);
    f64::from_le_bytes(a)
}

/// Reads vertices `first..first + count` to `sink`.
#[allow(clippy::too_many_arguments)]
pub fn read_vertices(
    path: &Path,
    bytes: &[u8],
    v: &VertexLayout,
    be: bool,
    first: u64,
    count: u64,
    chunk_points: usize,
    sink: &mut dyn FnMut(&[DVec3]) -> Result<()>,
) -> Result<ReadStats> {
    let [tx, ty, tz] = v.types;
    let [ox, oy, oz] = v.offsets;
    if let Some(stride) = v.stride.filter(|&s| s > 0) {
        // Fixed stride: fill whole chunks, then drop non-finite points.
        let cap = chunk_points.clamp(1, 1 << 24);
        let start = v.start + first as usize * stride;
        let data = &bytes[start..start + count as usize * stride];
        let mut st = crate::source::emit::ChunkStats::default();
        let fast_f32 = !be && tx == Scalar::F32 && ty == Scalar::F32 && tz == Scalar::F32;
        let fast_f64 = !be && tx == Scalar::F64 && ty == Scalar::F64 && tz == Scalar::F64;
        let adjacent_f32 = fast_f32 && oy == ox + 4 && oz == ox + 8;
        let adjacent_f64 = fast_f64 && oy == ox + 8 && oz == ox + 16;
        if adjacent_f32 || adjacent_f64 {
            // The common layouts: x, y, z adjacent little-endian float32 or
            // float64. One vectorised pass per chunk converts into a buffer
            // allocated (and zeroed) once and probes bounds and NaNs.
            let mut buf = vec![DVec3::ZERO; cap.min(count as usize)];
            for block in data.chunks(cap * stride) {
                let n = (block.len() / stride).min(buf.len());
                let out = &mut buf[..n];
                let probe = if adjacent_f32 {
                    kernels::f32_xyz(block, stride, ox, out)
                } else {
                    kernels::f64_xyz(block, stride, ox, out)
                };
                let kept = st.take_probed(out, &probe);
                if kept > 0 {
                    sink(&out[..kept])?;
                }
            }
            return Ok(st.finish(data.len() as u64));
        }
        let mut buf: Vec<DVec3> = Vec::with_capacity(cap.min(count as usize));
        for block in data.chunks(cap * stride) {
            buf.clear();
            let recs = block.chunks_exact(stride);
            if fast_f32 {
                buf.extend(recs.map(|r| DVec3::new(f32le(r, ox), f32le(r, oy), f32le(r, oz))));
            } else if fast_f64 {
                buf.extend(recs.map(|r| DVec3::new(f64le(r, ox), f64le(r, oy), f64le(r, oz))));
            } else {
                buf.extend(recs.map(|r| {
                    DVec3::new(
                        tx.decode(&r[ox..], be),
                        ty.decode(&r[oy..], be),
                        tz.decode(&r[oz..], be),
                    )
                }));
            }
            st.take(&mut buf);
            if !buf.is_empty() {
                sink(&buf)?;
            }
        }
        return Ok(st.finish(data.len() as u64));
    }
    // Vertices with list properties: walk every record.
    let mut em = Emitter::new(chunk_points, |c: &[DVec3]| sink(c));
    let mut pos = v.start;
    let mut vals = [0.0f64; 3];
    for _ in 0..v.count {
        pos = walk_record(path, bytes, "vertex", &v.fields, pos, be, &mut vals)?;
        em.push(DVec3::from_array(vals))?;
    }
    let read_bytes = (pos - v.start) as u64;
    let mut s = em.finish(true)?;
    s.bytes = read_bytes;
    Ok(s)
}

/// Reads fixed-stride vertices on up to `threads` threads.
#[allow(clippy::too_many_arguments)]
pub fn read_parallel(
    path: &Path,
    bytes: &[u8],
    v: &VertexLayout,
    be: bool,
    chunk_points: usize,
    threads: usize,
    sink: &ParChunkSink<'_>,
) -> Result<ReadStats> {
    use crate::source::las::mmap::{split_ranges, MIN_PART_RECORDS};
    let ranges = split_ranges(v.count, threads, MIN_PART_RECORDS);
    let results: Vec<Result<ReadStats>> = std::thread::scope(|s| {
        let hs: Vec<_> = ranges
            .iter()
            .map(|&(first, count)| {
                crate::error::spawn_scoped(s, "a PLY reader thread", move || {
                    read_vertices(path, bytes, v, be, first, count, chunk_points, &mut |c| {
                        sink(c)
                    })
                })
            })
            .collect();
        hs.into_iter()
            .map(|j| {
                j?.join().unwrap_or_else(|_| {
                    Err(Error::bad_input(
                        path,
                        None,
                        "a reader thread panicked",
                        "this is a bug in xsect; please report it",
                    ))
                })
            })
            .collect()
    });
    let mut parts = Vec::new();
    for r in results {
        parts.push(r?);
    }
    Ok(merge_stats(&parts))
}

/// A uniform sample of fixed-stride vertices, read by index.
pub fn sample(
    bytes: &[u8],
    v: &VertexLayout,
    be: bool,
    max_points: usize,
    seed: u64,
) -> PointSample {
    let Some(stride) = v.stride.filter(|&s| s > 0) else {
        return PointSample::default();
    };
    let n = v.count;
    let idx: Vec<u64> = if n <= max_points as u64 {
        (0..n).collect()
    } else {
        let mut rng = SplitMix(seed);
        let mut i: Vec<u64> = (0..max_points).map(|_| rng.below(n)).collect();
        i.sort_unstable();
        i.dedup();
        i
    };
    let points = idx
        .iter()
        .map(|&i| {
            let r = &bytes[v.start + i as usize * stride..];
            DVec3::new(
                v.types[0].decode(&r[v.offsets[0]..], be),
                v.types[1].decode(&r[v.offsets[1]..], be),
                v.types[2].decode(&r[v.offsets[2]..], be),
            )
        })
        .filter(|p| p.is_finite())
        .collect();
    PointSample {
        points,
        population: n,
    }
}
