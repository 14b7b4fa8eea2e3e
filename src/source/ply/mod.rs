//! Stanford PLY point sources: the `vertex` element's x, y, z of any scalar
//! type, from ascii, binary_little_endian or binary_big_endian bodies. Other
//! properties, list properties and other elements (before or after the
//! vertices) are skipped.
//!
//! * [`header`]: the header grammar.
//! * [`binary`]: binary bodies (fixed-stride vertices are read by index).
//! * [`ascii`]: text bodies (a token stream with line numbers for errors).

use std::path::Path;

use glam::DVec3;

use crate::source::{
    ChunkSink, FileBytes, Format, ParChunkSink, PointSample, PointSource, ReadStats, SourceDetails,
    SourceInfo,
};
use crate::Result;

pub mod ascii;
pub mod binary;
pub mod header;

use header::{Encoding, Field, PlyHeader, Scalar};

/// Where the vertices are and how x, y, z sit in a record.
#[derive(Debug, Clone)]
pub struct VertexLayout {
    /// Number of vertices.
    pub count: u64,
    /// The vertex record: x, y, z, the skips between them, its lists.
    pub fields: Vec<Field>,
    /// Types of x, y, z.
    pub types: [Scalar; 3],
    /// Byte offset of the first vertex record.
    pub start: usize,
    /// 1-based line of the first vertex record (ascii).
    pub start_line: u64,
    /// Bytes per vertex (binary, no list properties).
    pub stride: Option<usize>,
    /// Byte offsets of x, y, z inside a fixed-stride record.
    pub offsets: [usize; 3],
}

/// A PLY file.
#[derive(Debug)]
pub struct PlySource {
    info: SourceInfo,
    header: PlyHeader,
    vertex: VertexLayout,
    bytes: FileBytes,
}

impl PlySource {
    /// Parses the header, finds the vertex element and checks the body holds it.
    pub fn open(path: &Path, bytes: FileBytes) -> Result<PlySource> {
        let header = PlyHeader::parse(path, &bytes)?;
        let vertex = match header.encoding {
            Encoding::Ascii => ascii::locate_vertices(path, &bytes, &header)?,
            _ => binary::locate_vertices(path, &bytes, &header)?,
        };
        // the first names (all of them, on any ordinary file);
        // `all_attributes` lists every one for `xsect info`
        let attributes = header
            .vertex
            .as_ref()
            .map(|v| v.properties.first.clone())
            .unwrap_or_default();
        let info = SourceInfo {
            path: path.to_path_buf(),
            format: Format::Ply,
            version: Some(format!("{} {}", header.encoding.keyword(), header.version)),
            point_format: None,
            point_count: Some(vertex.count),
            bounds: None,
            scale: None,
            offset: None,
            attributes,
            crs: None,
            file_size: bytes.len_u64(),
        };
        Ok(PlySource {
            info,
            header,
            vertex,
            bytes,
        })
    }

    /// The parsed header.
    pub fn header(&self) -> &PlyHeader {
        &self.header
    }

    fn big_endian(&self) -> bool {
        self.header.encoding == Encoding::BinaryBigEndian
    }
}

impl PointSource for PlySource {
    fn info(&self) -> &SourceInfo {
        &self.info
    }

    fn read(&self, chunk_points: usize, sink: &mut ChunkSink<'_>) -> Result<ReadStats> {
        match self.header.encoding {
            Encoding::Ascii => {
                ascii::read_vertices(self.path(), &self.bytes, &self.vertex, chunk_points, sink)
            }
            _ => binary::read_vertices(
                self.path(),
                &self.bytes,
                &self.vertex,
                self.big_endian(),
                0,
                self.vertex.count,
                chunk_points,
                sink,
            ),
        }
    }

    fn mapped_bytes(&self) -> Option<&[u8]> {
        Some(&self.bytes)
    }

    fn can_read_parts(&self) -> bool {
        self.header.encoding != Encoding::Ascii && self.vertex.stride.is_some()
    }

    fn read_part(
        &self,
        part: usize,
        parts: usize,
        chunk_points: usize,
        sink: &mut ChunkSink<'_>,
    ) -> Result<ReadStats> {
        if !self.can_read_parts() {
            return crate::source::read_part_whole(self, part, chunk_points, sink);
        }
        match crate::source::las::mmap::part_range(self.vertex.count, part, parts) {
            Some((first, count)) => binary::read_vertices(
                self.path(),
                &self.bytes,
                &self.vertex,
                self.big_endian(),
                first,
                count,
                chunk_points,
                sink,
            ),
            None => Ok(ReadStats::default()),
        }
    }

    fn read_parallel(
        &self,
        chunk_points: usize,
        threads: usize,
        sink: &ParChunkSink<'_>,
    ) -> Result<ReadStats> {
        if !self.can_read_parts() {
            return self.read(chunk_points, &mut |c: &[DVec3]| sink(c));
        }
        binary::read_parallel(
            self.path(),
            &self.bytes,
            &self.vertex,
            self.big_endian(),
            chunk_points,
            threads,
            sink,
        )
    }

    fn sample(&self, max_points: usize, seed: u64) -> Result<PointSample> {
        match (self.header.encoding, self.vertex.stride) {
            (Encoding::Ascii, _) | (_, None) => {
                let mut r = crate::source::Reservoir::new(max_points, seed);
                self.read(1 << 16, &mut |c: &[DVec3]| {
                    c.iter().for_each(|p| r.offer(*p));
                    Ok(())
                })?;
                Ok(r.finish())
            }
            _ => Ok(binary::sample(
                &self.bytes,
                &self.vertex,
                self.big_endian(),
                max_points,
                seed,
            )),
        }
    }

    fn details(&self) -> SourceDetails {
        SourceDetails {
            warnings: Vec::new(),
            crs: None,
            record_length: self.vertex.stride.map(|s| s as u64),
            random_access: self.vertex.stride.is_some() && self.header.encoding != Encoding::Ascii,
        }
    }

    fn all_attributes(&self) -> Vec<String> {
        match &self.header.vertex {
            Some(v) if !v.properties.is_complete() => self
                .header
                .vertex_property_names(self.path(), &self.bytes)
                .unwrap_or_else(|_| self.info.attributes.clone()),
            _ => self.info.attributes.clone(),
        }
    }
}
