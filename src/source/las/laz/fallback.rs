//! The `las` crate's LAZ reader, for what the chunk decoders do not take:
//! COPC's variable-size chunk table (the crate's parallel reader) and LAZ 1.0
//! point-wise files (one thread), over a view of the file whose header
//! cannot drive the crate's allocations by a corrupt count.

use super::*;

impl LazSource {
    /// The `las` crate's reader, for files without a fixed-size chunk
    /// table at the start of the point data (COPC's variable-size table: its
    /// parallel reader; LAZ 1.0 point-wise files: one thread), over a
    /// [`SanitizedFile`] view of the file.
    pub(super) fn read_through_las(
        &self,
        threads: usize,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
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
}

/// The file as the `las` crate sees it: the header's VLR count replaced by
/// the number of VLRs really present and the EVLR count set to 0, so the
/// crate's own header parse cannot be driven by a corrupt count (it
/// allocates VLR/EVLR payloads by their declared lengths).
#[derive(Debug)]
pub(super) struct SanitizedFile {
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
