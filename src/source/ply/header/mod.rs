//! The PLY header: `ply`, `format`, `comment`/`obj_info`, `element`,
//! `property` (scalar or list) and `end_header`, with CR, LF or CRLF line ends.
//!
//! The header is read as a stream of lines ([`Lines`]) straight from the
//! file's bytes, and only what the readers need is kept, so that a header
//! declaring a million properties or elements costs next to nothing
//! (issue 15): [`PlyHeader`] holds the format, where the body starts, the
//! vertex element's place and count, and the first [`NAMES_KEPT`] element
//! and vertex property names (for messages and `xsect info`), not a record
//! per element or property. The readers walk the lines again
//! ([`walk_to_vertices`]): each element before the vertices becomes a
//! record of [`Field`]s (consecutive scalars merged into one skip; one field
//! per list property), its records are skipped and the fields dropped, and
//! the vertex element becomes the record the reader keeps (x, y, z, the
//! skips between them and its lists). Elements after the vertices are only
//! checked.

mod fields;
mod lines;

pub use fields::{fixed_size, walk_to_vertices, Field, VertexRecord};
pub use lines::{Line, Lines};

use std::path::Path;

use crate::error::Location;
use crate::{Error, Result};

/// The largest header xsect will look through for `end_header`.
pub const MAX_HEADER_BYTES: usize = 16 << 20;

/// Body encodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Whitespace-separated text.
    Ascii,
    /// Binary, little-endian.
    BinaryLittleEndian,
    /// Binary, big-endian.
    BinaryBigEndian,
}

impl Encoding {
    /// The keyword as written in the header.
    pub fn keyword(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::BinaryLittleEndian => "binary_little_endian",
            Encoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// PLY scalar types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    /// int8 / char
    I8,
    /// uint8 / uchar
    U8,
    /// int16 / short
    I16,
    /// uint16 / ushort
    U16,
    /// int32 / int
    I32,
    /// uint32 / uint
    U32,
    /// float32 / float
    F32,
    /// float64 / double
    F64,
}

impl Scalar {
    /// Parses a type name, aliases included.
    pub fn parse(s: &[u8]) -> Option<Scalar> {
        Some(match s {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// Size in bytes in a binary body.
    pub fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// True for the integer types.
    pub fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Decodes one value from the start of `b` (at least `size()` bytes).
    #[inline]
    pub fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                if big_endian {
                    <$t>::from_be_bytes(a) as f64
                } else {
                    <$t>::from_le_bytes(a) as f64
                }
            }};
        }
        match self {
            Scalar::I8 => f64::from(b[0] as i8),
            Scalar::U8 => f64::from(b[0]),
            Scalar::I16 => get!(i16, 2),
            Scalar::U16 => get!(u16, 2),
            Scalar::I32 => get!(i32, 4),
            Scalar::U32 => get!(u32, 4),
            Scalar::F32 => get!(f32, 4),
            Scalar::F64 => get!(f64, 8),
        }
    }
}

/// How many element names and vertex property names a [`PlyHeader`] keeps
/// (for messages and `xsect info`); the rest are only counted.
pub const NAMES_KEPT: usize = 64;

/// Header words longer than this are cut (with `…`) where they are kept or shown.
const WORD_SHOWN: usize = 64;

/// A header word (a name, a type, a version) as text, cut to [`WORD_SHOWN`] bytes.
pub fn shown(word: &[u8]) -> String {
    if word.len() <= WORD_SHOWN {
        return String::from_utf8_lossy(word).into_owned();
    }
    let mut s = String::from_utf8_lossy(&word[..WORD_SHOWN]).into_owned();
    s.push('…');
    s
}

/// One `property` line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Property<'a> {
    /// `property TYPE NAME`
    Scalar {
        /// Name.
        name: &'a [u8],
        /// Type.
        ty: Scalar,
    },
    /// `property list COUNT_TYPE ITEM_TYPE NAME`
    List {
        /// Name.
        name: &'a [u8],
        /// Type of the item count.
        count: Scalar,
        /// Type of the items.
        item: Scalar,
    },
}

impl<'a> Property<'a> {
    /// The property's name.
    pub fn name(&self) -> &'a [u8] {
        match *self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

/// The first [`NAMES_KEPT`] names of a list (each cut to 64 bytes) and how
/// many there are.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NameList {
    /// The first names.
    pub first: Vec<String>,
    /// How many names there are.
    pub total: u64,
    /// True when a kept name was cut.
    pub cut: bool,
}

impl NameList {
    fn push(&mut self, name: &[u8]) {
        if self.first.len() < NAMES_KEPT {
            self.cut |= name.len() > WORD_SHOWN;
            self.first.push(shown(name));
        }
        self.total += 1;
    }

    /// True when every name is kept, uncut.
    pub fn is_complete(&self) -> bool {
        !self.cut && self.first.len() as u64 == self.total
    }
}

impl std::fmt::Display for NameList {
    /// `a, b, c`, or `a, b, …, and 699 998 more`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.first.join(", "))?;
        let more = self.total - self.first.len() as u64;
        if more > 0 {
            write!(f, ", … and {more} more")?;
        }
        Ok(())
    }
}

/// The `vertex` element, as the header declares it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VertexElement {
    /// Its place among the elements (0: the first).
    pub index: u64,
    /// Declared number of vertices.
    pub count: u64,
    /// Its property names.
    pub properties: NameList,
}

/// A parsed PLY header: what the readers need, whatever its size.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyHeader {
    /// Body encoding.
    pub encoding: Encoding,
    /// Format version (normally "1.0"; cut to 64 bytes).
    pub version: String,
    /// The element names.
    pub elements: NameList,
    /// The first element named `vertex`.
    pub vertex: Option<VertexElement>,
    /// Byte offset of the body (just past the `end_header` line end).
    pub body_offset: usize,
    /// 1-based line number of the body's first line (ASCII bodies).
    pub body_line: u64,
}

impl PlyHeader {
    /// Parses the header at the start of `bytes`.
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<PlyHeader> {
        let mut lines = Lines::new(path, bytes)?;
        let mut encoding = None;
        let mut version = String::new();
        let mut elements = NameList::default();
        let mut vertex: Option<VertexElement> = None;
        let mut in_vertex = false;
        loop {
            match lines.next_line()? {
                Line::Format {
                    encoding: e,
                    version: v,
                } => {
                    encoding = Some(e);
                    version = shown(v);
                }
                Line::Element { name, count } => {
                    in_vertex = vertex.is_none() && name == b"vertex";
                    if in_vertex {
                        vertex = Some(VertexElement {
                            index: elements.total,
                            count,
                            properties: NameList::default(),
                        });
                    }
                    elements.push(name);
                }
                Line::Property(p) => {
                    if let Some(v) = vertex.as_mut().filter(|_| in_vertex) {
                        v.properties.push(p.name());
                    }
                }
                Line::End => break,
            }
        }
        let Some(encoding) = encoding else {
            return Err(Error::bad_input(
                path,
                Some(Location::Line(2)),
                "the header has no `format` line",
                "add `format ascii 1.0` (or binary_little_endian)",
            ));
        };
        Ok(PlyHeader {
            encoding,
            version,
            elements,
            vertex,
            body_offset: lines.offset(),
            body_line: lines.line() + 1,
        })
    }

    /// All the vertex element's property names, read from the header again
    /// (for `xsect info`; [`VertexElement::properties`] keeps the first ones).
    pub fn vertex_property_names(&self, path: &Path, bytes: &[u8]) -> Result<Vec<String>> {
        let mut names = Vec::new();
        let Some(v) = &self.vertex else {
            return Ok(names);
        };
        let mut lines = Lines::new(path, bytes)?;
        let mut element = None::<u64>;
        loop {
            match lines.next_line()? {
                Line::Element { .. } => {
                    let e = element.map_or(0, |e| e + 1);
                    if e > v.index {
                        break;
                    }
                    element = Some(e);
                }
                Line::Property(p) if element == Some(v.index) => {
                    names.push(String::from_utf8_lossy(p.name()).into_owned());
                }
                Line::End => break,
                _ => {}
            }
        }
        Ok(names)
    }
}

#[cfg(test)]
mod tests;
