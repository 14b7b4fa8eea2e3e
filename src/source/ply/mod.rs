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

use crate::error::Location;
use crate::source::{
    ChunkSink, FileBytes, Format, ParChunkSink, PointSample, PointSource, ReadStats, SourceDetails,
    SourceInfo,
};
use crate::{Error, Result};

pub mod ascii;
pub mod binary;
pub mod header;

use header::{Encoding, PlyHeader, Property, Scalar};

/// Where the vertices are and how x, y, z sit in a record.
#[derive(Debug, Clone)]
pub struct VertexLayout {
    /// Index of the vertex element in the header.
    pub element: usize,
    /// Number of vertices.
    pub count: u64,
    /// Property indices of x, y, z.
    pub xyz: [usize; 3],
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
        let Some(element) = header.elements.iter().position(|e| e.name == "vertex") else {
            let names: Vec<&str> = header.elements.iter().map(|e| e.name.as_str()).collect();
            return Err(Error::bad_input(
                path,
                Some(Location::Line(1)),
                format!("the PLY header has no `vertex` element (elements: [{}])", names.join(", ")),
                "xsect reads the x, y, z of the `vertex` element; export the points as PLY vertices",
            ));
        };
        let el = &header.elements[element];
        let mut xyz = [usize::MAX; 3];
        let mut types = [Scalar::F32; 3];
        for (axis, want) in ["x", "y", "z"].iter().enumerate() {
            match el
                .properties
                .iter()
                .position(|p| p.name().eq_ignore_ascii_case(want))
            {
                Some(i) => match &el.properties[i] {
                    Property::Scalar { ty, .. } => {
                        xyz[axis] = i;
                        types[axis] = *ty;
                    }
                    Property::List { .. } => {
                        return Err(Error::bad_input(
                            path,
                            None,
                            format!("vertex property `{want}` is a list, not a number"),
                            "x, y and z must be scalar properties",
                        ))
                    }
                },
                None => {
                    let names: Vec<&str> = el.properties.iter().map(|p| p.name()).collect();
                    return Err(Error::bad_input(
                        path,
                        None,
                        format!(
                            "the vertex element has no `{want}` property (properties: [{}])",
                            names.join(", ")
                        ),
                        "xsect needs x, y and z vertex properties",
                    ));
                }
            }
        }
        let mut vertex = VertexLayout {
            element,
            count: el.count,
            xyz,
            types,
            start: header.body_offset,
            start_line: header.body_line,
            stride: None,
            offsets: [0; 3],
        };
        match header.encoding {
            Encoding::Ascii => ascii::locate_vertices(path, &bytes, &header, &mut vertex)?,
            _ => binary::locate_vertices(path, &bytes, &header, &mut vertex)?,
        }
        let info = SourceInfo {
            path: path.to_path_buf(),
            format: Format::Ply,
            version: Some(format!("{} {}", header.encoding.keyword(), header.version)),
            point_format: None,
            point_count: Some(vertex.count),
            bounds: None,
            scale: None,
            offset: None,
            attributes: el.properties.iter().map(|p| p.name().to_string()).collect(),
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
            Encoding::Ascii => ascii::read_vertices(
                self.path(),
                &self.bytes,
                &self.header,
                &self.vertex,
                chunk_points,
                sink,
            ),
            _ => binary::read_vertices(
                self.path(),
                &self.bytes,
                &self.header,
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
                &self.header,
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
            &self.header,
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
}
